"""The environment's side of a lost control game: a counter-strategy and one short play of it.

When no controller exists (the initial state is outside the winning region ``Z`` of
:func:`assured.planning.gr1.solve`), GR(1) games being determined, the environment has one
strategy that defeats *every* controller. This module computes it from the dual of the GR(1)
fixpoint (Könighofer, Hofferek and Bloem, "Debugging formal specifications using simple
counterstrategies", FMCAD 2009; Maoz and Sa'ar, "Counter play-out: executing unrealizable
scenario-based specifications", ICSE 2013, use the same strategy to *play* it to the user)::

    !Z = mu W. \\/_j nu Y. /\\_i mu X. (!g_j | epre(W)) & epre(Y) & (a_i | epre(X))

with the environment's predecessor ``epre(S) = !cpre(!S)`` of the event-based game
(docs/semantics.md): an environment state is in ``epre(S)`` when one of its uncontrollable moves
enters ``S``; a controller state when all its moves do, so a state without any move (a deadlock,
or the sink of a violated safety monitor) is in every ``epre(S)``.

Read as a strategy, with memory ``(k, j, i)``: the approximants ``W_0 = {} ⊆ W_1 ⊆ ...`` of the
least fixpoint are *layers*; a state first found in ``W_(k+1)`` belongs to ``C_j(W_k)`` (the
``nu Y`` set) for some goal ``j``, which the environment then keeps away from. Inside the layer
it plays in ``P = (!g_j | epre(W_k)) & epre(C_j(W_k))``: on a ``g_j`` state it escapes to a
lower layer ``W_k``; otherwise it walks down the attractor ranks of ``mu X`` towards assumption
``a_i`` and, once there, turns to ``a_(i+1)``. Layers only go down, so every play eventually
stays in one layer: then it either ends in a deadlock or the sink, or visits every assumption
infinitely often and never ``g_j`` again, which violates ``(/\\ []<> a_i) -> (/\\ []<> g_j)``.

:func:`counter_play` turns the strategy into one play to show the user (a :class:`Lasso`):

* when the environment can *force* a deadlock or a safety violation (the initial state is in the
  environment's attractor to the states without moves), the play is that attractor's: the
  environment takes a move of least rank, the controller one of greatest rank (it holds out as
  long as it can), and the play ends where the controller has no move left or the environment
  has just made a safety monitor fail; its length is the attractor rank of the initial state;
* otherwise the controller can stay safe forever, and the play is the shortest lasso of the
  product of the game with the strategy's memory in which the controller only takes moves that
  keep it safe and, among those, moves that bring it closest (cooperatively) to the goal the
  environment keeps it from, i.e. a controller that *tries*: the lasso shows how the
  environment still keeps it away.

Costs: each ``C_j(W_k)`` is the complement of the solver's ``mu Y`` for ``Z = !W_k``
(:func:`keep_away`), about one pass over the arena, so the fixpoint is O(n_W * n_g * (|S| + |->|))
for n_W layers and n_g goals; the rounds stop once ``W`` is the complement of the solver's
winning region. A layer's play region and ranks cost O(n_a * (|S| + |->|)) for n_a assumptions
and are computed on demand (a play touches few of them). The lasso search explores the product of
the reachable game with the memory breadth first, a whole frontier at a time with arrays and
only as deep as the search reaches (at most O(N + E) for its N nodes and E edges), and looks
for the shortest lasso by breadth-first searches from the nodes nearest to the start, pruned by
the best lasso found so far and bounded by an edge budget (the first lasso of a greedy walk is
always at hand, so the search returns a lasso whatever the budget).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from assured.errors import AssuredError, GameTooLargeError, InputError
from assured.planning.automata.lts import sorted_unique
from assured.planning.game.arena import Game
from assured.planning.logic.formula import Formula
from assured.planning.synthesis.gr1 import UNRANKED, Arena, Solution, mu_y

__all__ = [
    "CounterStrategy",
    "Lasso",
    "LassoKind",
    "counter_play",
    "counterstrategy",
    "keep_away",
    "replay",
]

IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

LassoKind = Literal["deadlock", "safety", "liveness"]

#: Largest product of game states and strategy memory that :func:`counter_play` explores.
MAX_PLAY_NODES = 2_000_000
#: Edges the shortest-lasso search may visit before it settles for the best lasso found.
SEARCH_BUDGET = 2_000_000


class _InternalError(AssuredError):
    """The counter-strategy contradicts the solver: a bug, never the user's input."""


