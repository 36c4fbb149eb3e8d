"""How many states the control game can have, known before the game is built.

The game of the paper's synthesis step is the reachable part of environment x monitors
(:mod:`assured.planning.game.arena`). Its size is not known until it is explored, but two upper
bounds are cheap, and the state budget (``--max-states``) is checked against them before the
game's arrays are allocated, so that a mission far over the budget is refused at once with its
figures instead of after a long exploration:

* the product bound ``|S_E| x |Q|``: every environment state with every joint monitor state;
  O(1), and loose, since most monitors read where the robot is (a patrol monitor is 5-10 times
  smaller in the game than in the product on the paper's missions);
* the projection bound: a reachable game state ``(s, q_1, ..., q_k)`` projects onto a reachable
  state ``(s, q_i)`` of environment x monitor ``i`` alone, for every ``i``; so with ``c_i(s)``
  the number of monitor-``i`` states reachable with environment state ``s``, the game has at most
  ``sum_s prod_i c_i(s)`` states (plus the losing sink). Each ``c_i`` is one breadth-first search
  over ``|S_E| x |Q_i|`` pairs, in arrays: O(k (|S_E| + |->_E|) max |Q_i|) time. It is computed
  only when the product bound is over the budget.

Both are upper bounds: a mission under them is never refused, and one over them may still fit
(its monitors' states may be correlated with each other as well as with the robot's place);
the exploration itself stops at the budget in any case.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from assured.errors import GameTooLargeError
from assured.planning.automata.automaton import VIOLATION, Monitor
from assured.planning.automata.lts import LTS, sorted_unique

__all__ = ["check_game_size", "projection_bound"]

IntArray = npt.NDArray[np.int64]

#: the largest environment x monitor pair table one projection search allocates (booleans)
PAIR_TABLE_LIMIT = 1 << 26


def _reachable_per_state(env: LTS, monitor: Monitor) -> npt.NDArray[np.float64]:
    """``c(s)``: how many states of ``monitor`` are reachable together with environment state
    ``s`` in environment x ``monitor`` (violations dropped, as the game drops them)."""
    size = len(monitor.table)
    if env.num_states * size > PAIR_TABLE_LIMIT:  # too big to tighten: every monitor state
        return np.full(env.num_states, float(size))
    offsets, env_act, env_dst = env.csr
    degree = np.diff(offsets)
    table = np.asarray(monitor.table, dtype=np.int64)
    action_class = monitor.class_array(env.actions)
    seen = np.zeros(env.num_states * size, dtype=bool)
    frontier = np.array([env.initial * size + monitor.initial], dtype=np.int64)
    seen[frontier] = True
    while len(frontier):
        here, state = frontier // size, frontier % size
        deg = degree[here]
        total = int(deg.sum())
        if total == 0:
            break
        edge = np.repeat(offsets[here] - np.cumsum(deg) + deg, deg) + np.arange(total)
        after = table[np.repeat(state, deg), action_class[env_act[edge]]]
        kept = after != VIOLATION
        codes = env_dst[edge][kept] * size + after[kept]
        frontier = sorted_unique(codes[~seen[codes]])
        seen[frontier] = True
    counts: npt.NDArray[np.float64] = seen.reshape(env.num_states, size).sum(
        axis=1, dtype=np.float64)
    return counts


def projection_bound(env: LTS, monitors: Sequence[Monitor]) -> int:
    """``sum_s prod_i c_i(s)`` (see the module docstring), plus one for the losing sink."""
    per_state = np.ones(env.num_states, dtype=np.float64)
    for monitor in monitors:
        per_state *= _reachable_per_state(env, monitor)
    return int(min(per_state.sum(), 2.0**62)) + 1


def check_game_size(env: LTS, monitors: Sequence[Monitor], joint_states: int,
                    max_states: int) -> None:
    """Refuse a game that the bounds put over ``max_states``, before it is allocated."""
    product = env.num_states * joint_states + 1
    if product <= max_states:
        return
    bound = projection_bound(env, monitors)
    if bound > max_states:
        raise GameTooLargeError(
            f"the game would have up to {min(bound, product):,} states ({env.num_states:,} "
            f"environment states x {joint_states:,} states of the mission's {len(monitors)} "
            f"monitors, counting only the pairs each monitor can reach), over the state budget "
            f"of {max_states:,}; simplify the mission (fewer cells, patterns or counts) or "
            "raise --max-states"
        )
