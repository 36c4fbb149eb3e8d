"""Planning again when the workspace changes mid-run (paper, Fig. "hybrid control architecture":
the Robot Workspace feeds the Synthesis Algorithm; here it does so again during the run).

The paper synthesises one controller, for the obstacles of the first camera frame. When a new
obstacle appears on the robot's way (:mod:`assured.perception.watch` finds it, the rig stops the
robot), a :class:`Replanner` is asked for a new plan: the same mission, with every obstacle
known so far added to the workspace and the robot's current cell as the start. A
:class:`MissionReplanner` does that for a mission file through the planning pipeline
(:func:`~assured.planning.mission.compiler.load_mission`,
:func:`~assured.planning.synthesis.readings.synthesize_mission`); where no controller exists
any more it gives the explanation (:func:`~assured.planning.explain.explanation.explain`)
instead. Planning stays in the composition root: perception only reports what it sees.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from assured.enactor.observers import EnactorObserver
from assured.errors import InputError, MissionError, UndecidedError
from assured.planning.automata.lts import LTS
from assured.planning.mission.compiler import Mission, load_mission
from assured.planning.mission.environment import cell_of_action
from assured.planning.synthesis.readings import synthesize_mission
from assured.workspace.grid import Cell, Grid

__all__ = ["MissionReplanner", "Plan", "Replanner", "controller_identity", "route_cells"]


@dataclass(frozen=True)
class Plan:
    """The outcome of planning again: a ``controller`` for ``grid`` (with the ``observers`` that
    watch its run), or no controller and the ``explanation`` of why none exists."""

    controller: LTS | None
    grid: Grid | None = None
    observers: tuple[EnactorObserver, ...] = ()
    explanation: tuple[str, ...] = ()
    mission: Mission | None = None


class Replanner(Protocol):
    """Plans the run again with ``obstacles`` (every one known so far) from cell ``start``."""

    def __call__(self, obstacles: frozenset[Cell], start: Cell) -> Plan:
        ...


class MissionReplanner:
    """Plans a mission file again (see the module docstring).

    ``observers_for`` gives the observers of each new plan's run (a live FLTL monitor of the new
    mission, which starts from the new plan's start as the new controller does).
    """

    def __init__(
        self, mission_path: str | Path, *,
        observers_for: Callable[[Mission], Sequence[EnactorObserver]] | None = None,
    ) -> None:
        self.mission_path = mission_path
        self.observers_for = observers_for
        #: every mission planned so far, in order
        self.missions: list[Mission] = []

    def __call__(self, obstacles: frozenset[Cell], start: Cell) -> Plan:
        try:
            mission = load_mission(self.mission_path, obstacles=obstacles, start=start)
        except MissionError as error:
            return Plan(None, explanation=(
                f"with the obstacles {sorted(obstacles)} and the robot at {start} the mission "
                f"is no longer valid: {error}",))
        self.missions.append(mission)
        try:
            result = synthesize_mission(mission).result
        except UndecidedError as error:  # fairness beyond the exact bound, strengthening lost
            return Plan(None, mission.grid, explanation=(str(error),), mission=mission)
        if result.controller is None:
            return Plan(None, mission.grid, explanation=self._explain(mission), mission=mission)
        observers = tuple(self.observers_for(mission)) if self.observers_for else ()
        return Plan(result.controller, mission.grid, observers, mission=mission)

    @staticmethod
    def _explain(mission: Mission) -> tuple[str, ...]:
        from assured.planning.explain.explanation import explain

        try:
            return tuple(explain(mission).lines(drawing=True))
        except InputError as error:  # an objective whose explanation is not a GR(1) one
            return (f"{mission.name}: no controller exists ({error})",)


def controller_identity(controller: LTS) -> str:
    """A controller named by its content: its name, size and a digest of its transitions, so
    that the trace tells two controllers apart (``C (58 states, sha256 1a2b3c4d5e6f)``)."""
    digest = hashlib.sha256()
    offsets, act, dst = controller.csr
    digest.update(repr((controller.initial, controller.actions,
                        sorted(controller.controllable))).encode("utf-8"))
    for array in (offsets, act, dst):
        digest.update(array.tobytes())
    return f"{controller.name} ({controller.num_states} states, sha256 {digest.hexdigest()[:12]})"


def route_cells(controller: LTS) -> frozenset[Cell]:
    """The cells the controller can send the robot to (targets of its ``go`` transitions)."""
    _, act, _ = controller.csr
    used = {controller.actions[int(index)] for index in set(act.tolist())}
    return frozenset(cell for action in used
                     if action.startswith("go.") and (cell := cell_of_action(action)) is not None)