# ==================================================================================================
# The strategy
# ==================================================================================================
@dataclass(frozen=True, eq=False)
class Layer:
    """``C_j(W_k)`` and what playing inside it needs, for one layer ``k`` and goal ``j``.

    ``keep_away`` is ``C = nu Y. /\\_i mu X. ...``: the states from which the environment keeps
    the play out of ``g_j`` (or escapes to ``W_k``) while meeting every assumption; ``inside``
    is ``P = (!g_j | epre(W_k)) & epre(C)``, where the play stays; ``ranks[i]`` is the rank of
    each state in the environment's attractor ``mu X`` to ``a_i`` within ``P`` (0 on ``a_i`` and
    on deadlocks, :data:`~assured.planning.gr1.UNRANKED` outside).
    """

    keep_away: BoolArray
    inside: BoolArray
    ranks: tuple[IntArray, ...]


@dataclass(eq=False)
class CounterStrategy:
    """The environment's winning strategy of a lost game (see the module docstring).

    ``approximants[k]`` is ``W_k`` (``W_0`` empty, the last one the whole losing region of the
    controller); ``layer_of[s]`` is the ``k`` with ``s`` in ``W_(k+1) \\ W_k`` (-1 where the
    controller wins) and ``goal_of[s]`` the least goal ``j`` with ``s`` in ``C_j(W_k)``.
    ``forced`` is the environment's attractor to the states without moves (deadlocks and the
    sink) and ``forced_rank`` its ranks: from there the environment forces a finite defeat.
    """

    game: Game
    arena: Arena
    approximants: tuple[BoolArray, ...]
    layer_of: IntArray
    goal_of: IntArray
    forced: BoolArray
    forced_rank: IntArray
    goals: tuple[BoolArray, ...]
    assumptions: tuple[BoolArray, ...]
    _layers: dict[tuple[int, int], Layer] = field(default_factory=dict, repr=False)
    #: the ``C_j(W_k)`` sets computed on the way (the layers are built on them)
    _kept: dict[tuple[int, int], BoolArray] = field(default_factory=dict, repr=False)

    @property
    def losing(self) -> BoolArray:
        """States from which the environment wins (the complement of the solver's ``Z``)."""
        return self.approximants[-1]

    @property
    def deadlock(self) -> BoolArray:
        """States without any move: deadlocks and the sink of violated safety monitors."""
        return _deadlocks(self.arena)

    def layer(self, k: int, j: int) -> Layer:
        """``C_j(W_k)`` with its play region and ranks (computed once, on demand)."""
        key = (k, j)
        found = self._layers.get(key)
        if found is None:
            kept = self._kept.get(key)
            if kept is None:
                kept = self._kept[key] = keep_away(
                    self.arena, self.goals[j], self.game.assumptions, self.approximants[k]
                )
            found = _layer(self.arena, self.goals[j], self.assumptions, self.approximants[k],
                           kept)
            self._layers[key] = found
        return found


def _deadlocks(arena: Arena) -> BoolArray:
    result: BoolArray = ~arena.owner_env & (arena.out_degree == 0)
    return result


def _epre(arena: Arena, target: BoolArray) -> BoolArray:
    """States from which the environment forces the next state into ``target`` in one move."""
    inside = target[arena.move_dst]
    hits = np.bincount(arena.move_src[inside], minlength=arena.num_states)
    env_ok = arena.owner_env & (hits > 0)
    ctrl_ok = ~arena.owner_env & (hits == arena.out_degree)
    result: BoolArray = env_ok | ctrl_ok
    return result


