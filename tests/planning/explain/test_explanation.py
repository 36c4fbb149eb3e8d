"""explain (:mod:`assured.planning.explain.explanation`) end to end: nothing to explain for a
realizable mission; on random small missions the core, the play and the environment's strategy
are checked by the oracles of ``support.explanations`` (definitions, replays, trace semantics).
"""

from __future__ import annotations

from pathlib import Path

import networkx as nx
import pytest
from hypothesis import given, settings

from assured.errors import InputError
from assured.planning.explain.causes import CAUSES
from assured.planning.explain.core import find_core
from assured.planning.explain.explanation import Explanation, explain
from assured.planning.game.problem import ControlProblem
from assured.planning.mission.compiler import load_mission, parse_mission
from assured.planning.synthesis.counterstrategy import (
    Node,
    _Play,
    counter_play,
    counterstrategy,
)
from assured.planning.synthesis.pipeline import synthesize
from support.explanations import check_core, check_play, small_missions


def test_a_realizable_mission_has_nothing_to_explain(missions_dir: Path) -> None:
    mission = load_mission(missions_dir / "paper" / "mission1.yaml")
    with pytest.raises(InputError, match="is realizable"):
        explain(mission)
    game_result = synthesize(mission.problem)
    with pytest.raises(InputError, match="controller wins"):
        counterstrategy(game_result.game, game_result.solution)


# -- random missions -------------------------------------------------------------------------------


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(small_missions())
def test_random_missions_core_and_play(text: str) -> None:
    mission = parse_mission(text, "random.yaml")
    problem = mission.problem
    if synthesize(problem, minimise_controller=False).realizable:
        with pytest.raises(InputError, match="is realizable"):
            find_core(problem)
        return
    found = find_core(problem)
    check_core(problem, found.core, found.assumed)
    explanation = explain(mission)
    assert explanation.core == found.core
    assert explanation.kind in CAUSES
    assert explanation.reasons and all(explanation.reasons)
    check_play(explanation, problem)
    _check_strategy(explanation, problem)


def _check_strategy(explanation: Explanation, problem: ControlProblem) -> None:
    """Every cycle the environment's strategy allows, whatever the controller does, keeps away
    from the goal of its layer and meets every assumption: the strategy wins against all."""
    core = (*explanation.assumed, *explanation.core)
    sub = ControlProblem.from_objectives(problem.name, problem.environment, core, problem.fluents)
    result = synthesize(sub, minimise_controller=False)
    strategy = counterstrategy(result.game, result.solution)
    assert counter_play(strategy).kind == explanation.lasso.kind
    play = _Play(strategy)
    start = result.game.initial
    root = play.normalise((start, int(strategy.layer_of[start]), int(strategy.goal_of[start]), 0))
    graph: nx.DiGraph[Node] = nx.DiGraph()
    graph.add_node(root)
    todo = [root]
    while todo:
        node = todo.pop()
        for _, target in play.allowed(node):
            nxt = play.normalise((target, node[1], node[2], node[3]))
            if nxt not in graph:
                todo.append(nxt)
            graph.add_edge(node, nxt)
    for component in nx.strongly_connected_components(graph):
        members = list(component)
        if len(members) == 1 and not graph.has_edge(members[0], members[0]):
            continue
        layers = {(k, j) for _, k, j, _ in members}
        assert len(layers) == 1, "a cycle of the strategy changes layer"
        ((_, j),) = layers
        assert not any(strategy.goals[j][s] for s, _, _, _ in members)
        for assumption in strategy.assumptions:
            assert any(assumption[s] for s, _, _, _ in members)
