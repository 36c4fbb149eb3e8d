"""Strategy extraction with goal memory, and the controller LTS it induces.

The memory is the index ``j`` of the liveness goal being pursued (Bloem et al., JCSS 2012,
sect. 5). On entering a state that satisfies goal ``j`` the memory moves on to ``j + 1`` (and
further while the next goals hold too). In a controller state the strategy takes one winning
successor of lowest rank towards goal ``j``; in a state of a ``nu X`` layer it stays inside that
layer's X set of the lowest assumption index, or goes lower. In an environment state it offers
no controllable action and accepts every uncontrollable one. Only the pairs (state, memory)
reachable from the initial state are built: O(|C| * d) for |C| controller states of out-degree
d, typically far fewer than the game's states.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from assured.errors import AssuredError
from assured.planning.automata.lts import LTS
from assured.planning.game.arena import Game
from assured.planning.synthesis.gr1 import Solution

IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class Strategy:
    """The controller LTS, and for each of its states the game state and the goal memory."""

    controller: LTS
    game_state: IntArray
    memory: IntArray


def extract_strategy(game: Game, solution: Solution, *, name: str = "C") -> Strategy:
    """Build the controller LTS from the winning region and ranks of ``solution``."""
    if not solution.realizable(game.initial):
        raise AssuredError("no controller exists: the initial state is not winning")
    winning = solution.winning
    ranks = solution.rank
    masks = solution.x_mask
    goals = game.guarantees
    n_goals = len(goals)
    owner_env = solution.arena.owner_env
    order = np.argsort(game.src, kind="stable")
    offsets = np.zeros(game.num_states + 1, dtype=np.int64)
    np.cumsum(np.bincount(game.src, minlength=game.num_states), out=offsets[1:])
    out_act = game.act[order]
    out_dst = game.dst[order]
    controllable = game.controllable

    def advance(state: int, memory: int) -> int:
        for _ in range(n_goals):
            if not goals[memory][state]:
                break
            memory = (memory + 1) % n_goals
        return memory

    def choose(state: int, memory: int) -> tuple[int, int]:
        lo, hi = int(offsets[state]), int(offsets[state + 1])
        acts = out_act[lo:hi]
        dsts = out_dst[lo:hi]
        ok = winning[dsts]
        rank = ranks[memory]
        here = rank[state]
        bits = int(masks[memory][state])
        succ_rank = rank[dsts]
        if bits:
            lowest = bits & -bits
            stay = (succ_rank == here) & ((masks[memory][dsts] & lowest) != 0)
            ok &= (succ_rank < here) | stay
        elif here > 0:
            ok &= succ_rank < here
        candidates = np.flatnonzero(ok)
        if len(candidates) == 0:
            raise AssuredError(f"strategy extraction found no winning move in game state {state}")
        best = candidates[np.lexsort((acts[candidates], succ_rank[candidates]))[0]]
        return int(acts[best]), int(dsts[best])

    start = (game.initial, advance(game.initial, 0))
    index = {start: 0}
    queue = deque([start])
    src: list[int] = []
    act: list[int] = []
    dst: list[int] = []
    while queue:
        state, memory = queue.popleft()
        here = index[(state, memory)]
        if owner_env[state]:
            lo, hi = int(offsets[state]), int(offsets[state + 1])
            moves = [
                (int(a), int(t))
                for a, t in zip(out_act[lo:hi], out_dst[lo:hi], strict=True)
                if not controllable[a]
            ]
        else:
            moves = [choose(state, memory)]
        for action, target in moves:
            key = (target, advance(target, memory))
            if key not in index:
                index[key] = len(index)
                queue.append(key)
            src.append(here)
            act.append(action)
            dst.append(index[key])
    pairs = sorted(index, key=index.__getitem__)
    env = game.environment
    controller = LTS(
        env.actions, env.controllable, len(index),
        np.array(src, dtype=np.int64), np.array(act, dtype=np.int64),
        np.array(dst, dtype=np.int64), 0, name, alphabet_checked=True,  # the environment's
    )
    return Strategy(
        controller,
        np.array([p[0] for p in pairs], dtype=np.int64),
        np.array([p[1] for p in pairs], dtype=np.int64),
    )