def keep_away(
    arena: Arena, goal: BoolArray, assumptions: tuple[BoolArray, ...], lower: BoolArray
) -> BoolArray:
    """``C = nu Y. /\\_i mu X. (!goal | epre(W)) & epre(Y) & (a_i | epre(X))`` for ``W = lower``.

    By duality (``epre(S) = !cpre(!S)``) ``C`` is the complement of the solver's
    ``mu Y. \\/_i nu X. (goal & cpre(!W)) | cpre(Y) | (!a_i & cpre(X))``
    (:func:`~assured.planning.synthesis.gr1.mu_y`), whose rounds are incremental: about one pass
    over the arena, O(|S| + |->|), instead of one attractor per ``nu Y`` iteration.
    ``assumptions`` are the game's (none: the attractor alone).
    """
    attracted, _, _ = mu_y(arena, goal & arena.cpre(~lower), assumptions)
    result: BoolArray = ~attracted
    return result


def _layer(
    arena: Arena, goal: BoolArray, assumptions: tuple[BoolArray, ...], lower: BoolArray,
    kept: BoolArray,
) -> Layer:
    """The play region ``P = (!goal | epre(W)) & epre(C)`` of ``C = kept`` and the ranks of the
    environment's attractors ``mu X`` to each ``a_i`` (and to the deadlocks) within ``P``:
    O(n_a * (|S| + |->|))."""
    deadlock = _deadlocks(arena)
    inside = (~goal | _epre(arena, lower)) & _epre(arena, kept)
    ranks: list[IntArray] = []
    for assumption in assumptions:
        reached, rank = arena.attractor(
            inside & (assumption | deadlock), for_env=True, avoid=~inside
        )
        ranks.append(np.where(reached, rank, UNRANKED))
    return Layer(kept, inside, tuple(ranks))


def counterstrategy(game: Game, solution: Solution) -> CounterStrategy:
    """The environment's strategy for a game the controller loses from its initial state.

    Computes the layers of the dual fixpoint (module docstring), each ``C_j(W_k)`` by
    :func:`keep_away`, until they make up the complement of the solver's winning region ``Z``:
    a layer that meets ``Z``, or a fixpoint short of its complement, would mean that the two
    fixpoints disagree (an internal error). Raises :class:`InputError` when the controller wins
    from the initial state.
    """
    if solution.realizable(game.initial):
        raise InputError(
            "the controller wins this game from its initial state, so the environment has no "
            "winning strategy to show; synthesise the controller instead"
        )
    arena = solution.arena
    n = arena.num_states
    goals = tuple(game.guarantees)
    assumptions = tuple(game.assumptions) or (np.ones(n, dtype=bool),)
    losing = ~solution.winning
    approximants: list[BoolArray] = [np.zeros(n, dtype=bool)]
    layer_of = np.full(n, -1, dtype=np.int64)
    goal_of = np.full(n, -1, dtype=np.int64)
    kept_sets: dict[tuple[int, int], BoolArray] = {}
    while not np.array_equal(approximants[-1], losing):
        w = approximants[-1]
        new_w = w.copy()
        k = len(approximants) - 1
        for j, goal in enumerate(goals):
            kept = kept_sets[k, j] = keep_away(arena, goal, game.assumptions, w)
            fresh = kept & ~new_w
            goal_of[fresh] = j
            new_w |= kept
            if np.array_equal(new_w, losing):
                break  # every later goal adds nothing: no state is left to be fresh
        if np.array_equal(new_w, w) or bool(np.any(new_w & solution.winning)):
            raise _InternalError(
                "internal error: the environment's fixpoint disagrees with the solver's winning "
                f"region on {int(np.sum(new_w == solution.winning))} states; please "
                "report this with the mission file"
            )
        layer_of[new_w & ~w] = k
        approximants.append(new_w)
    forced, forced_rank = arena.attractor(_deadlocks(arena), for_env=True)
    return CounterStrategy(
        game, arena, tuple(approximants), layer_of, goal_of, forced, forced_rank, goals,
        assumptions, _kept=kept_sets,
    )


