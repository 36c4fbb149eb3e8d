"""The FSP export of YAML missions (issue 5, the round trip) and the fast paths of the FSP loader.

* every mission of ``missions/paper`` and ``missions/unrealizable`` (and of ``missions/patterns``
  when it has an FSP form) is exported with :func:`mission_to_fsp` and read back with
  :func:`parse_fsp`: the same verdict, the same number of game states, the same alphabet and
  controllable actions, bisimilar controllers, and each controller passes the independent checker
  against the other problem; random small grid missions (patrol, avoid, alert_in, moves that can
  fail) do the same;
* pattern monitors: a value a goal reads becomes a fluent, a monitor with violations a property
  process; a value that depends on the monitor's state is an error naming the entry;
* the text of mission 3 is a golden file (``UPDATE_GOLDEN=1`` regenerates it);
* the parser tables shipped with the package match the grammar (regenerate them with
  ``python -m assured.planning.fsp.tables``) and parse as the grammar does;
* generated expression code agrees with an independent evaluator (Java's division), errors
  included, and sequential alphabets are sorted.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from assured.errors import InputError, MissionError
from assured.planning.automata.bisimulation import bisimilar
from assured.planning.checker.check import check_controller
from assured.planning.fsp import FspError, parse_fsp
from assured.planning.fsp.evaluate import WARM_UP_CALLS
from assured.planning.fsp.export import mission_to_fsp
from assured.planning.fsp.syntax import (
    TABLES,
    build_parser,
    grammar_text,
    load_tables,
    strip_comments,
    tables_header,
)
from assured.planning.game.problem import ControlProblem
from assured.planning.mission.compiler import Mission, load_mission, parse_mission
from assured.planning.mission.environment import robot_environment
from assured.planning.synthesis.pipeline import synthesize
from assured.workspace.grid import Grid

ROOT = Path(__file__).resolve().parents[3]
GOLDEN = Path(__file__).resolve().parents[2] / "golden"
UPDATE = os.environ.get("UPDATE_GOLDEN") == "1"
ROUND_TRIP = sorted((ROOT / "missions" / "paper").glob("*.yaml")) + sorted(
    (ROOT / "missions" / "unrealizable").glob("*.yaml")
)
PATTERN_MISSIONS = sorted((ROOT / "missions" / "patterns").glob("*.yaml"))
SPECS = sorted((Path(__file__).resolve().parents[2] / "fsp").glob("*.lts"))


def round_trip(mission: Mission) -> tuple[str, ControlProblem]:
    """The exported text and the problem read back from it."""
    text = mission_to_fsp(mission)
    return text, parse_fsp(text, f"{mission.source}.lts").control_problem()


def assert_same_game(mission: Mission) -> str:
    """Export, read back, and compare everything the round trip promises; returns the text."""
    text, problem = round_trip(mission)
    env, back = mission.problem.environment, problem.environment
    assert set(back.actions) == set(env.actions)
    assert back.controllable == env.controllable
    from_yaml, from_fsp = synthesize(mission.problem), synthesize(problem)
    assert from_fsp.realizable == from_yaml.realizable
    assert from_fsp.game_states == from_yaml.game_states
    assert from_fsp.game.num_transitions == from_yaml.game.num_transitions
    if from_yaml.realizable:
        assert from_yaml.controller is not None and from_fsp.controller is not None
        assert bisimilar(from_yaml.controller, from_fsp.controller)
        assert check_controller(problem, from_yaml.controller).ok
        assert check_controller(mission.problem, from_fsp.controller).ok
    else:
        assert from_fsp.controller is None
    return text


def assert_same_game_or_named(mission: Mission) -> None:
    """The round trip of :func:`assert_same_game`, or an export error that names the entry."""
    try:
        mission_to_fsp(mission)
    except InputError as error:
        message = str(error)
        assert "cannot be exported to FSP" in message and "mission[" in message, message
        return
    assert_same_game(mission)


# ---- the missions of the repository -------------------------------------------------------------


@pytest.mark.parametrize("path", ROUND_TRIP, ids=[f"{p.parent.name}/{p.stem}" for p in ROUND_TRIP])
def test_yaml_and_exported_fsp_give_the_same_game(path: Path) -> None:
    assert_same_game(load_mission(path))


@pytest.mark.parametrize("path", PATTERN_MISSIONS, ids=[p.stem for p in PATTERN_MISSIONS])
def test_pattern_missions_round_trip_or_name_the_entry(path: Path) -> None:
    mission = load_mission(path)
    assert_same_game_or_named(mission)


def test_mission3_golden_file() -> None:
    text = mission_to_fsp(load_mission(ROOT / "missions" / "paper" / "mission3.yaml"))
    path = GOLDEN / "mission3.lts"
    if UPDATE:
        path.write_text(text, encoding="utf-8")
        pytest.skip(f"UPDATE_GOLDEN=1: {path.name} was rewritten, nothing was compared")
    assert path.exists(), f"{path} is missing: run with UPDATE_GOLDEN=1 to create it"
    assert text == path.read_text(encoding="utf-8")


def test_exported_text_is_compact_and_mtsa_shaped() -> None:
    """Movement is written with ranges and guards, so the text does not grow with the grid."""
    cells = ", ".join(f"[{r}, {c}]" for r, c in [(3, 3), (10, 20), (20, 5)])
    mission = parse_mission(
        "workspace: {rows: 32, cols: 32, start: [0, 0], obstacles: [" + cells + "]}\n"
        "capabilities: [motion, alert]\n"
        "mission:\n  - patrol: [[0, 0], [31, 31]]\n  - alert_in: {rows: [30, 31]}\n",
        "big.yaml",
    )
    text = mission_to_fsp(mission)
    assert len(text.splitlines()) < 60
    for piece in ("Rest[r:Row][c:Col]", "when (r > 0 && !Blocked(r-1, c))", "def Blocked(r, c)",
                  "fluent InAlertZone = <{at[30..31][Col]}", "controllable = {go[Row][Col]",
                  "controller ||C = (Env)~{Mission}."):
        assert piece in text, piece
    assert "go.0.1" not in text and "go[0][1]" not in text  # no transition is listed


# ---- pattern monitors ----------------------------------------------------------------------------

GRID = ("workspace: {rows: 3, cols: 4, start: [0, 0], obstacles: [[1, 1]]}\n"
        "capabilities: [motion, alert]\nregions: {dock: [[2, 2], [2, 3]]}\nmission:\n")
PATROL = "  - patrol: [[0, 0], [2, 3]]\n"
MONITOR_CASES = {
    # a region's arrival: a fluent that every other action clears (the others set)
    "patrolling: [dock, [0, 3]]": ["set ArrivalInDockOthers = Alphabet \\ {at[2][2..3]}",
                                  "fluent ArrivedDock = <{at[2][2..3]}, ArrivalInDockOthers>"],
    # latches: fluents without a terminating set
    "visit: [[0, 3], [2, 0]]": ["= <{at[0][3]}, Alphabet \\ Alphabet> initially 0"],
    # fairness bits: violations, so a property process under safety
    "fair_visit: [[0, 3], [2, 0]]": ["property FairVisit0_1 = Q0,", "safety = {FairVisit0_1}"],
    # an order counter with violations, whose value is a fluent once violations are excluded
    "ordered_visit: [[0, 3], [2, 0]]": ["property OrderedVisit0_1",
                                        "<{at[2][0]}, Alphabet \\ Alphabet>"],
    "upper_restricted_avoidance: {location: [0, 3], times: 2}": ["property"],
    "delayed_reaction: {if: dock, then: [0, 0]}": ["<{at[2][2..3]}, {at[0][0]}>"],
    "wait: {in: [0, 0], until: alert.on}": ["ltl_property Wait0_1 = Wait0Inside W alert.on"],
}


@pytest.mark.parametrize("entry", sorted(MONITOR_CASES))
def test_monitors_become_fluents_and_property_processes(entry: str) -> None:
    mission = parse_mission(GRID + f"  - {entry}\n" + PATROL, "monitors.yaml")
    assert mission.problem.monitors
    text = assert_same_game(mission)
    for piece in MONITOR_CASES[entry]:
        assert piece in text, piece


@pytest.mark.parametrize("entry, value", [
    ("sequenced_visit: [[0, 3], [2, 0]]", "sequenced_visit_1.done"),
    ("sequenced_patrolling: [[0, 3], dock]", "sequenced_patrolling_1.round"),
    ("lower_restricted_avoidance: {location: [0, 3], times: 2}", "lower_restricted_avoidance_1"),
])
def test_a_state_dependent_monitor_value_is_an_error_naming_the_entry(entry: str,
                                                                     value: str) -> None:
    mission = parse_mission(GRID + PATROL + f"  - {entry}\n", "counters.yaml")
    with pytest.raises(InputError) as caught:
        mission_to_fsp(mission)
    message = str(caught.value)
    assert message.startswith("counters.yaml: mission[1] ")
    assert "cannot be exported to FSP" in message and value in message
    assert "fluents" in message  # why, and what to do


# ---- names, fluents and the environment ----------------------------------------------------------


def test_fluent_names_sets_and_formulas() -> None:
    """A fluent FSP would misread (a keyword of FSP that formulas may name) is renamed, a
    lower-case one kept; an action in both sets of a fluent initiates it (assured), so MTSA's
    disjoint sets leave it out of the terminating one. (Words of the formula language, X or
    true, are refused as names by the mission reader.)"""
    mission = parse_mission(
        "workspace: {rows: 2, cols: 3, start: [0, 0]}\ncapabilities: [motion]\n"
        "fluents:\n"
        "  END: {on: [at.0.1], off: [at.0.0]}\n"
        "  busy: {on: [go.1.0, go.1.1], off: [at.1.0, go.1.1], initially: true}\n"
        "formulas:\n  safety: ['[] (busy -> !at.0.2)']\n  goals: ['[]<> (at.1.2 && !busy)']\n",
        "names.yaml",
    )
    text = assert_same_game(mission)
    assert "fluent END_2 = <{at[0][1]}, {at[0][0]}> initially 0" in text
    assert "fluent busy = <{go[1][0..1]}, {at[1][0]}> initially 1" in text
    assert "ltl_property Safety0 = [](busy -> !at[0][2])" in text
    assert "assert Goals0 = at[1][2] && !busy" in text


def test_unreachable_cells_stay_in_the_alphabet() -> None:
    """Free cells the robot cannot reach keep their actions (``+{..}``), as in the YAML
    environment, so that the controllers have the same alphabet."""
    mission = parse_mission(
        "workspace: {rows: 3, cols: 3, start: [0, 0], obstacles: [[1, 2], [2, 1]]}\n"
        "capabilities: [motion]\nmission:\n  - patrol: [[0, 0], [1, 1]]\n", "walled.yaml",
    )
    text = assert_same_game(mission)
    assert "+ {go[2][2], at[2][2]}" in text


def test_an_environment_that_is_not_the_robot_environment_is_refused() -> None:
    mission = load_mission(ROOT / "missions" / "paper" / "mission1.yaml")
    other = robot_environment(Grid(2, 2))
    changed = dataclasses.replace(
        mission, problem=dataclasses.replace(mission.problem, environment=other)
    )
    with pytest.raises(InputError, match="is not the robot environment of its grid"):
        mission_to_fsp(changed)


# ---- random small grid missions ------------------------------------------------------------------


@st.composite
def grid_cells(draw: st.DrawFn, rows: int, cols: int) -> tuple[
        list[tuple[int, int]], tuple[int, int], list[tuple[int, int]], list[tuple[int, int]]]:
    """The cells of a grid, a start, obstacles (a third at most, never the start), free cells."""
    cells = [(r, c) for r in range(rows) for c in range(cols)]
    start = draw(st.sampled_from(cells))
    obstacles = draw(st.lists(st.sampled_from([c for c in cells if c != start]), unique=True,
                              max_size=len(cells) // 3))
    return cells, start, obstacles, [c for c in cells if c not in obstacles]


@st.composite
def grid_missions(draw: st.DrawFn) -> str:
    rows, cols = draw(st.integers(1, 4)), draw(st.integers(2, 4))
    _, start, obstacles, free = draw(grid_cells(rows, cols))
    patrol = draw(st.lists(st.sampled_from(free), min_size=1, max_size=3, unique=True))
    avoid = draw(st.lists(st.sampled_from(free), max_size=2, unique=True))
    alert_rows = draw(st.lists(st.integers(0, rows - 1), max_size=rows, unique=True))
    can_fail = draw(st.booleans())

    def cell_list(items: list[tuple[int, int]]) -> str:
        return "[" + ", ".join(f"[{r}, {c}]" for r, c in items) + "]"

    motion = "{motion: {can_fail: true}}" if can_fail else "motion"
    lines = [
        f"workspace: {{rows: {rows}, cols: {cols}, start: [{start[0]}, {start[1]}], "
        f"obstacles: {cell_list(obstacles)}}}",
        f"capabilities: [{motion}{', alert' if alert_rows else ''}]",
        "mission:",
        f"  - patrol: {cell_list(patrol)}",
    ]
    if avoid:
        lines.append(f"  - avoid: {cell_list(avoid)}")
    if alert_rows:
        lines.append(f"  - alert_in: {{rows: {sorted(alert_rows)}}}")
    return "\n".join(lines) + "\n"


@pytest.mark.slow
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(grid_missions())
def test_random_grid_missions_round_trip(text: str) -> None:
    try:
        mission = parse_mission(text, "random.yaml")
    except MissionError:  # e.g. an alert zone made only of obstacles
        assume(False)
        return
    assert_same_game(mission)


#: Entries of the pattern catalogue the generated missions draw from, by the locations they take.
_LIST_PATTERNS = ("patrol", "visit", "sequenced_patrolling", "fair_patrolling", "avoid",
                  "patrol_any", "sequenced_visit")


@st.composite
def pattern_missions(draw: st.DrawFn) -> str:
    """A mission of regions and several patterns: a region may hold obstacles (only its free
    cells count) and be named by two entries, obstacles may sit inside label ranges."""
    rows, cols = draw(st.integers(2, 3)), draw(st.integers(2, 4))
    cells, start, obstacles, free = draw(grid_cells(rows, cols))
    region = draw(st.lists(st.sampled_from(cells), min_size=1, max_size=3, unique=True))
    if not any(c in free for c in region):
        region.append(draw(st.sampled_from(free)))

    def cell_list(items: list[tuple[int, int]]) -> str:
        return "[" + ", ".join(f"[{r}, {c}]" for r, c in items) + "]"

    location = st.one_of(st.sampled_from(free).map(lambda c: f"[{c[0]}, {c[1]}]"),
                         st.just("Zone"))
    lines = [
        f"workspace: {{rows: {rows}, cols: {cols}, start: [{start[0]}, {start[1]}], "
        f"obstacles: {cell_list(obstacles)}}}",
        f"regions: {{Zone: {cell_list(region)}}}",
        "mission:",
    ]
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from((*_LIST_PATTERNS, "future_avoidance", "past_avoidance",
                                     "lower_restricted_avoidance", "upper_restricted_avoidance",
                                     "prompt_reaction")))
        if kind in _LIST_PATTERNS:
            items = draw(st.lists(location, min_size=1, max_size=3, unique=True))
            lines.append(f"  - {kind}: [{', '.join(items)}]")
        elif kind == "future_avoidance":
            lines.append(f"  - future_avoidance: {{if: {draw(location)}, "
                         f"avoid: [{draw(location)}]}}")
        elif kind == "past_avoidance":
            lines.append(f"  - past_avoidance: {{avoid: [{draw(location)}], "
                         f"until: {draw(location)}}}")
        elif kind == "prompt_reaction":
            lines.append(f"  - prompt_reaction: {{if: {draw(location)}, then: {draw(location)}}}")
        else:
            lines.append(f"  - {kind}: {{location: {draw(location)}, "
                         f"times: {draw(st.integers(1, 3))}}}")
    return "\n".join(lines) + "\n"


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pattern_missions())
# found by this test in CI: two entries read one region's arrival monitor, written twice
@example("workspace: {rows: 2, cols: 2, start: [0, 0], obstacles: []}\n"
         "regions: {Zone: [[0, 0]]}\nmission:\n  - patrol: [Zone]\n  - patrol: [Zone]\n")
# found by this test: an obstacle's arrival folded into two choices of one property state
@example("workspace: {rows: 2, cols: 3, start: [0, 2], obstacles: [[0, 1]]}\n"
         "regions: {Zone: [[0, 2]]}\nmission:\n  - fair_patrolling: [Zone, [0, 0]]\n")
def test_generated_pattern_missions_round_trip_or_name_the_entry(text: str) -> None:
    """Every mission the YAML front end accepts is exported to FSP that reads back into the
    same game (states, transitions, verdict, bisimilar controllers), or the export names the
    entry it cannot express."""
    try:
        mission = parse_mission(text, "generated.yaml")
    except MissionError:  # e.g. two entries that contradict the schema's rules on locations
        assume(False)
        return
    assert_same_game_or_named(mission)


# ---- the parser tables ---------------------------------------------------------------------------


def test_shipped_parser_tables_match_the_grammar() -> None:
    path = ROOT / "src" / "assured" / "planning" / "fsp" / TABLES
    assert path.exists(), f"{path} is missing: run python -m assured.planning.fsp.tables"
    assert load_tables(grammar_text()) is not None, (
        f"{path} is stale (fsp.lark or lark changed, {tables_header(grammar_text())}): "
        "run python -m assured.planning.fsp.tables and commit the file"
    )


def test_stale_tables_are_not_used() -> None:
    assert load_tables(grammar_text() + "\n// a changed grammar\n") is None


def test_shipped_tables_parse_as_the_grammar_does() -> None:
    loaded, built = load_tables(grammar_text()), build_parser()
    assert loaded is not None
    for path in SPECS:
        text = strip_comments(path.read_text(encoding="utf-8"))
        assert loaded.parse(text) == built.parse(text), path.name


# ---- the loader's fast paths ---------------------------------------------------------------------


def java_div(a: int, b: int) -> int:
    quotient = abs(a) // abs(b)
    return quotient if (a >= 0) == (b >= 0) else -quotient


@st.composite
def expressions(draw: st.DrawFn, depth: int = 0) -> tuple[str, object]:
    """FSP text of an integer expression over x and y, and its meaning as a function."""
    if depth >= 3 or draw(st.integers(0, 3)) == 0:
        leaf = draw(st.sampled_from(["x", "y", "N", "0", "1", "2", "7"]))
        return leaf, leaf
    op = draw(st.sampled_from(["+", "-", "*", "\\", "%", "==", "!=", "<", "<=", ">", ">=", "&&",
                               "||", "neg", "not", "call"]))
    left = draw(expressions(depth + 1))
    if op in ("neg", "not", "call"):
        symbol = {"neg": "-", "not": "!", "call": "Twice"}[op]
        return (f"{symbol}({left[0]})", (op, left[1]))
    right = draw(expressions(depth + 1))
    return f"({left[0]} {op} {right[0]})", (op, left[1], right[1])


def meaning(tree: object, x: int, y: int) -> int:
    """The value MTSA gives: booleans are 0 and 1, ``\\`` truncates towards zero, ``&&`` and
    ``||`` do not evaluate their right operand when the left one decides."""
    if isinstance(tree, str):
        names = {"x": x, "y": y, "N": 5}
        return names[tree] if tree in names else int(tree)
    assert isinstance(tree, tuple)
    op, *args = tree
    if op in ("&&", "||"):  # short-circuit, as in Java
        first = bool(meaning(args[0], x, y))
        if first == (op == "||"):
            return int(first)
        return int(bool(meaning(args[1], x, y)))
    values = [meaning(a, x, y) for a in args]
    if op == "neg":
        return -values[0]
    if op == "not":
        return int(not values[0])
    if op == "call":
        return 2 * values[0]
    a, b = values
    if op in ("\\", "%"):
        if b == 0:
            raise ZeroDivisionError
        return java_div(a, b) if op == "\\" else a - b * java_div(a, b)
    table = {"+": a + b, "-": a - b, "*": a * b, "==": int(a == b), "!=": int(a != b),
             "<": int(a < b), "<=": int(a <= b), ">": int(a > b), ">=": int(a >= b)}
    return table[op]


@settings(max_examples=150, deadline=None)
@given(expressions(), st.integers(-6, 6), st.integers(-6, 6))
def test_generated_expressions_agree_with_an_independent_evaluator(
    expression: tuple[str, object], x: int, y: int
) -> None:
    text, tree = expression
    source = (f"const N = 5\ndef Twice(v) = v * 2\ndef F(x, y) = {text}\n"
              f"const K = F({x}, {y})\nP = STOP.\n")
    try:
        expected = meaning(tree, x, y)
    except ZeroDivisionError:
        with pytest.raises(FspError, match="division by zero"):
            parse_fsp(source)
        return
    model = parse_fsp(source)
    assert model.context.const("K", model.program.where) == expected
    # the body evaluated again and again: by the closures first, then by the generated function
    body = model.context.functions["F"].body
    for _ in range(WARM_UP_CALLS + 2):
        assert model.context.value(body, {"x": x, "y": y}) == expected


@pytest.mark.slow
@settings(max_examples=150, deadline=None)
@given(expressions())
def test_vectorised_expressions_agree_with_an_independent_evaluator(
    expression: tuple[str, object]
) -> None:
    """One numpy evaluation over a grid of values of x and y equals the independent meaning at
    every point, or raises (a zero divisor somewhere, even where a short circuit would skip
    it), and the exact evaluation takes over."""
    text, tree = expression
    model = parse_fsp(f"const N = 5\ndef Twice(v) = v * 2\ndef F(x, y) = {text}\nP = STOP.\n")
    ctx = model.context
    vector = ctx.vector_text(ctx.functions["F"].body)
    assert vector is not None
    function = ctx.vector_generate(f"lambda s: {vector}")
    assert function is not None
    xs, ys = (a.ravel() for a in np.meshgrid(np.arange(-6, 7), np.arange(-6, 7)))
    try:
        values = np.broadcast_to(np.asarray(function({"x": xs, "y": ys})), xs.shape)
    except ArithmeticError:
        return
    for x, y, value in zip(xs.tolist(), ys.tolist(), values.tolist(), strict=True):
        assert value == meaning(tree, x, y), (x, y)


def test_recursive_functions_are_left_to_the_closures() -> None:
    with pytest.raises(FspError, match="calls itself too deeply"):
        parse_fsp("def F(x) = F(x - 1) + 1\nconst K = F(3)\nP = STOP.\n")


def test_fast_labels_keep_their_errors() -> None:
    with pytest.raises(FspError, match="indices of action labels must be 0 or more"):
        parse_fsp("range R = 0..2\nP = Q[0],\nQ[i:R] = (a[i-1] -> Q[i]).\n").lts("P")
    with pytest.raises(FspError, match="the variable j is not bound here"):
        parse_fsp("range R = 0..2\nP = Q[0],\nQ[i:R] = (a[j] -> Q[i]).\n").lts("P")
    # a reference outside the range is ERROR, with a warning, as in MTSA
    model = parse_fsp("range R = 0..2\nP = Q[0],\nQ[i:R] = (a[i] -> Q[i+1]).\n")
    lts = model.lts("P")
    assert lts.state_names == ("Q[0]", "Q[1]", "Q[2]", "ERROR")
    assert any("Q[3]: the index 3 is outside the range of i" in w for w in model.warnings)


def test_sequential_alphabets_are_sorted_with_numbers_as_numbers() -> None:
    lts = parse_fsp("P = (b -> go[10] -> a -> go[2] -> go[1][3] -> P).\n").lts("P")
    assert lts.actions == ("a", "b", "go.1.3", "go.2", "go.10")


@pytest.mark.parametrize("kind", ["fair_patrolling", "fair_visit"])
def test_a_strengthened_fairness_exports_as_what_is_solved(kind: str) -> None:
    """Beyond the exact bound the FSP holds the strengthening (and says so) and reads back to
    the same game."""
    mission = parse_mission(
        f"workspace: {{rows: 2, cols: 3, start: [0, 0]}}\nmission:\n"
        f"  - {kind}: [[0, 1], [1, 2], [0, 2]]\n", "fair.yaml", fair_exact_locations=2)
    text = assert_same_game(mission)
    assert "//   reading: strengthened (the locations in cyclic order" in text
