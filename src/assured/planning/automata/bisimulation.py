"""Strong bisimulation: minimising the synthesised controller (paper, Sect. "Synthesis Algorithm").

The controller handed to the Enactor is "restricted to reachable states and minimised" (MTSA
prints its controllers minimised the same way). Two states are *strongly bisimilar* when every
transition ``s --a--> s'`` of one is matched by a transition ``t --a--> t'`` of the other with
``s'`` and ``t'`` bisimilar again, and vice versa (Milner, "Communication and Concurrency", 1989).
``tau`` is treated as an ordinary label here: this is *strong* bisimulation, not the weak or
branching kind, so hiding actions and then minimising does not collapse ``tau`` steps.

Algorithm: partition refinement by signatures (Blom & Orzan, "Distributed state space
minimization", 2003). Start with one block; in every round the signature of a state is the *set*
of pairs ``(label, block of target)`` over its transitions, and states are split by (old block,
signature). When a round no longer increases the number of blocks, the partition is the
coarsest stable one, i.e. bisimilarity. Every round is vectorised with numpy: one sort of the
transitions by (source, pair), a 64-bit hash of each state's pair set, and an exact check that
states given the same block really have equal signatures (a hash collision is resolved exactly,
never guessed), so a round costs O(m log m) and the whole refinement O(rounds · m log m) for m
transitions. ``rounds`` is at most the number of states (a long chain ``a^n`` needs n rounds) but
is a handful for the grid environments and controllers of this package: 100 000 states and
400 000 transitions minimise in a fraction of a second when the graph converges in few rounds.

Numbering is canonical: the block of the initial state is 0 and the others follow in
breadth-first order from it, successors visited by action *name* and then by a block key that is
itself computed only from signatures, so two LTSs that differ only in how their states (or
their alphabets) are numbered minimise to the same transitions. Blocks unreachable from the
initial state, if any, come last; use ``minimise(lts.reachable())`` for the usual canonical form.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from assured.planning.automata.lts import LTS, IntArray, sorted_unique

UIntArray = npt.NDArray[np.uint64]

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)


def _splitmix64(values: IntArray) -> UIntArray:
    """The splitmix64 finaliser (Steele, Lea & Flood 2014), applied element-wise.

    It scatters consecutive integers over all 64 bits, so sums of mixed codes make a good hash of
    a set of codes. Arithmetic wraps modulo 2**64, as intended.
    """
    with np.errstate(over="ignore"):
        z = values.astype(np.uint64) + _GOLDEN
        z = (z ^ (z >> np.uint64(30))) * _MIX1
        z = (z ^ (z >> np.uint64(27))) * _MIX2
        return z ^ (z >> np.uint64(31))


#: The hash of one (label, block) code; a module attribute so tests can force collisions.
_code_hash: Callable[[IntArray], UIntArray] = _splitmix64


def _action_ranks(lts: LTS) -> IntArray:
    """``rank[a]``: position of action id ``a`` among the actions that label a transition,
    sorted by name (0 for the others, which no transition carries). Only the order of the ranks
    matters, and only the labels are sorted: a controller over a grid's alphabet of hundreds of
    thousands of actions uses a few thousand of them."""
    used = sorted_unique(lts.act).tolist()
    used.sort(key=lts.actions.__getitem__)
    rank = np.zeros(len(lts.actions), dtype=np.int64)
    rank[np.asarray(used, dtype=np.int64)] = np.arange(len(used), dtype=np.int64)
    return rank


def _packed(columns: list[IntArray], bounds: list[int]) -> IntArray | None:
    """The rows of ``columns`` packed into one int64 key (first column most significant), or
    None when ``prod(bounds)`` does not fit in int64. Requires ``0 <= columns[i] < bounds[i]``."""
    total = 1
    for bound in bounds:
        total *= max(bound, 1)
    if total >= 2**63:
        return None
    key = np.zeros(len(columns[0]), dtype=np.int64)
    for column, bound in zip(columns, bounds, strict=True):
        key = key * max(bound, 1) + column
    return key


def _lexicographic_order(columns: list[IntArray], bounds: list[int]) -> IntArray:
    """An argsort of rows by ``columns`` (first most significant; rows that are equal in every
    column come in no particular order). One sort of a packed key when it fits in int64,
    otherwise ``np.lexsort``."""
    key = _packed(columns, bounds)
    if key is None:
        return np.lexsort(tuple(reversed(columns)))
    return np.argsort(key)


def _changes(*sorted_columns: npt.NDArray[np.generic]) -> npt.NDArray[np.bool_]:
    """``mask[k]`` is True where row ``k`` differs from row ``k - 1`` (always True at 0)."""
    mask = np.zeros(len(sorted_columns[0]), dtype=bool)
    mask[:1] = True
    for column in sorted_columns:
        mask[1:] |= column[1:] != column[:-1]
    return mask


def _sorted_unique_pairs(
    src: IntArray, code: IntArray, num_states: int, code_range: int
) -> tuple[IntArray, IntArray]:
    """The distinct ``(src, code)`` pairs, sorted by source and then code."""
    if len(src) == 0:
        return src, code
    key = _packed([src, code], [num_states, code_range])
    if key is not None:
        ordered = np.sort(key)
        ordered = ordered[_changes(ordered)]
        return ordered // code_range, ordered % code_range
    order = np.lexsort((code, src))
    s, c = src[order], code[order]
    keep = _changes(s, c)
    return s[keep], c[keep]


def _signature_key(block: IntArray, degree: IntArray, set_hash: UIntArray) -> UIntArray:
    """One 64-bit key per state from (old block, number of pairs, hash of the pair set)."""
    with np.errstate(over="ignore"):
        mixed = _splitmix64(block) ^ set_hash
        return _splitmix64((mixed + degree.astype(np.uint64)).view(np.int64))


def _refine_round(
    block: IntArray, num_blocks: int, src: IntArray, dst: IntArray, act_rank: IntArray,
    num_actions: int,
) -> tuple[IntArray, int]:
    """One signature round: split every block by the set of (label, block of target) pairs.

    O(m log m): one sort of the m transition pairs and one of the n state keys.
    """
    n = len(block)
    code = act_rank * num_blocks + block[dst]
    pair_src, pair_code = _sorted_unique_pairs(src, code, n, max(num_actions * num_blocks, 1))
    degree = np.bincount(pair_src, minlength=n).astype(np.int64)
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(degree, out=offsets[1:])
    set_hash = np.zeros(n, dtype=np.uint64)
    busy = degree > 0
    if len(pair_code):
        with np.errstate(over="ignore"):
            set_hash[busy] = np.add.reduceat(_code_hash(pair_code), offsets[:-1][busy])
    key = _signature_key(block, degree, set_hash)
    order = np.argsort(key)
    change = _changes(key[order])
    candidate = np.empty(n, dtype=np.int64)
    candidate[order] = np.cumsum(change) - 1
    count = int(change.sum())

    # Exact check against one member of every candidate block.
    rep = order[change][candidate]
    bad = (block != block[rep]) | (degree != degree[rep])
    position = np.arange(len(pair_src), dtype=np.int64) - offsets[pair_src]
    probe = np.minimum(offsets[rep[pair_src]] + position, max(len(pair_code) - 1, 0))
    bad[pair_src[pair_code != pair_code[probe]]] = True
    if not bad.any():
        return candidate, count
    return _resolve_collisions(candidate, count, np.flatnonzero(bad), block, pair_code, offsets)


def _resolve_collisions(
    candidate: IntArray, count: int, bad_states: IntArray, block: IntArray,
    pair_code: IntArray, offsets: IntArray,
) -> tuple[IntArray, int]:
    """Split the candidate blocks whose members turned out to have different signatures.

    Only reached on a 64-bit hash collision; the affected candidates are split exactly by
    comparing (old block, pair list) as tuples, sub-blocks ordered by that tuple, so the
    numbering stays canonical.
    """
    bad_blocks = np.unique(candidate[bad_states])
    sub = np.zeros(len(candidate), dtype=np.int64)
    members = np.flatnonzero(np.isin(candidate, bad_blocks))
    groups: dict[int, dict[tuple[int, ...], list[int]]] = {}
    for state in members.tolist():
        sig = (int(block[state]), *pair_code[offsets[state]:offsets[state + 1]].tolist())
        groups.setdefault(int(candidate[state]), {}).setdefault(sig, []).append(state)
    for by_signature in groups.values():
        for index, sig in enumerate(sorted(by_signature)):
            sub[by_signature[sig]] = index
    order = _lexicographic_order([candidate, sub], [count, len(candidate)])
    change = _changes(candidate[order], sub[order])
    ids = np.empty(len(candidate), dtype=np.int64)
    ids[order] = np.cumsum(change) - 1
    return ids, int(change.sum())


def _raw_blocks(lts: LTS) -> tuple[IntArray, int]:
    """Coarsest stable partition, numbered by signature (not yet in BFS order)."""
    n = lts.num_states
    block = np.zeros(n, dtype=np.int64)
    num_blocks = 1 if n else 0
    if n == 0:
        return block, 0
    rank = _action_ranks(lts)[lts.act] if lts.num_transitions else lts.act
    num_actions = max(len(lts.actions), 1)
    for _ in range(_SIGNATURE_ROUNDS):
        block, count = _refine_round(block, num_blocks, lts.src, lts.dst, rank, num_actions)
        if count == num_blocks:
            return block, count
        num_blocks = count
    if _deterministic(lts):
        return _hopcroft(lts, block, num_blocks)
    while True:
        block, count = _refine_round(block, num_blocks, lts.src, lts.dst, rank, num_actions)
        if count == num_blocks:
            return block, count
        num_blocks = count


#: Signature rounds tried before a deterministic LTS switches to Hopcroft's algorithm (a long
#: chain of distinct states, such as a controller that counts ten thousand visits, would
#: otherwise need as many rounds as states: quadratic).
_SIGNATURE_ROUNDS = 24


def _deterministic(lts: LTS) -> bool:
    """Whether no state has two transitions with the same label. O(m log m)."""
    if lts.num_transitions == 0:
        return True
    key = _packed([lts.src, lts.act], [lts.num_states, max(len(lts.actions), 1)])
    if key is None:
        order = np.lexsort((lts.act, lts.src))
        return not bool((~_changes(lts.src[order], lts.act[order])).any())
    return len(np.unique(key)) == len(key)


def _hopcroft(lts: LTS, block: IntArray, num_blocks: int) -> tuple[IntArray, int]:
    """:func:`refine_deterministic` over the transitions of ``lts``."""
    refined = refine_deterministic(lts.num_states, lts.src, lts.act, lts.dst, block,
                                   num_blocks)
    return refined, int(refined.max()) + 1 if len(refined) else 0


def refine_deterministic(num_states: int, src: IntArray, act: IntArray, dst: IntArray,
                         block: IntArray, num_blocks: int) -> IntArray:
    """The coarsest stable refinement of ``block`` for a deterministic LTS, by Hopcroft's
    algorithm ("An n log n algorithm for minimizing states in a finite automaton", 1971).

    For a deterministic LTS strong bisimulation is the coarsest partition, finer than the one
    by enabled labels, that every "predecessors by ``a`` of a block" set splits no further;
    ``block`` (after one signature round or more) is already finer than the enabled-label
    partition, which stands for the missing sink state of a partial automaton. A split keeps
    the larger part under the old id and gives the smaller one a new id, which is queued as a
    splitter (with every label at once); every state is thus in a processed splitter at most
    log2(n) times: O(m log n) for m transitions.
    """
    n = num_states
    block_of = block.tolist()
    members: list[set[int]] = [set() for _ in range(num_blocks)]
    for state, b in enumerate(block_of):
        members[b].add(state)
    incoming: list[list[tuple[int, int]]] = [[] for _ in range(n)]
    for source, action, target in zip(src.tolist(), act.tolist(), dst.tolist(), strict=True):
        incoming[target].append((action, source))
    queued = set(range(num_blocks))
    splitters = list(range(num_blocks))
    while splitters:
        splitter = splitters.pop()
        queued.discard(splitter)
        by_label: dict[int, list[int]] = {}
        for target in members[splitter]:
            for action, source in incoming[target]:
                by_label.setdefault(action, []).append(source)
        for sources in by_label.values():
            touched: dict[int, list[int]] = {}
            for source in sources:
                touched.setdefault(block_of[source], []).append(source)
            for old, inside in touched.items():
                everyone = members[old]
                if len(inside) == len(everyone):
                    continue
                moved = set(inside) if 2 * len(inside) <= len(everyone) else everyone - set(inside)
                everyone -= moved
                new = len(members)
                members.append(moved)
                for state in moved:
                    block_of[state] = new
                if new not in queued:
                    queued.add(new)
                    splitters.append(new)
    return np.asarray(block_of, dtype=np.int64)


def _bfs_order(
    start: int, num_blocks: int, num_actions: int, q_src: IntArray, q_rank: IntArray,
    q_dst: IntArray,
) -> IntArray:
    """Blocks in BFS order from ``start``, successors by (action name, block key); then the rest.

    Level-synchronous and vectorised: each level gathers the frontier's transitions in order and
    keeps the first occurrence of every unseen target, which is exactly the order a queue-based
    BFS discovers them. O(levels · log) numpy calls and O(m log m) work.
    """
    order = _lexicographic_order([q_src, q_rank, q_dst], [num_blocks, num_actions, num_blocks])
    q_dst = q_dst[order]
    offsets = np.zeros(num_blocks + 1, dtype=np.int64)
    np.cumsum(np.bincount(q_src, minlength=num_blocks), out=offsets[1:])
    seen = np.zeros(num_blocks, dtype=bool)
    seen[start] = True
    levels = [np.array([start], dtype=np.int64)]
    frontier = levels[0]
    while len(frontier):
        lo, hi = offsets[frontier], offsets[frontier + 1]
        lengths = hi - lo
        total = int(lengths.sum())
        if total == 0:
            break
        starts = np.repeat(lo - np.cumsum(lengths) + lengths, lengths)
        targets = q_dst[starts + np.arange(total, dtype=np.int64)]
        targets = targets[~seen[targets]]
        if len(targets) == 0:
            break
        by_value = np.argsort(targets, kind="stable")
        first = by_value[_changes(targets[by_value])]
        frontier = targets[np.sort(first)]
        seen[frontier] = True
        levels.append(frontier)
    levels.append(np.flatnonzero(~seen).astype(np.int64))
    return np.concatenate(levels)


def blocks(lts: LTS) -> IntArray:
    """Block id of every state under strong bisimulation, in the canonical numbering.

    ``blocks(lts)[s] == blocks(lts)[t]`` iff ``s`` and ``t`` are strongly bisimilar; the initial
    state's block is 0 and the rest are numbered in BFS order from it (see the module docstring).
    O(rounds · m log m).
    """
    raw, count = _raw_blocks(lts)
    if lts.num_states == 0:
        return raw
    rank = _action_ranks(lts)
    q_src, q_rank, q_dst = raw[lts.src], rank[lts.act], raw[lts.dst]
    order = _bfs_order(
        int(raw[lts.initial]), count, max(len(lts.actions), 1), q_src, q_rank, q_dst
    )
    canonical = np.empty(count, dtype=np.int64)
    canonical[order] = np.arange(count, dtype=np.int64)
    result: IntArray = canonical[raw]
    return result


def minimise(lts: LTS) -> LTS:
    """The quotient of ``lts`` by strong bisimulation (``tau`` counts as an ordinary label).

    The result keeps the alphabet (in its order), the controllable set and the name of ``lts``.
    State ``b`` of the result is block ``b`` of :func:`blocks`: the initial state is 0 and the
    others follow in BFS order, so the result is canonical. Each state keeps the name of a
    representative, the lowest-numbered state of its block (the initial state for block 0).
    Duplicate transitions between blocks are merged. O(rounds · m log m).
    """
    if lts.num_states == 0:
        return lts
    block = blocks(lts)
    count = int(block.max()) + 1
    src, act, dst = block[lts.src], lts.act, block[lts.dst]
    order = _lexicographic_order([src, act, dst], [count, max(len(lts.actions), 1), count])
    src, act, dst = src[order], act[order], dst[order]  # by (source, action id, target)
    keep = _changes(src, act, dst) if len(src) else np.zeros(0, dtype=bool)
    src, act, dst = src[keep], act[keep], dst[keep]
    names = None
    if lts.state_names is not None:
        by_block = np.argsort(block, kind="stable")
        rep = by_block[_changes(block[by_block])]  # lowest-numbered member of every block
        rep[0] = lts.initial
        names = tuple(lts.state_names[r] for r in rep.tolist())
    return LTS(
        lts.actions, lts.controllable, count, src, act, dst, 0, lts.name, names,
        alphabet_checked=True,  # the alphabet of an LTS, checked when it was built
    )


def bisimilar(a: LTS, b: LTS) -> bool:
    """Whether the initial states of ``a`` and ``b`` are strongly bisimilar.

    Alphabets are compared as sets (the order of the actions does not matter, their names do):
    LTSs over different alphabets are never bisimilar. Controllability is not compared. Built as
    the disjoint union of the two LTSs, then one partition refinement: O(rounds · m log m).
    """
    if set(a.actions) != set(b.actions):
        return False
    if a.num_states == 0 or b.num_states == 0:
        return a.num_states == b.num_states
    index = a.action_index
    remap = np.array([index[name] for name in b.actions], dtype=np.int64)
    union = LTS(
        a.actions, frozenset(), a.num_states + b.num_states,
        np.concatenate([a.src, b.src + a.num_states]),
        np.concatenate([a.act, remap[b.act]]),
        np.concatenate([a.dst, b.dst + a.num_states]),
        a.initial, f"{a.name}+{b.name}",
    )
    raw, _ = _raw_blocks(union)
    return bool(raw[a.initial] == raw[a.num_states + b.initial])