# ==================================================================================================
# One play of it
# ==================================================================================================
@dataclass(frozen=True)
class Lasso:
    """One play of the environment's winning strategy, from the initial state.

    ``kind`` says what it demonstrates:

    * ``"liveness"``: the infinite run ``prefix · loop^ω`` of the environment, which never
      violates a safety formula, satisfies every assumption ``[]<> a_i`` infinitely often (each
      holds somewhere in the loop) and never satisfies guarantee ``goal`` in the loop, so the
      goal ``(/\\ []<> a_i) -> (/\\ []<> g_j)`` fails;
    * ``"deadlock"``: after the finite run ``prefix`` (``loop`` is empty) the controller has no
      action left: each one the environment enables violates a safety formula, or none is
      enabled at all;
    * ``"safety"``: the last action of ``prefix`` is uncontrollable and violates a safety
      formula: the environment forced the violation.

    ``states`` are the game states the play passes through, ``states[0]`` the initial one and
    ``states[t]`` the state after ``t`` actions of ``prefix + loop`` (for a liveness lasso the
    state after the loop is ``states[len(prefix)]`` again). ``goal`` is the index of the
    guarantee the environment keeps the play from (liveness only) and ``goal_formula`` that
    guarantee.
    """

    prefix: tuple[str, ...]
    loop: tuple[str, ...]
    kind: LassoKind
    states: tuple[int, ...]
    goal: int | None = None
    goal_formula: Formula | None = None

    @property
    def actions(self) -> tuple[str, ...]:
        """``prefix + loop``."""
        return self.prefix + self.loop

    def __len__(self) -> int:
        return len(self.prefix) + len(self.loop)

    def describe(self) -> str:
        """``go.0.1, at.0.1, then forever: go.0.0, at.0.0, go.0.1, at.0.1``."""
        head = ", ".join(self.prefix) if self.prefix else "(the start)"
        if self.kind != "liveness":
            return head
        loop = ", ".join(self.loop)
        return f"{head}, then forever: {loop}" if self.prefix else f"forever: {loop}"


def replay(game: Game, actions: Sequence[str]) -> list[int] | None:
    """The game states along ``actions`` from the initial state (None when one is not enabled).

    Follows the first game transition with each label: O(len(actions) * d) for out-degree d.
    """
    offsets, acts, dsts = _game_csr(game)
    index = {a: i for i, a in enumerate(game.actions)}
    state = game.initial
    states = [state]
    for action in actions:
        code = index.get(action)
        if code is None:
            return None
        lo, hi = int(offsets[state]), int(offsets[state + 1])
        hits = np.flatnonzero(acts[lo:hi] == code)
        if len(hits) == 0:
            return None
        state = int(dsts[lo + int(hits[0])])
        states.append(state)
    return states


def _game_csr(game: Game) -> tuple[IntArray, IntArray, IntArray]:
    order = np.argsort(game.src, kind="stable")
    offsets = np.zeros(game.num_states + 1, dtype=np.int64)
    np.cumsum(np.bincount(game.src, minlength=game.num_states), out=offsets[1:])
    return offsets, game.act[order], game.dst[order]


Node = tuple[int, int, int, int]  # (game state, layer k, goal j, assumption i)

#: Dense node-id tables up to this many (state, memory) codes; beyond, a dict.
DENSE_NODE_LIMIT = 1 << 25


@dataclass(frozen=True, eq=False)
class _Nodes:
    """Nodes of the product of the game with the strategy's memory, one per position."""

    state: IntArray
    k: IntArray
    j: IntArray
    i: IntArray

    @classmethod
    def one(cls, node: Node) -> _Nodes:
        state, k, j, i = (np.array([value], dtype=np.int64) for value in node)
        return cls(state, k, j, i)

    def at(self, position: int) -> Node:
        return (int(self.state[position]), int(self.k[position]), int(self.j[position]),
                int(self.i[position]))


