"""The control game: environment x fluents x safety monitors, built only where reachable.

This is the arena of the paper's synthesis step (and of MTSA's): a state of the game is a state of
the environment LTS together with the state of every monitor (fluents the goals read, action
atoms, and one deterministic monitor per safety formula). Monitors are complete deterministic
automata, so they are first folded into one joint automaton over *joint action classes* (actions
that no monitor tells apart share a class; a grid of 16 000 cells typically has a dozen classes).
The product with the environment is then explored breadth-first, one whole frontier at a time,
with array operations: each layer costs O(frontier edges) numpy work, so the game is built in
O(|S| + |->|) time overall and O(|S| + |->|) memory, in compact int arrays.

A transition that takes a safety monitor to a violation is dropped when it is controllable (the
controller simply never takes it) and redirected to a losing sink state when it is
uncontrollable (the environment could force the violation from there).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from assured import config
from assured.errors import GameTooLargeError, InputError
from assured.planning.automata.automaton import (
    VIOLATION,
    Monitor,
    action_monitor,
    explore,
    fluent_monitor,
)
from assured.planning.automata.lts import LTS, group_rows, sorted_unique
from assured.planning.game.estimate import check_game_size
from assured.planning.game.problem import ControlProblem
from assured.planning.logic.formula import (
    Const,
    Formula,
    atoms,
)
from assured.planning.logic.state_formulas import evaluate_state_formula

IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

#: Dense state-id tables up to this many (environment state, monitor state) codes; beyond, a dict.
DENSE_CODE_LIMIT = 1 << 25


@dataclass(frozen=True, eq=False)
class JointMonitor:
    """All monitors folded into one deterministic automaton over joint action classes.

    ``table[q, c]`` is the next joint state (``VIOLATION`` if some safety monitor is violated),
    ``action_class[a]`` the joint class of environment action ``a``; ``values[name][q]`` the
    value of fluent or action atom ``name`` in joint state ``q``.
    """

    monitors: tuple[Monitor, ...]
    table: IntArray
    action_class: IntArray
    values: Mapping[str, BoolArray]
    components: IntArray  # components[q, k] = state of monitor k in joint state q

    @property
    def num_states(self) -> int:
        return int(self.table.shape[0])


def fold_monitors(monitors: Sequence[Monitor], actions: tuple[str, ...]) -> JointMonitor:
    """Reachable product of ``monitors`` over the joint classes of ``actions``.

    O(|Q| |C| k) for |Q| reachable joint states, |C| joint classes and k monitors.
    """
    k = len(monitors)
    if k == 0:
        return JointMonitor(
            (), np.zeros((1, 1), dtype=np.int64), np.zeros(len(actions), dtype=np.int64), {},
            np.zeros((1, 0), dtype=np.int64),
        )
    per_monitor = [m.class_array(actions) for m in monitors]
    action_class, first = group_rows(per_monitor, [m.num_classes for m in monitors], len(actions))
    signatures = np.stack([column[first] for column in per_monitor], axis=1)
    tables = [np.asarray(m.table) for m in monitors]
    start = tuple(m.initial for m in monitors)
    sig_rows = signatures.tolist()

    def step(state: tuple[int, ...], signature: list[int]) -> tuple[int, ...] | None:
        nxt = tuple(int(tables[i][state[i], signature[i]]) for i in range(k))
        return None if VIOLATION in nxt else nxt

    rows, order = explore(start, sig_rows, step, max_states=config.MAX_GAME_STATES,
                          what="the product of the mission's monitors")
    components = np.array(order, dtype=np.int64).reshape(len(order), k)
    values: dict[str, BoolArray] = {}
    for i, monitor in enumerate(monitors):
        for name, per_state in monitor.values.items():
            values.setdefault(name, np.asarray(per_state, dtype=bool)[components[:, i]])
    return JointMonitor(
        tuple(monitors), np.array(rows, dtype=np.int64), action_class, values, components
    )


@dataclass(frozen=True, eq=False)
class Game:
    """The explicit game arena in arrays.

    ``src/act/dst`` are the game transitions (``act`` indexes ``actions``); ``owner_env[s]`` is
    True where some uncontrollable action is enabled; ``env_state[s]`` and ``monitor_state[s]``
    give the components of state ``s`` (``-1`` for the losing sink); ``guarantees[j]`` and
    ``assumptions[i]`` are boolean arrays over states.
    """

    actions: tuple[str, ...]
    controllable: BoolArray
    num_states: int
    initial: int
    src: IntArray
    act: IntArray
    dst: IntArray
    env_state: IntArray
    monitor_state: IntArray
    guarantees: tuple[BoolArray, ...]
    assumptions: tuple[BoolArray, ...]
    guarantee_formulas: tuple[Formula, ...]
    assumption_formulas: tuple[Formula, ...]
    joint: JointMonitor
    environment: LTS
    sink: int | None = None
    layers: int = 0
    stats: dict[str, float] = field(default_factory=dict)

    @property
    def num_transitions(self) -> int:
        return len(self.src)

    @property
    def uncontrollable_edge(self) -> BoolArray:
        return ~self.controllable[self.act]

    @property
    def owner_env(self) -> BoolArray:
        """States where the environment may move (some uncontrollable action enabled)."""
        owner = np.zeros(self.num_states, dtype=bool)
        owner[self.src[self.uncontrollable_edge]] = True
        return owner


def target_formulas(problem: ControlProblem) -> tuple[Formula, ...]:
    """The state formulas the game evaluates as ``Game.guarantees``: the GR(1) guarantees
    (``true`` when there are none), or the marking of a non-blocking problem."""
    if problem.marking is not None:
        return (problem.marking,)
    return tuple(problem.guarantees) or (Const(True),)


def goal_monitors(problem: ControlProblem, formulas: Sequence[Formula]) -> list[Monitor]:
    """Fluent monitors and action-atom monitors for every atom the liveness formulas read."""
    fluents = problem.fluent_map
    alphabet = set(problem.environment.actions)
    provided = {name for monitor in problem.monitors for name in monitor.values}
    needed: dict[str, Monitor] = {}
    for formula in formulas:
        for name in sorted(atoms(formula)):
            if name in needed or name in provided:
                continue
            if name in fluents:
                needed[name] = fluent_monitor(fluents[name])
            elif name in alphabet:
                needed[name] = action_monitor(name)
            else:
                raise InputError(f"goal '{formula}' names '{name}', which is no fluent or action")
    return list(needed.values())


def build_game(
    problem: ControlProblem,
    safety_monitors: Sequence[Monitor],
    *,
    max_states: int = config.MAX_GAME_STATES,
    progress: Callable[[int], None] | None = None,
) -> Game:
    """Explore environment x joint monitor from the initial state, a BFS layer at a time.

    For a non-blocking problem the marking is the game's one "guarantee": ``guarantees[0]`` is
    then the set of marked states (and there are no assumptions).
    """
    env = problem.environment
    guarantees = target_formulas(problem)
    assumptions = tuple(problem.assumptions)
    monitors = [
        *safety_monitors, *problem.monitors, *goal_monitors(problem, (*guarantees, *assumptions))
    ]
    joint = fold_monitors(monitors, env.actions)
    num_q = joint.num_states
    check_game_size(env, monitors, num_q, max_states)  # before the arrays are allocated
    offsets, env_act, env_dst = env.csr
    degree = np.diff(offsets)
    action_class = joint.action_class
    table = joint.table
    controllable = env.controllable_mask
    code_space = env.num_states * num_q
    dense = code_space <= DENSE_CODE_LIMIT
    # int32 ids (the table is the game's largest array): a dense table has at most
    # DENSE_CODE_LIMIT codes, so fewer states than that
    ids = np.full(code_space if dense else 0, -1, dtype=np.int32)
    lookup: dict[int, int] = {}

    first = env.initial * num_q
    if dense:
        ids[first] = 0
    else:
        lookup[first] = 0
    env_of: list[IntArray] = [np.array([env.initial], dtype=np.int64)]
    mon_of: list[IntArray] = [np.array([0], dtype=np.int64)]
    edge_src: list[IntArray] = []
    edge_act: list[IntArray] = []
    edge_dst: list[IntArray] = []
    frontier_ids = np.array([0], dtype=np.int64)
    frontier_env = env_of[0]
    frontier_mon = mon_of[0]
    count = 1
    sink_edges: list[tuple[IntArray, IntArray]] = []
    layers = 0
    while len(frontier_ids):
        layers += 1
        deg = degree[frontier_env]
        total = int(deg.sum())
        if total == 0:
            break
        # positions of every outgoing environment edge of the frontier, in CSR order
        starts = np.repeat(offsets[frontier_env] - np.cumsum(deg) + deg, deg)
        edge = starts + np.arange(total)
        owner = np.repeat(frontier_ids, deg)
        owner_mon = np.repeat(frontier_mon, deg)
        action = env_act[edge]
        nxt_env = env_dst[edge]
        nxt_mon = table[owner_mon, action_class[action]]
        violated = nxt_mon == VIOLATION
        if violated.any():
            bad_unc = violated & ~controllable[action]
            if bad_unc.any():
                sink_edges.append((owner[bad_unc], action[bad_unc]))
            ok = ~violated
            owner, action, nxt_env, nxt_mon = owner[ok], action[ok], nxt_env[ok], nxt_mon[ok]
        codes = nxt_env * num_q + nxt_mon
        if dense:
            target = ids[codes]
            fresh_codes = sorted_unique(codes[target < 0])
            new_ids = np.arange(count, count + len(fresh_codes), dtype=np.int64)
            ids[fresh_codes] = new_ids
            target = ids[codes].astype(np.int64)
        else:
            code_list = codes.tolist()
            fresh = sorted({c for c in code_list if c not in lookup})
            for offset, code in enumerate(fresh):
                lookup[code] = count + offset
            fresh_codes = np.array(fresh, dtype=np.int64)
            new_ids = np.arange(count, count + len(fresh_codes), dtype=np.int64)
            target = np.array([lookup[c] for c in code_list], dtype=np.int64)
        count += len(fresh_codes)
        if count > max_states:
            raise GameTooLargeError(
                f"the game has more than {max_states} states after {layers} BFS layers; "
                "simplify the mission or raise the limit (--max-states)"
            )
        edge_src.append(owner)
        edge_act.append(action)
        edge_dst.append(target)
        frontier_ids = new_ids
        frontier_env = fresh_codes // num_q
        frontier_mon = fresh_codes % num_q
        env_of.append(frontier_env)
        mon_of.append(frontier_mon)
        if progress is not None:
            progress(count)

    env_state = np.concatenate(env_of)
    monitor_state = np.concatenate(mon_of)
    src = np.concatenate(edge_src) if edge_src else np.zeros(0, dtype=np.int64)
    act = np.concatenate(edge_act) if edge_act else np.zeros(0, dtype=np.int64)
    dst = np.concatenate(edge_dst) if edge_dst else np.zeros(0, dtype=np.int64)
    sink: int | None = None
    if sink_edges:
        sink = count
        count += 1
        bad_src = np.concatenate([s for s, _ in sink_edges])
        bad_act = np.concatenate([a for _, a in sink_edges])
        src = np.concatenate([src, bad_src])
        act = np.concatenate([act, bad_act])
        dst = np.concatenate([dst, np.full(len(bad_src), sink, dtype=np.int64)])
        env_state = np.concatenate([env_state, [-1]])
        monitor_state = np.concatenate([monitor_state, [-1]])
    values = {name: np.append(v[monitor_state[: len(monitor_state) - (sink is not None)]], False)
              if sink is not None else v[monitor_state] for name, v in joint.values.items()}
    return Game(
        actions=env.actions,
        controllable=controllable,
        num_states=count,
        initial=0,
        src=src,
        act=act,
        dst=dst,
        env_state=env_state,
        monitor_state=monitor_state,
        guarantees=tuple(evaluate_state_formula(g, values.__getitem__, count) for g in guarantees),
        assumptions=tuple(
            evaluate_state_formula(a, values.__getitem__, count) for a in assumptions
        ),
        guarantee_formulas=guarantees,
        assumption_formulas=assumptions,
        joint=joint,
        environment=env,
        sink=sink,
        layers=layers,
    )
