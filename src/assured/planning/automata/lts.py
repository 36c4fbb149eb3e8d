"""Labelled transition systems with a controllable/uncontrollable alphabet.

An :class:`LTS` keeps its transitions in three parallel integer arrays (source, action, target),
so that environments of tens of thousands of states compose, restrict and export in vectorised
time. Parallel composition interleaves non-shared actions and synchronises shared ones (the
usual CSP/FSP operator of Magee & Kramer, "Concurrency: State Models & Java Programs").
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import numpy.typing as npt

from assured import config
from assured.errors import GameTooLargeError, InputError
from assured.planning.automata.labels import TAU

IntArray = npt.NDArray[np.int64]


def sorted_unique(values: IntArray) -> IntArray:
    """Sorted distinct values (numpy 2's hash-based ``np.unique`` is slow on large int64)."""
    if len(values) == 0:
        return values
    ordered = np.sort(values)
    keep = np.empty(len(ordered), dtype=bool)
    keep[0] = True
    np.not_equal(ordered[1:], ordered[:-1], out=keep[1:])
    return ordered[keep]


def group_rows(
    columns: Sequence[npt.NDArray[np.integer]], bounds: Sequence[int], num_rows: int
) -> tuple[IntArray, IntArray]:
    """Equal rows of ``columns`` (``0 <= columns[i] < bounds[i]``) grouped: ``(group, first)``,
    ``group[k]`` the group of row ``k``, numbered in the lexicographic order of the rows (first
    column most significant, as ``np.unique(..., axis=0)`` numbers them), and ``first[g]`` the
    first row of group ``g``.

    The columns are packed into one integer key (renumbered densely whenever the next column
    could overflow it), and keys are numbered by a counting pass over the key range when it is
    small, else by one sort of integers: O(rows x columns), never a sort of rows.
    """
    key = np.zeros(num_rows, dtype=np.int64)
    bound = 1
    for column, size in zip(columns, bounds, strict=True):
        size = max(size, 1)
        if bound * size > _PACKED_KEY_LIMIT:
            key = _dense_numbers(key, bound)
            bound = int(key.max()) + 1 if num_rows else 1
        key = key * size + column
        bound *= size
    group = _dense_numbers(key, bound)
    count = int(group.max()) + 1 if num_rows else 0
    first = np.full(count, num_rows, dtype=np.int64)
    np.minimum.at(first, group, np.arange(num_rows, dtype=np.int64))
    return group, first


#: Largest packed key :func:`group_rows` lets grow (far below 2**63, so one more column fits).
_PACKED_KEY_LIMIT = 1 << 40


def _dense_numbers(key: IntArray, bound: int) -> IntArray:
    """``key`` (``0 <= key < bound``) renumbered 0, 1, ... in increasing order of the values."""
    if bound <= max(4 * len(key), 1 << 16):  # a counting pass over the key range
        present = np.zeros(bound, dtype=bool)
        present[key] = True
        numbers = np.cumsum(present, dtype=np.int64) - 1
        dense: IntArray = numbers[key]
        return dense
    _, inverse = np.unique(key, return_inverse=True)
    return np.asarray(inverse, dtype=np.int64).reshape(-1)


def group_by(keys: IntArray, values: IntArray, size: int) -> tuple[IntArray, IntArray]:
    """CSR grouping: ``(offsets, grouped)`` with the values of key ``k`` (``0 <= k < size``) in
    ``grouped[offsets[k]:offsets[k + 1]]``, in their original order. O(n log n)."""
    offsets = np.zeros(size + 1, dtype=np.int64)
    np.cumsum(np.bincount(keys, minlength=size), out=offsets[1:])
    return offsets, values[np.argsort(keys, kind="stable")]


def bfs_layers(offsets: IntArray, targets: IntArray, start: IntArray,
               allowed: npt.NDArray[np.bool_] | None = None) -> list[IntArray]:
    """Breadth-first layers in the graph whose edges out of node ``v`` lead to
    ``targets[offsets[v]:offsets[v + 1]]`` (a CSR, see :func:`group_by`).

    Layer 0 is ``start``; each next layer holds the nodes one edge further that no earlier layer
    has, sorted, keeping to the nodes of ``allowed`` (all when None). One whole layer per step
    with array operations: O(V + E) in total.
    """
    # nodes outside ``allowed`` count as seen: never added, never expanded
    seen = np.zeros(len(offsets) - 1, dtype=bool) if allowed is None else ~allowed
    seen[start] = True
    frontier = start
    layers = [start]
    while len(frontier):
        lo = offsets[frontier]
        degree = offsets[frontier + 1] - lo
        total = int(degree.sum())
        if total == 0:
            break
        candidates = targets[np.repeat(lo - np.cumsum(degree) + degree, degree)
                             + np.arange(total)]
        frontier = sorted_unique(candidates[~seen[candidates]])
        seen[frontier] = True
        if len(frontier):
            layers.append(frontier)
    return layers


@dataclass(frozen=True, eq=False)
class LTS:
    """A finite LTS ``(S, A, ->, s0)`` with ``A`` split into controllable and uncontrollable.

    ``src[k] --actions[act[k]]--> dst[k]`` is transition ``k``. States are ``0..num_states-1``.
    ``tau`` is the silent action produced by hiding.
    """

    actions: tuple[str, ...]
    controllable: frozenset[str]
    num_states: int
    src: IntArray
    act: IntArray
    dst: IntArray
    initial: int = 0
    name: str = "E"
    state_names: tuple[str, ...] | None = field(default=None)
    #: Set by the operators of this module, whose alphabets are distinct and whose controllable
    #: actions are among them by construction: the O(|A|) alphabet checks are skipped (on a
    #: 512 x 512 grid they cost a quarter of a second per LTS).
    alphabet_checked: bool = field(default=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.alphabet_checked and len(set(self.actions)) != len(self.actions):
            raise InputError(f"LTS {self.name}: the alphabet lists an action twice")
        for arr_name in ("src", "act", "dst"):
            object.__setattr__(
                self, arr_name, np.ascontiguousarray(getattr(self, arr_name), dtype=np.int64)
            )
        if not (len(self.src) == len(self.act) == len(self.dst)):
            raise InputError(f"LTS {self.name}: transition arrays differ in length")
        if not 0 <= self.initial < max(self.num_states, 1):
            raise InputError(f"LTS {self.name}: initial state {self.initial} does not exist")
        unknown = frozenset() if self.alphabet_checked else self.controllable - set(self.actions)
        if unknown:
            raise InputError(
                f"LTS {self.name}: controllable actions {sorted(unknown)} are not in its alphabet"
            )

    # -- construction ----------------------------------------------------------------------
    @classmethod
    def from_transitions(
        cls,
        transitions: Iterable[tuple[int, str, int]],
        *,
        actions: Sequence[str] | None = None,
        controllable: Iterable[str] = (),
        initial: int = 0,
        num_states: int | None = None,
        name: str = "E",
        state_names: Sequence[str] | None = None,
    ) -> LTS:
        """Build an LTS from ``(source, action, target)`` triples."""
        triples = list(transitions)
        alphabet: list[str] = list(actions) if actions is not None else []
        index = {a: i for i, a in enumerate(alphabet)}
        for _, a, _ in triples:
            if a not in index:
                if actions is not None:
                    raise InputError(f"LTS {name}: action {a!r} is not in the given alphabet")
                index[a] = len(alphabet)
                alphabet.append(a)
        control = frozenset(controllable)
        for a in sorted(control - set(alphabet)):
            index[a] = len(alphabet)
            alphabet.append(a)
        n = num_states
        if n is None:
            n = 1 + max([initial, *(max(s, t) for s, _, t in triples)])
        src = np.array([s for s, _, _ in triples], dtype=np.int64)
        act = np.array([index[a] for _, a, _ in triples], dtype=np.int64)
        dst = np.array([t for _, _, t in triples], dtype=np.int64)
        if len(triples) and (src.min() < 0 or dst.min() < 0 or max(src.max(), dst.max()) >= n):
            raise InputError(f"LTS {name}: a transition names a state outside 0..{n - 1}")
        return cls(
            tuple(alphabet), control, n, src, act, dst, initial, name,
            tuple(state_names) if state_names is not None else None,
        )

    # -- queries ---------------------------------------------------------------------------
    @property
    def num_transitions(self) -> int:
        return len(self.src)

    @cached_property
    def action_index(self) -> dict[str, int]:
        return {a: i for i, a in enumerate(self.actions)}

    @cached_property
    def controllable_mask(self) -> npt.NDArray[np.bool_]:
        """``mask[a]`` is True when action id ``a`` is controllable."""
        return np.array([a in self.controllable for a in self.actions], dtype=bool)

    @property
    def uncontrollable(self) -> frozenset[str]:
        return frozenset(self.actions) - self.controllable

    @cached_property
    def csr(self) -> tuple[IntArray, IntArray, IntArray]:
        """``(offsets, act, dst)`` sorted by source; state ``s`` owns ``offsets[s]:offsets[s+1]``.
        """
        order = np.argsort(self.src, kind="stable")
        offsets = np.zeros(self.num_states + 1, dtype=np.int64)
        np.cumsum(np.bincount(self.src, minlength=self.num_states), out=offsets[1:])
        return offsets, self.act[order], self.dst[order]

    def transitions(self) -> list[tuple[int, str, int]]:
        """All transitions as ``(source, action, target)``, sorted."""
        rows = sorted(zip(self.src.tolist(), self.act.tolist(), self.dst.tolist(), strict=True))
        return [(s, self.actions[a], t) for s, a, t in rows]

    def outgoing(self, state: int) -> list[tuple[str, int]]:
        offsets, act, dst = self.csr
        lo, hi = offsets[state], offsets[state + 1]
        return [(self.actions[a], int(t)) for a, t in zip(act[lo:hi], dst[lo:hi], strict=True)]

    def state_label(self, state: int) -> str:
        return self.state_names[state] if self.state_names else f"Q{state}"

    def is_deterministic(self) -> bool:
        """No state has two transitions with the same action."""
        return self.nondeterministic_choice() is None

    def nondeterministic_choice(self) -> tuple[int, str] | None:
        """A state and an action it offers towards two targets, or None (O(|->| log |->|))."""
        if self.num_transitions == 0:
            return None
        width = max(len(self.actions), 1)
        key = np.sort(self.src * width + self.act)
        twice = np.flatnonzero(key[1:] == key[:-1])
        if len(twice) == 0:
            return None
        first = int(key[twice[0]])
        return first // width, self.actions[first % width]

    def deadlocks(self) -> IntArray:
        """States with no outgoing transition."""
        return np.flatnonzero(np.bincount(self.src, minlength=self.num_states) == 0)

    # -- operators -------------------------------------------------------------------------
    def reachable_states(self) -> IntArray:
        """States reachable from the initial state, in BFS order.

        One whole frontier per step with array operations: O(|S| + |->|) in total.
        """
        if self.num_states == 0:
            return np.zeros(0, dtype=np.int64)
        offsets, _, targets = self.csr
        return np.concatenate(bfs_layers(offsets, targets,
                                         np.array([self.initial], dtype=np.int64)))

    def restrict(self, keep: IntArray) -> LTS:
        """The sub-LTS on states ``keep``, renumbered in that order (keeping the initial)."""
        new_id = np.full(self.num_states, -1, dtype=np.int64)
        new_id[keep] = np.arange(len(keep))
        if new_id[self.initial] < 0:
            raise InputError(f"LTS {self.name}: restriction drops the initial state")
        inside = (new_id[self.src] >= 0) & (new_id[self.dst] >= 0)
        names = (
            tuple(self.state_names[k] for k in keep.tolist()) if self.state_names else None
        )
        return LTS(
            self.actions, self.controllable, len(keep), new_id[self.src[inside]],
            self.act[inside], new_id[self.dst[inside]], int(new_id[self.initial]), self.name, names,
            alphabet_checked=True,
        )

    def reachable(self) -> LTS:
        """The LTS restricted to the states reachable from the initial state."""
        return self.restrict(self.reachable_states())

    def hide(self, hidden: Iterable[str]) -> LTS:
        """Relabel ``hidden`` actions as ``tau`` (the FSP ``\\{...}`` operator)."""
        hidden_set = set(hidden) & set(self.actions)
        if not hidden_set:
            return self
        kept = [a for a in self.actions if a not in hidden_set and a != TAU]
        alphabet = (*kept, TAU)
        index = {a: i for i, a in enumerate(alphabet)}
        remap = np.array(
            [index[TAU] if a in hidden_set or a == TAU else index[a] for a in self.actions],
            dtype=np.int64,
        )
        return LTS(
            alphabet, self.controllable - hidden_set, self.num_states, self.src, remap[self.act],
            self.dst, self.initial, self.name, self.state_names, alphabet_checked=True,
        )

    def relabel(self, mapping: dict[str, str]) -> LTS:
        """Rename actions (FSP ``/{new/old}``); two old names may map to one new name."""
        renamed = [mapping.get(a, a) for a in self.actions]
        alphabet = tuple(dict.fromkeys(renamed))
        index = {a: i for i, a in enumerate(alphabet)}
        remap = np.array([index[a] for a in renamed], dtype=np.int64)
        control = frozenset(mapping.get(a, a) for a in self.controllable)
        return LTS(
            alphabet, control, self.num_states, self.src, remap[self.act], self.dst,
            self.initial, self.name, self.state_names, alphabet_checked=True,
        )

    def with_name(self, name: str) -> LTS:
        return LTS(
            self.actions, self.controllable, self.num_states, self.src, self.act, self.dst,
            self.initial, name, self.state_names, alphabet_checked=True,
        )


def _expand(starts: IntArray, counts: IntArray) -> tuple[IntArray, IntArray]:
    """For ranges ``starts[i] : starts[i] + counts[i]``: the owner ``i`` of each element and the
    element, laid end to end (O(total))."""
    total = int(counts.sum())
    owner = np.repeat(np.arange(len(counts), dtype=np.int64), counts)
    if total == 0:
        return owner, owner
    first = np.cumsum(counts) - counts
    return owner, starts[owner] + np.arange(total, dtype=np.int64) - first[owner]


class _SeenSet:
    """A set of int64 codes below ``size``: a dense table of one byte a code when ``size`` is at
    most ``config.MAX_DENSE_PRODUCT_PAIRS`` (O(1) a query), else sorted runs of decreasing
    length (a log-structured merge: adding a sorted run of new codes costs O(n log n) over a
    whole exploration, a query O(log^2 n))."""

    def __init__(self, size: int) -> None:
        self.runs: list[IntArray] = []
        self.dense = (np.zeros(size, dtype=bool) if size <= config.MAX_DENSE_PRODUCT_PAIRS
                      else None)

    def missing(self, codes: IntArray) -> npt.NDArray[np.bool_]:
        """``mask[i]`` is True when ``codes[i]`` is not in the set."""
        if self.dense is not None:
            return ~self.dense[codes]
        absent = np.ones(len(codes), dtype=bool)
        for run in self.runs:
            position = np.minimum(np.searchsorted(run, codes), len(run) - 1)
            absent &= run[position] != codes
        return absent

    def add(self, codes: IntArray) -> None:
        """Add sorted codes, none of them in the set yet."""
        if len(codes) == 0:
            return
        if self.dense is not None:
            self.dense[codes] = True
            return
        self.runs.append(codes)
        while len(self.runs) > 1 and len(self.runs[-2]) <= 2 * len(self.runs[-1]):
            last = self.runs.pop()
            self.runs[-1] = np.sort(np.concatenate([self.runs[-1], last]))


def _explore_layers(start: int, size: int,
                    expand: Callable[[IntArray, int], list[IntArray]], budget: int | None,
                    what: str, max_states: int) -> IntArray:
    """Breadth-first search over int64 codes below ``size`` from ``start``, one layer at a
    time: ``expand(layer, first)`` records the layer's transitions (its states are numbered
    from ``first``) and returns their target codes. The codes reached, in breadth-first order,
    each layer sorted. Stops with :func:`_check_reached`."""
    seen = _SeenSet(size)
    frontier = np.array([start], dtype=np.int64)
    seen.add(frontier)
    layers: list[IntArray] = []
    found = 0
    while len(frontier):
        layers.append(frontier)
        found += len(frontier)
        _check_reached(found, budget, what, max_states)
        reached = expand(frontier, found - len(frontier))
        if not reached:
            break
        candidates = sorted_unique(np.concatenate(reached))
        frontier = candidates[seen.missing(candidates)]
        seen.add(frontier)
    return np.concatenate(layers)


def _numbered(codes: IntArray, wanted: IntArray, size: int) -> IntArray:
    """The positions in ``codes`` (distinct, below ``size``) of the codes ``wanted`` (all among
    them): a table over the code range when it is small against the arrays, else a sort and a
    binary search."""
    if size <= _DENSE_FACTOR * (len(codes) + len(wanted)):
        position = np.empty(size, dtype=np.int64)
        position[codes] = np.arange(len(codes), dtype=np.int64)
        found: IntArray = position[wanted]
        return found
    by_code = np.argsort(codes)  # distinct: any sort gives the one order
    return by_code[np.searchsorted(codes[by_code], wanted)]


def _distinct_order(keys: IntArray, size: int) -> IntArray:
    """``np.argsort(keys)`` of distinct keys below ``size``: a counting pass over the key range
    when it is small against the keys, else a sort."""
    if size > _DENSE_FACTOR * len(keys):
        return np.argsort(keys)
    slot = np.full(size, -1, dtype=np.int64)
    slot[keys] = np.arange(len(keys), dtype=np.int64)
    ordered: IntArray = slot[slot >= 0]
    return ordered


#: A table over a code range is used when the range is at most this many times the codes.
_DENSE_FACTOR = 4


def _offsets(sources: IntArray, num_states: int) -> IntArray:
    """CSR offsets of transitions with these sources, grouped by source: a counting pass."""
    offsets = np.zeros(num_states + 1, dtype=np.int64)
    np.cumsum(np.bincount(sources, minlength=num_states), out=offsets[1:])
    return offsets


def _action_ids(lts: LTS, names: list[str]) -> list[int]:
    """The ids of ``names`` in ``lts``: by a scan of the alphabet for a few names when its index
    is not built (a grid's alphabet has hundreds of thousands of names; its index costs more
    than a few scans), else from the index."""
    if len(names) <= 8 and "action_index" not in lts.__dict__:
        return [lts.actions.index(name) for name in names]
    index = lts.action_index
    return [index[name] for name in names]


class _OverBudget(Exception):
    """A product reached more states than the caller's budget (see :func:`compose`)."""


def _check_reached(found: int, budget: int | None, what: str, max_states: int) -> None:
    """Stop an exploration that has ``found`` states: past the caller's budget, or past
    ``max_states`` (the user's state budget, ``--max-states``) with
    :class:`GameTooLargeError`."""
    if budget is not None and found > budget:
        raise _OverBudget
    if found > max_states:
        raise GameTooLargeError(
            f"{what} reaches more than {max_states} product states, over the state budget; "
            "compose fewer or smaller processes, or raise --max-states"
        )


def parallel(left: LTS, right: LTS, *, name: str | None = None,
             budget: int | None = None, max_states: int = config.MAX_GAME_STATES) -> LTS:
    """``left || right``: interleave non-shared actions, synchronise shared ones.

    Only the reachable part of the product is built: a breadth-first exploration from the pair
    of initial states, one whole layer at a time with array operations (the moves of ``left``
    alone, of ``right`` alone, and the pairs of shared transitions with the same label, found
    by binary search in ``right``'s transitions sorted by state and action). Memory and time
    follow the reachable product, O(R log R + T) for R reachable pairs and T transitions, not
    the full product ``|S1| x |S2|``. The states are numbered in breadth-first order, each
    layer in the order of the pair codes ``s1 * |S2| + s2``, and the transitions are kept in
    the order the full product would list them (moves of ``left``, of ``right``, then shared
    actions by name), so the result does not depend on how it was explored. States are named
    ``(left,right)`` up to ``config.MAX_NAMED_PRODUCT_STATES`` of them. An action is
    controllable in the result when it is controllable in either operand. Raises
    :class:`GameTooLargeError` once more than ``max_states`` pairs are reached.
    """
    n1, n2 = left.num_states, right.num_states
    # the alphabet is left's then right's new actions; only the smaller side is walked by name
    # (a grid's motion has hundreds of thousands of actions, the alert two)
    small, big = (right, left) if len(right.actions) <= len(left.actions) else (left, right)
    common = set(small.actions).intersection(big.actions)  # |big| look-ups in a small set
    alphabet = (*left.actions, *(a for a in right.actions if a not in common))
    label = name or f"{left.name}||{right.name}"
    control = left.controllable | right.controllable
    if n1 == 0 or n2 == 0:
        empty = np.zeros(0, dtype=np.int64)
        return LTS(alphabet, control, 0, empty, empty, empty, 0, label, alphabet_checked=True)
    if n1 * n2 >= 2**62:
        raise GameTooLargeError(
            f"composing {left.name} ({n1} states) with {right.name} ({n2} states): the pairs of "
            "states do not fit in 62 bits; compose smaller parts first"
        )
    map1 = np.arange(len(left.actions), dtype=np.int64)
    common_names = list(common)
    in_left = dict(zip(common_names, _action_ids(left, common_names), strict=True))
    new_in_right = iter(range(len(left.actions), len(alphabet)))
    map2 = np.array([in_left[a] if a in common else next(new_in_right)
                     for a in right.actions], dtype=np.int64)
    shared = sorted(common - {TAU})
    ids1, ids2 = _action_ids(left, shared), _action_ids(right, shared)
    shared1 = _marked(len(left.actions), ids1)[left.act]
    shared2 = _marked(len(right.actions), ids2)[right.act]

    # each move's place in the full product's transition list, to keep that order:
    # left alone (own1 x S2), right alone (S1 x own2), then per shared action (k1 x k2)
    own1, own2 = np.flatnonzero(~shared1), np.flatnonzero(~shared2)
    by_source1 = own1[np.argsort(left.src[own1], kind="stable")]
    offsets1 = _offsets(left.src[own1], n1)
    rank1 = np.empty(len(left.act), dtype=np.int64)
    rank1[own1] = np.arange(len(own1))
    by_source2 = own2[np.argsort(right.src[own2], kind="stable")]
    offsets2 = _offsets(right.src[own2], n2)
    rank2 = np.empty(len(right.act), dtype=np.int64)
    rank2[own2] = np.arange(len(own2))
    base_right = len(own1) * n2
    base = base_right + n1 * len(own2)
    # shared: left's by source, right's by (source, action); per action a base and a width
    width = len(alphabet)
    sync1 = np.flatnonzero(shared1)
    sync1 = sync1[np.argsort(left.src[sync1], kind="stable")]
    sync_offsets1 = _offsets(left.src[sync1], n1)
    sync2 = np.flatnonzero(shared2)
    sync_key2 = right.src[sync2] * width + map2[right.act[sync2]]
    order2 = np.argsort(sync_key2, kind="stable")
    sync2, sync_key2 = sync2[order2], sync_key2[order2]
    action_base = np.zeros(width, dtype=np.int64)
    action_width = np.zeros(width, dtype=np.int64)
    rank_shared1 = np.zeros(len(left.act), dtype=np.int64)
    rank_shared2 = np.zeros(len(right.act), dtype=np.int64)
    for id1, id2 in zip(ids1, ids2, strict=True):
        k1 = np.flatnonzero(left.act == id1)
        k2 = np.flatnonzero(right.act == id2)
        rank_shared1[k1] = np.arange(len(k1))
        rank_shared2[k2] = np.arange(len(k2))
        action_base[map2[id2]] = base
        action_width[map2[id2]] = len(k2)
        base += len(k1) * len(k2)

    parts_src: list[IntArray] = []
    parts_act: list[IntArray] = []
    parts_dst: list[IntArray] = []
    parts_key: list[IntArray] = []

    def expand(frontier: IntArray, first: int) -> list[IntArray]:
        f1, f2 = np.divmod(frontier, n2)
        # left alone
        owner, edge = _expand(offsets1[f1], offsets1[f1 + 1] - offsets1[f1])
        k = by_source1[edge]
        parts_src.append(first + owner)
        parts_act.append(map1[left.act[k]])
        parts_dst.append(left.dst[k] * n2 + f2[owner])
        parts_key.append(rank1[k] * n2 + f2[owner])
        # right alone
        owner, edge = _expand(offsets2[f2], offsets2[f2 + 1] - offsets2[f2])
        k = by_source2[edge]
        parts_src.append(first + owner)
        parts_act.append(map2[right.act[k]])
        parts_dst.append(f1[owner] * n2 + right.dst[k])
        parts_key.append(base_right + f1[owner] * len(own2) + rank2[k])
        # shared: each left move, then the right moves of the same action from the right state
        if not (len(sync1) and len(sync2)):
            return parts_dst[-2:]
        owner, edge = _expand(sync_offsets1[f1], sync_offsets1[f1 + 1] - sync_offsets1[f1])
        k1 = sync1[edge]
        label_of = map1[left.act[k1]]
        wanted = f2[owner] * width + label_of
        lo = np.searchsorted(sync_key2, wanted, side="left")
        hi = np.searchsorted(sync_key2, wanted, side="right")
        pair, edge2 = _expand(lo, hi - lo)
        k1, label_of, owner = k1[pair], label_of[pair], owner[pair]
        k2 = sync2[edge2]
        parts_src.append(first + owner)
        parts_act.append(label_of)
        parts_dst.append(left.dst[k1] * n2 + right.dst[k2])
        parts_key.append(action_base[label_of] + rank_shared1[k1] * action_width[label_of]
                         + rank_shared2[k2])
        return parts_dst[-3:]

    codes = _explore_layers(left.initial * n2 + right.initial, n1 * n2, expand, budget,
                            f"composing {left.name} ({n1} states) with {right.name} ({n2} "
                            "states)", max_states)
    src = np.concatenate(parts_src)
    act = np.concatenate(parts_act)
    dst = _numbered(codes, np.concatenate(parts_dst), n1 * n2)
    order = _distinct_order(np.concatenate(parts_key), base)
    names = None
    if (left.state_names or right.state_names) and len(codes) <= config.MAX_NAMED_PRODUCT_STATES:
        left_names = left.state_names or tuple(f"Q{k}" for k in range(n1))
        right_names = right.state_names or tuple(f"Q{k}" for k in range(n2))
        names = tuple(f"({left_names[k // n2]},{right_names[k % n2]})" for k in codes.tolist())
    return LTS(alphabet, control, len(codes), src[order], act[order], dst[order], 0, label,
               names, alphabet_checked=True)


def _marked(size: int, positions: list[int]) -> npt.NDArray[np.bool_]:
    """A mask of ``size`` that is True at ``positions``."""
    mask = np.zeros(size, dtype=bool)
    mask[positions] = True
    return mask


def compose(components: Sequence[LTS], *, name: str | None = None,
            max_states: int = config.MAX_GAME_STATES,
            progress: Callable[[str, int], None] | None = None) -> LTS:
    """Parallel composition of several LTSs.

    Left to right with :func:`parallel` while every intermediate product stays within
    ``config.MAX_BINARY_INTERMEDIATE_STATES`` states. A product of some of the components can
    be far larger than the whole (a component not composed yet cannot block the moves it
    shares): once one grows past that bound, what is composed so far and the remaining
    components are explored at once (:func:`compose_reachable`), whose memory follows the
    reachable product of all of them; when their tuples of states do not fit in 62 bits the
    chain goes on instead. All give the same LTS up to the numbering of its states. More than
    ``max_states`` states reached: :class:`GameTooLargeError`. ``progress("compose", states)``
    is told the size of the product after each component, when given.
    """
    if not components:
        raise InputError("nothing to compose: give at least one LTS")
    result = components[0]
    for position in range(1, len(components)):
        try:
            result = parallel(result, components[position],
                              budget=config.MAX_BINARY_INTERMEDIATE_STATES,
                              max_states=max_states)
        except _OverBudget:
            # the rest at once, with what is composed so far as one component, when the tuples
            # of states fit in 62 bits; else on two at a time (the product is still reachable)
            rest = [result, *components[position:]]
            if _fits_in_codes(rest):
                result = compose_reachable(rest, max_states=max_states)
                break
            result = parallel(result, components[position], max_states=max_states)
        if progress is not None:
            progress("compose", result.num_states)
    return result.with_name(name) if name else result


def _fits_in_codes(components: Sequence[LTS]) -> bool:
    """Whether the tuples of the components' states code into int64 (:func:`compose_reachable`)."""
    total = 1
    for component in components:
        total *= max(component.num_states, 1)
    return total < 2**62


MoveTable = tuple[IntArray, IntArray, IntArray]


def move_table(component: LTS, global_act: IntArray, weight: int) -> MoveTable:
    """A component's transitions by state for :func:`joint_moves`: CSR offsets, each
    transition's action (``global_act[a]`` for its own action ``a``) and the change
    ``(target - source) * weight`` it makes to a mixed-radix code."""
    offsets, act, dst = component.csr
    source = np.repeat(np.arange(component.num_states, dtype=np.int64), np.diff(offsets))
    return offsets, global_act[act] if len(act) else act, (dst - source) * weight


def joint_moves(local: Sequence[IntArray], rows: IntArray, tables: Sequence[MoveTable],
                owners: IntArray, width: int, group_of: Sequence[int], groups: int
                ) -> tuple[IntArray, IntArray, list[IntArray]]:
    """The moves of a composition of *deterministic* components out of the states ``rows``
    (component ``k`` in state ``local[k][row]``): every transition of every component out of
    its state, grouped by (row, action); a group holding all ``owners[action]`` components
    that have the action is a move. Returns ``(row, action, change)``, ``change[g]`` the sum of
    the changes (:func:`move_table`) of the components of group ``g`` (``group_of[k]``).
    A few array operations per component: O(T log T) for T component transitions."""
    keys: list[IntArray] = []
    changes: list[IntArray] = []
    group_parts: list[IntArray] = []
    for k, (offsets, act, change) in enumerate(tables):
        here = local[k][rows]
        lo = offsets[here]
        count = offsets[here + 1] - lo
        total = int(count.sum())
        if total == 0:
            continue
        edge = np.repeat(lo - np.cumsum(count) + count, count) + np.arange(total, dtype=np.int64)
        keys.append(np.repeat(rows, count) * width + act[edge])
        changes.append(change[edge])
        group_parts.append(np.full(total, group_of[k], dtype=np.int64))
    if not keys:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, [empty for _ in range(groups)]
    key = np.concatenate(keys)
    order = np.argsort(key, kind="stable")
    key = key[order]
    change_all = np.concatenate(changes)[order]
    group = np.concatenate(group_parts)[order]
    starts = np.flatnonzero(np.concatenate([[True], key[1:] != key[:-1]]))
    count = np.diff(np.append(starts, len(key)))
    row, act = np.divmod(key[starts], width)
    move = count == owners[act]
    return row[move], act[move], [
        np.add.reduceat(np.where(group == g, change_all, 0), starts)[move] for g in range(groups)
    ]


def compose_reachable(components: Sequence[LTS], *, name: str | None = None,
                      max_states: int = config.MAX_GAME_STATES) -> LTS:
    """``C1 || C2 || ... || Cn`` explored at once: only its reachable states are built.

    A state is the tuple of the components' states, coded in mixed radix (the first component
    most significant). Breadth-first from the initial tuple, one layer at a time: for each
    action, the components that have it in their alphabet must all move on it (each one's
    transitions are sorted by state and action and found by binary search, several targets
    giving several successors), the others stay; ``tau`` moves each component alone. States are
    numbered in breadth-first order, each layer by code, and named ``((s1,s2),s3)`` as
    :func:`parallel` would (up to ``config.MAX_NAMED_PRODUCT_STATES``); transitions come sorted
    by state, action and target. O(R log R + T + L |A|) for R reachable states, T transitions
    and L layers.
    """
    if not components:
        raise InputError("nothing to compose: give at least one LTS")
    sizes = [c.num_states for c in components]
    total = 1
    for size in sizes:
        total *= max(size, 1)
    if not _fits_in_codes(components):
        raise GameTooLargeError(
            f"composing {len(components)} processes: the tuples of their states do not fit in "
            "62 bits; compose smaller groups first"
        )
    weights = [1] * len(components)
    for k in range(len(components) - 2, -1, -1):
        weights[k] = weights[k + 1] * sizes[k + 1]
    alphabet = tuple(dict.fromkeys(a for c in components for a in c.actions))
    index = {a: i for i, a in enumerate(alphabet)}
    width = max(len(alphabet), 1)
    keys: list[IntArray] = []
    targets: list[IntArray] = []
    for component in components:
        global_act = np.array([index[a] for a in component.actions], dtype=np.int64)
        key = component.src * width + global_act[component.act] if len(component.act) else (
            np.zeros(0, dtype=np.int64))
        order = np.argsort(key, kind="stable")
        keys.append(key[order])
        targets.append(component.dst[order])
    # the moves: each shared action with the components that have it; tau of each one alone
    moves: list[tuple[int, list[int]]] = []
    for action in alphabet:
        owners = [k for k, c in enumerate(components) if action in c.action_index]
        if action == TAU:
            moves += [(index[action], [k]) for k in owners]
        else:
            moves.append((index[action], owners))
    control = frozenset().union(*(c.controllable for c in components))
    # deterministic components (tau aside): every action in one pass (joint_moves)
    at_once = TAU not in index and all(c.is_deterministic() for c in components)
    move_tables = [move_table(c, np.array([index[a] for a in c.actions], dtype=np.int64), w)
                   for c, w in zip(components, weights, strict=True)] if at_once else []
    owners_of = np.zeros(width, dtype=np.int64)
    for label, owners in moves:
        owners_of[label] = len(owners)

    parts_src: list[IntArray] = []
    parts_act: list[IntArray] = []
    parts_dst: list[IntArray] = []

    def expand(frontier: IntArray, first: int) -> list[IntArray]:
        states = [(frontier // w) % size for w, size in zip(weights, sizes, strict=True)]
        if at_once:
            rows, labels, (change,) = joint_moves(
                states, np.arange(len(frontier), dtype=np.int64), move_tables, owners_of, width,
                [0] * len(components), 1)
            if len(rows) == 0:
                return []
            parts_src.append(first + rows)
            parts_act.append(labels)
            parts_dst.append(frontier[rows] + change)
            return [parts_dst[-1]]
        layer_dst: list[IntArray] = []
        for label, owners in moves:
            rows = np.arange(len(frontier), dtype=np.int64)
            code = frontier.copy()
            for k in owners:
                wanted = states[k][rows] * width + label
                lo = np.searchsorted(keys[k], wanted, side="left")
                hi = np.searchsorted(keys[k], wanted, side="right")
                owner, edge = _expand(lo, hi - lo)
                rows = rows[owner]
                if len(rows) == 0:
                    break
                code = code[owner] + (targets[k][edge] - states[k][rows]) * weights[k]
            if len(rows) == 0:
                continue
            parts_src.append(first + rows)
            parts_act.append(np.full(len(rows), label, dtype=np.int64))
            parts_dst.append(code)
            layer_dst.append(code)
        return layer_dst

    start = sum(c.initial * w for c, w in zip(components, weights, strict=True))
    codes = _explore_layers(start, total, expand, None,
                            f"composing {len(components)} processes", max_states)
    empty = np.zeros(0, dtype=np.int64)
    src = np.concatenate(parts_src) if parts_src else empty
    act = np.concatenate(parts_act) if parts_act else empty
    dst = _numbered(codes, np.concatenate(parts_dst), total) if parts_dst else empty
    order = np.lexsort((dst, act, src))
    names = None
    if any(c.state_names for c in components) and len(codes) <= config.MAX_NAMED_PRODUCT_STATES:
        tables = [c.state_names or tuple(f"Q{k}" for k in range(c.num_states))
                  for c in components]
        values = [((codes // w) % size).tolist() for w, size in zip(weights, sizes, strict=True)]
        shown = [tables[0][v] for v in values[0]]
        for table, column in zip(tables[1:], values[1:], strict=True):
            shown = [f"({left},{table[v]})" for left, v in zip(shown, column, strict=True)]
        names = tuple(shown)
    title = name or "||".join(c.name for c in components)
    return LTS(alphabet, control, len(codes), src[order], act[order], dst[order], 0, title,
               names)