class _Play:
    """The product of the game with the strategy's memory, as the lasso search sees it; every
    step works on a whole array of nodes at once (a frontier of the search)."""

    def __init__(self, strategy: CounterStrategy) -> None:
        self.strategy = strategy
        game, arena = strategy.game, strategy.arena
        self.game = game
        # the arena's moves with their actions: uncontrollable ones in environment states
        relevant = np.where(arena.owner_env[game.src], game.uncontrollable_edge, True)
        src, act, dst = game.src[relevant], game.act[relevant], game.dst[relevant]
        order = np.lexsort((act, src))
        self.act = act[order]
        self.dst = dst[order]
        self.offsets = np.zeros(game.num_states + 1, dtype=np.int64)
        np.cumsum(np.bincount(src, minlength=game.num_states), out=self.offsets[1:])
        self.owner_env = arena.owner_env
        self.safe = ~strategy.forced
        self.assumption_table = np.stack(strategy.assumptions)
        self._distance: dict[int, IntArray] = {}

    def moves(self, state: int) -> list[tuple[int, int]]:
        lo, hi = int(self.offsets[state]), int(self.offsets[state + 1])
        return list(zip(self.act[lo:hi].tolist(), self.dst[lo:hi].tolist(), strict=True))

    def moves_of(self, states: IntArray) -> tuple[IntArray, IntArray, IntArray]:
        """``(position in states, action, target)`` of every move out of ``states``, by state and
        then by action."""
        lo = self.offsets[states]
        degree = self.offsets[states + 1] - lo
        owner = np.repeat(np.arange(len(states)), degree)
        position = np.arange(len(owner)) + np.repeat(lo - (np.cumsum(degree) - degree), degree)
        return owner, self.act[position], self.dst[position]

    def normalise_all(
        self, state: IntArray, k: IntArray, j: IntArray, i: IntArray
    ) -> _Nodes:
        """Memory update on arriving in ``state``: drop to its layer, skip met assumptions."""
        strategy = self.strategy
        own = strategy.layer_of[state]
        if np.any(own < 0):
            raise _InternalError(
                "internal error: the environment's play reached game state "
                f"{int(state[np.argmax(own < 0)])}, from which the controller wins; please "
                "report this with the mission file"
            )
        lower = own < k
        k = np.where(lower, own, k)
        j = np.where(lower, strategy.goal_of[state], j)
        count = len(strategy.assumptions)
        going = np.ones(len(state), dtype=bool)
        for _ in range(count):
            going &= self.assumption_table[i, state]
            if not going.any():
                break
            i = np.where(going, (i + 1) % count, i)
        return _Nodes(state, k, j, i)

    def normalise(self, node: Node) -> Node:
        state, k, j, i = node
        one = np.array([0], dtype=np.int64)
        return self.normalise_all(one + state, one + k, one + j, one + i).at(0)

    def allowed_all(self, nodes: _Nodes) -> tuple[IntArray, IntArray, IntArray]:
        """``(position in nodes, action, target)`` of the strategy's moves (environment) or the
        moves it allows (controller) in every node."""
        strategy = self.strategy
        owner, act, dst = self.moves_of(nodes.state)
        src = nodes.state[owner]
        goals, count = len(strategy.goals), len(strategy.assumptions)
        memory = ((nodes.k * goals + nodes.j) * count + nodes.i)[owner]
        codes = sorted_unique(memory)
        single = len(codes) == 1
        keep = np.zeros(len(owner), dtype=bool)
        for code in codes.tolist():
            k, rest = divmod(code, goals * count)
            j, i = divmod(rest, count)
            layer = strategy.layer(k, j)
            rank = layer.ranks[i]
            chosen = slice(None) if single else memory == code
            here, there = src[chosen], dst[chosen]
            held = rank[here]
            keep[chosen] = np.where(
                strategy.goals[j][here], strategy.approximants[k][there],
                np.where((held != UNRANKED) & (held > 0), rank[there] < held,
                         layer.keep_away[there]),
            )
        size = len(nodes.state)
        total = np.bincount(owner, minlength=size)
        kept = np.bincount(owner[keep], minlength=size)
        broken = (~self.owner_env[nodes.state] & (kept != total)) | ((total > 0) & (kept == 0))
        if broken.any():
            state, k, j, i = nodes.at(int(np.argmax(broken)))
            raise _InternalError(
                f"internal error: the environment's strategy has no move in game state {state} "
                f"(layer {k}, goal {j}, assumption {i}); please report this with the mission file"
            )
        return owner[keep], act[keep], dst[keep]

    def allowed(self, node: Node) -> list[tuple[int, int]]:
        _, act, dst = self.allowed_all(_Nodes.one(node))
        return list(zip(act.tolist(), dst.tolist(), strict=True))

    def distance(self, goal: int) -> IntArray:
        """Moves to the nearest safe ``g_goal`` state if both players cooperated (BFS)."""
        found = self._distance.get(goal)
        if found is not None:
            return found
        arena = self.strategy.arena
        n = arena.num_states
        distance = np.full(n, UNRANKED, dtype=np.int64)
        frontier = np.flatnonzero(self.strategy.goals[goal] & self.safe)
        distance[frontier] = 0
        step = 0
        while len(frontier):
            step += 1
            preds = arena.predecessors(frontier)
            preds = sorted_unique(preds[(distance[preds] == UNRANKED) & self.safe[preds]])
            distance[preds] = step
            frontier = preds
        self._distance[goal] = distance
        return distance

    def successors_all(self, nodes: _Nodes) -> tuple[IntArray, IntArray, _Nodes]:
        """Liveness mode: the environment plays its strategy, the controller stays safe and
        takes the moves that bring it nearest to the goal the environment keeps it from.
        ``(position in nodes, action, successor node)``, by node and then by action."""
        owner, act, dst = self.allowed_all(nodes)
        controller = ~self.owner_env[nodes.state[owner]]
        if controller.any():
            goal = nodes.j[owner]
            distance = np.full(len(dst), UNRANKED, dtype=np.int64)
            for j in sorted_unique(goal[controller]).tolist():
                chosen = controller & (goal == j)
                distance[chosen] = self.distance(j)[dst[chosen]]
            candidate = controller & self.safe[dst]
            best = np.full(len(nodes.state), UNRANKED, dtype=np.int64)
            np.minimum.at(best, owner[candidate], distance[candidate])
            keep = ~controller | (candidate & (distance == best[owner]))
            owner, act, dst = owner[keep], act[keep], dst[keep]
        after = self.normalise_all(dst, nodes.k[owner], nodes.j[owner], nodes.i[owner])
        return owner, act, after


