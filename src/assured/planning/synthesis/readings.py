"""Synthesis of a mission whose fairness entries have two readings (paper, Sect. "Synthesis
Algorithm", for Menghi et al.'s fair visit and fair patrolling).

The exact monitor of ``/\\ [](l_i -> X(!l_i W l(i+1)%n))`` has ``2^n - 1`` states and no smaller
one exists (docs/semantics.md). Over more than :data:`assured.config.FAIR_EXACT_LOCATIONS`
locations the mission compiler gives such an entry its sound strengthening (the locations in
cyclic order, a counter of n + 1 or 2n states) and keeps the exact form aside
(:attr:`~assured.planning.mission.compiler.Mission.exact_problem`). A controller of the
strengthening is a controller of the mission, so "realizable" carries over. "Unrealizable" does
not: the exact problem may still have a controller. Then the exact problem is solved when its
monitor and estimated game fit the limits, and otherwise the answer is
:class:`~assured.errors.UndecidedError` (exit 4) with the reason and what to change.

Cost: one synthesis (:func:`~assured.planning.synthesis.pipeline.synthesize`) of the compiled
problem, plus one of the exact problem only when the first is unrealizable.
"""

from __future__ import annotations

from dataclasses import dataclass

from assured import config
from assured.errors import GameTooLargeError, UndecidedError
from assured.planning.automata.monitors import MAX_MONITOR_STATES
from assured.planning.game.problem import ControlProblem
from assured.planning.mission.compiler import Mission
from assured.planning.mission.patterns import CompiledPattern
from assured.planning.synthesis.pipeline import Progress, SynthesisResult, synthesize

__all__ = ["MissionSynthesis", "synthesize_mission"]


@dataclass(frozen=True, eq=False)
class MissionSynthesis:
    """The result, and one line per entry with two readings saying which one it was solved in
    (``mission[0] fair_patrolling: strengthened (...)``), for every verdict to show."""

    result: SynthesisResult
    readings: tuple[str, ...]
    #: True when the strengthening was unrealizable and the exact problem decided the verdict
    decided_exactly: bool = False


def synthesize_mission(
    mission: Mission, *, minimise_controller: bool = True,
    max_states: int = config.MAX_GAME_STATES, progress: Progress | None = None,
    controller_name: str = "C",
) -> MissionSynthesis:
    """Synthesise ``mission.problem``; if it is unrealizable and some entry was strengthened,
    decide on the exact problem, or raise :class:`UndecidedError` when that is beyond the
    limits (see the module docstring).

    >>> from assured.planning.mission.compiler import parse_mission
    >>> text = ("workspace: {rows: 1, cols: 3, start: [0, 0]}\\n"
    ...         "mission:\\n  - fair_patrolling: [[0, 0], [0, 2]]\\n")
    >>> done = synthesize_mission(parse_mission(text, "m.yaml", fair_exact_locations=1))
    >>> done.result.realizable, done.readings[0].split(" (")[0]
    (True, 'mission[0] fair_patrolling: strengthened')
    """
    def solve(problem: ControlProblem) -> SynthesisResult:
        return synthesize(problem, minimise_controller=minimise_controller, max_states=max_states,
                          progress=progress, controller_name=controller_name)

    result = solve(mission.problem)
    lines = tuple(f"{label}: {reading.describe()}" for label, reading in mission.readings)
    strengthened = mission.strengthened
    if result.realizable or not strengthened or mission.exact_problem is None:
        return MissionSynthesis(result, lines)
    exact_states = 1
    for entry in strengthened:
        assert entry.reading is not None
        exact_states *= entry.reading.exact_states
    env_states = mission.problem.environment.num_states
    if any(_too_big(e) for e in strengthened) or env_states * exact_states > max_states:
        raise UndecidedError(_undecided(strengthened, env_states * exact_states, max_states))
    try:
        result = solve(mission.exact_problem)
    except GameTooLargeError as err:
        raise UndecidedError(f"{_undecided(strengthened, None, max_states)} ({err})") from None
    exact_lines = tuple(
        f"{label}: exact (its strengthening was unrealizable, so the verdict is the exact "
        f"monitor's, one bit per location)" if reading.kind != "exact"
        else f"{label}: {reading.describe()}"
        for label, reading in mission.readings
    )
    return MissionSynthesis(result, exact_lines, decided_exactly=True)


def _too_big(entry: CompiledPattern) -> bool:
    return entry.reading is not None and entry.reading.exact_states > MAX_MONITOR_STATES


def _undecided(entries: tuple[CompiledPattern, ...], game_states: int | None,
               max_states: int) -> str:
    first = entries[0]
    reading = first.reading
    assert reading is not None
    n = reading.locations
    if any(_too_big(e) for e in entries):
        limit = (f"more than the monitor limit of {MAX_MONITOR_STATES:,} (at most "
                 f"{MAX_MONITOR_STATES.bit_length() - 1} locations)")
    elif game_states is not None:
        limit = f"a game of up to {game_states:,} states, more than --max-states {max_states:,}"
    else:
        limit = "more than the limits allow"
    return (
        f"not decided: {first.label} over {n} locations was solved in its sound strengthening "
        f"(the locations in the cyclic order of the list, {reading.monitor_states} monitor "
        "states), which is unrealizable here; an exact answer needs the exact monitor of "
        f"2^{n} - 1 = {reading.exact_states:,} states, {limit}. List the locations in an order "
        "the robot can follow one after the other, give fewer locations (up to "
        f"{config.FAIR_EXACT_LOCATIONS} are solved exactly), or use patrol (no fairness) or "
        "sequenced_patrolling (a fixed order, n states)"
    )
