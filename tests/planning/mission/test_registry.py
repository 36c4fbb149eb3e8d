"""The pattern registry (:mod:`assured.planning.mission.registry`): every pattern declared once,
the schema, the compiler's dispatch, the shorthands and the explanation kinds generated from it.

A pattern registered here, in the test, is a mission key at once: it validates, compiles,
synthesises and passes the checker, its entries get the schema's messages, and explanations read
its targets; no other module is touched.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from assured.errors import MissionError
from assured.planning.automata.automaton import VIOLATION
from assured.planning.checker.check import check_controller
from assured.planning.explain.causes import targets
from assured.planning.explain.explanation import explain
from assured.planning.game.problem import Objective
from assured.planning.logic.formula import And
from assured.planning.mission import patterns as P
from assured.planning.mission import registry
from assured.planning.mission.compiler import Mission, parse_mission
from assured.planning.mission.patterns import CompiledPattern
from assured.planning.mission.registry import Entry, EntryContext, PatternSpec
from assured.planning.mission.schema import (
    FutureAvoidanceSpec,
    Locations,
    PastAvoidanceSpec,
    ReactionSpec,
    RestrictedSpec,
    WaitSpec,
    ZoneSpec,
)
from assured.planning.synthesis.pipeline import synthesize

RING = "{rows: 3, cols: 3, obstacles: [[1, 1]]}"


def load(entries: str, workspace: str = RING) -> Mission:
    return parse_mission(
        f"name: registry test\nworkspace: {workspace}\ncapabilities: [motion, alert]\n"
        f"mission:\n{entries}", "r.yaml",
    )


# ==================================================================================================
# A pattern declared in the test
# ==================================================================================================
def visit_twice_pattern(context: EntryContext, entry: Entry) -> CompiledPattern:
    """Visit each location at least twice: the catalogue's counter of visits, twice per cell."""
    context.require_motion(entry.path, entry.key)
    found = context.locations(entry.path, entry.value, entry.key, policy="unique")
    parts = [P.lower_restricted_avoidance(loc, 2, ident=f"{entry.ident}_{i}", where=entry.where)
             for i, loc in enumerate(found)]
    objective = Objective(
        entry.label, guarantees=tuple(g for p in parts for g in p.guarantees),
        monitors=tuple(m for p in parts for m in p.monitors),
    )
    template = parts[0].template
    for part in parts[1:]:
        template = And(template, part.template)
    return CompiledPattern("visit_twice", template, objective, "visit each location twice")


@pytest.fixture
def visit_twice() -> Iterator[PatternSpec]:
    spec = PatternSpec("visit_twice", Locations, "coverage", "liveness", targets="each")
    registry.register(spec)(visit_twice_pattern)
    try:
        found = registry.find("visit_twice")
        assert found is not None
        yield found
    finally:
        registry.unregister("visit_twice")


def test_a_pattern_registered_in_a_test_is_a_mission_key(visit_twice: PatternSpec) -> None:
    mission = load("  - visit_twice: [[2, 2], [0, 2]]\n  - avoid: [[1, 0]]\n")
    entry, _ = mission.patterns
    assert entry.pattern == "visit_twice" and entry.label == "mission[0] visit_twice"
    assert "visit_twice" in registry.CATALOGUE
    result = synthesize(mission.problem)
    assert result.realizable and result.controller is not None
    assert check_controller(mission.problem, result.controller).ok
    # the entry's cells are checked by the compiler and its schema gives the usual messages
    with pytest.raises(MissionError, match=r"r.yaml:5:\d+: mission\[0\].visit_twice\[0\]: "
                                           r"visit_twice cell \(1, 1\) is an obstacle"):
        load("  - visit_twice: [[1, 1]]\n")
    with pytest.raises(MissionError, match=r"mission\[0\].visit_twice: needs at least 1 item"):
        load("  - visit_twice: []\n")
    with pytest.raises(MissionError, match="did you mean 'visit_twice'"):
        load("  - visit_twise: [[2, 2]]\n")


def test_explanations_read_the_targets_a_registered_pattern_declares(
    visit_twice: PatternSpec,
) -> None:
    walled = load("  - visit_twice: [[2, 2]]\n  - avoid: [[1, 2], [2, 1]]\n")
    assert [t.cells for t in targets(walled.problem.objectives[0])] == [((2, 2),)]
    explanation = explain(walled)
    assert explanation.kind == "unreachable_target"
    assert (2, 2) in explanation.target_cells


