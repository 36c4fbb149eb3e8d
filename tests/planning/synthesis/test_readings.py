"""The two readings of fair visit and fair patrolling: the exact monitor (2^n - 1 states) up to
the bound, a sound strengthening with a linear monitor beyond it, and the verdicts built on
them (a strengthened controller checked against the formula as written; an unrealizable
strengthening decided exactly, or answered "not decided" with exit 4)."""

from __future__ import annotations

import itertools
import json
from collections.abc import Sequence
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from assured import config
from assured.cli import EXIT_LIMIT, EXIT_OK, app
from assured.errors import MissionError, UndecidedError
from assured.planning.automata.automaton import VIOLATION, Monitor
from assured.planning.automata.lts import LTS
from assured.planning.checker.check import check_controller
from assured.planning.mission.compiler import parse_mission
from assured.planning.mission.patterns import (
    EXACT,
    STRENGTHENED,
    fairness_bits,
    fairness_conjuncts,
    fairness_order,
)
from assured.planning.synthesis.pipeline import synthesize
from assured.planning.synthesis.readings import synthesize_mission


# -- the monitors against the definition ---------------------------------------------------------
def fair(word: Sequence[frozenset[int]], n: int) -> bool:
    """The definition: between two arrivals in ``l_i`` (positions p < q) some position in
    (p, q] is an arrival in ``l(i+1)%n`` (the oracle, written from the formula's meaning)."""
    for i in range(n):
        hits = [p for p, hit in enumerate(word) if i in hit]
        for p, q in itertools.pairwise(hits):
            if not any((i + 1) % n in word[k] for k in range(p + 1, q + 1)):
                return False
    return True


def accepts(monitors: Sequence[Monitor], actions: Sequence[str]) -> bool:
    for monitor in monitors:
        state = monitor.initial
        for action in actions:
            state = int(monitor.table[state, monitor.class_of(action)])
            if state == VIOLATION:
                return False
    return True


@st.composite
def words(draw: st.DrawFn) -> tuple[int, list[frozenset[str]], list[str], list[frozenset[int]]]:
    """n locations over a few actions (locations may share actions) and a word of actions."""
    n = draw(st.integers(1, 5))
    actions = [f"at.0.{k}" for k in range(draw(st.integers(n, n + 2)))]
    sets = [frozenset({actions[i]}) | frozenset(draw(st.lists(st.sampled_from(actions),
                                                              max_size=1)))
            for i in range(n)]
    word = draw(st.lists(st.sampled_from([*actions, "go.0.0"]), max_size=14))
    hits = [frozenset(i for i, s in enumerate(sets) if a in s) for a in word]
    return n, sets, word, hits


@settings(max_examples=300, deadline=None)
@given(words())
def test_exact_monitors_match_the_definition_and_the_strengthening_implies_it(
    case: tuple[int, list[frozenset[str]], list[str], list[frozenset[int]]],
) -> None:
    n, sets, word, hits = case
    expected = fair(hits, n)
    assert accepts([fairness_bits("f", sets)], word) == expected
    assert accepts(fairness_conjuncts("f", sets), word) == expected
    for strengthened in (fairness_order("o", sets), fairness_order("o", sets, value="done")):
        if accepts([strengthened], word):
            assert expected


# -- the property over random small grids ------------------------------------------------------
@st.composite
def fair_missions(draw: st.DrawFn) -> str:
    rows, cols = draw(st.integers(1, 3)), draw(st.integers(2, 4))
    cells = [(r, c) for r in range(rows) for c in range(cols)]
    start = draw(st.sampled_from(cells))
    n = draw(st.integers(2, min(6, len(cells))))
    places = draw(st.lists(st.sampled_from(cells), min_size=n, max_size=n, unique=True))
    blocked = draw(st.lists(st.sampled_from(cells), max_size=2, unique=True))
    obstacles = [list(c) for c in blocked if c != start and c not in places]
    kind = draw(st.sampled_from(["fair_patrolling", "fair_visit"]))
    region = draw(st.booleans())
    entries: list[object] = [list(c) for c in places]
    regions = ""
    if region:  # the first two locations as one region: sets of several cells
        entries = ["Two", *entries[2:]]
        regions = f"regions: {{Two: {json.dumps([list(places[0]), list(places[1])])}}}\n"
    return (f"workspace: {{rows: {rows}, cols: {cols}, start: {list(start)}, "
            f"obstacles: {json.dumps(obstacles)}}}\n{regions}"
            f"mission:\n  - {kind}: {json.dumps(entries)}\n")


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(fair_missions())
def test_a_realizable_strengthening_is_a_controller_of_the_exact_mission(text: str) -> None:
    try:
        strengthened = parse_mission(text, "m.yaml", fair_exact_locations=0)
    except MissionError:  # e.g. a location walled in
        assume(False)
        return
    exact = parse_mission(text, "m.yaml")
    assert [r.kind for _, r in strengthened.readings] == [STRENGTHENED]
    assert [r.kind for _, r in exact.readings] == [EXACT]
    result = synthesize(strengthened.problem)
    event(f"strengthening realizable: {result.realizable}")
    if not result.realizable:
        return
    assert result.controller is not None
    assert synthesize(exact.problem).realizable
    # the formula as written, checked two ways: one bit per location, and the exact monitor
    written = check_controller(strengthened.checked_problem, result.controller)
    assert written.ok, written.summary()
    assert check_controller(exact.problem, result.controller).ok


