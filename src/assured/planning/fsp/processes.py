"""FSP processes compiled into LTSs: sequential processes, composition, relabelling and hiding.

This is the operational semantics of FSP (Magee & Kramer, "Concurrency: State Models & Java
Programs", ch. 2-4 and appendix) as LTSA implements it:

* a sequential process is explored from its first local process: every reachable combination of
  a local process and the values of its indices is a state (``Cell[1][2]``), every alternative
  whose guard holds adds one transition per action its label names; ``STOP`` and ``END`` have no
  transitions and ``ERROR`` is the error state; its alphabet is sorted, numeric parts as numbers
  (``go.1.2`` before ``go.1.10``), so that it does not depend on the order of exploration;
* ``property P`` completes P: every action of its alphabet that a state does not offer leads to
  ``ERROR`` (P must be deterministic);
* ``||`` is :func:`assured.planning.lts.parallel`; a composite in which some component reached
  ``ERROR`` is in ``ERROR`` (each component's error state carries its own marker self-loop
  through the composition, and the states showing a marker are merged into one afterwards);
* relabelling ``/{new/old}`` and hiding ``\\{..}`` act on label prefixes as in LTSA: ``/{x/a}``
  renames ``a.b`` to ``x.b``, ``\\{a}`` hides ``a.b``; ``@{..}`` keeps the actions with a listed
  prefix and hides the others; ``a:P`` prefixes every action, ``{a,b}::P`` makes every action
  ``a.x`` and ``b.x``;
* ``minimal`` minimises by strong bisimulation (:func:`assured.planning.bisim.minimise`; LTSA
  uses observational equivalence, which also merges ``tau`` steps); ``deterministic`` is the
  subset construction over ``tau``-closures.

A sequential process made of indexed local processes whose alternatives each take one action
to an indexed local process (a grid robot's ``Rest[r][c]`` and ``Moving[r][c]``) is compiled over
whole index ranges at once by :func:`~assured.planning.fsp.bulk.compile_indexed`, into the same
LTS. Any other costs O(S x A) evaluations of guards, labels and indices for S states and A
alternatives per state (generated Python functions, see
:class:`~assured.planning.fsp.evaluate.Context`; the simple alternatives of a choice, one
action to an indexed local process, are evaluated together by one function a state), a lookup
per transition into a state already built, plus the sort of its alphabet; the LTS is built
from integer arrays; composition costs what :func:`parallel` costs.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from assured import config
from assured.errors import InputError, SourceLocation
from assured.planning.automata.automaton import VIOLATION, Monitor
from assured.planning.automata.bisimulation import minimise
from assured.planning.automata.labels import TAU
from assured.planning.automata.lts import LTS, IntArray, compose, sorted_unique
from assured.planning.automata.monitors import compile_safety
from assured.planning.fsp import nodes as n
from assured.planning.fsp.bulk import compile_indexed
from assured.planning.fsp.evaluate import Context, Scope, suggest
from assured.planning.fsp.formulas import FormulaBuilder

#: Prefix of the marker actions that carry a component's ERROR state through a composition.
MARKER = "__error__"
ERROR = "ERROR"


@dataclass(frozen=True, eq=False)
class Machine:
    """An LTS compiled from FSP, and its ``ERROR`` state (None when it has none).

    The error state has no outgoing transitions. The alphabet may hold actions that label no
    transition (FSP's alphabet extension ``+{..}``).
    """

    lts: LTS
    error: int | None = None

    @property
    def alphabet(self) -> tuple[str, ...]:
        return self.lts.actions


def _lts(
    actions: Sequence[str], num_states: int, src: IntArray, act: IntArray, dst: IntArray,
    initial: int, name: str, names: Sequence[str] | None,
) -> LTS:
    return LTS(tuple(actions), frozenset(), num_states, src, act, dst, initial, name,
               tuple(names) if names is not None else None)


def _sorted_lts(met: Sequence[str], num_states: int, src: IntArray, codes: IntArray,
                dst: IntArray, initial: int, name: str, names: Sequence[str]) -> LTS:
    """The LTS of transitions whose actions are numbered in the order ``met`` lists them, with
    the alphabet sorted (:func:`sorted_labels`) and the numbers changed to match: the order in
    which an exploration met the actions must not show in the order of actions, by which
    strategy extraction breaks ties between equally good moves."""
    actions = sorted_labels(met)
    code = {action: k for k, action in enumerate(met)}
    position = np.empty(len(actions), dtype=np.int64)
    position[[code[a] for a in actions]] = np.arange(len(actions), dtype=np.int64)
    act = position[codes] if len(codes) else np.zeros(0, np.int64)
    return _lts(actions, num_states, src, act, dst, initial, name, names)


def _deduplicated(lts: LTS) -> LTS:
    """The same LTS without repeated ``(source, action, target)`` triples, sorted by them.

    Each triple is one integer ``(source x |A| + action) x |S| + target`` when that fits in 63
    bits (a sort of integers, O(T log T)), rows of a table otherwise.
    """
    if lts.num_transitions < 2:
        return lts
    states, actions = lts.num_states, max(len(lts.actions), 1)
    if states * states * actions < 2**62:
        src64, act64, dst64 = (a.astype(np.int64) for a in (lts.src, lts.act, lts.dst))
        keys = sorted_unique((src64 * actions + act64) * states + dst64)
        src, rest = np.divmod(keys, actions * states)
        act, dst = np.divmod(rest, states)
    else:
        rows = np.unique(np.stack([lts.src, lts.act, lts.dst], axis=1), axis=0)
        src, act, dst = rows[:, 0], rows[:, 1], rows[:, 2]
    return LTS(lts.actions, lts.controllable, lts.num_states, src, act, dst,
               lts.initial, lts.name, lts.state_names)


def mark(machine: Machine, tag: str) -> LTS:
    """The machine's LTS with a self-loop on ``__error__.tag`` at its error state."""
    lts = machine.lts
    if machine.error is None:
        return lts
    marker = f"{MARKER}.{tag}"
    actions = (*lts.actions, marker)
    return _lts(
        actions, lts.num_states, np.append(lts.src, machine.error),
        np.append(lts.act, len(actions) - 1), np.append(lts.dst, machine.error),
        lts.initial, lts.name, lts.state_names,
    )


def unmark(lts: LTS) -> Machine:
    """Merge the states that show a marker loop into one ERROR state and drop the markers.

    Transitions out of error states are removed, transitions into them go to the single ERROR
    state, and the result is restricted to the reachable states. O(|S| + |->|).
    """
    is_marker = np.array([a.startswith(MARKER) for a in lts.actions], dtype=bool)
    kept_actions = [a for a, m in zip(lts.actions, is_marker.tolist(), strict=True) if not m]
    remap = np.cumsum(~is_marker) - 1
    error = np.zeros(lts.num_states, dtype=bool)
    if len(lts.act):
        error[lts.src[is_marker[lts.act]]] = True
    names = list(lts.state_names) if lts.state_names else None
    if not error.any():
        keep = ~is_marker[lts.act] if len(lts.act) else np.zeros(0, dtype=bool)
        return Machine(_lts(kept_actions, lts.num_states, lts.src[keep], remap[lts.act[keep]],
                            lts.dst[keep], lts.initial, lts.name, names))
    sink = lts.num_states
    keep = ~error[lts.src] & ~is_marker[lts.act]
    dst = np.where(error[lts.dst[keep]], sink, lts.dst[keep])
    if names is not None:
        names.append(ERROR)
    merged = _lts(
        kept_actions, lts.num_states + 1, lts.src[keep], remap[lts.act[keep]], dst,
        sink if error[lts.initial] else lts.initial, lts.name, names,
    )
    order = merged.reachable_states()
    result = merged.restrict(order)
    position = np.flatnonzero(order == sink)
    return Machine(_deduplicated(result), int(position[0]) if len(position) else None)


def composition_order(machines: Sequence[Machine]) -> list[Machine]:
    """The machines in the order :func:`compose_machines` composes them.

    ``||`` is commutative and associative, but :func:`parallel` pays for the full product of
    its operands before keeping the reachable part, so the order matters: start with the
    largest machine, then always take the one that shares the largest fraction of its alphabet
    with what is composed so far (synchronisation prunes the product), ties by size and then
    by position. O(k^2 |A|) for k machines.
    """
    rest = list(range(len(machines)))
    first = max(rest, key=lambda k: (machines[k].lts.num_states, -k))
    rest.remove(first)
    order = [first]
    alphabet = set(machines[first].alphabet)

    def affinity(k: int) -> tuple[float, int, int]:
        own = set(machines[k].alphabet)
        return len(own & alphabet) / max(len(own), 1), -machines[k].lts.num_states, -k

    while rest:
        best = max(rest, key=affinity)
        rest.remove(best)
        order.append(best)
        alphabet |= set(machines[best].alphabet)
    return [machines[k] for k in order]


def compose_machines(machines: Sequence[Machine], name: str, *,
                     max_states: int = config.MAX_GAME_STATES,
                     progress: Callable[[str, int], None] | None = None) -> Machine:
    """``M1 || M2 || ...`` with FSP's ERROR propagation (:func:`lts.compose` underneath),
    in the order of :func:`composition_order`; more than ``max_states`` reachable states is a
    :class:`~assured.errors.GameTooLargeError`."""
    if len(machines) == 1:
        only = machines[0]
        return Machine(only.lts.with_name(name), only.error)
    marked = [mark(m, str(k)) for k, m in enumerate(composition_order(machines))]
    return unmark(compose(marked, name=name, max_states=max_states, progress=progress))


def rename(machine: Machine, mapping: Callable[[str], Sequence[str]]) -> Machine:
    """Replace every action ``a`` by the actions ``mapping(a)`` (one transition for each)."""
    lts = machine.lts
    alphabet: dict[str, int] = {}
    images: list[list[int]] = []
    for action in lts.actions:
        targets = [action] if action == TAU else list(dict.fromkeys(mapping(action)))
        images.append([alphabet.setdefault(t, len(alphabet)) for t in targets])
    counts = np.array([len(i) for i in images], dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    flat = np.array([t for i in images for t in i], dtype=np.int64)
    per = counts[lts.act] if len(lts.act) else np.zeros(0, dtype=np.int64)
    total = int(per.sum())
    offset = np.arange(total, dtype=np.int64) - np.repeat(np.cumsum(per) - per, per)
    new_act = flat[np.repeat(starts[lts.act], per) + offset] if total else np.zeros(0, np.int64)
    renamed = _lts(list(alphabet), lts.num_states, np.repeat(lts.src, per), new_act,
                   np.repeat(lts.dst, per), lts.initial, lts.name, lts.state_names)
    return Machine(_deduplicated(renamed), machine.error)


def prefix_of(action: str, prefixes: Collection[str]) -> str | None:
    """The longest of ``prefixes`` that is ``action`` or a dotted prefix of it (O(parts))."""
    candidate = action
    while True:
        if candidate in prefixes:
            return candidate
        cut = candidate.rfind(".")
        if cut < 0:
            return None
        candidate = candidate[:cut]


def hide(machine: Machine, hidden: Iterable[str]) -> Machine:
    """``\\{..}``: actions with a hidden prefix become ``tau``."""
    prefixes = set(hidden)
    chosen = [a for a in machine.alphabet if a != TAU and prefix_of(a, prefixes) is not None]
    return Machine(machine.lts.hide(chosen), machine.error)


def interface(machine: Machine, kept: Iterable[str]) -> Machine:
    """``@{..}``: actions without a listed prefix become ``tau``."""
    prefixes = set(kept)
    chosen = [a for a in machine.alphabet if a != TAU and prefix_of(a, prefixes) is None]
    return Machine(machine.lts.hide(chosen), machine.error)


def extend(machine: Machine, actions: Iterable[str]) -> Machine:
    """``+{..}``: add actions to the alphabet (they then block in a composition)."""
    lts = machine.lts
    extra = [a for a in dict.fromkeys(actions) if a not in lts.action_index]
    if not extra:
        return machine
    return Machine(_lts((*lts.actions, *extra), lts.num_states, lts.src, lts.act, lts.dst,
                        lts.initial, lts.name, lts.state_names), machine.error)


def minimal(machine: Machine) -> Machine:
    """Strong-bisimulation quotient (the error state stays apart from deadlocks)."""
    marked = mark(machine, "min")
    return unmark(minimise(marked.reachable()).with_name(machine.lts.name))


def determinise(machine: Machine) -> Machine:
    """Subset construction over ``tau``-closures; a subset holding ERROR is ERROR.

    O(2^|S|) in the worst case, O(|S| |A|) subsets for the usual nearly deterministic input.
    """
    lts = machine.lts
    tau = lts.action_index.get(TAU)
    successors: list[dict[int, set[int]]] = [{} for _ in range(lts.num_states)]
    for s, a, t in zip(lts.src.tolist(), lts.act.tolist(), lts.dst.tolist(), strict=True):
        successors[s].setdefault(a, set()).add(t)

    def closure(states: Iterable[int]) -> frozenset[int]:
        seen = set(states)
        stack = list(seen)
        while stack:
            state = stack.pop()
            for nxt in successors[state].get(tau, ()) if tau is not None else ():
                if nxt not in seen:
                    seen.add(nxt)
                    stack.append(nxt)
        return frozenset(seen)

    error = machine.error
    start = closure([lts.initial])
    index: dict[frozenset[int], int] = {start: 0}
    queue = deque([start])
    triples: list[tuple[int, int, int]] = []
    error_id: int | None = None
    while queue:
        subset = queue.popleft()
        source = index[subset]
        if error is not None and error in subset:
            error_id = source
            continue
        moves: dict[int, set[int]] = {}
        for state in subset:
            for a, targets in successors[state].items():
                if a != tau:
                    moves.setdefault(a, set()).update(targets)
        for a in sorted(moves):
            target = closure(moves[a])
            if error is not None and error in target:
                target = frozenset({error})
            if target not in index:
                index[target] = len(index)
                queue.append(target)
            triples.append((source, a, index[target]))
    alphabet = [a for a in lts.actions if a != TAU]
    position = {lts.action_index[a]: k for k, a in enumerate(alphabet)}
    result = _lts(
        alphabet, len(index), np.array([s for s, _, _ in triples], dtype=np.int64),
        np.array([position[a] for _, a, _ in triples], dtype=np.int64),
        np.array([t for _, _, t in triples], dtype=np.int64), 0, lts.name, None,
    )
    return Machine(result, error_id)


def complete_property(machine: Machine, name: str, where: SourceLocation,
                      context: Context) -> Machine:
    """``property P``: every alphabet action a state lacks leads to ERROR (P deterministic)."""
    lts = machine.lts
    if TAU in lts.action_index:
        raise context.error(f"property {name} hides actions; a property cannot have tau steps",
                            where)
    if not lts.is_deterministic():
        seen: set[tuple[int, int]] = set()
        for s, a, _ in zip(lts.src.tolist(), lts.act.tolist(), lts.dst.tolist(), strict=True):
            if (s, a) in seen:
                raise context.error(
                    f"property {name} is not deterministic: state {lts.state_label(s)} has two "
                    f"transitions on {lts.actions[a]}; a property must be deterministic", where,
                )
            seen.add((s, a))
    error = machine.error if machine.error is not None else lts.num_states
    enabled = {(s, a) for s, a in zip(lts.src.tolist(), lts.act.tolist(), strict=True)}
    extra = [
        (s, a) for s in range(lts.num_states) if s != error
        for a in range(len(lts.actions)) if (s, a) not in enabled
    ]
    if not extra and machine.error is None:
        return machine
    names = list(lts.state_names) if lts.state_names else None
    num_states = lts.num_states
    if machine.error is None:
        num_states += 1
        if names is not None:
            names.append(ERROR)
    src = np.concatenate([lts.src, np.array([s for s, _ in extra], dtype=np.int64)])
    act = np.concatenate([lts.act, np.array([a for _, a in extra], dtype=np.int64)])
    dst = np.concatenate([lts.dst, np.full(len(extra), error, dtype=np.int64)])
    return Machine(_lts(lts.actions, num_states, src, act, dst, lts.initial, lts.name, names),
                   error)


def monitor_machine(monitor: Monitor, name: str, *, blocking: bool) -> Machine:
    """A safety monitor as an FSP process over the monitor's alphabet.

    With ``blocking`` false (``ltl_property``) a violating action leads to ERROR; with
    ``blocking`` true (``constraint``) it is simply not offered, so the composition cannot take it.
    """
    alphabet = sorted(monitor.alphabet)
    triples: list[tuple[int, int, int]] = []
    error = monitor.num_states
    used_error = False
    for state in range(monitor.num_states):
        for k, action in enumerate(alphabet):
            target = int(monitor.table[state, monitor.class_of(action)])
            if target == VIOLATION:
                if blocking:
                    continue
                target = error
                used_error = True
            triples.append((state, k, target))
    names = [f"{name}.{q}" for q in range(monitor.num_states)] + [ERROR]
    lts = _lts(
        alphabet, monitor.num_states + 1, np.array([t[0] for t in triples], dtype=np.int64),
        np.array([t[1] for t in triples], dtype=np.int64),
        np.array([t[2] for t in triples], dtype=np.int64), monitor.initial, name, names,
    )
    order = lts.reachable_states()
    restricted = lts.restrict(order)
    if not used_error:
        return Machine(restricted)
    position = np.flatnonzero(order == error)
    return Machine(restricted, int(position[0]) if len(position) else None)


def property_monitor(machine: Machine, name: str) -> Monitor:
    """A completed ``property`` process as a :class:`Monitor`: ERROR is :data:`VIOLATION`.

    Actions outside the property's alphabet are class 0 and leave the state unchanged.
    """
    lts = machine.lts
    error = machine.error
    states = [s for s in range(lts.num_states) if s != error]
    number = {s: k for k, s in enumerate(states)}
    classes = {a: k + 1 for k, a in enumerate(lts.actions)}
    table = np.empty((len(states), len(lts.actions) + 1), dtype=np.int64)
    table[:, 0] = np.arange(len(states))
    table[:, 1:] = VIOLATION
    for s, a, t in zip(lts.src.tolist(), lts.act.tolist(), lts.dst.tolist(), strict=True):
        if s in number:
            table[number[s], a + 1] = VIOLATION if t == error else number[t]
    return Monitor(name, classes, table, number[lts.initial])


def environment_lts(machine: Machine) -> LTS:
    """The machine as a plain LTS: ERROR is a state without transitions (losing in the game)."""
    lts = machine.lts
    if machine.error is None or lts.state_names is not None:
        return lts
    names = [f"Q{s}" for s in range(lts.num_states)]
    names[machine.error] = ERROR
    return _lts(lts.actions, lts.num_states, lts.src, lts.act, lts.dst, lts.initial, lts.name,
                names)


# ---- compilers ----------------------------------------------------------------------------------

StateKey = tuple[object, ...]
_STOP: StateKey = ("STOP",)
_END: StateKey = ("END",)
_ERROR: StateKey = ("ERROR",)


@dataclass(frozen=True)
class _Chain:
    """The state between two actions of a prefix chain ``a -> b -> P``."""

    alternative: n.Alternative
    position: int


@dataclass(frozen=True, eq=False)
class _ChoicePlan:
    """The alternatives of a choice (each with the local process it continues with when it is
    direct) and the generated function of its direct ones (see ``SequentialCompiler._plan``)."""

    entries: tuple[tuple[n.Alternative, str | None], ...]
    fast: Callable[..., Any] | None


_Body = n.Choice | _Chain | None
_Resolved = tuple[StateKey, _Body, Scope, str]


def _scope_key(scope: Scope) -> tuple[tuple[str, int], ...]:
    return tuple(sorted(scope.items()))


class SequentialCompiler:
    """Compiles one sequential process definition called with given parameter values."""

    def __init__(self, context: Context, definition: n.ProcessDef, scope: Scope,
                 max_states: int, *, at_once: bool = True) -> None:
        self.ctx = context
        #: try :func:`~assured.planning.fsp.bulk.compile_indexed` first (False: state by state)
        self.at_once = at_once
        self.definition = definition
        self.base = dict(scope)
        self.max_states = max_states
        #: the first definition of each local process, and all of them (Q[0] = .., Q[1] = ..)
        self.locals: dict[str, n.LocalDef] = {}
        self.variants: dict[str, list[n.LocalDef]] = {}
        for local in definition.locals:
            first = self.locals.get(local.name)
            # COUNT = COUNT[0], COUNT[i:R] = ...: an indexed local may take the process's name
            if (local.name == definition.name and not local.binds) or (first is not None and (
                    len(first.binds) != len(local.binds) or not local.binds)):
                raise context.error(
                    f"local process {local.name} is defined twice in {definition.name}"
                    + ("" if first is None or not local.binds else
                       f" with {len(first.binds)} and {len(local.binds)} indices; give every "
                       "definition the same number of indices"),
                    local.where,
                )
            self.locals.setdefault(local.name, local)
            self.variants.setdefault(local.name, []).append(local)
        self.anonymous = 0
        #: the states built so far, by key (see compile), and the index functions of references
        self.states: dict[StateKey, int] = {}
        self._indices: dict[int, Callable[[Scope], tuple[int, ...]]] = {}
        #: the values of a bind's range, by the bind and the values of the indices before it
        self._allowed: dict[tuple[int, tuple[int, ...]], range] = {}

    def resolve(self, term: n.LocalProcess, scope: Scope,
                seen: tuple[StateKey, ...] = ()) -> _Resolved:
        """The state a process term stands for, following references to local processes."""
        if isinstance(term, n.Stop):
            return _STOP, None, {}, "STOP"
        if isinstance(term, n.End):
            return _END, None, {}, "END"
        if isinstance(term, n.ErrorState):
            return _ERROR, None, {}, ERROR
        if isinstance(term, n.Choice):
            self.anonymous += 1
            key: StateKey = ("node", id(term), _scope_key(scope))
            return key, term, scope, f"{self.definition.name}.{self.anonymous}"
        if isinstance(term, n.Conditional):
            if self.ctx.value(term.condition, scope):
                return self.resolve(term.then, scope, seen)
            if term.otherwise is None:
                return _STOP, None, {}, "STOP"
            return self.resolve(term.otherwise, scope, seen)
        return self._reference(term, scope, seen)

    def _reference(self, term: n.Reference, scope: Scope,
                   seen: tuple[StateKey, ...]) -> _Resolved:
        ctx = self.ctx
        definition = self.definition
        if term.name == definition.name and not (term.indices and term.name in self.locals):
            if term.indices:
                raise ctx.error(
                    f"{term.name} is the process itself and takes no indices; index a local "
                    "process instead", term.where,
                )
            key: StateKey = ("def", term.name, ())
            body: n.LocalProcess = definition.body
            inner: Scope = self.base
            label = term.name
        elif term.name in self.locals:
            local = self.locals[term.name]
            if len(term.indices) != len(local.binds):
                raise ctx.error(
                    f"{term.name} takes {len(local.binds)} index(es), {len(term.indices)} "
                    "given", term.where,
                )
            indices = self._indices.get(id(term))
            if indices is None:
                indices = self._indices[id(term)] = ctx.indices(term.indices)
            return self.local_state(term, indices(scope), seen)
        else:
            if term.name in ctx.processes:
                ctx.warn(
                    f"{definition.name} refers to the process {term.name}: a sequential process "
                    "continues with its own local processes only, so, as in MTSA, this is "
                    "ERROR; compose the two with || instead", term.where,
                )
                return _ERROR, None, {}, ERROR
            local_names = ", ".join(self.locals) or "none"
            ctx.warn(
                f"{term.name} is not a local process of {definition.name}"
                f"{suggest(term.name, [*self.locals, definition.name])} (its local processes: "
                f"{local_names}); as in MTSA it is taken to be ERROR", term.where,
            )
            return _ERROR, None, {}, ERROR
        if key in seen:
            raise ctx.error(
                f"{label} is defined as itself without any action in between", term.where
            )
        if isinstance(body, n.Choice):
            return key, body, inner, label
        return self.resolve(body, inner, (*seen, key))

    def local_state(self, term: n.Reference, values: tuple[int, ...],
                    seen: tuple[StateKey, ...] = ()) -> _Resolved:
        """The state of the local process ``term`` names with the index values ``values``:
        found when built before, else checked against the ranges of its binds (memoised per
        bind and the values before it) and resolved; O(number of indices)."""
        ctx = self.ctx
        key: StateKey = ("def", term.name, values)
        if key in self.states:  # a state already built: its indices were checked then
            return key, None, {}, ""
        outside = ""
        for local in self.variants[term.name]:
            extended: dict[str, int] = dict(self.base)
            for depth, bind in enumerate(local.binds):
                value = values[depth]
                # a bind's range depends on the parameters and the indices before it only
                known = (id(bind), values[:depth])
                allowed = self._allowed.get(known)
                if allowed is None:
                    allowed = self._allowed[known] = ctx.range_values(bind.range, extended)
                if value not in allowed:
                    shown = "" if bind.var.startswith("#") else f" of {bind.var}"
                    outside = (f"the index {value} is outside the range{shown} "
                               f"({allowed.start}..{allowed.stop - 1}) declared at line "
                               f"{bind.where.line}")
                    break
                extended[bind.var] = value
            else:
                break
        else:
            shown = term.name + "".join(f"[{v}]" for v in values)
            if len(self.variants[term.name]) > 1:
                outside = f"it matches no definition of {term.name}"
            ctx.warn(f"{shown}: {outside}; as in MTSA this state is ERROR (a guard should "
                     "exclude it)", term.where)
            return _ERROR, None, {}, ERROR
        label = term.name + "".join([f"[{v}]" for v in values])
        if key in seen:
            raise ctx.error(
                f"{label} is defined as itself without any action in between", term.where
            )
        if isinstance(local.body, n.Choice):
            return key, local.body, extended, label
        return self.resolve(local.body, extended, (*seen, key))

    def _plan(self, choice: n.Choice) -> _ChoicePlan:
        """How the alternatives of ``choice`` are taken in every state that offers them.

        An alternative of one action named by a single label (``go[r][c+1]``) that continues
        with an indexed local process (``-> Moving[r][c+1]``) is *direct*: its guard, its
        action and the indices of its target are one slot of a Python function generated for
        the whole choice, which gives, for a scope, ``None`` (guard false) or ``(action,
        indices)`` for each direct alternative; one call per state then replaces the separate
        evaluation of guards, labels and indices. Other alternatives (prefix chains, labels
        over ranges, other targets) are taken one by one. O(size of the choice) once.
        """
        ctx = self.ctx
        entries: list[tuple[n.Alternative, str | None]] = []
        slots: list[str] = []
        for alt in choice.alternatives:
            then = alt.then
            slot: str | None = None
            local: str | None = None
            if (len(alt.actions) == 1 and isinstance(then, n.Reference)
                    and then.name in self.locals
                    and len(then.indices) == len(self.locals[then.name].binds)):
                label = ctx.label_text(alt.actions[0])
                indices = [ctx.expression_text(e) for e in then.indices]
                condition = "1" if alt.guard is None else ctx.condition_text(alt.guard)
                if label is not None and condition is not None and None not in indices:
                    values = "".join(f"{t}, " for t in indices if t is not None)
                    slot = f"(({label}), ({values})) if {condition} else None"
                    local = then.name
            if slot is not None:
                slots.append(slot)
            entries.append((alt, local))
        source = "lambda s: (" + "".join(f"{t}, " for t in slots) + ")"
        fast = ctx.generate(source) if slots else None
        return _ChoicePlan(tuple(entries), fast)

    def compile(self) -> Machine:
        """Breadth-first exploration of the reachable states, O(S x A) as the module says.

        Transitions are collected as three integer lists (action numbers in order of first
        appearance, renumbered once the alphabet is sorted), so the LTS is built from arrays.
        """
        ctx = self.ctx
        definition = self.definition
        if self.at_once:
            single = {name: local for name, local in self.locals.items()
                      if len(self.variants[name]) == 1}
            indexed = compile_indexed(ctx, definition, self.base, single, self.max_states)
            if indexed is not None:
                build = _lts if indexed.in_order else _sorted_lts
                return Machine(_deduplicated(build(
                    indexed.actions, indexed.num_states, indexed.src, indexed.act, indexed.dst,
                    0, definition.name, indexed.names,
                )))
        ids = self.states
        names: list[str] = []
        queue: deque[tuple[int, _Body, Scope]] = deque()
        sources: list[int] = []
        codes: list[int] = []
        targets_of: list[int] = []
        alphabet: dict[str, int] = {}

        def state(resolved: _Resolved) -> int:
            key, body, scope, label = resolved
            found = ids.get(key)
            if found is not None:
                return found
            number = len(names)
            ids[key] = number
            names.append(label)
            if len(names) > self.max_states:
                raise ctx.error(
                    f"process {definition.name} has more than {self.max_states} states; make "
                    "its ranges smaller", definition.where,
                )
            queue.append((number, body, scope))
            return number

        def add(source: int, action: str, target: int) -> None:
            code = alphabet.get(action)
            if code is None:
                code = alphabet[action] = len(alphabet)
            sources.append(source)
            codes.append(code)
            targets_of.append(target)

        # for an alternative that ends in a local process, the function giving its indices: a
        # target state built before is then found without resolving the reference again
        targets: dict[int, tuple[str, Callable[[Scope], tuple[int, ...]]] | None] = {}

        def target_of(alt: n.Alternative, scope: Scope) -> int:
            if id(alt) not in targets:
                then = alt.then
                targets[id(alt)] = (
                    (then.name, ctx.indices(then.indices))
                    if isinstance(then, n.Reference) and then.name in self.locals else None
                )
            plan = targets[id(alt)]
            if plan is not None:
                found = ids.get(("def", plan[0], plan[1](scope)))
                if found is not None:
                    return found
            return state(self.resolve(alt.then, scope))

        def alternative(source: int, alt: n.Alternative, position: int, scope: Scope) -> None:
            for action, extended in ctx.labels(alt.actions[position], scope):
                if position + 1 < len(alt.actions):
                    self.anonymous += 1
                    key: StateKey = ("chain", id(alt), position + 1, _scope_key(extended))
                    target = state((key, _Chain(alt, position + 1), extended,
                                    f"{definition.name}.{self.anonymous}"))
                else:
                    target = target_of(alt, extended)
                add(source, action, target)

        # the process starts as a reference to itself, so that "P = (a -> P)" has one state
        initial = state(self.resolve(n.Reference(definition.name, (), where=definition.where),
                                     self.base))
        plans: dict[int, _ChoicePlan] = {}
        while queue:
            source, body, scope = queue.popleft()
            if isinstance(body, n.Choice) and body.foreach:  # once for every value
                for inner in ctx.bindings(body.foreach, scope):
                    for alt in body.alternatives:
                        if alt.guard is None or ctx.value(alt.guard, inner):
                            alternative(source, alt, 0, inner)
            elif isinstance(body, n.Choice):
                plan = plans.get(id(body))
                if plan is None:
                    plan = plans[id(body)] = self._plan(body)
                results: tuple[tuple[str, tuple[int, ...]] | None, ...] | None = None
                if plan.fast is not None:
                    try:
                        results = plan.fast(scope)
                    except Exception:  # evaluated again one by one below, which reports it
                        results = None
                slot = 0
                for alt, local in plan.entries:
                    if local is not None and results is not None:
                        hit = results[slot]
                        slot += 1
                        if hit is None:
                            continue
                        found = ids.get(("def", local, hit[1]))
                        if found is None:
                            assert isinstance(alt.then, n.Reference)
                            found = state(self.local_state(alt.then, hit[1]))
                        code = alphabet.get(hit[0])
                        if code is None:
                            code = alphabet[hit[0]] = len(alphabet)
                        sources.append(source)
                        codes.append(code)
                        targets_of.append(found)
                    elif alt.guard is None or ctx.value(alt.guard, scope):
                        alternative(source, alt, 0, scope)
            elif isinstance(body, _Chain):
                alternative(source, body.alternative, body.position, scope)
        lts = _sorted_lts(list(alphabet), len(names), np.array(sources, dtype=np.int64),
                          np.array(codes, dtype=np.int64), np.array(targets_of, dtype=np.int64),
                          initial, definition.name, names)
        error = ids.get(_ERROR)
        return Machine(_deduplicated(lts), error)


class ProcessCompiler:
    """Compiles any process of a program by name and arguments (memoised)."""

    def __init__(self, context: Context, formulas: FormulaBuilder, *, max_states: int,
                 controller: Callable[[str], LTS] | None = None,
                 progress: Callable[[str, int], None] | None = None) -> None:
        self.ctx = context
        self.formulas = formulas
        self.max_states = max_states
        self.progress = progress
        self.controller = controller
        self._cache: dict[tuple[str, tuple[int, ...]], Machine] = {}
        self._busy: set[tuple[str, tuple[int, ...]]] = set()

    def instance(self, name: str, args: tuple[int, ...], where: SourceLocation) -> Machine:
        """The machine of process ``name`` called with ``args``."""
        ctx = self.ctx
        key = (name, args)
        if key in self._cache:
            return self._cache[key]
        definition = ctx.processes.get(name)
        if definition is None:
            if name in ctx.assertions:
                raise ctx.error(
                    f"{name} is an assertion (assert), not a process; use ltl_property or "
                    "constraint to make a process of a formula", where,
                )
            raise ctx.error(f"unknown process {name}{suggest(name, ctx.processes)}", where)
        if key in self._busy:
            raise ctx.error(f"process {name} is composed of itself", where)
        self._busy.add(key)
        try:
            machine = self._compile(definition, args, where)
        finally:
            self._busy.discard(key)
        self._cache[key] = machine
        return machine

    def composite(self, name: str, where: SourceLocation) -> Machine:
        """The composite ``||name`` that shares its name with a sequential process (which a
        reference to ``name`` means), memoised."""
        key = ("||" + name, ())
        if key not in self._cache:
            self._cache[key] = self._compile(self.ctx.composites[name], (), where)
        return self._cache[key]

    def _compile(self, definition: n.ProcessDef | n.CompositeDef | n.AssertionDef
                 | n.ControllerDef, args: tuple[int, ...], where: SourceLocation) -> Machine:
        ctx = self.ctx
        if isinstance(definition, n.ControllerDef):
            if args:
                raise ctx.error(f"controller {definition.name} takes no parameters", where)
            if self.controller is None:  # pragma: no cover - the model always sets the hook
                raise ctx.error("controllers cannot be composed here", where)
            return Machine(self.controller(definition.name))
        if isinstance(definition, n.AssertionDef):
            formula = self.formulas.assertion(definition.name, args, where)
            fluents = self.formulas.fluents
            extension = (self.ctx.actions(definition.extension, {})
                         if definition.extension is not None else None)
            try:
                monitor = compile_safety(formula, fluents, definition.name, alphabet=extension)
            except InputError as exc:
                raise ctx.error(
                    f"{definition.kind} {definition.name}: {exc}", definition.where
                ) from None
            return monitor_machine(monitor, definition.name,
                                   blocking=definition.kind == "constraint")
        scope = ctx.arguments("process", definition.name, definition.params, args, where)
        if isinstance(definition, n.ProcessDef):
            machine = SequentialCompiler(ctx, definition, scope, self.max_states).compile()
            if definition.extension is not None:
                machine = extend(machine, ctx.actions(definition.extension, scope))
            if "property" in definition.modifiers:
                machine = complete_property(machine, definition.name, definition.where, ctx)
        else:
            machine = compose_machines(self.items(definition.body, scope), definition.name,
                                       max_states=self.max_states, progress=self.progress)
        machine = self.transform(machine, definition.relabel, definition.hiding, scope)
        if "deterministic" in definition.modifiers:
            machine = determinise(machine)
        if "minimal" in definition.modifiers:
            machine = minimal(machine)
        return machine

    def transform(self, machine: Machine, relabel: n.Relabel | None, hiding: n.Hiding | None,
                  scope: Scope) -> Machine:
        """Apply ``/{..}`` then ``\\{..}`` or ``@{..}``."""
        if relabel is not None:
            mapping = self.relabelling(relabel.entries, scope)
            machine = rename(machine, lambda a: _renamed(a, mapping))
        if hiding is not None:
            actions = self.ctx.actions(hiding.actions, scope)
            machine = interface(machine, actions) if hiding.interface else hide(machine, actions)
        return machine

    def relabelling(self, entries: Sequence[n.RelabelEntry], scope: Scope
                    ) -> dict[str, list[str]]:
        """old label prefix -> new label prefixes, from ``/{new/old, forall[i:R] {...}}``."""
        ctx = self.ctx
        mapping: dict[str, list[str]] = {}
        for entry in entries:
            if isinstance(entry, n.RelabelForall):
                for inner in ctx.bindings(entry.binds, scope):
                    for old, news in self.relabelling(entry.entries, inner).items():
                        mapping.setdefault(old, []).extend(news)
                continue
            if isinstance(entry.new, n.SetLabel):
                pairs = ctx.labels(entry.new.label, scope)
            else:
                pairs = [(a, scope) for a in ctx.actions(entry.new, scope)]
            for new, extended in pairs:
                for old in ctx.actions(entry.old, extended):
                    mapping.setdefault(old, []).append(new)
        return mapping

    def items(self, body: n.ParList | n.ParReference, scope: Scope) -> list[Machine]:
        """The machines a composition body stands for, in order."""
        if isinstance(body, n.ParReference):
            args = tuple(self.ctx.value(a, scope) for a in body.args)
            return [self.instance(body.name, args, body.where)]
        machines: list[Machine] = []
        for item in body.items:
            machines.extend(self._item(item, scope))
        if not machines:
            raise self.ctx.error(
                "this composition has no components (a forall over an empty range?); compose "
                "at least one process", body.where,
            )
        return machines

    def components(self, body: n.ParList | n.ParReference, scope: Scope) -> list[Machine]:
        """The machines a composition body stands for with its composites opened: a reference
        to a composite that renames, hides or minimises nothing is replaced by its own
        components, recursively (the parallel composition is associative, and ERROR in any
        component is ERROR of the whole), so that they can be composed on demand. Anything
        else is compiled as by :meth:`items`."""
        if isinstance(body, n.ParReference):
            opened = self._opened(body, scope)
            return opened if opened is not None else self.items(body, scope)
        machines: list[Machine] = []
        for item in body.items:
            machines.extend(self._components_of(item, scope))
        if not machines:
            return self.items(body, scope)  # its error message
        return machines

    def _components_of(self, item: n.ParItem, scope: Scope) -> list[Machine]:
        if isinstance(item, n.ParForall):
            machines: list[Machine] = []
            for inner in self.ctx.bindings(item.binds, scope):
                machines.extend(self._components_of(item.item, inner))
            return machines
        if item.prefix is None and item.relabel is None and item.hiding is None:
            if isinstance(item.atom, n.ParList):
                return self.components(item.atom, scope)
            opened = self._opened(item.atom, scope)
            if opened is not None:
                return opened
        return self._item(item, scope)

    def _opened(self, reference: n.ParReference, scope: Scope) -> list[Machine] | None:
        definition = self.ctx.processes.get(reference.name)
        if (not isinstance(definition, n.CompositeDef) or definition.modifiers
                or definition.relabel is not None or definition.hiding is not None):
            return None
        args = tuple(self.ctx.value(a, scope) for a in reference.args)
        key = ("||" + reference.name, args)
        if key in self._busy:
            raise self.ctx.error(f"process {reference.name} is composed of itself",
                                 reference.where)
        inner = self.ctx.arguments("process", definition.name, definition.params, args,
                                   reference.where)
        self._busy.add(key)
        try:
            return self.components(definition.body, inner)
        finally:
            self._busy.discard(key)

    def _item(self, item: n.ParItem, scope: Scope) -> list[Machine]:
        ctx = self.ctx
        if isinstance(item, n.ParForall):
            machines: list[Machine] = []
            for inner in ctx.bindings(item.binds, scope):
                machines.extend(self._item(item.item, inner))
            return machines
        parts = self.items(item.atom, scope)
        if isinstance(item.atom, n.ParReference):
            base = parts[0]
        else:
            base = compose_machines(parts, "(" + "||".join(m.lts.name for m in parts) + ")",
                                    max_states=self.max_states, progress=self.progress)
        base = self.transform(base, item.relabel, item.hiding, scope)
        if isinstance(item.prefix, n.LabelPrefix):
            result = []
            for prefix, _ in ctx.labels(item.prefix.label, scope):
                renamed = rename(base, _prefixer([prefix]))
                result.append(Machine(renamed.lts.with_name(f"{prefix}:{base.lts.name}"),
                                      renamed.error))
            return result
        if isinstance(item.prefix, n.SharePrefix):
            prefixes = ctx.actions(item.prefix.labels, scope)
            return [rename(base, _prefixer(prefixes))]
        return [base]


def label_order(action: str) -> tuple[tuple[int, int, str], ...]:
    """Sort key of labels, numeric parts as numbers: ``go.1.2`` before ``go.1.10``."""
    return tuple((0, int(p), "") if p.isdigit() else (1, 0, p) for p in action.split("."))


def sorted_labels(actions: Iterable[str]) -> list[str]:
    """``sorted(actions, key=label_order)``, the key of each distinct part computed once
    (labels share few distinct parts: ``go``, ``0``, ``1``, ...) and the keys of the parts
    laid end to end in one flat tuple, which orders as the tuple of tuples does and compares
    faster; O(n log n + total parts)."""
    keys: dict[str, tuple[int, int, str]] = {}

    def order(action: str) -> tuple[int | str, ...]:
        out: list[int | str] = []
        for part in action.split("."):
            key = keys.get(part)
            if key is None:
                key = keys[part] = (0, int(part), "") if part.isdigit() else (1, 0, part)
            out.extend(key)
        return tuple(out)

    return sorted(actions, key=order)


def _renamed(action: str, mapping: Mapping[str, list[str]]) -> list[str]:
    old = prefix_of(action, mapping)
    if old is None:
        return [action]
    rest = action[len(old):]
    return [new + rest for new in mapping[old]]


def _prefixer(prefixes: Sequence[str]) -> Callable[[str], list[str]]:
    return lambda action: [f"{p}.{action}" for p in prefixes]
