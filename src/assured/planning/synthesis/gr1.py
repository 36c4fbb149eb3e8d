"""Explicit-state GR(1) solver for the event-based control game.

The winning region of ``(/\\_i []<> a_i) -> (/\\_j []<> g_j)`` is the fixpoint of Piterman, Pnueli
and Sa'ar ("Synthesis of Reactive(1) Designs", VMCAI 2006; Bloem, Jobstmann, Piterman, Pnueli,
Sa'ar, "Synthesis of Reactive(1) designs", JCSS 2012)::

    Z = nu Z. /\\_j mu Y. \\/_i nu X. (g_j & cpre(Z)) | cpre(Y) | (!a_i & cpre(X))

with the controllable predecessor ``cpre`` of the event-based game (docs/semantics.md): a state
where some uncontrollable action is enabled belongs to the environment and is in ``cpre(S)``
when *every* uncontrollable successor is in ``S`` (the controller's own actions cannot be relied
on there); a state with only controllable actions is in ``cpre(S)`` when *some* successor is in
``S``; a state with no action is in no ``cpre``.

The ``mu Y`` of a goal without assumptions is an attractor, computed backwards with predecessor
counters (each environment state counts its successors still outside the set), one whole BFS
layer at a time with array operations: O(|S| + |->|) per attractor, so
O(n_goals * n_Z * (|S| + |->|)) for the whole game, where n_Z is the number of outer iterations.
With assumptions the ``mu Y`` alternates an attractor with one ``nu X`` per assumption for n_Y
rounds (as many as the goal is far, in moves, when moves can fail); both are incremental
(:func:`_mu_y_with_assumptions`): the attractor keeps its counters from round to round and each
``nu X`` is computed on the states that can reach what the last round added, so a ``mu Y`` costs
about one pass over the arena plus the size of the candidate sets of its rounds, instead of
O(n_assumptions * n_Y * (|S| + |->|)).

The solver keeps, for the final ``Z``, the rank of every state towards each goal (its ``mu Y``
layer) and, with assumptions, the ``nu X`` sets each layer came from: exactly what strategy
extraction with goal memory needs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from assured.planning.automata.lts import sorted_unique
from assured.planning.game.arena import Game

IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]
UNRANKED = np.iinfo(np.int64).max


def _gather(lo: IntArray, deg: IntArray, total: int) -> IntArray:
    """Positions ``lo[i] .. lo[i] + deg[i] - 1`` for every ``i``, laid end to end (``total`` of
    them). Array methods rather than numpy's function wrappers: the solver calls this once per
    BFS layer, thousands of times on a large grid, mostly on small frontiers."""
    ends = deg.cumsum()
    positions: IntArray = (lo - ends + deg).repeat(deg) + np.arange(total)
    return positions


@dataclass(frozen=True, eq=False)
class Arena:
    """The game's relevant moves in both directions, as CSR arrays.

    In an environment state only its uncontrollable transitions are moves; in a controller state
    its (controllable) transitions are.
    """

    num_states: int
    owner_env: BoolArray
    move_src: IntArray
    move_dst: IntArray
    out_degree: IntArray
    pred_offsets: IntArray
    pred_src: IntArray
    succ_offsets: IntArray
    succ_dst: IntArray

    @classmethod
    def of(cls, game: Game) -> Arena:
        n = game.num_states
        owner_env = game.owner_env
        unc = game.uncontrollable_edge
        relevant = np.where(owner_env[game.src], unc, True)
        move_src = game.src[relevant]
        move_dst = game.dst[relevant]
        out_degree = np.bincount(move_src, minlength=n).astype(np.int64)
        order = np.argsort(move_dst, kind="stable")
        pred_offsets = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(move_dst, minlength=n), out=pred_offsets[1:])
        succ_offsets = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(out_degree, out=succ_offsets[1:])
        succ_dst = move_dst[np.argsort(move_src, kind="stable")]
        return cls(n, owner_env, move_src, move_dst, out_degree, pred_offsets, move_src[order],
                   succ_offsets, succ_dst)

    def successors(self, states: IntArray) -> tuple[IntArray, IntArray]:
        """``(position in states, target)`` of every move out of ``states``."""
        lo = self.succ_offsets[states]
        deg = self.out_degree[states]
        total = int(deg.sum())
        if total == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        owner = np.arange(len(states)).repeat(deg)
        return owner, self.succ_dst[_gather(lo, deg, total)]

    def predecessors(self, states: IntArray) -> IntArray:
        """Sources of every move into ``states`` (with multiplicity)."""
        lo = self.pred_offsets[states]
        deg = self.pred_offsets[states + 1] - lo
        total = int(deg.sum())
        if total == 0:
            return np.zeros(0, dtype=np.int64)
        return self.pred_src[_gather(lo, deg, total)]

    def cpre(self, target: BoolArray) -> BoolArray:
        """Controllable predecessor of ``target`` (see the module docstring)."""
        inside = target[self.move_dst]
        hits = np.bincount(self.move_src[inside], minlength=self.num_states)
        env_ok = self.owner_env & (hits == self.out_degree)
        ctrl_ok = ~self.owner_env & (hits > 0)
        result: BoolArray = (env_ok | ctrl_ok) & (self.out_degree > 0)
        return result

    def attractor(self, target: BoolArray, *, for_env: bool = False,
                  avoid: BoolArray | None = None) -> tuple[BoolArray, IntArray]:
        """States from which the controller (or, with ``for_env``, the environment) forces a
        visit to ``target``, never entering ``avoid`` on the way; and each state's BFS rank.

        Predecessor counters make it O(|S| + |->|). For the environment, a controller state is
        forced when every move leads into the set, an environment state when one move does; a
        controller state with no move at all is a deadlock, which the environment wins.
        """
        n = self.num_states
        needs_all = ~self.owner_env if for_env else self.owner_env
        counters = np.where(needs_all, self.out_degree, 1)
        # states to avoid count as already inside: never added, never counted down through
        walls = np.zeros(n, dtype=bool) if avoid is None else avoid & ~target
        inside = walls.copy()
        added, layers = _attract_more(self, inside, counters, np.flatnonzero(target))
        inside &= ~walls
        rank = np.full(n, UNRANKED, dtype=np.int64)
        rank[added] = layers
        return inside, rank


@dataclass(frozen=True, eq=False)
class Solution:
    """The winning region and what the strategy needs.

    ``rank[j][s]`` is the ``mu Y`` layer of ``s`` towards goal ``j`` (``UNRANKED`` outside);
    ``x_mask[j][s]`` has bit ``i`` set when ``s`` is in the ``nu X`` set of assumption ``i`` at
    its layer, without being in that layer's start set (``g_j & cpre(Z) | cpre(Y)``).
    """

    winning: BoolArray
    rank: tuple[IntArray, ...]
    x_mask: tuple[IntArray, ...]
    iterations: int
    arena: Arena

    def realizable(self, state: int = 0) -> bool:
        return bool(self.winning[state])


def solve(game: Game, *, progress: Callable[[int], None] | None = None) -> Solution:
    """Solve the GR(1) game; see the module docstring for the fixpoint and its complexity."""
    arena = Arena.of(game)
    n = game.num_states
    z = np.ones(n, dtype=bool)
    if game.sink is not None:
        z[game.sink] = False
    goals = game.guarantees
    assumptions = game.assumptions
    iterations = 0
    while True:
        iterations += 1
        if progress is not None:
            progress(iterations)
        cpre_z = arena.cpre(z)
        ranks: list[IntArray] = []
        masks: list[IntArray] = []
        new_z = z.copy()
        for goal in goals:
            y, rank, mask = mu_y(arena, goal & cpre_z & z, assumptions)
            ranks.append(rank)
            masks.append(mask)
            new_z &= y
            if not new_z.any():
                break
        if np.array_equal(new_z, z) or not new_z.any():
            z = new_z
            break
        z = new_z
    if len(ranks) < len(goals):  # stopped early: the region is empty
        ranks += [np.full(n, UNRANKED, dtype=np.int64)] * (len(goals) - len(ranks))
        masks += [np.zeros(n, dtype=np.int64)] * (len(goals) - len(masks))
    return Solution(z, tuple(ranks), tuple(masks), iterations, arena)


def mu_y(
    arena: Arena, start: BoolArray, assumptions: tuple[BoolArray, ...]
) -> tuple[BoolArray, IntArray, IntArray]:
    """``mu Y. \\/_i nu X. start | cpre(Y) | (!a_i & cpre(X))`` (``start | cpre(Y)`` without
    assumptions, an attractor) with each state's rank and ``nu X`` mask (see :class:`Solution`).

    The solver calls it with ``start = g_j & cpre(Z)``; its complement with
    ``Z = !W`` is the environment's ``C_j(W)``
    (:mod:`assured.planning.synthesis.counterstrategy`). O(|S| + |->|) without assumptions,
    about that with them (:func:`_mu_y_with_assumptions`).
    """
    if not assumptions:
        y, rank = arena.attractor(start)
        return y, rank, np.zeros(arena.num_states, dtype=np.int64)
    return _mu_y_with_assumptions(arena, start, assumptions)


def _mu_y_with_assumptions(
    arena: Arena, goal_start: BoolArray, assumptions: tuple[BoolArray, ...]
) -> tuple[BoolArray, IntArray, IntArray]:
    """``mu Y. \\/_i nu X. start | cpre(Y) | (!a_i & cpre(X))`` with ranks and X masks.

    Each round k first closes ``Y`` under attraction, ``T_k = attr(Y | start)`` (which only adds
    states ``mu Y`` would add anyway, in fewer rounds), then adds, for every assumption ``i``,
    ``X_i(T_k) \\ T_k`` where ``X_i(T) = nu X. T | (!a_i & !deadlock & cpre(X))``: the states from
    which the controller can reach ``T`` or stay forever where ``a_i`` is false. Ranks grow
    along the construction, so a strategy that always moves to a lower rank, or stays in the
    same round's ``X`` set, reaches the goal unless the environment gives up an assumption.

    Both steps are incremental, so a whole ``mu Y`` costs about one pass over the arena instead
    of one pass per round (there are as many rounds as the goal is far, in moves, when moves can
    fail):

    * the attractor keeps its predecessor counters from round to round and continues its
      backward search from the states added since (an attractor of a growing target only grows);
    * ``X_i(T_k) \\ T_k`` is computed on candidates only: for ``k >= 1`` every such state can
      reach ``T_k \\ T_(k-1)`` through states where ``a_i`` is false (otherwise it would already
      be in ``X_i(T_(k-1)) \\subseteq T_k``), so a backward search from the new states gives the
      candidates, and a greatest fixpoint with counters (remove a controller state with no move
      into candidates or ``T_k``, an environment state with a move elsewhere) gives the set.

    Cost: O(|S| + |->|) for all attractor steps of one ``mu Y``, plus per round and assumption
    O(size of the candidates and their edges).
    """
    n = arena.num_states
    env = arena.owner_env
    deadlock = (arena.out_degree == 0) & ~env
    safe = [~a & ~deadlock for a in assumptions]
    inside = np.zeros(n, dtype=bool)  # T_k, the attractor so far
    y = np.zeros(n, dtype=bool)
    counters = np.where(env, arena.out_degree, 1).astype(np.int64)
    rank = np.full(n, UNRANKED, dtype=np.int64)
    mask = np.zeros(n, dtype=np.int64)
    # scratch arrays, all false / zero between uses (each user resets what it set)
    marks = np.zeros(n, dtype=bool)
    counts = np.zeros(n, dtype=np.int64)
    bits = np.zeros(n, dtype=np.int64)
    next_rank = 0
    targets = np.flatnonzero(goal_start)
    first = True
    while True:
        delta, layer = _attract_more(arena, inside, counters, targets)
        is_fresh = ~y[delta]
        fresh = delta[is_fresh]
        if len(fresh):
            rank[fresh] = next_rank + layer[is_fresh]
            next_rank = int(rank[fresh].max()) + 1
            y[fresh] = True
        found: list[IntArray] = []
        for i, allowed in enumerate(safe):
            if first:
                candidates = np.flatnonzero(allowed & ~inside)
            else:
                candidates = _reach_back(arena, delta, allowed, inside, marks)
            if not len(candidates):
                continue
            stay = _stay_or_reach(arena, candidates, inside, marks, counts)
            bits[stay] |= 1 << i
            found.append(stay)
        if not found:
            return y, rank, mask
        stays = sorted_unique(np.concatenate(found))
        rank[stays] = next_rank
        mask[stays] = bits[stays]
        bits[stays] = 0
        next_rank += 1
        y[stays] = True
        targets = stays
        first = False


def _attract_more(
    arena: Arena, inside: BoolArray, counters: IntArray, targets: IntArray
) -> tuple[IntArray, IntArray]:
    """Add ``targets`` to the attractor ``inside`` (updated in place, with its predecessor
    ``counters``: how many more moves into the set each state needs) and close it, one BFS layer
    at a time; returns the states added and their layer. O(|S| + |->|) over all calls."""
    added = targets[~inside[targets]]
    inside[added] = True
    parts = [added]
    frontier = targets
    while len(frontier):
        preds = arena.predecessors(frontier)
        preds = preds[~inside[preds]]
        if len(preds) == 0:
            break
        # a large grid has thousands of small layers: as few numpy calls per layer as can be
        # (an unbuffered subtraction with repeats instead of counting distinct predecessors)
        np.subtract.at(counters, preds, 1)
        frontier = sorted_unique(preds[counters[preds] <= 0])
        inside[frontier] = True
        parts.append(frontier)
    sizes = np.fromiter(map(len, parts), dtype=np.int64, count=len(parts))
    return np.concatenate(parts), np.repeat(np.arange(len(parts), dtype=np.int64), sizes)


def _reach_back(
    arena: Arena, sources: IntArray, allowed: BoolArray, outside: BoolArray, marks: BoolArray
) -> IntArray:
    """States where ``allowed`` holds and ``outside`` does not, from which a path through such
    states reaches ``sources`` (``marks`` is a clean scratch array, left clean)."""
    parts: list[IntArray] = []
    frontier = sources
    while len(frontier):
        preds = arena.predecessors(frontier)
        preds = preds[allowed[preds] & ~outside[preds] & ~marks[preds]]
        frontier = sorted_unique(preds)
        marks[frontier] = True
        parts.append(frontier)
    found = np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)
    marks[found] = False
    return found


def _stay_or_reach(
    arena: Arena, candidates: IntArray, target: BoolArray, marks: BoolArray, counts: IntArray
) -> IntArray:
    """Greatest subset of ``candidates`` from which the controller keeps every play inside it or
    moves into ``target``: counters of moves into (subset | target), removed backwards.
    ``marks`` and ``counts`` are clean scratch arrays, left clean."""
    env = arena.owner_env
    marks[candidates] = True
    owner, dst = arena.successors(candidates)
    ok = marks[dst] | target[dst]
    good = np.bincount(owner[ok], minlength=len(candidates))
    counts[candidates] = good
    degree = arena.out_degree[candidates]
    frontier = candidates[np.where(env[candidates], good < degree, good == 0)]
    marks[frontier] = False
    while len(frontier):
        preds = arena.predecessors(frontier)
        preds = preds[marks[preds]]
        if len(preds) == 0:
            break
        on_env = env[preds]
        controller = preds[~on_env]
        np.subtract.at(counts, controller, 1)
        frontier = sorted_unique(
            np.concatenate([preds[on_env], controller[counts[controller] <= 0]]))
        marks[frontier] = False
    stay = candidates[marks[candidates]]
    marks[stay] = False
    counts[candidates] = 0
    return stay