def counter_play(
    strategy: CounterStrategy,
    *,
    max_nodes: int = MAX_PLAY_NODES,
    search_budget: int = SEARCH_BUDGET,
) -> Lasso:
    """One play of ``strategy`` from the initial state, as short as the search finds (see the
    module docstring for which play and its cost)."""
    game = strategy.game
    if strategy.forced[game.initial]:
        return _forced_play(strategy)
    play = _Play(strategy)
    start = game.initial
    root = play.normalise(
        (start, int(strategy.layer_of[start]), int(strategy.goal_of[start]), 0)
    )
    graph = _Graph(play, root, max_nodes)
    prefix_end, cycle = _shortest_lasso(graph, search_budget)
    path = graph.path_to(prefix_end)
    prefix_actions = [a for a, _ in path]
    states = [graph.state(0), *(graph.state(v) for _, v in path)]
    loop_actions = [a for a, _ in cycle]
    states += [graph.state(v) for _, v in cycle][:-1]
    # Unroll the loop until it begins where the controller is to move (the robot at rest):
    # the same run, read more easily.
    shift = next(
        (r for r in range(len(loop_actions))
         if not play.owner_env[states[len(prefix_actions) + r]]), 0,
    )
    if shift:
        states += states[len(prefix_actions): len(prefix_actions) + shift]
        prefix_actions += loop_actions[:shift]
        loop_actions = loop_actions[shift:] + loop_actions[:shift]
    names = game.actions
    j = graph.goal(prefix_end)
    return Lasso(
        tuple(names[a] for a in prefix_actions), tuple(names[a] for a in loop_actions),
        "liveness", tuple(states), j, game.guarantee_formulas[j],
    )


