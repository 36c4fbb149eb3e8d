"""Oracles for explanations of unrealizable missions, independent of how they are found: a core
is checked against its definition (unrealizable, every proper subset realizable, each a synthesis
of its own); a play is replayed in the environment LTS and in the game, and judged by the trace
semantics (:mod:`assured.planning.logic.trace_semantics`): a liveness lasso must keep every safety
formula and assumption of the core and miss one of its goals, a finite play must end where every
action the environment enables violates a safety formula of the core."""

from __future__ import annotations

import itertools
import json
from collections.abc import Sequence
from pathlib import Path

from hypothesis import strategies as st

from assured.planning.automata.lts import LTS
from assured.planning.explain.explanation import Explanation
from assured.planning.game.problem import ControlProblem, Objective
from assured.planning.logic.formula import TRUE, Always, And, Eventually, Formula, Implies
from assured.planning.logic.trace_semantics import Verdict, evaluate_lasso, evaluate_prefix
from assured.planning.mission.compiler import Mission, load_mission
from assured.planning.synthesis.counterstrategy import replay
from assured.planning.synthesis.pipeline import synthesize


def realizable(problem: ControlProblem, objectives: Sequence[Objective]) -> bool:
    sub = ControlProblem.from_objectives(
        problem.name, problem.environment, tuple(objectives), problem.fluents
    )
    return synthesize(sub, minimise_controller=False).realizable


def conjunction(parts: Sequence[Formula]) -> Formula:
    result: Formula = TRUE
    for part in parts:
        result = part if result == TRUE else And(result, part)
    return result


def recurrence(formulas: Sequence[Formula]) -> Formula:
    return conjunction([Always(Eventually(f)) for f in formulas])


def env_run(env: LTS, actions: Sequence[str]) -> list[int]:
    """The environment states along ``actions``; fails if one is not enabled (a legal play)."""
    state = env.initial
    states = [state]
    for action in actions:
        targets = [t for a, t in env.outgoing(state) if a == action]
        assert targets, f"{action} is not enabled in {env.state_label(state)}"
        state = targets[0]
        states.append(state)
    return states


def check_play(explanation: Explanation, problem: ControlProblem) -> None:
    """The play is legal in the environment and in the core's game, and violates the core."""
    lasso = explanation.lasso
    core = (*explanation.assumed, *explanation.core)
    fluents = problem.fluent_map
    env_states = env_run(problem.environment, lasso.actions)
    sub = ControlProblem.from_objectives(problem.name, problem.environment, core, problem.fluents)
    game = synthesize(sub, minimise_controller=False).game
    states = replay(game, lasso.actions)
    assert states is not None
    assert tuple(states[: len(lasso)]) == lasso.states[: len(lasso)]
    safety = [f for o in core for f in o.safety]
    if lasso.kind == "liveness":
        assert lasso.loop
        # the loop closes, in the environment and in the game
        assert env_states[-1] == env_states[len(lasso.prefix)]
        assert states[-1] == states[len(lasso.prefix)]
        for formula in safety:
            assert evaluate_lasso(formula, lasso.prefix, lasso.loop, fluents)
        for assumption in sub.assumptions:
            assert evaluate_lasso(recurrence([assumption]), lasso.prefix, lasso.loop, fluents)
        assert lasso.goal_formula is not None
        assert not evaluate_lasso(
            recurrence([lasso.goal_formula]), lasso.prefix, lasso.loop, fluents
        )
        # hence the mission as one formula is violated
        mission = And(conjunction(list(problem.safety)), Implies(
            recurrence(problem.assumptions), recurrence(problem.guarantees)
        ))
        assert not evaluate_lasso(mission, lasso.prefix, lasso.loop, fluents)
    elif lasso.kind == "deadlock":
        assert not lasso.loop
        last = states[-1]
        assert not any(game.src == last), "the play must end where the controller has no move"
        for action, _ in problem.environment.outgoing(env_states[-1]):
            verdicts = [evaluate_prefix(f, [*lasso.prefix, action], fluents) for f in safety]
            assert Verdict.VIOLATED in verdicts, f"{action} should violate a safety entry"
    else:
        assert lasso.prefix[-1] not in problem.environment.controllable
        verdicts = [evaluate_prefix(f, lasso.prefix, fluents) for f in safety]
        assert Verdict.VIOLATED in verdicts


def check_core(problem: ControlProblem, core: Sequence[Objective],
                assumed: Sequence[Objective]) -> None:
    """Unrealizable, and every proper subset realizable (each a synthesis)."""
    assert not realizable(problem, (*assumed, *core))
    for size in range(len(core)):
        for subset in itertools.combinations(core, size):
            assert realizable(problem, (*assumed, *subset)), (
                f"{[o.label for o in subset]} is a smaller unrealizable subset of the core"
            )


def load_unrealizable(missions_dir: Path, name: str) -> Mission:
    return load_mission(missions_dir / "unrealizable" / f"{name}.yaml")


@st.composite
def small_missions(draw: st.DrawFn) -> str:
    """A mission file on a grid of at most 3 x 4 cells with obstacles and 1-4 entries among
    patrol, avoid, alert_in and a safety formula that forbids the alert."""
    rows, cols = draw(st.integers(1, 3)), draw(st.integers(2, 4))
    cells = [(r, c) for r in range(rows) for c in range(cols)]
    obstacles = draw(st.sets(st.sampled_from(cells[1:]), max_size=3))
    free = [c for c in cells if c not in obstacles]
    alert, can_fail = draw(st.booleans()), draw(st.booleans())
    kinds = ["patrol", "avoid", *(["alert_in", "no_alert"] if alert else [])]
    chosen = draw(st.lists(st.sampled_from(kinds), min_size=1, max_size=4))
    entries: list[dict[str, object]] = []
    safety: list[str] = []
    for kind in chosen:
        if kind in ("patrol", "avoid"):
            picked = draw(st.lists(st.sampled_from(free), min_size=1, max_size=2, unique=True))
            entries.append({kind: [list(c) for c in picked]})
        elif kind == "alert_in" and not any("alert_in" in e for e in entries):
            zone = draw(st.sets(st.integers(0, rows - 1), min_size=1))
            if any(r in zone for r, _ in free):
                entries.append({"alert_in": {"rows": sorted(zone)}})
        elif kind == "no_alert" and not safety:
            safety.append("[] !alert.on")
    if not entries and not safety:
        entries.append({"patrol": [list(free[-1])]})
    motion: object = {"motion": {"can_fail": True}} if can_fail else "motion"
    document = {
        "workspace": {"rows": rows, "cols": cols, "start": [0, 0],
                      "obstacles": [list(c) for c in sorted(obstacles)]},
        "capabilities": [motion, *(["alert"] if alert else [])],
        "mission": entries,
        "formulas": {"safety": safety},
    }
    return json.dumps(document)
