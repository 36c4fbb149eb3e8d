"""The minimal unrealizable core (:mod:`assured.planning.explain.core`): unrealizable, every
proper subset realizable, found in about n + 2 checks, each decided as a synthesis of its own
would; assumption-only entries are kept, not blamed."""

from __future__ import annotations

import itertools
from pathlib import Path
from random import Random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from assured import config
from assured.planning.explain.core import _Checks, entries_and_assumed, find_core, whole_check
from assured.planning.explain.explanation import explain
from assured.planning.mission.compiler import parse_mission
from support.explanations import (
    check_core,
    check_play,
    load_unrealizable,
    realizable,
    small_missions,
)

#: The benchmark family at 6 x 6 (patrol of three corners, alert in the bottom half), the corner
#: (5, 5) walled in, moves that may fail (assumed not to fail forever).
WALLED_FAMILY = """\
workspace: {rows: 6, cols: 6, start: [0, 0], obstacles: [[2, 3], [4, 5], [5, 4]]}
capabilities: [{motion: {can_fail: true}}, alert]
mission:
  - patrol: [[0, 0], [5, 5], [0, 5]]
  - alert_in: {rows: [3, 4, 5]}
"""


@pytest.mark.parametrize("name", ["walled_in", "avoided_patrol", "alert_contradiction"])
def test_the_cores_of_the_examples_are_minimal(missions_dir: Path, name: str) -> None:
    mission = load_unrealizable(missions_dir, name)
    found = find_core(mission.problem)
    check_core(mission.problem, found.core, found.assumed)
    assert found.checks <= len(mission.problem.objectives) + 2


def test_assumption_entries_are_kept_not_blamed() -> None:
    mission = parse_mission(
        "workspace: {rows: 2, cols: 2, start: [0, 0]}\n"
        "capabilities: [{motion: {can_fail: true}}]\n"
        "mission: [{patrol: [[1, 1]]}, {avoid: [[1, 1]]}]\n", "fail.yaml",
    )
    found = find_core(mission.problem)
    assert [o.label for o in found.core] == ["mission[0] patrol", "mission[1] avoid"]
    assert found.assumed and all(o.assumptions for o in found.assumed)
    explanation = explain(mission)
    assert explanation.kind == "avoided_target"
    check_play(explanation, mission.problem)


@settings(max_examples=25, deadline=None)
@given(small_missions(), st.randoms(use_true_random=False))
def test_every_check_gives_the_verdict_of_a_synthesis_of_its_own(text: str, rng: Random) -> None:
    """Verdicts by monotonicity and on the whole problem's game, asked in any order, are those
    of a synthesis of the subset alone."""
    problem = parse_mission(text, "random.yaml").problem
    entries, assumed = entries_and_assumed(problem)
    checks = _Checks(problem, entries, assumed, config.MAX_GAME_STATES)
    checks.synthesis(range(len(entries)), whole_check(problem))
    subsets = [list(s) for size in range(len(entries) + 1)
               for s in itertools.combinations(range(len(entries)), size)]
    rng.shuffle(subsets)
    for subset in subsets:
        expected = realizable(problem, (*assumed, *(entries[i] for i in subset)))
        assert checks.realizable(subset) == expected, subset


def test_the_family_core_needs_one_synthesis_besides_the_whole_problem() -> None:
    """Walled-in corner, moves that may fail: dropping the patrol is solved on the whole game,
    the environment alone follows from that by monotonicity; only the core is synthesised."""
    mission = parse_mission(WALLED_FAMILY, "family6.yaml")
    found = find_core(mission.problem, whole=whole_check(mission.problem))
    assert found.labels == ("mission[0] patrol",)
    assert (found.checks, found.syntheses) == (4, 2)
    check_core(mission.problem, found.core, found.assumed)
