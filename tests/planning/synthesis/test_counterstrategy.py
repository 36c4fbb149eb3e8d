"""The environment's strategy (:mod:`assured.planning.synthesis.counterstrategy`): each layer
``C_j(W)`` against the dual fixpoint computed as its formula reads (a ``nu Y`` of attractors,
whatever ``W``), the layers against the solver's winning region, and the product explored a
whole frontier at a time against a search that expands one node after the other."""

from __future__ import annotations

from collections import deque

import numpy as np
import numpy.typing as npt
from hypothesis import given, settings

from assured.planning.mission.compiler import parse_mission
from assured.planning.synthesis.counterstrategy import (
    Node,
    _epre,
    _Graph,
    _layer,
    _Play,
    counter_play,
    counterstrategy,
    keep_away,
)
from assured.planning.synthesis.gr1 import UNRANKED, Arena, Solution
from assured.planning.synthesis.pipeline import synthesize
from support.explanations import small_missions

BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]


def fixpoint_as_written(
    arena: Arena, goal: BoolArray, assumptions: tuple[BoolArray, ...], lower: BoolArray
) -> tuple[BoolArray, BoolArray, tuple[IntArray, ...]]:
    """``nu Y. /\\_i mu X. (!goal | epre(W)) & epre(Y) & (a_i | epre(X))``, one attractor per
    assumption and ``nu Y`` round: ``(C, P, ranks)`` of its last round."""
    deadlock = ~arena.owner_env & (arena.out_degree == 0)
    escape = _epre(arena, lower)
    y = np.ones(arena.num_states, dtype=bool)
    while True:
        inside = (~goal | escape) & _epre(arena, y)
        new_y = inside.copy()
        ranks = []
        for assumption in assumptions:
            reached, rank = arena.attractor(
                inside & (assumption | deadlock), for_env=True, avoid=~inside
            )
            new_y &= reached
            ranks.append(np.where(reached, rank, UNRANKED))
        if np.array_equal(new_y, y):
            return y, inside, tuple(ranks)
        y = new_y


@settings(max_examples=60, deadline=None)
@given(small_missions())
def test_each_layer_is_the_dual_fixpoint(text: str) -> None:
    result = synthesize(parse_mission(text, "random.yaml").problem, minimise_controller=False)
    assert isinstance(result.solution, Solution)
    game, arena = result.game, result.solution.arena
    n = arena.num_states
    assumptions = tuple(game.assumptions) or (np.ones(n, dtype=bool),)
    losing = ~result.solution.winning
    for goal in game.guarantees:
        for lower in (np.zeros(n, dtype=bool), losing, losing & goal, ~goal):
            kept, inside, ranks = fixpoint_as_written(arena, goal, assumptions, lower)
            fast = keep_away(arena, goal, game.assumptions, lower)
            assert np.array_equal(fast, kept)
            layer = _layer(arena, goal, assumptions, lower, fast)
            assert np.array_equal(layer.inside, inside)
            assert all(np.array_equal(a, b) for a, b in zip(layer.ranks, ranks, strict=True))
    if result.realizable:
        return
    strategy = counterstrategy(game, result.solution)
    assert np.array_equal(strategy.losing, losing)
    for k, (w, after) in enumerate(zip(strategy.approximants, strategy.approximants[1:],
                                       strict=False)):
        grown = w.copy()
        for j, goal in enumerate(game.guarantees):
            kept = fixpoint_as_written(arena, goal, assumptions, w)[0]
            assert np.all(strategy.goal_of[kept & ~grown] == j)
            grown |= kept
        assert np.array_equal(grown, after)
        assert np.all(strategy.layer_of[after & ~w] == k)


def node_by_node(play: _Play, root: Node) -> tuple[list[Node], list[list[tuple[int, int]]],
                                                    list[tuple[int, int]]]:
    """The product explored one node at a time: nodes, successors ``(action, node id)`` and
    BFS parents."""

    def successors(node: Node) -> list[tuple[int, Node]]:
        state, k, j, i = node
        moves = play.allowed(node)
        if not play.owner_env[state]:
            moves = [m for m in moves if play.safe[m[1]]]
            distance = play.distance(j)
            best = min(int(distance[t]) for _, t in moves)
            moves = [m for m in moves if int(distance[m[1]]) == best]
        return [(a, play.normalise((t, k, j, i))) for a, t in moves]

    index = {root: 0}
    nodes, succ, parent = [root], [], [(-1, -1)]
    queue = deque([root])
    while queue:
        node = queue.popleft()
        row = []
        for action, nxt in successors(node):
            if nxt not in index:
                index[nxt] = len(nodes)
                nodes.append(nxt)
                parent.append((action, index[node]))
                queue.append(nxt)
            row.append((action, index[nxt]))
        succ.append(row)
    return nodes, succ, parent


@settings(max_examples=60, deadline=None)
@given(small_missions())
def test_the_product_is_numbered_as_a_node_by_node_search(text: str) -> None:
    result = synthesize(parse_mission(text, "random.yaml").problem, minimise_controller=False)
    assert isinstance(result.solution, Solution)
    if result.realizable:
        return
    strategy = counterstrategy(result.game, result.solution)
    if strategy.forced[result.game.initial]:
        assert counter_play(strategy).kind in ("deadlock", "safety")
        return
    play = _Play(strategy)
    start = result.game.initial
    root = play.normalise((start, int(strategy.layer_of[start]), int(strategy.goal_of[start]), 0))
    nodes, succ, parent = node_by_node(play, root)
    graph = _Graph(play, root, max_nodes=10_000)
    while graph.expand(graph.expanded):
        pass
    assert [graph.state(v) for v in range(len(nodes))] == [node[0] for node in nodes]
    assert [graph.goal(v) for v in range(len(nodes))] == [node[2] for node in nodes]
    assert graph.parent == parent
    assert [[(graph.acts[e], graph.targets[e]) for e in graph.successors(v)]
            for v in range(len(nodes))] == succ
    assert counter_play(strategy).kind == "liveness"
