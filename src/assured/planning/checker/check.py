"""The independent checker behind ``assured check``: does a controller solve a control problem?

The paper's claim is that the synthesised controller is correct by construction. This module
lets a user (or a test) confirm it for any controller LTS, synthesised or written by hand, by an
algorithm that shares nothing with the synthesiser but the problem definition and the safety
monitor compiler:

* the synthesiser solves a game (attractors, GR(1) fixpoints of Piterman, Pnueli and Sa'ar) on
  the product of the environment with the monitors and extracts a strategy;
* the checker composes the environment E with the controller C and the monitors, explores the
  reachable closed loop E||C by breadth-first search over explicit states, and then looks for bad
  behaviours directly: deadlocks, blocked uncontrollable actions, monitor violations, and fair
  cycles that avoid a guarantee, found as strongly connected components (Pearce's algorithm,
  "A space-efficient algorithm for finding strongly connected components", IPL 2016: the
  checker's own, up to :data:`~assured.config.CHECKER_OWN_SCC_MAX_TRANSITIONS` transitions, and
  :func:`scipy.sparse.csgraph.connected_components` beyond, where its compiled loop pays for its
  import), in the manner of explicit-state LTL model
  checkers (the emptiness check of Couvreur's SCC-based algorithm, CAV 1999, without nesting);
  for the non-blocking objective, states from which no marked state can be reached, found by a
  backward breadth-first search from the marked states of E||C.

Nothing of ``game``, ``gr1``, ``strategy`` or :func:`assured.planning.lts.parallel` is used, so a
bug in the game solver or in the composition operator cannot hide itself here. A bug in
:func:`~assured.planning.automata.monitors.compile_safety` would be shared, and so would one in the
monitors
a problem carries (``problem.monitors``, the counters and latches of mission patterns): they are
part of the problem definition. The patterns' FLTL templates are checked independently of both,
on closed-loop lassos, by :mod:`assured.planning.logic.trace_semantics` (tests/test_patterns.py).
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from assured import config
from assured.errors import GameTooLargeError, UnknownNameError
from assured.planning.automata.automaton import VIOLATION, Monitor, action_monitor, fluent_monitor
from assured.planning.automata.lts import LTS, bfs_layers, group_by
from assured.planning.game.problem import ControlProblem
from assured.planning.logic.formula import (
    Atom,
    Const,
    Fluent,
    Formula,
    atoms,
)
from assured.planning.logic.state_formulas import evaluate_state_formula

IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

#: Kinds of :class:`Violation`, in the order a report lists them.
KINDS: tuple[str, ...] = (
    "alphabet", "deadlock", "blocks_uncontrollable", "safety", "liveness", "blocking",
)

#: Mixed-radix state codes are used while the product space stays below this bound; above it the
#: monitor part of each state is interned instead (see :class:`_StateCodec`).
_DIRECT_CODE_LIMIT = 2**62


@dataclass(frozen=True)
class Violation:
    """One way in which the closed loop E||C fails the control problem.

    ``kind`` is one of :data:`KINDS`. ``trace`` is a shortest run of the closed loop from its
    initial state that exhibits the problem: for ``safety`` it ends with the rejected action, for
    ``deadlock`` and ``blocks_uncontrollable`` it ends in the state where the problem shows. For
    ``liveness`` the witness is a lasso: ``trace`` leads to a cycle, ``loop`` is the cycle, and
    repeating ``loop`` forever gives a run that satisfies every assumption and misses the goal.
    """

    kind: str
    message: str
    trace: tuple[str, ...] = ()
    loop: tuple[str, ...] = ()


@dataclass(frozen=True)
class CheckReport:
    """The outcome of :func:`check_controller`."""

    ok: bool
    closed_loop_states: int
    closed_loop_transitions: int
    violations: tuple[Violation, ...]
    seconds: float

    def kinds(self) -> frozenset[str]:
        """The kinds of violation found."""
        return frozenset(v.kind for v in self.violations)

    def summary(self) -> str:
        """A few lines for a terminal: the verdict, the size of E||C, and every witness."""
        head = (
            f"closed loop: {self.closed_loop_states} states, "
            f"{self.closed_loop_transitions} transitions, checked in {self.seconds:.3f} s"
        )
        if self.ok:
            return f"OK: the controller solves the control problem\n{head}"
        lines = [f"FAILED: {len(self.violations)} violation(s)", head]
        for violation in self.violations:
            lines.append(f"- [{violation.kind}] {violation.message}")
            if violation.trace or violation.kind != "alphabet":
                lines.append(f"    trace: {_show(violation.trace)}")
            if violation.loop:
                lines.append(f"    loop:  {_show(violation.loop)} (repeated forever)")
        return "\n".join(lines)


def _show(actions: Sequence[str]) -> str:
    return ", ".join(actions) if actions else "(the initial state)"


# -- state formulas -----------------------------------------------------------------------------
def _operand(formula: Formula) -> str:
    """``formula`` as the operand of ``[]<>``: parenthesised unless it is an atom or constant."""
    return str(formula) if isinstance(formula, Atom | Const) else f"({formula})"


def _goal_monitors(
    problem: ControlProblem, offset: int = 0
) -> tuple[list[Monitor], dict[str, tuple[int, str]]]:
    """One two-state monitor per fluent or action atom read by a guarantee or assumption.

    Returns the monitors and, for each atom name, ``(monitor index, values key)``; the indices of
    the new monitors start at ``offset``. A name that a monitor of ``problem.monitors`` provides
    (a pattern's counter or latch) is read from that monitor (``offset`` is where those monitors
    are put, just before the new ones); otherwise a declared fluent is that fluent, and any other
    name must be an action of the environment.
    """
    fluents: Mapping[str, Fluent] = problem.fluent_map
    actions = set(problem.environment.actions)
    monitors: list[Monitor] = []
    where: dict[str, tuple[int, str]] = {}
    for index, provider in enumerate(problem.monitors):
        for name in provider.values:
            where.setdefault(name, (offset - len(problem.monitors) + index, name))
    marking = (problem.marking,) if problem.marking is not None else ()
    for role, formulas in (("guarantee", problem.guarantees), ("assumption", problem.assumptions),
                           ("marking", marking)):
        for formula in formulas:
            for name in sorted(atoms(formula)):
                if name in where:
                    continue
                if name in fluents:
                    monitor = fluent_monitor(fluents[name])
                elif name in actions:
                    monitor = action_monitor(name)
                else:
                    declared = ", ".join(sorted(fluents)) or "none declared"
                    raise UnknownNameError(
                        f"{role} []<> {_operand(formula)} names {name!r}, which is neither a "
                        f"declared fluent ({declared}) nor an action of environment "
                        f"{problem.environment.name}; declare the fluent or fix the spelling"
                    )
                where[name] = (offset + len(monitors), name)
                monitors.append(monitor)
    return monitors, where


def _safety_monitors(problem: ControlProblem) -> list[Monitor]:
    if not problem.safety:
        return []
    # Imported here: the monitor compiler is the one piece shared with the synthesiser.
    from assured.planning.automata.monitors import compile_safety

    fluents = problem.fluent_map
    return [compile_safety(formula, fluents) for formula in problem.safety]


# -- state encoding -----------------------------------------------------------------------------
class _StateCodec:
    """Injective int64 codes for product states ``(e, c, q_1..q_k)``, for duplicate detection.

    While ``|S_E| |S_C| prod |Q_i|`` stays below :data:`_DIRECT_CODE_LIMIT` the code is the
    mixed-radix number of the tuple. Otherwise each distinct monitor vector seen so far gets a
    serial number ``v`` (at most one per product state) and the code is
    ``v |S_E||S_C| + e |S_C| + c``.
    """

    def __init__(self, num_env: int, num_ctrl: int, radices: Sequence[int],
                 max_states: int) -> None:
        self.pair = num_env * num_ctrl
        self.num_ctrl = num_ctrl
        space = self.pair
        for radix in radices:
            space *= radix
        self.direct = space < _DIRECT_CODE_LIMIT
        self.weights = np.ones(len(radices), dtype=np.int64)
        if self.direct:
            for j in range(len(radices) - 2, -1, -1):
                self.weights[j] = self.weights[j + 1] * radices[j + 1]
            self.monitor_space = space // self.pair
        elif self.pair * (max_states + 1) >= 2**63:
            raise GameTooLargeError(
                f"the closed loop of {num_env} environment states and {num_ctrl} controller "
                f"states cannot be encoded in 64 bits with a budget of {max_states} states; "
                "check a smaller controller (synthesis writes them minimised)"
            )
        self.vectors: dict[bytes, int] = {}

    def encode(self, env: IntArray, ctrl: IntArray, mon: IntArray) -> IntArray:
        pair = env * self.num_ctrl + ctrl
        if mon.shape[1] == 0:
            return pair
        if self.direct:
            return pair * self.monitor_space + mon @ self.weights
        unique, inverse = np.unique(mon, axis=0, return_inverse=True)
        serial = np.empty(len(unique), dtype=np.int64)
        for row, vector in enumerate(unique):
            key = vector.tobytes()
            serial[row] = self.vectors.setdefault(key, len(self.vectors))
        return serial[inverse.reshape(-1)] * self.pair + pair


# -- the checker --------------------------------------------------------------------------------
def check_controller(problem: ControlProblem, controller: LTS, *,
                     max_states: int = config.MAX_CLOSED_LOOP_STATES,
                     progress: Callable[[str, int], None] | None = None) -> CheckReport:
    """Check that ``controller`` solves ``problem`` by exploring the closed loop explicitly.

    Algorithm
    ---------
    1. *Alphabet*: every action of C must be an action of E; transitions of C on other actions
       are reported and then ignored. A ``tau`` of E (a hidden action) is an uncontrollable
       action like any other, as in the game: the controller tracks it.
    2. *Product*: level-synchronous BFS from ``(e0, c0, q0)`` over states ``(e, c, q_1..q_k)``,
       where the ``q_j`` are the states of the safety monitors, of the problem's own monitors
       (``problem.monitors``: pattern counters, latches, pending bits, whose ``VIOLATION``
       entries are safety violations and whose values the goals may read) and of two-state
       monitors for the other fluents and action atoms the goals read. An action of E shared
       with C moves both; an action of E outside C's alphabet moves E alone. Each level is
       expanded with array operations: E's outgoing transitions come from its CSR arrays, C's
       matching transitions by binary search in C's transitions sorted by ``(state, action)``,
       and each monitor steps through a precomputed per-action class array. New states are
       numbered in BFS order, with their parent and incoming action, so the path to any state is
       a shortest run.
    3. *Local checks* during the BFS: a state with no successor is a deadlock; a state where E
       enables an uncontrollable action of C's alphabet that C does not enable blocks it; a
       transition that takes a safety monitor to ``VIOLATION`` violates that formula (the target
       is not explored).
    4. *Liveness*: for each guarantee ``g``, the subgraph of states where ``g`` is false is split
       into strongly connected components; a component with a cycle that holds, for every
       assumption ``a_i``, a state where ``a_i`` is true is a fair cycle that never meets ``g``.
       The witness is the BFS path to the component plus a cycle inside it through one
       ``a_i``-state for each ``i``. Values are read off the monitor components, i.e. after the
       last action, as ``docs/semantics.md`` defines positions.
    5. *Non-blocking* (a problem with a marking): every reachable state must have a run to a
       state where the marking holds; a backward breadth-first search from the marked states
       finds those that have none (``blocking``, witnessed by the BFS path to the nearest).
       Together with 3 this is the whole non-blocking objective: no ERROR or deadlock, no
       blocked uncontrollable action, a marked state reachable from everywhere.

    Complexity
    ----------
    With ``R <= |S_E| |S_C| prod |Q_j|`` reachable states and ``T`` transitions, the BFS costs
    O(R + T (k + log |->_C|)), the SCC analysis O(|G| (R + T)) and each lasso O(|A| (R + T)) for
    ``|G|`` guarantees and ``|A|`` assumptions: O((|S_E||S_C||Q|)(1 + |A|)) per guarantee for
    bounded degree. Memory is O(R k + T).

    Raises
    ------
    GameTooLargeError
        When more than ``max_states`` closed-loop states are reachable.
    UnknownNameError, UnsupportedFormulaError
        When a goal names an unknown fluent or action, or is not a state formula.

    Example
    -------
    The paper's worked example: the synthesised controller passes; a controller that moves to
    (0, 1) and then offers nothing deadlocks the closed loop, and the report gives the run.

    >>> from assured.planning.automata.lts import LTS
    >>> from assured.planning.mission.compiler import WORKED_EXAMPLE, parse_mission
    >>> from assured.planning.synthesis.pipeline import synthesize
    >>> problem = parse_mission(WORKED_EXAMPLE, "example.yaml").problem
    >>> check_controller(problem, synthesize(problem).controller).ok
    True
    >>> stuck = LTS.from_transitions(
    ...     [(0, "go.0.1", 1), (1, "at.0.1", 2)], actions=problem.environment.actions,
    ...     controllable=problem.environment.controllable, name="Stuck")
    >>> report = check_controller(problem, stuck)
    >>> report.ok, sorted(report.kinds())
    (False, ['deadlock'])
    >>> print(report.summary().splitlines()[-1])
        trace: go.0.1, at.0.1
    """
    started = time.perf_counter()
    env = problem.environment
    violations: list[Violation] = []

    # 1. alphabet
    env_index = env.action_index
    foreign = sorted(a for a in controller.actions if a not in env_index)
    if foreign:
        violations.append(Violation(
            "alphabet",
            f"controller {controller.name} uses {', '.join(foreign)}, which environment "
            f"{env.name} cannot synchronise on (not in its alphabet, or silent); rename them to "
            "environment actions or remove them (they were ignored in the other checks)",
        ))

    safety = _safety_monitors(problem)
    # the problem's own monitors (pattern counters) may reject actions too, like safety monitors
    checked = [*safety, *problem.monitors]
    goal_monitors, atom_slot = _goal_monitors(problem, offset=len(checked))
    monitors = [*checked, *goal_monitors]
    num_safety = len(checked)
    tables = [m.table for m in monitors]
    class_arrays = [m.class_array(env.actions) for m in monitors]

    # C's transitions on E's actions, sorted by key (c state, E action id)
    num_actions = max(len(env.actions), 1)
    ctrl_to_env = np.array(
        [env_index.get(a, -1) for a in controller.actions],
        dtype=np.int64,
    )
    ctrl_env_act = ctrl_to_env[controller.act]
    usable = ctrl_env_act >= 0
    ctrl_keys = controller.src[usable] * num_actions + ctrl_env_act[usable]
    order = np.argsort(ctrl_keys, kind="stable")
    ctrl_keys = ctrl_keys[order]
    ctrl_dst = controller.dst[usable][order]

    in_ctrl = np.zeros(num_actions, dtype=bool)
    in_ctrl[ctrl_to_env[ctrl_to_env >= 0]] = True
    shared = in_ctrl.copy()
    must_accept = shared.copy()
    must_accept[: len(env.actions)] &= ~env.controllable_mask

    env_offsets, env_act, env_dst = env.csr
    codec = _StateCodec(env.num_states, controller.num_states, [m.num_states for m in monitors],
                        max_states)

    # per-state arrays, grown level by level
    state_env = [np.array([env.initial], dtype=np.int64)]
    state_ctrl = [np.array([controller.initial], dtype=np.int64)]
    state_mon = [np.array([[m.initial for m in monitors]], dtype=np.int64).reshape(1, -1)]
    parents = [np.array([-1], dtype=np.int64)]
    via = [np.array([-1], dtype=np.int64)]
    depth_parts = [np.array([0], dtype=np.int64)]
    seen: dict[int, int] = {
        int(codec.encode(state_env[0], state_ctrl[0], state_mon[0])[0]): 0
    }
    edge_src: list[IntArray] = []
    edge_dst: list[IntArray] = []
    edge_act: list[IntArray] = []
    deadlocks: list[int] = []
    blocked: list[tuple[int, int]] = []
    unsafe: dict[int, tuple[int, int]] = {}  # monitor -> (source state, action), first found
    unsafe_count = [0] * num_safety

    frontier = np.array([0], dtype=np.int64)
    f_env, f_ctrl, f_mon = state_env[0], state_ctrl[0], state_mon[0]
    count = 1
    level = 0
    while len(frontier):
        level += 1
        # E's transitions out of every frontier state
        lo = env_offsets[f_env]
        degree = env_offsets[f_env + 1] - lo
        owner = np.repeat(np.arange(len(frontier)), degree)
        starts = np.cumsum(degree) - degree
        k = lo[owner] + np.arange(len(owner)) - starts[owner]
        action = env_act[k]
        env_next = env_dst[k]
        ctrl_now = f_ctrl[owner]
        # C's matching transitions (exactly one "stay" for actions outside C's alphabet)
        key = ctrl_now * num_actions + action
        first = np.searchsorted(ctrl_keys, key, side="left")
        matches = np.searchsorted(ctrl_keys, key, side="right") - first
        is_shared = shared[action]
        matches = np.where(is_shared, matches, 1)
        refused = np.flatnonzero(must_accept[action] & (matches == 0))
        if len(refused):
            blocked.extend(zip(frontier[owner[refused]].tolist(), action[refused].tolist(),
                               strict=True))
        row = np.repeat(np.arange(len(owner)), matches)
        offset = np.arange(len(row)) - (np.cumsum(matches) - matches)[row]
        ctrl_next = ctrl_now[row]
        sync = is_shared[row]
        ctrl_next[sync] = ctrl_dst[first[row][sync] + offset[sync]]
        action = action[row]
        env_next = env_next[row]
        source_pos = owner[row]
        successors = np.bincount(source_pos, minlength=len(frontier))
        deadlocks.extend(frontier[successors == 0].tolist())
        # monitors
        mon_now = f_mon[source_pos]
        mon_next = np.empty_like(mon_now)
        for j, (table, classes) in enumerate(zip(tables, class_arrays, strict=True)):
            mon_next[:, j] = table[mon_now[:, j], classes[action]]
        keep = np.ones(len(row), dtype=bool)
        for j in range(num_safety):
            bad = np.flatnonzero(mon_next[:, j] == VIOLATION)
            if len(bad):
                unsafe_count[j] += len(bad)
                if j not in unsafe:
                    pick = bad[np.lexsort((action[bad], frontier[source_pos[bad]]))[0]]
                    unsafe[j] = (int(frontier[source_pos[pick]]), int(action[pick]))
                keep[bad] = False
        action, env_next, ctrl_next = action[keep], env_next[keep], ctrl_next[keep]
        mon_next, source = mon_next[keep], frontier[source_pos[keep]]
        # duplicate detection and numbering of the new states
        codes = codec.encode(env_next, ctrl_next, mon_next)
        target = np.fromiter((seen.get(c, -1) for c in codes.tolist()), dtype=np.int64,
                             count=len(codes))
        fresh = np.flatnonzero(target < 0)
        new_codes, first_row, inverse = np.unique(codes[fresh], return_index=True,
                                                  return_inverse=True)
        # number new states in order of discovery, so ids do not depend on the encoding
        discovery = np.argsort(first_row, kind="stable")
        new_ids = np.empty(len(new_codes), dtype=np.int64)
        new_ids[discovery] = count + np.arange(len(new_codes), dtype=np.int64)
        target[fresh] = new_ids[inverse.reshape(-1)]
        seen.update(zip(new_codes.tolist(), new_ids.tolist(), strict=True))
        count += len(new_codes)
        if count > max_states:
            raise GameTooLargeError(
                f"the closed loop of {env.name} and {controller.name} has more than "
                f"{max_states} reachable states (reached at BFS depth {level}); raise --max-states "
                "or check a smaller problem"
            )
        if progress is not None:
            progress("check", count)
        rows = fresh[first_row[discovery]]
        edge_src.append(source)
        edge_dst.append(target)
        edge_act.append(action)
        f_env, f_ctrl, f_mon = env_next[rows], ctrl_next[rows], mon_next[rows]
        state_env.append(f_env)
        state_ctrl.append(f_ctrl)
        state_mon.append(f_mon)
        parents.append(source[rows])
        via.append(action[rows])
        depth_parts.append(np.full(len(rows), level, dtype=np.int64))
        frontier = count - len(rows) + np.arange(len(rows), dtype=np.int64)

    parent = np.concatenate(parents)
    incoming = np.concatenate(via)
    depth = np.concatenate(depth_parts)
    mon_all = np.concatenate(state_mon)
    src = np.concatenate(edge_src)
    dst = np.concatenate(edge_dst)
    act = np.concatenate(edge_act)
    names = env.actions

    def path_to(state: int) -> tuple[str, ...]:
        labels: list[str] = []
        while parent[state] >= 0:
            labels.append(names[int(incoming[state])])
            state = int(parent[state])
        return tuple(reversed(labels))

    env_of = np.concatenate(state_env)
    ctrl_of = np.concatenate(state_ctrl)

    def describe(state: int) -> str:
        return (f"environment state {env.state_label(int(env_of[state]))}, "
                f"controller state {controller.state_label(int(ctrl_of[state]))}")

    # 3. local checks, shortest witness first (BFS numbering is by depth)
    if deadlocks:
        where = min(deadlocks)
        violations.append(Violation(
            "deadlock",
            f"the closed loop stops in {describe(where)}: no action is enabled in both "
            f"({len(deadlocks)} deadlock state(s) in all)",
            path_to(where),
        ))
    if blocked:
        where, action_id = min(blocked)
        everything = sorted({names[a] for _, a in blocked})
        violations.append(Violation(
            "blocks_uncontrollable",
            f"in {describe(where)}, the environment can do the uncontrollable "
            f"{names[action_id]} but the controller does not accept it (blocked in all: "
            f"{', '.join(everything)})",
            path_to(where),
        ))
    for j in range(num_safety):
        if j in unsafe:
            where, action_id = unsafe[j]
            what = (
                f"safety formula {problem.safety[j]}" if j < len(safety)
                else f"the safety part of monitor '{monitors[j].name}'"
            )
            violations.append(Violation(
                "safety",
                f"{what} is violated by {names[action_id]} "
                f"({unsafe_count[j]} violating transition(s) in all)",
                (*path_to(where), names[action_id]),
            ))

    def value_of(name: str) -> BoolArray:
        slot, key = atom_slot[name]
        values = monitors[slot].values[key]
        return np.asarray(values[mon_all[:, slot]], dtype=bool)

    # 4. liveness
    if problem.guarantees:
        size = count
        holds = [evaluate_state_formula(a, value_of, size) for a in problem.assumptions]
        for guarantee in problem.guarantees:
            missed = ~evaluate_state_formula(guarantee, value_of, size)
            witness = _fair_cycle(missed, holds, src, dst, act, depth)
            if witness is None:
                continue
            entry, loop = witness
            assumed = (" while every assumption holds infinitely often"
                       if problem.assumptions else "")
            violations.append(Violation(
                "liveness",
                f"guarantee []<> {_operand(guarantee)} fails: the closed loop can cycle forever "
                f"through states where {guarantee} is false{assumed}",
                path_to(entry),
                tuple(names[a] for a in loop),
            ))

    # 5. non-blocking: from every reachable state some run reaches a marked state
    if problem.marking is not None:
        marked = evaluate_state_formula(problem.marking, value_of, count)
        stuck = np.flatnonzero(~_can_reach(marked, src, dst))
        if len(stuck):
            where = int(stuck[np.lexsort((stuck, depth[stuck]))[0]])
            violations.append(Violation(
                "blocking",
                f"from {describe(where)} no run of the closed loop reaches a marked state "
                f"(where {problem.marking} holds; {len(stuck)} such state(s) in all)",
                path_to(where),
            ))

    violations.sort(key=lambda v: KINDS.index(v.kind))
    return CheckReport(
        not violations, count, len(src), tuple(violations), time.perf_counter() - started,
    )


def _can_reach(target: BoolArray, src: IntArray, dst: IntArray) -> BoolArray:
    """The states with a path (of zero or more transitions ``src -> dst``) into ``target``:
    a backward breadth-first search over the transitions grouped by target, O(R + T)."""
    offsets, sources = group_by(dst, src, len(target))
    reached = np.zeros(len(target), dtype=bool)
    for layer in bfs_layers(offsets, sources, np.flatnonzero(target)):
        reached[layer] = True
    return reached


def _fair_cycle(avoid: BoolArray, holds: Sequence[BoolArray], src: IntArray, dst: IntArray,
                act: IntArray, depth: IntArray) -> tuple[int, list[int]] | None:
    """A fair cycle inside the states ``avoid``: ``(entry state, loop actions)``, or None.

    SCCs of the subgraph induced by ``avoid`` (O(R + T)); a component qualifies when it has a
    cycle (two or more states, or a self-loop) and a state of every ``holds[i]``. The entry is
    the qualifying state of least BFS depth; the loop visits one ``holds[i]`` state per
    assumption in turn by BFS inside the component and returns to the entry.
    """
    size = len(avoid)
    inner = avoid[src] & avoid[dst]
    num, label = strong_components(size, src[inner], dst[inner])
    members = np.bincount(label[avoid], minlength=num)
    cyclic = members >= 2
    loops = inner & (src == dst)
    cyclic[label[src[loops]]] = True
    fair = cyclic
    for h in holds:
        fair = fair & (np.bincount(label[avoid & h], minlength=num) > 0)
    candidates = np.flatnonzero(avoid & fair[label])
    if len(candidates) == 0:
        return None
    entry = int(candidates[np.lexsort((candidates, depth[candidates]))[0]])
    component = label[entry]
    within = inner & (label[src] == component) & (label[dst] == component)
    adjacency: dict[int, list[tuple[int, int]]] = {}
    for s, a, t in zip(src[within].tolist(), act[within].tolist(), dst[within].tolist(),
                       strict=True):
        adjacency.setdefault(s, []).append((a, t))
    in_component = label == component
    loop: list[int] = []
    here = entry
    for h in holds:
        leg, here = _bfs(adjacency, here, h & in_component, nonempty=False)
        loop.extend(leg)
    back_home = np.zeros(size, dtype=bool)
    back_home[entry] = True
    leg, here = _bfs(adjacency, here, back_home, nonempty=not loop)
    loop.extend(leg)
    return entry, loop


def strong_components(size: int, src: IntArray, dst: IntArray) -> tuple[int, IntArray]:
    """The strongly connected components of the graph on nodes ``0 .. size - 1`` with edges
    ``src[i] -> dst[i]``: ``(count, label)`` with ``label[v]`` in ``0 .. count - 1``, equal for
    two nodes exactly when each reaches the other. O(V + E).

    Small graphs (up to :data:`~assured.config.CHECKER_OWN_SCC_MAX_TRANSITIONS` edges) go
    through :func:`_pearce_components`, which needs nothing but the standard library; larger
    ones through scipy's compiled implementation of the same algorithm, imported only then
    (its import costs about as much as the whole check of a small mission).

    >>> count, label = strong_components(4, np.array([0, 1, 2]), np.array([1, 0, 3]))
    >>> count, bool(label[0] == label[1]), bool(label[2] == label[3])
    (3, True, False)
    """
    if len(src) <= config.CHECKER_OWN_SCC_MAX_TRANSITIONS:
        return _pearce_components(size, src, dst)
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    graph = csr_matrix((np.ones(len(src), dtype=np.int8), (src, dst)), shape=(size, size))
    count, label = connected_components(graph, directed=True, connection="strong")
    return int(count), np.asarray(label, dtype=np.int64)


def _pearce_components(size: int, src: IntArray, dst: IntArray) -> tuple[int, IntArray]:
    """Pearce's one-stack SCC algorithm (IPL 2016, PEA_FIND_SCC2), with an explicit stack of
    (node, next edge) frames instead of recursion. ``rindex[v]`` is the DFS visit number while
    ``v`` is open and becomes its component's number once the component is closed; components
    are numbered from ``size - 1`` down, as they are closed."""
    offsets, grouped = group_by(src, dst, size)
    first = offsets.tolist()
    targets = grouped.tolist()
    rindex = [0] * size
    is_root = [False] * size
    waiting: list[int] = []  # visited nodes whose component is not closed yet
    visit = 1
    component = size - 1
    for start in range(size):
        if rindex[start]:
            continue
        rindex[start] = visit
        visit += 1
        is_root[start] = True
        frames = [(start, first[start])]
        while frames:
            node, edge = frames[-1]
            if edge < first[node + 1]:
                frames[-1] = (node, edge + 1)
                successor = targets[edge]
                if not rindex[successor]:  # tree edge: descend
                    rindex[successor] = visit
                    visit += 1
                    is_root[successor] = True
                    frames.append((successor, first[successor]))
                elif rindex[successor] < rindex[node]:
                    rindex[node] = rindex[successor]
                    is_root[node] = False
                continue
            frames.pop()  # every edge of ``node`` seen: close it
            if is_root[node]:
                visit -= 1
                while waiting and rindex[node] <= rindex[waiting[-1]]:
                    member = waiting.pop()
                    rindex[member] = component
                    visit -= 1
                rindex[node] = component
                component -= 1
            else:
                waiting.append(node)
            if frames:  # back in the parent: take the child's lowest reach
                parent = frames[-1][0]
                if rindex[node] < rindex[parent]:
                    rindex[parent] = rindex[node]
                    is_root[parent] = False
    count = size - 1 - component
    return count, np.asarray(rindex, dtype=np.int64) - (component + 1)


def _bfs(adjacency: Mapping[int, list[tuple[int, int]]], start: int, is_goal: BoolArray,
         *, nonempty: bool) -> tuple[list[int], int]:
    """Shortest action path from ``start`` to a goal state inside one SCC (O(R + T)).

    With ``nonempty`` the path has at least one step (used to close a loop at its start). A goal
    always exists: the caller only asks for states of the same strongly connected component.
    """
    if not nonempty and is_goal[start]:
        return [], start
    back: dict[int, tuple[int, int]] = {}
    queue = deque([start])
    visited = {start} if not nonempty else set()
    while queue:
        state = queue.popleft()
        for action, nxt in adjacency.get(state, ()):
            if nxt in visited:
                continue
            visited.add(nxt)
            back[nxt] = (state, action)
            if is_goal[nxt]:
                path: list[int] = []
                node = nxt
                while True:  # walk back; with ``nonempty`` the goal may be ``start`` itself
                    node, label = back[node]
                    path.append(label)
                    if node == start:
                        break
                return path[::-1], nxt
            queue.append(nxt)
    raise AssertionError("no path inside a strongly connected component")  # pragma: no cover
