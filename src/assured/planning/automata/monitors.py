"""FLTL safety formulas compiled into deterministic monitors (paper, Sect. "Synthesis": the safety
part of the goal G, composed with the environment in the game).

A monitor reads every action of the run and rejects one exactly when the run so far has no
continuation satisfying the formula (docs/semantics.md). The construction:

1. **Negation normal form** (:func:`assured.planning.specs.to_nnf`) with constants folded; the
   safety fragment then has only ``[]``, ``X``, ``W``, ``&&``, ``||`` and literals.
2. **Action classes.** The actions of ``α(φ)`` (atoms plus the fluents' sets) are grouped by
   their signature: the effect on each fluent the formula reads and which action atom they are.
   Every other action is class 0: it makes every action atom false, leaves the fluents as they
   are and, not being in ``α(φ)``, does not count for ``X``. A fluent over 16 000 actions costs
   O(16 000) once, not once per state.
3. **Formula progression** (Bacchus & Kabanza, "Planning for temporally extended goals", Annals of
   Mathematics and AI 22, 1998). An obligation is a positive boolean combination of *terms*:
   "sub-formula ψ holds at the next position" and "ψ holds at the next position whose action is
   in ``α(φ)``" (written ``N ψ``; it is what ``X ψ`` leaves behind, and it stays pending through
   class-0 actions; pending forever is fine, ``X`` being weak). Reading an action of class c
   rewrites each term: ``[]ψ -> prog(ψ) && []ψ``, ``ψ W χ -> prog(χ) || (prog(ψ) && ψ W χ)``,
   ``X ψ -> N ψ``, ``N ψ -> prog(ψ)`` (class in α) or ``N ψ`` (class 0), literals to constants.
   Obligations are kept canonical as a set of clauses (sets of term ids) with subsumed clauses
   removed, i.e. the unique irredundant DNF of a monotone function of the terms.
4. **Exploration.** States are (values of the fluents the formula reads, canonical obligation),
   explored breadth-first over (state, class); an obligation that becomes false is
   :data:`~assured.planning.automata.automaton.VIOLATION`.
5. **Early violation.** A state from which no infinite path avoids VIOLATION (greatest fixpoint,
   by counting live successors backwards) is itself a violation: such a state's obligation is
   unsatisfiable even if it is not yet syntactically false (``[]a && []!a``). Because every
   violation of the fragment has a finite informative witness (Kupferman & Vardi, "Model
   checking of safety properties", FMSD 19, 2001), an infinite VIOLATION-free path is a run that
   satisfies the formula, so after this step the monitor rejects exactly the bad prefixes.
6. **Minimisation** by Moore's partition refinement (Moore 1956; Hopcroft 1971 is the
   O(n k log n) refinement of it) on the small automaton; the initial partition groups states
   by the fluent values, so merged states agree on ``values``.

7. **Liveness parts** (mission patterns and the wider fragment of ``formulas:``):
   :func:`compile_cosafety` builds, by the same progression, the automaton of a co-safety
   formula (``<>``, ``U``) with a flag that is set when the formula is complete (or, restarted,
   each time it completes: ``[]<>`` of a co-safety formula); :func:`compile_response` builds the
   pending bit of ``[](p -> <> q)``. Neither has violations: they are read by GR(1) goals.

Complexity: the classes take O(|α| |F|) for |F| fluents read. With T terms (at most twice the
number of sub-formulas) the monitor has at most 2^|F| x (antichains over T) states before
minimisation, doubly exponential in the formula in the worst case (the known bound for LTL
safety monitors) and a handful of states for the mission patterns; each of its n states costs
O(|C| P) to expand, P the cost of progressing an obligation (memoised per term, fluent values
and action atom, an atom that does not occur under the term counting as none: the classes of a
region's n arrivals then cost O(n) once plus O(depth) each rather than O(n) each). The
fixpoint is O(n |C|), refinement O(n^2 |C|) worst case (O(n |C| log n) per round with numpy).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from itertools import pairwise, repeat
from typing import Any

import numpy as np
import numpy.typing as npt

from assured.errors import UnsupportedFormulaError
from assured.planning.automata.automaton import VIOLATION, BoolArray, IntTable, Monitor, explore
from assured.planning.automata.lts import group_rows
from assured.planning.logic.analysis import (
    cosafety_problem,
    formula_alphabet,
    is_safety,
    is_state_formula,
    not_safety_error,
    to_nnf,
)
from assured.planning.logic.formula import (
    FALSE,
    TRUE,
    Always,
    And,
    Atom,
    Const,
    Eventually,
    Fluent,
    Formula,
    Iff,
    Implies,
    Next,
    Not,
    Or,
    Until,
    WeakUntil,
    atoms,
)

#: Largest monitor (before minimisation) that :func:`compile_safety` builds.
MAX_MONITOR_STATES = 200_000

Clause = frozenset[int]
Dnf = frozenset[Clause]

TRUE_DNF: Dnf = frozenset({frozenset()})
FALSE_DNF: Dnf = frozenset()


def _minimal(clauses: Collection[Clause]) -> Dnf:
    """Drop every clause that contains another one (absorption): the irredundant DNF."""
    kept: list[Clause] = []
    for clause in sorted(set(clauses), key=len):
        if not any(k <= clause for k in kept):
            kept.append(clause)
    return frozenset(kept)


def _dnf_or(left: Dnf, right: Dnf) -> Dnf:
    if left == TRUE_DNF or right == TRUE_DNF:
        return TRUE_DNF
    return _minimal(left | right)


def _dnf_and(left: Dnf, right: Dnf) -> Dnf:
    if not left or not right:
        return FALSE_DNF
    if left == TRUE_DNF:
        return right
    if right == TRUE_DNF:
        return left
    return _minimal([a | b for a in left for b in right])


def simplify(formula: Formula) -> Formula:
    """Fold ``true``/``false`` through an NNF formula of the safety or co-safety fragment
    (``[] false == false`` since every run has a first position; ``X false`` stays: it holds when
    the alphabet stops; ``<> true == true``, ``a U false == false``). Linear."""
    if isinstance(formula, Const | Atom | Not):
        return formula
    w = formula.where
    if isinstance(formula, Eventually):
        operand = simplify(formula.operand)
        return operand if isinstance(operand, Const) else Eventually(operand, where=w)
    if isinstance(formula, Until):
        left, right = simplify(formula.left), simplify(formula.right)
        if isinstance(right, Const) or left == FALSE:
            return right
        if left == TRUE:
            return Eventually(right, where=w)
        return Until(left, right, where=w)
    if isinstance(formula, Next | Always):
        operand = simplify(formula.operand)
        if isinstance(operand, Const) and (operand.value or isinstance(formula, Always)):
            return operand
        return Next(operand, where=w) if isinstance(formula, Next) else Always(operand, where=w)
    if isinstance(formula, And | Or):
        left, right = simplify(formula.left), simplify(formula.right)
        absorbing = isinstance(formula, Or)  # true absorbs ||, false absorbs &&
        for a, b in ((left, right), (right, left)):
            if isinstance(a, Const):
                return a if a.value == absorbing else b
        if left == right:
            return left
        return And(left, right, where=w) if isinstance(formula, And) else Or(left, right, where=w)
    if isinstance(formula, WeakUntil):
        left, right = simplify(formula.left), simplify(formula.right)
        if right == TRUE or left == TRUE:
            return TRUE
        if left == FALSE:
            return right
        if right == FALSE:
            return Always(left, where=w)  # left is simplified and not a constant here
        return WeakUntil(left, right, where=w)
    raise not_safety_error(formula)


@dataclass(frozen=True)
class _Class:
    """What one action class does: effect per fluent (1 sets, 0 clears, -1 keeps), which action
    atom it is (-1: none) and whether it is in α(φ) (counts for ``X``)."""

    effects: tuple[int, ...]
    atom: int
    in_alphabet: bool

    def apply(self, valuation: tuple[bool, ...]) -> tuple[bool, ...]:
        return tuple(v if e < 0 else bool(e) for v, e in zip(valuation, self.effects, strict=True))


class _Nodes:
    """The sub-formulas of a formula as integer nodes (children first, shared ones once), each
    with the action atoms that occur under it. Evaluating or progressing a node just after an
    action whose atom does not occur under it is the same as after no atom of the formula, so
    memo entries keyed by :meth:`relevant` serve all those atoms: over the classes of a region's
    n arrivals the work is O(n) once plus O(depth) per class, not O(n) per class. With
    ``literals``, a ``Not`` node is a leaf (a literal of a formula in negation normal form)."""

    def __init__(self, action_index: Mapping[str, int], *, literals: bool) -> None:
        self.action_index = action_index
        self.literals = literals
        self.nodes: list[Formula] = []
        self.kids: list[tuple[int, ...]] = []
        self.atoms_under: list[frozenset[int]] = []
        self.ids: dict[Formula, int] = {}

    def intern(self, formula: Formula) -> int:
        found = self.ids.get(formula)
        if found is not None:
            return found
        leaf = self.literals and isinstance(formula, Not)
        kids = () if leaf else tuple(self.intern(c) for c in formula.children())
        under: frozenset[int] = frozenset().union(*(self.atoms_under[k] for k in kids))
        literal = formula.operand if leaf and isinstance(formula, Not) else formula
        if isinstance(literal, Atom) and literal.name in self.action_index:
            under = frozenset({self.action_index[literal.name]})
        self.ids[formula] = len(self.nodes)
        self.nodes.append(formula)
        self.kids.append(kids)
        self.atoms_under.append(under)
        return self.ids[formula]

    def relevant(self, k: int, atom: int) -> int:
        """``atom`` if it occurs under node k, else -1 (no atom of the formula)."""
        return atom if atom in self.atoms_under[k] else -1


class _Progression(_Nodes):
    """Sub-formulas of an NNF safety formula as integer nodes, and memoised progression.

    Term ``2k`` is "node k holds at the next position", term ``2k + 1`` is ``N`` node k.
    """

    def __init__(self, root: Formula, fluents: tuple[str, ...], actions: tuple[str, ...]) -> None:
        super().__init__({name: i for i, name in enumerate(actions)}, literals=True)
        self.fluent_index = {name: i for i, name in enumerate(fluents)}
        self.root = self.intern(root)
        self.memo: dict[tuple[int, tuple[bool, ...], int], Dnf] = {}

    def pending(self, k: int) -> Dnf:
        """Node k must hold at the next position, as an obligation (the initial obligation)."""
        node = self.nodes[k]
        if isinstance(node, Const):
            return TRUE_DNF if node.value else FALSE_DNF
        if isinstance(node, And):
            return _dnf_and(self.pending(self.kids[k][0]), self.pending(self.kids[k][1]))
        if isinstance(node, Or):
            return _dnf_or(self.pending(self.kids[k][0]), self.pending(self.kids[k][1]))
        return frozenset({frozenset({2 * k})})

    def literal(self, node: Formula, valuation: tuple[bool, ...], atom: int) -> bool:
        positive = not isinstance(node, Not)
        atom_node = node.operand if isinstance(node, Not) else node
        assert isinstance(atom_node, Atom)
        name = atom_node.name
        if name in self.fluent_index:
            value = valuation[self.fluent_index[name]]
        else:
            value = atom == self.action_index[name]
        return value == positive

    def progress_node(self, k: int, valuation: tuple[bool, ...], atom: int) -> Dnf:
        """What must hold from the next position on for node k to hold at the current one."""
        atom = self.relevant(k, atom)
        key = (k, valuation, atom)
        found = self.memo.get(key)
        if found is not None:
            return found
        node = self.nodes[k]
        kids = self.kids[k]
        result: Dnf
        if isinstance(node, Const):
            result = TRUE_DNF if node.value else FALSE_DNF
        elif isinstance(node, Atom | Not):
            result = TRUE_DNF if self.literal(node, valuation, atom) else FALSE_DNF
        elif isinstance(node, And | Or):
            left = self.progress_node(kids[0], valuation, atom)
            right = self.progress_node(kids[1], valuation, atom)
            result = _dnf_and(left, right) if isinstance(node, And) else _dnf_or(left, right)
        elif isinstance(node, Next):
            result = frozenset({frozenset({2 * kids[0] + 1})})
        elif isinstance(node, Always):
            now = self.progress_node(kids[0], valuation, atom)
            result = _dnf_and(now, frozenset({frozenset({2 * k})}))
        elif isinstance(node, WeakUntil | Until):
            hold = self.progress_node(kids[0], valuation, atom)
            release = self.progress_node(kids[1], valuation, atom)
            result = _dnf_or(release, _dnf_and(hold, frozenset({frozenset({2 * k})})))
        elif isinstance(node, Eventually):
            now = self.progress_node(kids[0], valuation, atom)
            result = _dnf_or(now, frozenset({frozenset({2 * k})}))
        else:  # pragma: no cover - the compilers reject the rest before building
            raise not_safety_error(node)
        self.memo[key] = result
        return result

    def progress(self, obligation: Dnf, valuation: tuple[bool, ...], cls: _Class) -> Dnf:
        """The obligation after one action of class ``cls`` (``valuation`` already updated)."""
        result = FALSE_DNF
        for clause in obligation:
            part = TRUE_DNF
            for term in sorted(clause):
                if term & 1 and not cls.in_alphabet:
                    step: Dnf = frozenset({frozenset({term})})
                else:
                    step = self.progress_node(term >> 1, valuation, cls.atom)
                part = _dnf_and(part, step)
                if not part:
                    break
            result = _dnf_or(result, part)
            if result == TRUE_DNF:
                break
        return result


def action_classes(
    alphabet: Collection[str], fluents: tuple[Fluent, ...], actions: tuple[str, ...]
) -> tuple[dict[str, int], list[_Class]]:
    """Group the actions of ``alphabet`` by (effect on each fluent, action atom); class 0 is the
    actions outside it. Classes are numbered in the order their least action (by name) comes.

    O(|alphabet| + sum of the fluents' sets) dictionary look-ups, done by ``map`` (a grid's
    fluents name hundreds of thousands of actions), and array work: one effect digit per action
    and fluent, the rows grouped by :func:`~assured.planning.automata.lts.group_rows`; no sort of
    the alphabet's names is needed, only the least name of each group.
    """
    names = list(alphabet)
    index = dict(zip(names, range(len(names)), strict=True))
    atom_of = {name: i for i, name in enumerate(actions)}
    atom = np.zeros(len(names), dtype=np.int64)  # the action atom + 1 (0: none)
    for name, atom_id in atom_of.items():
        position = index.get(name)
        if position is not None:
            atom[position] = atom_id + 1
    digits: list[npt.NDArray[np.int8]] = []
    for fluent in fluents:  # digit = effect + 1: 0 keeps, 1 clears, 2 sets; initiating wins
        digit = np.zeros(len(names), dtype=np.int8)
        digit[_positions(index, fluent.terminating)] = 1
        digit[_positions(index, fluent.initiating)] = 2
        digits.append(digit)
    group, _ = group_rows([atom, *digits], [len(actions) + 1, *[3] * len(digits)], len(names))
    members = np.argsort(group, kind="stable").tolist()
    ends = np.cumsum(np.bincount(group)).tolist()
    least = [min(members[lo:hi], key=names.__getitem__) for lo, hi in pairwise([0, *ends])]
    order = sorted(range(len(least)), key=lambda g: names[least[g]])
    number = np.empty(len(least), dtype=np.int64)
    number[np.asarray(order, dtype=np.int64)] = np.arange(1, len(order) + 1, dtype=np.int64)
    table = [_Class(tuple(-1 for _ in fluents), -1, False)]
    for g in order:
        first = least[g]
        effects = tuple(int(digit[first]) - 1 for digit in digits)
        table.append(_Class(effects, atom_of.get(names[first], -1), True))
    classes = dict(zip(names, number[group].tolist(), strict=True))
    return classes, table


def _positions(index: Mapping[str, int], names: Collection[str]) -> npt.NDArray[np.int64]:
    """Positions in ``index`` of those of ``names`` it has."""
    found = np.fromiter(map(index.get, names, repeat(-1)), dtype=np.int64, count=len(names))
    return found[found >= 0]


def compile_safety(
    formula: Formula,
    fluents: Mapping[str, Fluent],
    name: str | None = None,
    *,
    alphabet: Collection[str] | None = None,
    max_states: int = MAX_MONITOR_STATES,
) -> Monitor:
    """The minimal deterministic monitor of the safety formula ``formula``.

    ``fluents`` maps names to fluent definitions; any other atom is an action. ``alphabet`` is
    the set of actions ``X`` counts, ``α(formula)`` by default; pass the alphabet of the whole
    formula when ``formula`` is a conjunct split off a larger one. Raises
    :class:`~assured.errors.UnsupportedFormulaError` (naming the sub-formula) when the formula is
    not in the safety fragment, and :class:`~assured.errors.GameTooLargeError` beyond
    ``max_states`` monitor states. See the module docstring for the algorithm and its cost.
    """
    if not is_safety(formula):
        raise not_safety_error(formula)
    nnf = simplify(to_nnf(formula))
    used = sorted(n for n in atoms(formula) if n in fluents)
    used_fluents = tuple(fluents[n] for n in used)
    actions = tuple(sorted(n for n in atoms(formula) if n not in fluents))
    sigma = set(formula_alphabet(formula, fluents))
    if alphabet is not None:
        sigma |= set(alphabet)
    classes, kinds = action_classes(sigma, used_fluents, actions)
    progression = _Progression(nnf, tuple(used), actions)

    start = (tuple(f.initial for f in used_fluents), progression.pending(progression.root))

    def step(state: tuple[tuple[bool, ...], Dnf], cls: Any) -> tuple[tuple[bool, ...], Dnf] | None:
        valuation, obligation = state
        after = cls.apply(valuation)
        nxt = progression.progress(obligation, after, cls) if obligation else FALSE_DNF
        return (after, nxt) if nxt else None

    rows, order = explore(
        start, kinds, step, max_states=max_states, what=f"the monitor of '{formula}'"
    )

    table: IntTable = np.array(rows, dtype=np.int64).reshape(len(rows), len(kinds))
    valuations: BoolArray = np.array(
        [v for v, _ in order], dtype=bool
    ).reshape(len(order), len(used))
    table = prune_dead(table)
    table, valuations = _restrict_reachable(table, valuations, 0)
    table, valuations = minimise(table, valuations, 0)
    values = {n: valuations[:, i].copy() for i, n in enumerate(used)}
    return Monitor(name or str(formula), classes, table, 0, values, formula)


def prune_dead(table: IntTable) -> IntTable:
    """Redirect to VIOLATION every transition into a state with no infinite VIOLATION-free path.

    Greatest fixpoint computed backwards by counting each state's live successors (the
    standard linear algorithm for "can stay in the safe region forever"): O(n |C|). A dead
    initial state is kept, with every transition a violation.
    """
    n = table.shape[0]
    live_count = (table >= 0).sum(axis=1)
    predecessors: list[list[int]] = [[] for _ in range(n)]
    for state, target in zip(*np.nonzero(table >= 0), strict=True):
        predecessors[int(table[state, target])].append(int(state))
    dead = np.zeros(n, dtype=bool)
    queue = deque(int(s) for s in np.flatnonzero(live_count == 0))
    dead[list(queue)] = True
    while queue:
        state = queue.popleft()
        for pred in predecessors[state]:
            live_count[pred] -= 1
            if live_count[pred] == 0 and not dead[pred]:
                dead[pred] = True
                queue.append(pred)
    if not dead.any():
        return table
    pruned = table.copy()
    pruned[(pruned >= 0) & dead[np.maximum(pruned, 0)]] = VIOLATION
    pruned[dead] = VIOLATION
    return pruned


def _restrict_reachable(
    table: IntTable, valuations: BoolArray, initial: int
) -> tuple[IntTable, BoolArray]:
    """Keep the states reachable from ``initial``, numbered in BFS order (initial = 0)."""
    order = [initial]
    number = {initial: 0}
    head = 0
    while head < len(order):
        state = order[head]
        head += 1
        for target in table[state]:
            t = int(target)
            if t >= 0 and t not in number:
                number[t] = len(order)
                order.append(t)
    keep = np.array(order, dtype=np.int64)
    renumber = np.full(table.shape[0], VIOLATION, dtype=np.int64)
    renumber[keep] = np.arange(len(keep))
    sub = table[keep]
    new_table = np.where(sub >= 0, renumber[np.maximum(sub, 0)], VIOLATION).astype(np.int64)
    return new_table, valuations[keep]


#: Rounds of Moore's refinement before the rest is left to Hopcroft's algorithm (a counter of n
#: states needs n rounds of Moore's refinement, each O(n |C| log n)).
_MOORE_ROUNDS = 16


def _hopcroft_blocks(table: IntTable, block: IntTable, count: int) -> IntTable:
    """The coarsest stable refinement of ``block`` (numbered ``0..count-1``), by Hopcroft's
    algorithm (:func:`assured.planning.automata.bisimulation.refine_deterministic`) on the
    table as a complete deterministic LTS whose violation is one more state: O(n |C| log n)."""
    from assured.planning.automata.bisimulation import refine_deterministic

    n, classes = table.shape
    sink = n
    target = np.where(table >= 0, table, sink)
    src = np.repeat(np.arange(n + 1, dtype=np.int64), classes)
    act = np.tile(np.arange(classes, dtype=np.int64), n + 1)
    dst = np.concatenate([target.reshape(-1), np.full(classes, sink, dtype=np.int64)])
    start = np.concatenate([block, np.array([count], dtype=np.int64)])
    refined = refine_deterministic(n + 1, src, act, dst, start, count + 1)[:n]
    _, compact = np.unique(refined, return_inverse=True)
    return np.asarray(compact, dtype=np.int64).reshape(-1)


def minimise(
    table: IntTable, valuations: BoolArray, initial: int = 0
) -> tuple[IntTable, BoolArray]:
    """Moore's partition refinement: the coarsest partition that respects ``valuations`` (one
    row of fluent values per state) and the transitions; VIOLATION is its own block.

    Returns the quotient, numbered in BFS order from the block of ``initial`` (which becomes 0).
    Each round is O(n |C| log n) (a lexicographic sort of the signatures); after
    :data:`_MOORE_ROUNDS` rounds Hopcroft's algorithm finishes the refinement in O(n |C| log n).
    """
    n = table.shape[0]
    if valuations.shape[1]:
        _, block = np.unique(valuations, axis=0, return_inverse=True)
        block = np.asarray(block, dtype=np.int64).reshape(-1)
    else:
        block = np.zeros(n, dtype=np.int64)
    count = int(block.max()) + 1 if n else 0
    for _ in range(_MOORE_ROUNDS):
        successor = np.where(table >= 0, block[np.maximum(table, 0)], VIOLATION)
        signature = np.column_stack([block, successor])
        _, refined = np.unique(signature, axis=0, return_inverse=True)
        refined = np.asarray(refined, dtype=np.int64).reshape(-1)
        new_count = int(refined.max()) + 1 if n else 0
        block = refined
        if new_count == count:
            break
        count = new_count
    else:
        block = _hopcroft_blocks(table, block, count)
    _, first = np.unique(block, return_index=True)
    representative = np.asarray(first, dtype=np.int64)  # the first state of each block
    quotient = table[representative]
    quotient = np.where(quotient >= 0, block[np.maximum(quotient, 0)], VIOLATION).astype(np.int64)
    return _restrict_reachable(quotient, valuations[representative], int(block[initial]))


# -- liveness parts: co-safety formulas and responses (mission patterns, wider fragment) --------


class _StateFormula(_Nodes):
    """A state formula (a boolean combination of fluents and action atoms) evaluated just after
    an action, memoised per (node, fluent values, relevant action atom, see :class:`_Nodes`)."""

    def __init__(self, formula: Formula, fluent_index: Mapping[str, int],
                 action_index: Mapping[str, int]) -> None:
        super().__init__(action_index, literals=False)
        self.fluent_index = fluent_index
        self.root = self.intern(formula)
        self.memo: dict[tuple[int, tuple[bool, ...], int], bool] = {}

    def holds(self, valuation: tuple[bool, ...], atom: int) -> bool:
        """Whether the formula holds just after an action of atom id ``atom`` (-1: none of the
        formula's), with the fluents it reads at ``valuation``."""
        return self._node(self.root, valuation, atom)

    def _node(self, k: int, valuation: tuple[bool, ...], atom: int) -> bool:
        atom = self.relevant(k, atom)
        key = (k, valuation, atom)
        found = self.memo.get(key)
        if found is not None:
            return found
        formula = self.nodes[k]
        kids = self.kids[k]
        if isinstance(formula, Const):
            result = formula.value
        elif isinstance(formula, Atom):
            index = self.fluent_index.get(formula.name)
            result = (valuation[index] if index is not None
                      else atom == self.action_index[formula.name])
        elif isinstance(formula, Not):
            result = not self._node(kids[0], valuation, atom)
        elif isinstance(formula, And | Or | Implies | Iff):
            left = self._node(kids[0], valuation, atom)
            right = self._node(kids[1], valuation, atom)
            if isinstance(formula, And):
                result = left and right
            elif isinstance(formula, Or):
                result = left or right
            elif isinstance(formula, Implies):
                result = (not left) or right
            else:
                result = left == right
        else:  # pragma: no cover - callers pass state formulas only
            raise not_safety_error(formula)
        self.memo[key] = result
        return result


def _finish(
    rows: list[list[int]], flags: list[bool], classes: dict[str, int], name: str, value: str,
    source: Formula,
) -> Monitor:
    """Table -> reachable, Moore-minimal :class:`Monitor` whose only value is ``value``."""
    table: IntTable = np.array(rows, dtype=np.int64).reshape(len(rows), -1)
    valuations: BoolArray = np.array(flags, dtype=bool).reshape(len(flags), 1)
    table, valuations = _restrict_reachable(table, valuations, 0)
    table, valuations = minimise(table, valuations, 0)
    return Monitor(name, classes, table, 0, {value: valuations[:, 0].copy()}, source)


def compile_cosafety(
    formula: Formula,
    fluents: Mapping[str, Fluent],
    name: str,
    value: str,
    *,
    recurrent: bool = False,
    max_states: int = MAX_MONITOR_STATES,
) -> Monitor:
    """The minimal deterministic monitor of a co-safety formula, with a flag for its completion.

    ``formula`` must be in the co-safety fragment (after NNF: ``<>``, ``U``, ``&&``, ``||`` and
    literals; no ``X``, which is weak and would let the formula hold on a run that no finite
    prefix confirms; see :func:`assured.planning.specs.cosafety_problem`). Every run that
    satisfies such a formula has a finite prefix after which every continuation satisfies it,
    and formula progression (as in :func:`compile_safety`, with ``ψ U χ -> prog(χ) || (prog(ψ) &&
    ψ U χ)`` and ``<>ψ -> prog(ψ) || <>ψ``) reaches the obligation ``true`` exactly there.

    * ``recurrent=False``: ``value`` becomes true at the first such prefix and stays true, so the
      GR(1) goal ``[]<> value`` is the formula itself. An obligation that became ``false`` is a
      non-accepting sink, not a violation: a goal that can no longer be met is for the game to
      judge (the environment may have given up an assumption).
    * ``recurrent=True`` (``[]<> formula``): the automaton of ``<> formula`` is restarted after
      each completion, and ``value`` holds in the state reached by the completing action.
      ``[]<> value`` then holds exactly when ``formula`` holds at infinitely many positions (the
      LTL meaning of ``[]<>``): each completion witnesses a position inside its own window, and
      from any restart point a later position satisfying the formula completes the automaton.

    States are (values of the fluents read, canonical obligation, completed); the cost is that
    of :func:`compile_safety` (exponential in the formula in the worst case, a handful of states
    for mission formulas). Raises :class:`~assured.errors.UnsupportedFormulaError` outside the
    fragment and :class:`~assured.errors.GameTooLargeError` beyond ``max_states``.
    """
    problem = cosafety_problem(formula)
    if problem is not None:
        raise UnsupportedFormulaError(problem)
    body = Eventually(formula, where=formula.where) if recurrent else formula
    nnf = simplify(to_nnf(body))
    used = sorted(n for n in atoms(formula) if n in fluents)
    used_fluents = tuple(fluents[n] for n in used)
    actions = tuple(sorted(n for n in atoms(formula) if n not in fluents))
    classes, kinds = action_classes(formula_alphabet(formula, fluents), used_fluents, actions)
    progression = _Progression(nnf, tuple(used), actions)
    initial = progression.pending(progression.root)
    start = (tuple(f.initial for f in used_fluents), initial, initial == TRUE_DNF)

    def step(
        state: tuple[tuple[bool, ...], Dnf, bool], cls: Any
    ) -> tuple[tuple[bool, ...], Dnf, bool]:
        valuation, obligation, _ = state
        after = cls.apply(valuation)
        nxt = progression.progress(obligation, after, cls)
        done = nxt == TRUE_DNF
        return (after, initial if recurrent and done else nxt, done)

    rows, order = explore(
        start, kinds, step, max_states=max_states, what=f"the monitor of '{formula}'"
    )
    source = Always(body, where=formula.where) if recurrent else formula
    return _finish(rows, [done for _, _, done in order], classes, name, value, source)


def compile_response(
    trigger: Formula,
    response: Formula,
    fluents: Mapping[str, Fluent],
    name: str,
    value: str,
) -> Monitor:
    """The pending-bit monitor of the response ``[](trigger -> <> response)``.

    ``trigger`` and ``response`` are state formulas (boolean combinations of fluents and action
    atoms). ``value`` ("an answer is pending") is set by a position where ``trigger`` holds and
    ``response`` does not, and cleared by a position where ``response`` holds:
    ``pending' = (pending || trigger) && !response``. The response holds on a run exactly when
    ``!value`` holds infinitely often, so its GR(1) goal is ``[]<> !value``. States are
    (values of the fluents read, pending): at most ``2^(|F| + 1)`` before minimisation, O(that x
    classes) to build.
    """
    for part in (trigger, response):
        if not is_state_formula(part):
            raise UnsupportedFormulaError(
                f"the response [](p -> <> q) needs p and q to be boolean combinations of "
                f"fluents and actions; '{part}' has a temporal operator"
            )
    names = atoms(trigger) | atoms(response)
    used = sorted(n for n in names if n in fluents)
    used_fluents = tuple(fluents[n] for n in used)
    actions = tuple(sorted(n for n in names if n not in fluents))
    whole = And(trigger, response)
    classes, kinds = action_classes(formula_alphabet(whole, fluents), used_fluents, actions)
    fluent_index = {n: i for i, n in enumerate(used)}
    action_index = {n: i for i, n in enumerate(actions)}
    start = (tuple(f.initial for f in used_fluents), False)
    asks = _StateFormula(trigger, fluent_index, action_index)
    answers = _StateFormula(response, fluent_index, action_index)

    def step(state: tuple[tuple[bool, ...], bool], cls: Any) -> tuple[tuple[bool, ...], bool]:
        valuation, pending = state
        after = cls.apply(valuation)
        asked = asks.holds(after, cls.atom)
        answered = answers.holds(after, cls.atom)
        return (after, (pending or asked) and not answered)

    rows, order = explore(start, kinds, step, max_states=MAX_MONITOR_STATES,
                           what=f"the monitor of '{trigger} -> <> {response}'")
    source = Always(Implies(trigger, Eventually(response)))
    return _finish(rows, [p for _, p in order], classes, name, value, source)
