"""The game's size bounds: never below the game that is built; a mission over the budget refused
before the game is explored, with the bound in the message."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from assured.errors import GameTooLargeError
from assured.planning.automata.monitors import compile_safety
from assured.planning.game.arena import build_game, goal_monitors, target_formulas
from assured.planning.game.estimate import projection_bound
from assured.planning.game.problem import ControlProblem
from assured.planning.mission.compiler import load_mission, parse_mission
from assured.planning.synthesis.pipeline import synthesize

MISSIONS = sorted((Path(__file__).resolve().parents[3] / "missions").rglob("*.yaml"))


def bounds(problem: ControlProblem) -> tuple[int, int, int]:
    """(product bound, projection bound, states of the game actually built)."""
    safety = [compile_safety(formula, problem.fluent_map) for formula in problem.safety]
    game = build_game(problem, safety)
    monitors = [*safety, *problem.monitors,
                *goal_monitors(problem, (*target_formulas(problem), *problem.assumptions))]
    product = problem.environment.num_states * game.joint.num_states + 1
    return product, projection_bound(problem.environment, monitors), game.num_states


@pytest.mark.parametrize("path", MISSIONS, ids=lambda path: path.stem)
def test_the_bounds_hold_on_every_mission_of_the_repository(path: Path) -> None:
    product, projection, built = bounds(load_mission(path).problem)
    assert built <= projection <= product


@st.composite
def missions(draw: st.DrawFn) -> str:
    rows, cols = draw(st.integers(2, 5)), draw(st.integers(2, 5))
    cells = st.tuples(st.integers(0, rows - 1), st.integers(0, cols - 1))
    patrolled = draw(st.lists(cells, min_size=1, max_size=3, unique=True))
    avoided = draw(st.lists(cells.filter(lambda cell: cell not in patrolled), max_size=3,
                            unique=True))
    entries = [f"  - patrol: {[list(cell) for cell in patrolled]}"]
    if avoided:
        entries.append(f"  - avoid: {[list(cell) for cell in avoided]}")
    alert = draw(st.booleans())
    if alert:
        entries.append(f"  - alert_in: {{rows: [{rows - 1}]}}")
    start = next((r, c) for r in range(rows) for c in range(cols) if (r, c) not in avoided)
    return "\n".join([
        "name: drawn",
        f"workspace: {{rows: {rows}, cols: {cols}, start: {list(start)}}}",
        f"capabilities: [motion{', alert' if alert else ''}]",
        "mission:", *entries, ""])


@settings(max_examples=40, deadline=None)
@given(missions())
def test_the_bounds_hold_on_drawn_missions(text: str) -> None:
    product, projection, built = bounds(parse_mission(text, "drawn.yaml").problem)
    assert built <= projection <= product


BIG = """\
name: a big patrol
workspace: {rows: 150, cols: 150, start: [0, 0]}
capabilities: [motion]
mission:
  - patrol: [[0, 0], [149, 149], [0, 149]]
"""


def test_a_game_over_the_budget_is_refused_with_its_bound() -> None:
    problem = parse_mission(BIG, "big.yaml").problem
    with pytest.raises(GameTooLargeError) as refused:
        synthesize(problem, max_states=10_000)
    message = str(refused.value)
    assert "would have up to" in message and "over the state budget of 10,000" in message
    assert "--max-states" in message
    assert "BFS layers" not in message  # refused before the exploration, not during it


def test_a_budget_at_the_bound_is_not_refused() -> None:
    for path in MISSIONS:
        problem = load_mission(path).problem
        _, projection, built = bounds(problem)
        assert synthesize(problem, max_states=projection).game_states == built
        with pytest.raises(GameTooLargeError):  # by the bound or by the exploration
            synthesize(problem, max_states=built - 1)