def test_the_checker_rejects_a_controller_that_breaks_the_fairness() -> None:
    # 1 x 3 corridor, fair patrolling of (0, 0) and (0, 2): the controller that runs
    # (0, 1) (0, 0) (0, 1) (0, 0) ... comes back to (0, 0) before (0, 2)
    text = ("workspace: {rows: 1, cols: 3, start: [0, 1]}\n"
            "mission:\n  - fair_patrolling: [[0, 0], [0, 2]]\n")
    mission = parse_mission(text, "m.yaml", fair_exact_locations=0)
    env = mission.problem.environment
    looping = LTS.from_transitions(
        [(0, "go.0.0", 1), (1, "at.0.0", 2), (2, "go.0.1", 3), (3, "at.0.1", 0)],
        actions=env.actions, controllable=env.controllable, name="Back")
    report = check_controller(mission.checked_problem, looping)
    assert "safety" in report.kinds()
    assert "fairness of location 1" in report.summary()


# -- the verdicts ---------------------------------------------------------------------------------
#: 2 x 3, fair patrolling of four cells: no controller follows the cyclic order (the
#: strengthening is unrealizable), but the exact formula has one.
GAP = ("workspace: {rows: 2, cols: 3, start: [1, 2]}\n"
       "mission:\n  - fair_patrolling: [[1, 1], [0, 0], [1, 0], [0, 2]]\n")


def test_an_unrealizable_strengthening_within_the_monitor_limit_is_decided_exactly() -> None:
    mission = parse_mission(GAP, "gap.yaml", fair_exact_locations=3)
    assert not synthesize(mission.problem).realizable
    done = synthesize_mission(mission)
    assert done.decided_exactly and done.result.realizable
    assert done.result.controller is not None
    assert "exact (its strengthening was unrealizable" in done.readings[0]
    assert check_controller(mission.checked_problem, done.result.controller).ok


def test_beyond_the_limits_an_unrealizable_strengthening_is_not_decided() -> None:
    mission = parse_mission(GAP, "gap.yaml", fair_exact_locations=3)
    with pytest.raises(UndecidedError, match=r"not decided: mission\[0\] fair_patrolling over 4 "
                       r"locations.*2\^4 - 1 = 15 states, a game of up to .*--max-states 100"):
        synthesize_mission(mission, max_states=100)


def corridor(n: int) -> str:
    """1 x n, every cell a location, listed so that the cyclic order makes the robot pass one
    location to reach the next: the strengthening is unrealizable."""
    order = [0, 2, 1, *range(3, n)]
    return (f"workspace: {{rows: 1, cols: {n}, start: [0, 0]}}\nmission:\n"
            f"  - fair_patrolling: {json.dumps([[0, c] for c in order])}\n")


def test_synth_says_not_decided_with_exit_4_and_what_to_do(tmp_path: Path) -> None:
    path = tmp_path / "corridor.yaml"
    path.write_text(corridor(20))
    result = CliRunner().invoke(app, ["synth", str(path)])
    assert result.exit_code == EXIT_LIMIT, result.output
    message = " ".join(result.stderr.split())
    for part in ("not decided: mission[0] fair_patrolling over 20 locations",
                 "sound strengthening", "2^20 - 1 = 1,048,575 states",
                 "more than the monitor limit", "sequenced_patrolling"):
        assert part in message, message


def test_every_verdict_and_show_say_which_reading(tmp_path: Path) -> None:
    n = config.FAIR_EXACT_LOCATIONS + 1
    path = tmp_path / "fair.yaml"
    path.write_text(f"workspace: {{rows: 2, cols: {2 * n}, start: [0, 0]}}\nmission:\n"
                    f"  - fair_patrolling: {json.dumps([[0, 2 * k] for k in range(n)])}\n")
    runner = CliRunner()
    synth = runner.invoke(app, ["synth", str(path), "--json", "-o", str(tmp_path / "out")])
    assert synth.exit_code == EXIT_OK, synth.output
    readings = json.loads(synth.stdout)["readings"]
    assert readings[0].startswith("mission[0] fair_patrolling: strengthened (")
    assert f"2^{n} - 1" in readings[0]
    text = runner.invoke(app, ["synth", str(path)])
    assert "reading     mission[0] fair_patrolling: strengthened" in text.stdout
    check = runner.invoke(app, ["check", str(path), str(tmp_path / "out" / "controller.json")])
    assert check.exit_code == EXIT_OK, check.output
    assert "mission[0] fair_patrolling: checked exact, as written" in check.stdout
    shown = runner.invoke(app, ["show", str(path), "--json"])
    assert "strengthened" in json.loads(shown.stdout)["readings"]["mission[0] fair_patrolling"]
    assert "reading: mission[0] fair_patrolling: strengthened" in runner.invoke(
        app, ["show", str(path)]).stdout
    path.write_text(f"workspace: {{rows: 2, cols: {2 * n}, start: [0, 0]}}\nmission:\n"
                    f"  - fair_patrolling: {json.dumps([[0, 2 * k] for k in range(n - 1)])}\n")
    small = json.loads(runner.invoke(app, ["synth", str(path), "--json"]).stdout)
    assert small["readings"][0].startswith("mission[0] fair_patrolling: exact (")
