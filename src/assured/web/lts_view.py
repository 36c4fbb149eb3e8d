"""The drawing of a controller (``assured view CONTROLLER``): the LTS the Enactor runs, with what
lies behind each state, or — for an unrealizable mission — the explanation's lasso on the grid
(paper, Sect. "Synthesis": the controller is a strategy over the game of environment x monitors).

From a mission the controller is synthesised again and drawn before minimisation, because then
each of its states is one (game state, goal memory) pair of the strategy: the page shows, for a
clicked state, the environment's state, the state of every monitor, the fluents' values, which
liveness goal the strategy pursues, whose turn it is and the transitions. From a controller
file only the LTS and its transitions are known. States are laid out in layers of
breadth-first depth from the initial state (O(|S| + |->|)).
"""

from __future__ import annotations

from collections import deque
from pathlib import Path
from typing import Any

from assured.planning.automata.lts import LTS
from assured.planning.mission.compiler import Mission
from assured.planning.mission.environment import cell_of_action
from assured.web.scene import mission_scene
from assured.workspace.grid import Cell

__all__ = ["controller_data", "mission_controller_data", "read_controller_data"]

_GAP_X, _GAP_Y, _MARGIN = 70.0, 46.0, 40.0
_LAYERS_PER_ROW = 8  # a long chain of layers snakes down the page instead of running off it


def _layout(lts: LTS) -> tuple[dict[int, tuple[float, float]], float, float]:
    depth = {lts.initial: 0}
    order = deque([lts.initial])
    while order:
        state = order.popleft()
        for _, target in lts.outgoing(state):
            if target not in depth:
                depth[target] = depth[state] + 1
                order.append(target)
    for state in range(lts.num_states):  # unreachable states go in a last layer
        depth.setdefault(state, max(depth.values(), default=0) + 1)
    layers: dict[int, list[int]] = {}
    for state in sorted(depth, key=lambda s: (depth[s], s)):
        layers.setdefault(depth[state], []).append(state)
    tallest = max(len(states) for states in layers.values())
    band = tallest * _GAP_Y + _GAP_Y  # the height of one row of layers
    positions: dict[int, tuple[float, float]] = {}
    for layer, states in layers.items():
        row, column = divmod(layer, _LAYERS_PER_ROW)
        if row % 2:
            column = _LAYERS_PER_ROW - 1 - column
        top = _MARGIN + row * band + (tallest - len(states)) * _GAP_Y / 2
        for k, state in enumerate(states):
            positions[state] = (_MARGIN + column * _GAP_X, top + k * _GAP_Y)
    columns = min(len(layers), _LAYERS_PER_ROW)
    rows = (max(layers) // _LAYERS_PER_ROW + 1) if layers else 1
    width = 2 * _MARGIN + (columns - 1) * _GAP_X
    height = 2 * _MARGIN + (rows - 1) * band + (tallest - 1) * _GAP_Y
    return positions, width, height


def _cells(lts: LTS, start: Cell | None) -> dict[int, Cell]:
    """The robot's cell in each state: the start, then the cell of the last ``at.r.c``."""
    if start is None:
        return {}
    cells = {lts.initial: start}
    order = deque([lts.initial])
    while order:
        state = order.popleft()
        for action, target in lts.outgoing(state):
            if target in cells:
                continue
            arrived = cell_of_action(action) if action.startswith("at.") else None
            cells[target] = arrived if arrived is not None else cells[state]
            order.append(target)
    return cells


def controller_data(
    lts: LTS, *, source: str, info: dict[int, list[str]] | None = None,
    scene: dict[str, Any] | None = None, start: Cell | None = None, note: str = "",
) -> dict[str, Any]:
    """The JSON of the controller page for ``lts``; ``info`` adds lines to each state's panel."""
    positions, width, height = _layout(lts)
    cells = _cells(lts, start)
    states = []
    for state in range(lts.num_states):
        outgoing = lts.outgoing(state)
        lines = [*(info or {}).get(state, [])]
        lines.append("transitions:" if outgoing else "no transition (the plan ends here)")
        for action, target in sorted(outgoing):
            who = "controllable" if action in lts.controllable else "uncontrollable"
            lines.append(f"  {action} -> Q{target}  ({who})")
        if not info:
            lines.append("(give the mission to see the game state and monitors behind it)")
        x, y = positions[state]
        cell = cells.get(state)
        states.append({"id": state, "label": lts.state_label(state), "x": x, "y": y,
                       "initial": state == lts.initial, "info": lines,
                       "cell": list(cell) if cell is not None else None})
    edges = [[s, a, t, a in lts.controllable] for s, a, t in lts.transitions()]
    return {"mode": "controller", "realizable": True, "source": source,
            "name": f"{lts.name}{f' — {note}' if note else ''}", "scene": scene,
            "states": states, "edges": edges, "width": max(width, 200.0),
            "height": max(height, 120.0)}


def mission_controller_data(mission: Mission, source: str) -> dict[str, Any]:
    """Synthesise ``mission`` and describe its controller (or why there is none)."""
    from assured.planning.synthesis.readings import synthesize_mission

    scene = mission_scene(mission)
    result = synthesize_mission(mission).result
    if result.strategy is None or result.controller is None:
        from assured.planning.explain.explanation import explain
        from assured.planning.explain.play import play_cells

        explanation = explain(mission)
        prefix, loop = play_cells(explanation.lasso, explanation.grid)
        return {"mode": "controller", "realizable": False, "source": source,
                "name": f"{mission.name}: no controller exists", "scene": scene,
                "explanation": {"lines": explanation.lines(drawing=False),
                                "prefix": [list(c) for c in prefix],
                                "loop": [list(c) for c in loop]}}
    strategy, game = result.strategy, result.game
    joint = game.joint
    owner_env = result.solution.arena.owner_env
    info: dict[int, list[str]] = {}
    for state in range(strategy.controller.num_states):
        g = int(strategy.game_state[state])
        q = int(game.monitor_state[g])
        memory = int(strategy.memory[state])
        lines = [f"game state {g}: {'the environment' if owner_env[g] else 'the controller'}"
                 " moves",
                 f"environment state: {game.environment.state_label(int(game.env_state[g]))}"]
        if game.guarantee_formulas:
            lines.append(f"pursuing goal {memory + 1} of {len(game.guarantee_formulas)}: "
                         f"{game.guarantee_formulas[memory]}")
        lines.append("monitors:")
        for k, monitor in enumerate(joint.monitors):
            lines.append(f"  {monitor.name}: state {int(joint.components[q, k])}")
        true = sorted(name for name, values in joint.values.items() if bool(values[q]))
        lines.append("fluents true: " + (", ".join(true) if true else "none"))
        info[state] = lines
    note = (f"the strategy before minimisation ({strategy.controller.num_states} states; "
            f"the Enactor runs {result.controller.num_states} after minimisation)")
    return controller_data(strategy.controller, source=source, info=info, scene=scene,
                           start=mission.grid.start, note=note)


def read_controller_data(path: Path, mission: Mission | None) -> dict[str, Any]:
    """The page for a controller file (``.json``, ``.aut``), on the mission's grid if given."""
    from assured.planning.automata.controller_files import read_controller

    lts = read_controller(path)
    return controller_data(lts, source=path.name,
                           scene=mission_scene(mission) if mission is not None else None,
                           start=mission.grid.start if mission is not None else None)