def _forced_play(strategy: CounterStrategy) -> Lasso:
    """The attractor play to a state without moves: least rank for the environment, greatest
    for the controller, the lowest action first among ties. Its length is the initial rank."""
    play = _Play(strategy)
    game = strategy.game
    rank = strategy.forced_rank
    state = game.initial
    states = [state]
    actions: list[str] = []
    while rank[state] > 0:
        moves = play.moves(state)
        if play.owner_env[state]:
            action, state = min(moves, key=lambda m: (int(rank[m[1]]), m[0]))
        else:
            action, state = min(moves, key=lambda m: (-int(rank[m[1]]), m[0]))
        actions.append(game.actions[action])
        states.append(state)
    kind: LassoKind = "safety" if game.sink is not None and state == game.sink else "deadlock"
    return Lasso(tuple(actions), (), kind, tuple(states))


class _Graph:
    """The product explored breadth first from ``root``, one whole frontier at a time and only
    as deep as the lasso search asks (:meth:`expand`): nodes are numbered in breadth-first
    order (new nodes in order of first discovery, as a node-by-node search numbers them), each
    with its BFS parent ``(action, node)`` (``(-1, -1)`` for the root) and depth; the
    successors ``(action, node)`` of an expanded node ``v`` are ``acts[e], targets[e]`` for
    ``e`` in ``range(offsets[v], offsets[v + 1])``, by action."""

    def __init__(self, play: _Play, root: Node, max_nodes: int) -> None:
        self.play = play
        self.max_nodes = max_nodes
        strategy = play.strategy
        self._goals, self._count = len(strategy.goals), len(strategy.assumptions)
        self._memories = len(strategy.approximants) * self._goals * self._count
        size = strategy.arena.num_states * self._memories
        self._dense = np.full(size, -1, dtype=np.int64) if size <= DENSE_NODE_LIMIT else None
        self._known: dict[int, int] = {}
        self.frontier = _Nodes.one(root)
        self._remember(self._encode(self.frontier), np.zeros(1, dtype=np.int64))
        self.layers: list[_Nodes] = [self.frontier]
        self.depth: list[int] = [0]
        self.parent: list[tuple[int, int]] = [(-1, -1)]
        self.offsets: list[int] = [0]
        self.acts: list[int] = []
        self.targets: list[int] = []
        self.expanded = 0  # layers 0 .. expanded - 1 have their successors
        self._first = 0  # id of the frontier's first node
        self._columns: dict[str, IntArray] = {}

    @property
    def complete(self) -> bool:
        return len(self.frontier.state) == 0

    def _encode(self, nodes: _Nodes) -> IntArray:
        code: IntArray = (nodes.state * self._memories
                          + (nodes.k * self._goals + nodes.j) * self._count + nodes.i)
        return code

    def _lookup(self, codes: IntArray) -> IntArray:
        if self._dense is not None:
            return self._dense[codes]
        return np.array([self._known.get(c, -1) for c in codes.tolist()], dtype=np.int64)

    def _remember(self, codes: IntArray, ids: IntArray) -> None:
        if self._dense is not None:
            self._dense[codes] = ids
        else:
            self._known.update(zip(codes.tolist(), ids.tolist(), strict=True))

    def expand(self, level: int) -> bool:
        """Expand the layers up to ``level``; False when the product has no such layer."""
        while self.expanded <= level:
            if self.complete:
                return False
            self._expand_frontier()
        return True

    def _expand_frontier(self) -> None:
        frontier, total = self.frontier, len(self.depth)
        owner, act, after = self.play.successors_all(frontier)
        degree = np.bincount(owner, minlength=len(frontier.state))
        if np.any(degree == 0):
            raise _InternalError(
                "internal error: the environment's play stops in game state "
                f"{int(frontier.state[np.argmax(degree == 0)])}, which the controller should be "
                "able to leave safely; please report this"
            )
        codes = self._encode(after)
        found = self._lookup(codes)
        fresh = np.flatnonzero(found < 0)
        new_codes, first_seen = np.unique(codes[fresh], return_index=True)
        order = np.argsort(first_seen)
        new_codes, where = new_codes[order], fresh[first_seen[order]]
        if total + len(new_codes) > self.max_nodes:
            raise GameTooLargeError(
                f"the environment's play has more than {self.max_nodes} (state, memory) "
                "nodes to search; explain a smaller mission (e.g. its core alone)"
            )
        self._remember(new_codes, total + np.arange(len(new_codes), dtype=np.int64))
        found[fresh] = self._lookup(codes[fresh])
        ends = np.cumsum(degree) + self.offsets[-1]
        self.offsets += ends.tolist()
        self.acts += act.tolist()
        self.targets += found.tolist()
        self.expanded += 1
        self.frontier = _Nodes(after.state[where], after.k[where], after.j[where], after.i[where])
        self.layers.append(self.frontier)
        self.depth += [self.expanded] * len(where)
        self.parent += zip(act[where].tolist(), (self._first + owner[where]).tolist(),
                           strict=True)
        self._first = total

    def successors(self, node: int) -> range:
        """The edges ``e`` out of ``node`` (expanding its layer first when needed)."""
        self.expand(self.depth[node])
        return range(self.offsets[node], self.offsets[node + 1])

    def state(self, node: int) -> int:
        return int(self._column("state")[node])

    def goal(self, node: int) -> int:
        return int(self._column("j")[node])

    def _column(self, name: str) -> IntArray:
        column = self._columns.get(name)
        if column is None or len(column) < len(self.depth):
            column = self._columns[name] = np.concatenate(
                [getattr(layer, name) for layer in self.layers]
            )
        return column

    def path_to(self, target: int) -> list[tuple[int, int]]:
        """``(action, node)`` steps of the BFS tree path from the root to ``target``."""
        steps: list[tuple[int, int]] = []
        node = target
        while node != 0:
            action, previous = self.parent[node]
            steps.append((action, node))
            node = previous
        steps.reverse()
        return steps