def test_an_unregistered_pattern_is_an_unknown_key(visit_twice: PatternSpec) -> None:
    registry.unregister("visit_twice")
    try:
        with pytest.raises(MissionError, match="unknown key 'visit_twice'"):
            load("  - visit_twice: [[2, 2]]\n")
    finally:
        registry.register(visit_twice)(visit_twice.compile)


def test_a_key_is_registered_once_and_is_a_snake_case_name() -> None:
    with pytest.raises(ValueError, match="already registered"):
        registry.register(PatternSpec("visit", Locations, "coverage", "liveness"))(
            visit_twice_pattern
        )
    with pytest.raises(ValueError, match="snake_case"):
        registry.register(PatternSpec("VisitTwice", Locations, "coverage", "liveness"))(
            visit_twice_pattern
        )


# ==================================================================================================
# The built-in patterns
# ==================================================================================================
def test_the_catalogue_has_all_22_patterns_and_a_function_for_each_key() -> None:
    base = {name for name in registry.CATALOGUE if not name.endswith("_any")}
    assert len(base) == 22
    for name in (*registry.CATALOGUE, *registry.SHORTHANDS):
        assert callable(getattr(P, name)), name


def test_shorthands_have_the_kind_of_their_pattern() -> None:
    assert dict(registry.SHORTHANDS) == {
        "patrol": "patrolling", "patrol_any": "patrolling_any",
        "avoid": "global_avoidance", "avoid_any": "global_avoidance_any",
    }
    for short, full in registry.SHORTHANDS.items():
        a, b = registry.find(short), registry.find(full)
        assert a is not None and b is not None
        assert (a.shape, a.family, a.objective, a.targets, a.order) == (
            b.shape, b.family, b.objective, b.targets, b.order
        )


def test_the_schema_lists_the_keys_in_declaration_order() -> None:
    keys = list(registry.mission_schema().entries)
    assert keys == [spec.name for spec in registry.registered()]
    assert keys[:2] == ["visit", "visit_any"] and keys[-1] == "alert_in"
    # the message for an unknown entry key lists exactly those keys, in that order
    with pytest.raises(MissionError, match=f"\\(allowed: {', '.join(keys)}\\)"):
        load("  - visit_thrice: [[0, 0]]\n")


#: One valid value per entry shape, on the ring (3 x 3 with an obstacle in the middle).
EXAMPLES: dict[object, str] = {
    Locations: "[[0, 2], [2, 2]]",
    PastAvoidanceSpec: "{avoid: [[0, 1]], until: alert.on}",
    FutureAvoidanceSpec: "{if: alert.on, avoid: [[0, 1]]}",
    RestrictedSpec: "{location: [0, 1], times: 2}",
    ReactionSpec: "{if: [0, 1], then: alert.on}",
    WaitSpec: "{in: [0, 0], until: alert.on}",
    ZoneSpec: "{rows: [2]}",
}


def _parts(objective: Objective) -> tuple[bool, bool]:
    """(constrains prefixes, constrains infinite behaviour) of a compiled entry."""
    violating = any(bool(np.any(m.table == VIOLATION)) for m in objective.monitors)
    return bool(objective.safety) or violating, bool(objective.guarantees)


@pytest.mark.parametrize("spec", registry.registered(), ids=lambda s: s.name)
def test_every_pattern_is_the_kind_of_objective_it_declares(spec: PatternSpec) -> None:
    compiled = load(f"  - {spec.name}: {EXAMPLES[spec.shape]}\n").patterns[0]
    assert compiled.label == f"mission[0] {spec.name}"
    prefixes, infinite = _parts(compiled.objective)
    expected = {"safety": (True, False), "liveness": (False, True), "mixed": (True, True)}
    assert (prefixes, infinite) == expected[spec.objective], spec.name


@pytest.mark.parametrize("spec", registry.registered(), ids=lambda s: s.name)
def test_explanations_find_the_targets_a_pattern_declares(spec: PatternSpec) -> None:
    compiled = load(f"  - {spec.name}: {EXAMPLES[spec.shape]}\n").patterns[0]
    found = targets(compiled.objective)
    if spec.targets is None:  # nothing to reach (no example has a goal []<> at.r.c)
        assert not found, spec.name
        return
    assert found, spec.name
    cells = {c for t in found for c in t.cells}
    assert cells == ({(0, 1)} if spec.shape is RestrictedSpec else {(0, 2), (2, 2)})
    if spec.targets == "any":  # one target: arriving in any of the locations will do
        assert len(found) == 1
    else:  # one target per location
        assert all(len(t.cells) == 1 for t in found)