def _shortest_lasso(graph: _Graph, budget: int) -> tuple[int, list[tuple[int, int]]]:
    """``(v, cycle)`` with the BFS path to ``v`` plus the cycle ``v -> ... -> v`` as short as
    found: a greedy walk gives the first lasso, then BFS from each node in order of depth,
    cut off by the best total so far, improves it until the edge budget is spent. The product
    is explored only as deep as these searches reach."""
    depth, acts, targets = graph.depth, graph.acts, graph.targets
    # greedy walk: follow the first successor until a node repeats
    seen: dict[int, int] = {}
    walk: list[tuple[int, int]] = []
    node = 0
    while node not in seen:
        seen[node] = len(walk)
        first = graph.successors(node)[0]
        walk.append((acts[first], targets[first]))
        node = targets[first]
    cycle = walk[seen[node]:]
    best_v, best_cycle = node, cycle
    best = depth[node] + len(cycle)
    spent = 0
    v = 0
    while v < len(depth) or graph.expand(graph.expanded):  # node ids are in order of depth
        if v >= len(depth):
            continue
        if depth[v] + 1 >= best or spent > budget:
            break
        limit = best - depth[v] - 1  # cycles longer than this cannot improve
        back: dict[int, tuple[int, int]] = {}
        queue = deque([(v, 0)])
        found: int | None = None
        while queue and found is None:
            here, length = queue.popleft()
            if length >= limit:
                break
            for edge in graph.successors(here):
                action, nxt = acts[edge], targets[edge]
                spent += 1
                if nxt == v:
                    back[v] = (action, here)
                    found = length + 1
                    break
                if nxt not in back:
                    back[nxt] = (action, here)
                    queue.append((nxt, length + 1))
        if found is not None:
            steps: list[tuple[int, int]] = []
            here = v
            while True:
                action, previous = back[here]
                steps.append((action, here))
                here = previous
                if here == v:
                    break
            steps.reverse()
            best_v, best_cycle, best = v, steps, depth[v] + found
        v += 1
    return best_v, best_cycle
