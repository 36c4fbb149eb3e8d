"""Robotic mission specification patterns (Menghi et al., "Specification Patterns for Robotic
Missions", IEEE TSE 2019) compiled into the control game (paper, Sect. "User Specification": the
mission is given as patterns, turned into FLTL, and synthesised).

Each function of this module is one pattern of the catalogue (``docs/semantics.md`` sect.
"Mission patterns"; :mod:`assured.planning.mission.registry` declares which mission key
compiles with which) and returns a :class:`CompiledPattern`:

* ``template`` — the pattern's FLTL template as the catalogue writes it, with each location read
  as its arrival event (below). It is for display and for the independent trace checker
  (:func:`assured.planning.logic.trace_semantics.evaluate_lasso`); the synthesiser never reads it.
* ``objective`` — what the pattern adds to the game: fluents, safety formulas (compiled later by
  :func:`assured.planning.automata.monitors.compile_safety`), extra deterministic monitors
  (counters,
  latches, pending bits, built here with explicit tables) and GR(1) guarantees over fluents,
  action atoms and the monitors' values.

**Locations.** A location is a cell ``(r, c)`` or a :class:`Region` (a named set of cells). As a
formula it is the *arrival event*: the cell ``(r, c)`` is the action atom ``at.r.c`` and a region
``R`` is ``at.c1 || at.c2 || ...`` over its cells, i.e. "the robot has just arrived in a cell of
R" (true at exactly the positions whose action is an arrival in ``R``). Read this way,
``l -> X(!l U ...)`` does not force the robot off a cell on its next action, and counting
patterns count visits, not steps. The one exception is :func:`wait`, whose location is the
fluent "the last arrival was in l" (``<{at.c : c in l}, {at.c : c not in l}>``): "the robot
remains in l until p".

**Conditions and reactions** (``p``, ``c``, ``r``) are state formulas: a cell or region (its
arrival event), an action (``alert.on``), a fluent (``Alert``) or a boolean combination of those.

**Monitor values** are named ``<ident>.<what>`` (e.g. ``sequenced_patrolling_0.round``); the
caller passes a unique ``ident`` per mission entry. A region's arrival, when a goal reads it, is
the value ``arrived.<region name>`` of a two-state monitor (one monitor instead of one
action-atom monitor per cell).

Each compiled form implies its template on every run (the tests check it on closed-loop lassos),
and is equivalent to it except where the template's weak ``X`` (MTSA: ``X`` holds when the
formula's alphabet stops) makes the template weaker than the pattern's intent: lower and exact
restricted avoidance compile the intended "at least n" and "exactly n" visits, which imply their
templates (see docs/semantics.md). Fair visit and fair patrolling over more than
:data:`assured.config.FAIR_EXACT_LOCATIONS` locations compile a sound strengthening (their
:class:`Reading`), which implies the template but not conversely; their exact form is kept as
``CompiledPattern.original`` for the checker.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Collection, Hashable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from assured import config
from assured.errors import GameTooLargeError, InputError, SourceLocation
from assured.planning.automata.automaton import VIOLATION, BoolArray, IntTable, Monitor
from assured.planning.automata.labels import (
    ALERT_OFF,
    ALERT_ON,
    arrive_label,
    fail_label,
    move_label,
    normalise_label,
)
from assured.planning.automata.monitors import (
    MAX_MONITOR_STATES,
    compile_cosafety,
    compile_response,
    minimise,
)
from assured.planning.game.problem import Objective
from assured.planning.logic import analysis
from assured.planning.logic.formula import (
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
    balanced,
)
from assured.workspace.grid import Cell, Grid

__all__ = [
    "ALERT",
    "EXACT",
    "MOVE_FAILED",
    "STRENGTHENED",
    "CompiledPattern",
    "Condition",
    "Location",
    "Reading",
    "Region",
    "alert_fluent",
    "alert_in",
    "arrivals",
    "avoid",
    "avoid_any",
    "bound_delay",
    "bound_reaction",
    "compile_formula",
    "delayed_reaction",
    "describe",
    "exact_restricted_avoidance",
    "expand_regions",
    "fair_patrolling",
    "fair_visit",
    "future_avoidance",
    "future_avoidance_any",
    "global_avoidance",
    "global_avoidance_any",
    "instantaneous_reaction",
    "lower_restricted_avoidance",
    "move_progress",
    "occupancy_fluent",
    "ordered_patrolling",
    "ordered_visit",
    "past_avoidance",
    "past_avoidance_any",
    "patrol",
    "patrol_any",
    "patrolling",
    "patrolling_any",
    "prompt_reaction",
    "sequenced_patrolling",
    "sequenced_visit",
    "strict_ordered_patrolling",
    "strict_ordered_visit",
    "tabulate",
    "upper_restricted_avoidance",
    "visit",
    "visit_any",
    "wait",
]

#: The alert fluent (paper's worked example): on after ``alert.on``, off after ``alert.off``.
ALERT = "Alert"
#: The fluent of a failed move (``can_fail`` missions): set by ``fail.*``, cleared by ``at.*``.
MOVE_FAILED = "MoveFailed"
#: Fluents that :func:`alert_in` defines.
IN_ZONE = "InAlertZone"
OUT_OF_ZONE = "OutOfAlertZone"


# ==================================================================================================
# Locations and conditions
# ==================================================================================================
@dataclass(frozen=True)
class Region:
    """A named set of cells (``regions:`` in a mission file); as a location, its arrival event.

    ``cells`` should be the free cells of the region: an obstacle has no arrival event."""

    name: str
    cells: tuple[Cell, ...]

    def __post_init__(self) -> None:
        if not self.cells:
            raise InputError(
                f"region '{self.name}' has no cell the robot can arrive in; give it free cells"
            )

    @property
    def arrivals(self) -> frozenset[str]:
        """``{at.r.c : (r, c) in cells}``."""
        return frozenset(arrive_label(*c) for c in self.cells)

    @property
    def value(self) -> str:
        """The monitor value "just arrived in this region" that goals read."""
        return f"arrived.{self.name}"


Location = Cell | Region
#: A state condition: a location (its arrival event), an action or fluent name, or a formula.
Condition = Formula | str | Cell | Region


def describe(location: Location) -> str:
    """``(1, 2)`` for a cell, the name for a region (for messages and descriptions)."""
    return location.name if isinstance(location, Region) else f"({location[0]}, {location[1]})"


def arrivals(location: Location) -> frozenset[str]:
    """The arrival actions of a location."""
    return location.arrivals if isinstance(location, Region) else frozenset(
        {arrive_label(*location)}
    )


def _is_cell(value: object) -> bool:
    return (
        isinstance(value, tuple) and len(value) == 2
        and all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    )


#: How many parts a conjunction or disjunction of a pattern nests to the left before it is built
#: as a balanced tree (the text of small templates reads as written).
RUN = 16


class _Builder:
    """Builds formula nodes that all carry the same source location."""

    def __init__(self, where: SourceLocation | None) -> None:
        self.w = where

    def atom(self, name: str) -> Atom:
        return Atom(name, where=self.w)

    def all(self, parts: Sequence[Formula]) -> Formula:
        """``p1 && p2 && ...``: nested to the left up to :data:`RUN` parts, balanced beyond
        (:func:`~assured.planning.logic.formula.balanced`), so that a thousand parts nest a
        few dozen deep rather than a thousand."""
        return balanced(And, parts, self.w, run=RUN)

    def any(self, parts: Sequence[Formula]) -> Formula:
        """``p1 || p2 || ...``, as :meth:`all` nests ``&&``."""
        return balanced(Or, parts, self.w, run=RUN)

    def cells_any(self, parts: Sequence[Formula]) -> Formula:
        """The arrivals of a region: balanced from four cells on."""
        return balanced(Or, parts, self.w)

    def no(self, f: Formula) -> Formula:
        return Not(f, where=self.w)

    def always(self, f: Formula) -> Formula:
        return Always(f, where=self.w)

    def eventually(self, f: Formula) -> Formula:
        return Eventually(f, where=self.w)

    def next(self, f: Formula) -> Formula:
        return Next(f, where=self.w)

    def and_(self, a: Formula, b: Formula) -> Formula:
        return And(a, b, where=self.w)

    def implies(self, a: Formula, b: Formula) -> Formula:
        return Implies(a, b, where=self.w)

    def iff(self, a: Formula, b: Formula) -> Formula:
        return Iff(a, b, where=self.w)

    def until(self, a: Formula, b: Formula) -> Formula:
        return Until(a, b, where=self.w)

    def weak_until(self, a: Formula, b: Formula) -> Formula:
        return WeakUntil(a, b, where=self.w)

    def arrival(self, location: Location) -> Formula:
        """The arrival event of ``location`` as a formula (``at.r.c``, or their disjunction)."""
        if isinstance(location, Region):
            return self.cells_any([self.atom(arrive_label(*c)) for c in location.cells])
        _check_cell(location)
        return self.atom(arrive_label(*location))

    def condition(self, condition: Condition) -> Formula:
        """A condition as a state formula (see :data:`Condition`)."""
        if isinstance(condition, Region) or _is_cell(condition):
            return self.arrival(condition)  # type: ignore[arg-type]
        if isinstance(condition, str):
            return self.atom(normalise_label(condition))
        if isinstance(condition, Formula):
            if not analysis.is_state_formula(condition):
                raise InputError(
                    f"a condition is a boolean combination of actions, fluents and locations, "
                    f"but '{condition}' has a temporal operator; write temporal properties under "
                    "formulas:"
                )
            return condition
        raise InputError(f"not a condition: {condition!r}")


def _check_cell(cell: object) -> None:
    if not _is_cell(cell):
        raise InputError(f"a location is a (row, col) cell or a Region, got {cell!r}")


def _locations(what: str, locations: Sequence[Location]) -> list[Location]:
    if not locations:
        raise InputError(f"{what} needs at least one location")
    for location in locations:
        if not isinstance(location, Region):
            _check_cell(location)
    return list(locations)


def _disjoint(what: str, locations: Sequence[Location]) -> None:
    """Ordered patterns need disjoint locations: one arrival may not count for two of them."""
    seen: dict[str, int] = {}
    for index, location in enumerate(locations):
        for action in sorted(arrivals(location)):
            if action in seen:
                raise InputError(
                    f"locations {seen[action] + 1} and {index + 1} of {what} share the cell "
                    f"{action.removeprefix('at.').replace('.', ', ')}; the locations of an "
                    "ordered pattern must be disjoint (an arrival there would count for both); "
                    "use the sequenced pattern to come back to a location"
                )
            seen[action] = index


# ==================================================================================================
# The result
# ==================================================================================================
#: A reading equivalent to the template.
EXACT = "exact"
#: A sound strengthening of the template: every run it allows satisfies the template.
STRENGTHENED = "strengthened"


@dataclass(frozen=True)
class Reading:
    """Which compiled form a pattern with two of them got (fair visit, fair patrolling).

    ``kind`` is :data:`EXACT` or :data:`STRENGTHENED`; ``locations`` is n; ``monitor_states``
    the size of the monitor compiled; ``how`` says what it is, in a few words."""

    kind: str
    locations: int
    monitor_states: int
    how: str

    @property
    def exact_states(self) -> int:
        """The size of the exact monitor, ``2^n - 1`` (docs/semantics.md)."""
        return (1 << self.locations) - 1

    def describe(self) -> str:
        """``exact (...)`` or ``strengthened (..., 33 states; the exact monitor ...)``."""
        if self.kind == EXACT:
            return f"exact ({self.how})"
        return (f"strengthened ({self.how}; the exact monitor of disjoint locations has "
                f"2^{self.locations} - 1 = {self.exact_states:,} states)")


@dataclass(frozen=True)
class CompiledPattern:
    """A pattern instance: its catalogue name, FLTL template and compiled form.

    ``pattern`` is the catalogue name in snake case (``sequenced_patrolling``), ``meaning`` one
    sentence in plain words, ``template`` the FLTL template (display and trace checking) and
    ``objective`` the parts the game is built from.
    """

    pattern: str
    template: Formula
    objective: Objective
    meaning: str = ""
    #: which reading of the template ``objective`` is, for patterns that have two (fairness)
    reading: Reading | None = None
    #: for a strengthened reading, the template's exact form (what the checker verifies)
    original: Objective | None = None

    @property
    def label(self) -> str:
        return self.objective.label

    @property
    def fluents(self) -> tuple[Fluent, ...]:
        return self.objective.fluents

    @property
    def safety(self) -> tuple[Formula, ...]:
        return self.objective.safety

    @property
    def guarantees(self) -> tuple[Formula, ...]:
        return self.objective.guarantees

    @property
    def assumptions(self) -> tuple[Formula, ...]:
        return self.objective.assumptions

    @property
    def monitors(self) -> tuple[Monitor, ...]:
        return self.objective.monitors


def _result(
    pattern: str, template: Formula, *, label: str | None, ident: str, meaning: str,
    safety: Iterable[Formula] = (), guarantees: Iterable[Formula] = (),
    assumptions: Iterable[Formula] = (), fluents: Iterable[Fluent] = (),
    monitors: Iterable[Monitor] = (), reading: Reading | None = None,
    original: Objective | None = None,
) -> CompiledPattern:
    objective = Objective(
        label or ident, tuple(safety), tuple(guarantees), tuple(assumptions), tuple(fluents),
        tuple(monitors),
    )
    return CompiledPattern(pattern, template, objective, meaning, reading, original)


# ==================================================================================================
# Monitors with explicit tables
# ==================================================================================================
State = TypeVar("State", bound=Hashable)


def _membership_classes(
    sets: Sequence[frozenset[str]],
) -> tuple[dict[str, int], list[frozenset[int]]]:
    """Group actions by which of ``sets`` hold them; class 0 is the actions in none.

    Returns action -> class and, per class, the indices of the sets. O(Σ |set|)."""
    membership: dict[str, set[int]] = {}
    for index, actions in enumerate(sets):
        for action in actions:
            membership.setdefault(action, set()).add(index)
    class_of: dict[frozenset[int], int] = {frozenset(): 0}
    kinds: list[frozenset[int]] = [frozenset()]
    classes: dict[str, int] = {}
    for action in sorted(membership):
        signature = frozenset(membership[action])
        found = class_of.get(signature)
        if found is None:
            found = class_of[signature] = len(kinds)
            kinds.append(signature)
        classes[action] = found
    return classes, kinds


def tabulate(
    name: str,
    sets: Sequence[frozenset[str]],
    initial: State,
    step: Callable[[State, frozenset[int]], State | None],
    values: Mapping[str, Callable[[State], bool]],
    source: Formula | None = None,
) -> Monitor:
    """The monitor whose state moves by ``step(state, indices of the sets the action is in)``.

    ``step`` returns None for a safety violation. States are explored breadth first from
    ``initial`` (only reachable ones are built), then minimised by Moore's refinement with the
    ``values`` as the initial partition: O(|Q| |C|) calls of ``step`` for |Q| reachable states and
    |C| action classes, plus the refinement (:func:`assured.planning.automata.monitors.minimise`).
    """
    classes, kinds = _membership_classes(sets)
    index: dict[State, int] = {initial: 0}
    order: list[State] = [initial]
    rows: list[list[int]] = []
    queue = deque([initial])
    while queue:
        state = queue.popleft()
        row: list[int] = []
        for kind in kinds:
            nxt = step(state, kind)
            if nxt is None:
                row.append(VIOLATION)
                continue
            if nxt not in index:
                index[nxt] = len(order)
                order.append(nxt)
                queue.append(nxt)
            row.append(index[nxt])
        rows.append(row)
    names = list(values)
    table: IntTable = np.array(rows, dtype=np.int64).reshape(len(rows), len(kinds))
    valuations: BoolArray = np.array(
        [[values[v](state) for v in names] for state in order], dtype=bool
    ).reshape(len(order), len(names))
    table, valuations = minimise(table, valuations, 0)
    return Monitor(
        name, classes, table, 0, {v: valuations[:, i].copy() for i, v in enumerate(names)}, source
    )


def region_monitor(region: Region) -> Monitor:
    """Two states, "the last action was an arrival in ``region``" (value ``arrived.<name>``)."""
    return tabulate(
        f"arrival in {region.name}", [region.arrivals], False,
        lambda _, hit: bool(hit), {region.value: lambda s: s},
    )


def latch(name: str, actions: frozenset[str], value: str) -> Monitor:
    """Two states: ``value`` becomes true at the first action of ``actions`` and stays true."""
    return tabulate(name, [actions], False, lambda seen, hit: seen or bool(hit),
                    {value: lambda s: s})


def sequence_counter(
    name: str, sets: Sequence[frozenset[str]], value: str, *, ordered: bool = False,
    strict: bool = False,
) -> Monitor:
    """Counter ``k = 0..n`` of the locations reached in order (sequenced/ordered/strict visit).

    An arrival in location ``k+1`` advances ``k`` (and further while the same action is also in
    the next locations: the template lets one position serve several ``<>``); ``value`` is
    ``k == n``. ``ordered`` adds the safety of ``/\\ (!l(i+1) U l_i)``: with ``k`` locations
    reached, an arrival in a location beyond ``k+1`` is a violation. ``strict`` (disjoint
    locations) adds ``!l_i U (l_i && X(!l_i U l(i+1)))``: while ``k`` is between 1 and n-1, a new
    arrival in location ``k`` is a violation. n+1 states.
    """
    n = len(sets)

    def step(k: int, hit: frozenset[int]) -> int | None:
        reached = k
        while reached < n and reached in hit:
            reached += 1
        if ordered and any(i > reached for i in hit):
            return None
        if strict and 1 <= k < n and (k - 1) in hit and reached == k:
            return None
        return reached

    return tabulate(name, sets, 0, step, {value: lambda k: k == n})


def cycle_counter(
    name: str, sets: Sequence[frozenset[str]], value: str, *, ordered: bool = False
) -> Monitor:
    """Cyclic counter ``k = 0..n-1`` of sequenced patrolling, with ``value`` = "a round of
    ``l1 .. ln`` was completed by the last action".

    An arrival in location ``k+1`` advances ``k``; the arrival that completes a round sets the
    flag and restarts at 0, where the same action may start the next round (at most one
    completion per position). ``[]<> value`` then holds exactly when
    ``[]<>(l1 && <>(l2 && ... <> ln))`` does. ``ordered`` (disjoint locations) adds the order
    constraints of ordered and strict ordered patrolling, which for disjoint locations both say
    that the arrivals in the locations follow ``l1 l2 .. ln l1 ..`` exactly: any other location
    than the expected one is a violation. At most 2n states.
    """
    n = len(sets)

    def step(state: tuple[int, bool], hit: frozenset[int]) -> tuple[int, bool] | None:
        k = state[0]
        if ordered and hit and hit != {k}:
            return None
        done = False
        while k in hit:
            k += 1
            if k < n:
                continue
            if done:  # a second completion by the same action counts once
                k = n - 1
                break
            done, k = True, 0
        return (k, done)

    return tabulate(name, sets, (0, False), step, {value: lambda s: s[1]})


def fairness_bits(name: str, sets: Sequence[frozenset[str]]) -> Monitor:
    """The safety of ``/\\ [](l_i -> X(!l_i W l(i+1)%n))`` (fair visit and fair patrolling).

    Bit ``i`` is set by an arrival in ``l_i`` and cleared by one in ``l(i+1)%n``; an arrival in
    ``l_i`` while bit ``i`` is set, and not also in ``l(i+1)%n``, is a violation. Up to 2^n
    states (only the reachable ones are built).

    No smaller exact monitor exists: for disjoint locations every set of bits but the full one
    is reachable (bit ``i`` set means "``l_i`` came after the last ``l(i+1)``", and only the
    full set would need a cycle of such orders), and two different sets differ in some bit
    ``i``, so an arrival in ``l_i`` is a violation after one and not after the other: the
    minimal deterministic monitor of this safety property has exactly ``2^n - 1`` states
    (docs/semantics.md). The size is therefore computed first and more than
    :data:`~assured.planning.automata.monitors.MAX_MONITOR_STATES` is refused at once with
    :class:`~assured.errors.GameTooLargeError`, instead of an exploration of minutes.
    """
    n = len(sets)
    disjoint = sum(len(s) for s in sets) == len(frozenset().union(*sets))
    if disjoint and n < 64 and (1 << n) - 1 > MAX_MONITOR_STATES:
        raise GameTooLargeError(
            f"the fairness of {name.removesuffix(' fairness')} over {n} locations needs a "
            f"monitor of 2^{n} - 1 = {(1 << n) - 1} states (each location remembers whether "
            "its successor came since its last visit), more than the limit of "
            f"{MAX_MONITOR_STATES}; give at most {MAX_MONITOR_STATES.bit_length() - 1} "
            "locations, or use patrol (no fairness) or sequenced_patrolling (a fixed order, "
            "n states)"
        )
    if n >= 64:
        raise GameTooLargeError(
            f"the fairness over {n} locations needs a monitor of up to 2^{n} states; give at "
            f"most {MAX_MONITOR_STATES.bit_length() - 1} locations"
        )

    def step(bits: int, hit: frozenset[int]) -> int | None:
        for i in hit:
            if bits >> i & 1 and (i + 1) % n not in hit:
                return None
        for i in range(n):
            if i in hit:
                bits |= 1 << i
            elif (i + 1) % n in hit:
                bits &= ~(1 << i)
        return bits

    return tabulate(name, sets, 0, step, {})


def fairness_conjuncts(name: str, sets: Sequence[frozenset[str]]) -> list[Monitor]:
    """The same safety as :func:`fairness_bits`, one monitor per conjunct
    ``[](l_i -> X(!l_i W l(i+1)%n))``: two states each (bit ``i`` alone).

    Their product is the exact monitor, but it is never built here: the independent checker
    steps each of them along the closed loop and meets only the combinations a controller
    reaches (for a controller of :func:`fairness_order`, at most n + 1). O(n) states in all.
    """
    n = len(sets)

    def conjunct(i: int) -> Monitor:
        # local set 0 is l_i, set 1 is l(i+1)%n (the same set when n == 1)
        def step(pending: bool, hit: frozenset[int]) -> bool | None:
            if 0 in hit:
                return None if pending and 1 not in hit else True
            return False if 1 in hit else pending

        return tabulate(f"{name} of location {i + 1}", [sets[i], sets[(i + 1) % n]], False,
                        step, {})

    return [conjunct(i) for i in range(n)]


def fairness_order(
    name: str, sets: Sequence[frozenset[str]], *, value: str | None = None
) -> Monitor:
    r"""The sound strengthening of fair visit and fair patrolling: arrivals in the locations
    follow the cyclic order ``l_k, l(k+1)%n, ...``; any other arrival in a location, or one
    that is in two locations at once, is a violation.

    Without ``value`` (fair patrolling) the first arrival may be in any location: the states are
    "none yet" and "the last one was ``l_k``", n + 1 states. With ``value`` (fair visit) the
    first arrival must be in ``l_1`` and ``value`` is "every location was visited" (the last
    one was reached after the others): the states are "the last one was ``l_k``" before and
    after that, and "none yet", 2n states. Every run that respects this order satisfies
    ``/\ [](l_i -> X(!l_i W l(i+1)%n))``: between two arrivals in ``l_i`` lies one in every
    other location, ``l(i+1)%n`` among them (docs/semantics.md). Only the O(n) reachable
    states are built, each with one entry per action class (at most n + 1): O(n^2) steps.
    """
    n = len(sets)
    free_start = value is None

    def step(state: tuple[int, bool], hit: frozenset[int]) -> tuple[int, bool] | None:
        last, done = state
        if not hit:
            return state
        if len(hit) != 1:
            return None
        (arrived,) = hit
        if not (free_start and last < 0) and arrived != (last + 1) % n:
            return None
        return (arrived, done or arrived == n - 1)

    values = {value: lambda s: s[1]} if value is not None else {}
    return tabulate(name, sets, (-1, False), step, values)


def visit_counter(
    name: str, actions: frozenset[str], times: int, *, value: str | None,
    at_most: bool,
) -> Monitor:
    """Saturating counter ``0..times`` of arrivals in a location (restricted avoidance).

    ``value`` (when given) is "``times`` arrivals so far"; with ``at_most`` an arrival beyond
    ``times`` is a violation. ``times + 1`` states, built as a counter: the table is written
    directly (state ``k`` is "k arrivals so far"), O(times), and it is already minimal (state
    ``k`` is the only one ``times - k`` arrivals away from the value or the violation), so it
    needs neither the exploration nor the refinement of :func:`tabulate`.
    """
    count = np.arange(times + 1, dtype=np.int64)
    arrived = np.minimum(count + 1, times)
    if at_most:
        arrived[times] = VIOLATION
    table: IntTable = np.column_stack([count, arrived]).astype(np.int64)
    values = {value: count == times} if value is not None else {}
    return Monitor(name, dict.fromkeys(sorted(actions), 1), table, 0, values)


# ==================================================================================================
# Goals on locations
# ==================================================================================================
def _goal(location: Location, monitors: list[Monitor], where: SourceLocation | None) -> Atom:
    """The state formula "just arrived in ``location``" for a GR(1) goal: the action atom of a
    cell, or the value of a region arrival monitor (added to ``monitors``)."""
    if isinstance(location, Region):
        if not any(m.values.keys() == {location.value} for m in monitors):
            monitors.append(region_monitor(location))
        return Atom(location.value, where=where)
    return Atom(arrive_label(*location), where=where)


def _names(locations: Sequence[Location]) -> str:
    return ", ".join(describe(loc) for loc in locations)


# ==================================================================================================
# Coverage
# ==================================================================================================
def visit(
    locations: Sequence[Location], *, ident: str = "visit", label: str | None = None,
    where: SourceLocation | None = None,
) -> CompiledPattern:
    """Visit: every location at least once. Template ``/\\ <> l_i``; one latch per location and
    the goal ``[]<> (all latches set)``."""
    locations = _locations("visit", locations)
    b = _Builder(where)
    template = b.all([b.eventually(b.arrival(loc)) for loc in locations])
    monitors = [
        latch(f"{ident} visited {describe(loc)}", arrivals(loc), f"{ident}.seen{i + 1}")
        for i, loc in enumerate(locations)
    ]
    goal = b.all([Atom(f"{ident}.seen{i + 1}") for i in range(len(locations))])
    return _result("visit", template, label=label, ident=ident, guarantees=[goal],
                   monitors=monitors, meaning=f"visit {_names(locations)}, each at least once")


def visit_any(
    locations: Sequence[Location], *, ident: str = "visit_any", label: str | None = None,
    where: SourceLocation | None = None,
) -> CompiledPattern:
    """Visit, "at least one of" variation: ``\\/ <> l_i``; one latch for all the locations."""
    locations = _locations("visit_any", locations)
    b = _Builder(where)
    template = b.any([b.eventually(b.arrival(loc)) for loc in locations])
    union = frozenset().union(*(arrivals(loc) for loc in locations))
    monitor = latch(f"{ident} visited one of {_names(locations)}", union, f"{ident}.seen")
    return _result("visit_any", template, label=label, ident=ident,
                   guarantees=[Atom(f"{ident}.seen")], monitors=[monitor],
                   meaning=f"visit at least one of {_names(locations)}")


def _sequence(b: _Builder, locations: Sequence[Location]) -> Formula:
    """``<>(l1 && <>(l2 && ... <> ln))``."""
    body = b.eventually(b.arrival(locations[-1]))
    for location in reversed(locations[:-1]):
        body = b.eventually(b.and_(b.arrival(location), body))
    return body


def _order(b: _Builder, locations: Sequence[Location]) -> list[Formula]:
    """``!l(i+1) U l_i`` for ``i < n``."""
    return [
        b.until(b.no(b.arrival(locations[i + 1])), b.arrival(locations[i]))
        for i in range(len(locations) - 1)
    ]


def sequenced_visit(
    locations: Sequence[Location], *, ident: str = "sequenced_visit", label: str | None = None,
    where: SourceLocation | None = None,
) -> CompiledPattern:
    """Sequenced visit: ``<>(l1 && <>(l2 && ... <> ln))``; counter 0..n, goal ``[]<> (k = n)``."""
    locations = _locations("sequenced_visit", locations)
    b = _Builder(where)
    monitor = sequence_counter(f"{ident} order", [arrivals(loc) for loc in locations],
                               f"{ident}.done")
    return _result("sequenced_visit", _sequence(b, locations), label=label, ident=ident,
                   guarantees=[Atom(f"{ident}.done")], monitors=[monitor],
                   meaning=f"visit {_names(locations)} in this order (other visits allowed)")


def ordered_visit(
    locations: Sequence[Location], *, ident: str = "ordered_visit", label: str | None = None,
    where: SourceLocation | None = None,
) -> CompiledPattern:
    """Ordered visit: sequenced visit ``&& /\\ (!l(i+1) U l_i)`` (disjoint locations); the order
    constraints are violations of the counter."""
    locations = _locations("ordered_visit", locations)
    _disjoint("ordered_visit", locations)
    b = _Builder(where)
    template = b.all([_sequence(b, locations), *_order(b, locations)])
    monitor = sequence_counter(f"{ident} order", [arrivals(loc) for loc in locations],
                               f"{ident}.done", ordered=True)
    return _result("ordered_visit", template, label=label, ident=ident,
                   guarantees=[Atom(f"{ident}.done")], monitors=[monitor],
                   meaning=f"visit {_names(locations)}, none before the previous one")


def strict_ordered_visit(
    locations: Sequence[Location], *, ident: str = "strict_ordered_visit",
    label: str | None = None, where: SourceLocation | None = None,
) -> CompiledPattern:
    """Strict ordered visit: ordered visit ``&& /\\ (!l_i U (l_i && X(!l_i U l(i+1))))``: no
    location is visited twice before the next one is reached."""
    locations = _locations("strict_ordered_visit", locations)
    _disjoint("strict_ordered_visit", locations)
    b = _Builder(where)
    strict = [
        b.until(
            b.no(b.arrival(locations[i])),
            b.and_(b.arrival(locations[i]), b.next(
                b.until(b.no(b.arrival(locations[i])), b.arrival(locations[i + 1]))
            )),
        )
        for i in range(len(locations) - 1)
    ]
    template = b.all([_sequence(b, locations), *_order(b, locations), *strict])
    monitor = sequence_counter(f"{ident} order", [arrivals(loc) for loc in locations],
                               f"{ident}.done", ordered=True, strict=True)
    return _result(
        "strict_ordered_visit", template, label=label, ident=ident,
        guarantees=[Atom(f"{ident}.done")], monitors=[monitor],
        meaning=f"visit {_names(locations)} in order, never twice before the next one",
    )


def _fairness(b: _Builder, locations: Sequence[Location]) -> list[Formula]:
    """``[](l_i -> X(!l_i W l(i+1)%n))`` for every ``i``."""
    n = len(locations)
    return [
        b.always(b.implies(b.arrival(locations[i]), b.next(
            b.weak_until(b.no(b.arrival(locations[i])), b.arrival(locations[(i + 1) % n]))
        )))
        for i in range(n)
    ]


def fair_visit(
    locations: Sequence[Location], *, ident: str = "fair_visit", label: str | None = None,
    where: SourceLocation | None = None, exact_locations: int = config.FAIR_EXACT_LOCATIONS,
) -> CompiledPattern:
    """Fair visit: ``/\\ <> l_i && /\\ [](l_i -> X(!l_i W l(i+1)%n))``: visit all, and none again
    before its successor. Up to ``exact_locations`` locations: latches plus the exact fairness
    bits; beyond, the strengthening of :func:`fairness_order` (``l_1`` first, then in cyclic
    order) with the goal "all visited", and the exact form kept as ``original``."""
    locations = _locations("fair_visit", locations)
    return _fair("fair_visit", locations, visit(locations, ident=ident, where=where),
                 ident=ident, label=label, where=where, exact_locations=exact_locations,
                 meaning=f"visit {_names(locations)}, none again before the next in turn")


def _fair(
    pattern: str, locations: Sequence[Location], base: CompiledPattern, *, ident: str,
    label: str | None, where: SourceLocation | None, exact_locations: int, meaning: str,
) -> CompiledPattern:
    """Fair visit or fair patrolling on top of ``base`` (the visit or the patrolling of the
    locations): its exact reading up to ``exact_locations`` locations, its strengthening beyond
    (the base's latches then give way to the value "all visited" of the counter)."""
    b = _Builder(where)
    template = b.all([base.template, *_fairness(b, locations)])
    sets = [arrivals(loc) for loc in locations]
    n = len(locations)
    if n <= exact_locations:
        bits = fairness_bits(f"{ident} fairness", sets)
        return _result(pattern, template, label=label, ident=ident,
                       guarantees=base.guarantees, monitors=[*base.monitors, bits],
                       meaning=meaning, reading=Reading(
                           EXACT, n, bits.num_states,
                           f"one bit per location, {bits.num_states} states"))
    visiting = pattern == "fair_visit"
    order = fairness_order(f"{ident} cyclic order", sets,
                           value=f"{ident}.done" if visiting else None)
    original = Objective(label or ident, (), base.guarantees, (), (), (
        *base.monitors, *fairness_conjuncts(f"{ident} fairness", sets)))
    start = "from the first location" if visiting else "from the first one reached"
    return _result(
        pattern, template, label=label, ident=ident,
        guarantees=[Atom(f"{ident}.done")] if visiting else base.guarantees,
        monitors=[order] if visiting else [*base.monitors, order], meaning=meaning,
        original=original, reading=Reading(
            STRENGTHENED, n, order.num_states,
            f"the locations in cyclic order {start}, {order.num_states} states"),
    )


# ==================================================================================================
# Surveillance
# ==================================================================================================
def patrolling(
    locations: Sequence[Location], *, ident: str = "patrolling", label: str | None = None,
    where: SourceLocation | None = None, pattern: str = "patrolling",
) -> CompiledPattern:
    """Patrolling: ``/\\ []<> l_i``, already GR(1): one guarantee per location."""
    locations = _locations(pattern, locations)
    b = _Builder(where)
    monitors: list[Monitor] = []
    goals = [_goal(location, monitors, where) for location in locations]
    template = b.all([b.always(b.eventually(b.arrival(loc))) for loc in locations])
    return _result(pattern, template, label=label, ident=ident, guarantees=goals,
                   monitors=monitors, meaning=f"visit {_names(locations)} again and again")


def patrolling_any(
    locations: Sequence[Location], *, ident: str = "patrolling_any", label: str | None = None,
    where: SourceLocation | None = None, pattern: str = "patrolling_any",
) -> CompiledPattern:
    """Patrolling, "at least one of": ``\\/ []<> l_i`` == ``[]<> (\\/ l_i)``, one guarantee."""
    locations = _locations(pattern, locations)
    b = _Builder(where)
    monitors: list[Monitor] = []
    goal = b.any([_goal(loc, monitors, where) for loc in locations])
    template = b.any([b.always(b.eventually(b.arrival(loc))) for loc in locations])
    return _result(pattern, template, label=label, ident=ident, guarantees=[goal],
                   monitors=monitors,
                   meaning=f"visit at least one of {_names(locations)} again and again")


def patrol(
    locations: Sequence[Location], *, ident: str = "patrol", label: str | None = None,
    where: SourceLocation | None = None,
) -> CompiledPattern:
    """Shorthand of :func:`patrolling` (the mission key ``patrol``)."""
    return patrolling(locations, ident=ident, label=label, where=where, pattern="patrol")


def patrol_any(
    locations: Sequence[Location], *, ident: str = "patrol_any", label: str | None = None,
    where: SourceLocation | None = None,
) -> CompiledPattern:
    """Shorthand of :func:`patrolling_any` (the mission key ``patrol_any``)."""
    return patrolling_any(locations, ident=ident, label=label, where=where, pattern="patrol_any")


def _rounds(
    pattern: str, locations: Sequence[Location], ident: str, label: str | None,
    where: SourceLocation | None, *, ordered: bool,
) -> CompiledPattern:
    locations = _locations(pattern, locations)
    if ordered:
        _disjoint(pattern, locations)
    b = _Builder(where)
    n = len(locations)
    parts = [b.always(_sequence(b, locations))]
    if ordered:
        parts += _order(b, locations)
        parts += [
            b.always(b.implies(b.arrival(locations[(i + 1) % n]), b.next(
                b.until(b.no(b.arrival(locations[(i + 1) % n])), b.arrival(locations[i]))
            )))
            for i in range(n)
        ]
    if pattern == "strict_ordered_patrolling":
        parts += [
            b.always(b.implies(b.arrival(locations[i]), b.next(
                b.until(b.no(b.arrival(locations[i])), b.arrival(locations[(i + 1) % n]))
            )))
            for i in range(n)
        ]
    monitor = cycle_counter(f"{ident} rounds", [arrivals(loc) for loc in locations],
                            f"{ident}.round", ordered=ordered)
    meaning = (
        f"visit {_names(locations)} in this order, round after round"
        + (", and no other order" if ordered else "")
    )
    return _result(pattern, b.all(parts), label=label, ident=ident,
                   guarantees=[Atom(f"{ident}.round")], monitors=[monitor], meaning=meaning)


def sequenced_patrolling(
    locations: Sequence[Location], *, ident: str = "sequenced_patrolling",
    label: str | None = None, where: SourceLocation | None = None,
) -> CompiledPattern:
    """Sequenced patrolling: ``[]<>(l1 && <>(l2 && ... <> ln))``; cyclic counter, goal
    ``[]<> round``. Locations may repeat (``[A, B, A]``)."""
    return _rounds("sequenced_patrolling", locations, ident, label, where, ordered=False)


def ordered_patrolling(
    locations: Sequence[Location], *, ident: str = "ordered_patrolling",
    label: str | None = None, where: SourceLocation | None = None,
) -> CompiledPattern:
    """Ordered patrolling: sequenced patrolling ``&& /\\ (!l(i+1) U l_i) &&
    /\\ [](l(i+1)%n -> X(!l(i+1)%n U l_i))`` (disjoint locations)."""
    return _rounds("ordered_patrolling", locations, ident, label, where, ordered=True)


def strict_ordered_patrolling(
    locations: Sequence[Location], *, ident: str = "strict_ordered_patrolling",
    label: str | None = None, where: SourceLocation | None = None,
) -> CompiledPattern:
    """Strict ordered patrolling: ordered patrolling ``&& /\\ [](l_i -> X(!l_i U l(i+1)%n))``.
    For disjoint locations it compiles to the same monitor as ordered patrolling: both already
    force the arrivals in the locations to follow the cycle exactly."""
    return _rounds("strict_ordered_patrolling", locations, ident, label, where, ordered=True)


def fair_patrolling(
    locations: Sequence[Location], *, ident: str = "fair_patrolling", label: str | None = None,
    where: SourceLocation | None = None, exact_locations: int = config.FAIR_EXACT_LOCATIONS,
) -> CompiledPattern:
    """Fair patrolling: ``/\\ []<> l_i && /\\ [](l_i -> X(!l_i W l(i+1)%n))``. Up to
    ``exact_locations`` locations: the goals and the exact fairness bits; beyond, the goals and
    the strengthening of :func:`fairness_order` (cyclic order from whichever location comes
    first), with the exact form kept as ``original``."""
    locations = _locations("fair_patrolling", locations)
    return _fair(
        "fair_patrolling", locations, patrolling(locations, ident=ident, where=where),
        ident=ident, label=label, where=where, exact_locations=exact_locations,
        meaning=f"visit {_names(locations)} again and again, none twice before the next in turn",
    )


# ==================================================================================================
# Avoidance
# ==================================================================================================
def _union(b: _Builder, locations: Sequence[Location]) -> Formula:
    """``l1 || l2 || ...`` flattened over the cells of every location."""
    return b.any([b.atom(a) for loc in locations for a in _ordered_arrivals(loc)])


def _ordered_arrivals(location: Location) -> list[str]:
    if isinstance(location, Region):
        return [arrive_label(*c) for c in location.cells]
    return [arrive_label(*location)]


def global_avoidance(
    locations: Sequence[Location], *, ident: str = "global_avoidance", label: str | None = None,
    where: SourceLocation | None = None, pattern: str = "global_avoidance",
) -> CompiledPattern:
    """Global avoidance: ``[] !l`` for ``l`` the union of the locations (one safety formula)."""
    locations = _locations(pattern, locations)
    b = _Builder(where)
    template = b.always(b.no(_union(b, locations)))
    return _result(pattern, template, label=label, ident=ident, safety=[template],
                   meaning=f"never enter {_names(locations)}")


def global_avoidance_any(
    locations: Sequence[Location], *, ident: str = "global_avoidance_any",
    label: str | None = None, where: SourceLocation | None = None,
    pattern: str = "global_avoidance_any",
) -> CompiledPattern:
    """Global avoidance, "at least one of": ``\\/ [] !l_i`` (safety)."""
    locations = _locations(pattern, locations)
    b = _Builder(where)
    template = b.any([b.always(b.no(b.arrival(loc))) for loc in locations])
    return _result(pattern, template, label=label, ident=ident, safety=[template],
                   meaning=f"never enter at least one of {_names(locations)}")


def avoid(
    locations: Sequence[Location], *, ident: str = "avoid", label: str | None = None,
    where: SourceLocation | None = None,
) -> CompiledPattern:
    """Shorthand of :func:`global_avoidance` (the mission key ``avoid``)."""
    return global_avoidance(locations, ident=ident, label=label, where=where, pattern="avoid")


def avoid_any(
    locations: Sequence[Location], *, ident: str = "avoid_any", label: str | None = None,
    where: SourceLocation | None = None,
) -> CompiledPattern:
    """Shorthand of :func:`global_avoidance_any` (the mission key ``avoid_any``)."""
    return global_avoidance_any(locations, ident=ident, label=label, where=where,
                                pattern="avoid_any")


def _release_latch(
    ident: str, p: Formula, fluents: Mapping[str, Fluent]
) -> tuple[Monitor, Formula]:
    """The latch "p has held" (``<> p``) and its goal atom."""
    value = f"{ident}.released"
    return compile_cosafety(Eventually(p), fluents, f"{ident} <>({p})", value), Atom(value)


def past_avoidance(
    locations: Sequence[Location], until: Condition, *, fluents: Mapping[str, Fluent] = {},
    ident: str = "past_avoidance", label: str | None = None,
    where: SourceLocation | None = None,
) -> CompiledPattern:
    """Past avoidance: ``!l U p`` — keep out of ``l`` until ``p``, and ``p`` must come. Safety
    ``!l W p`` and a latch set by ``p`` with the goal ``[]<> latch``."""
    locations = _locations("past_avoidance", locations)
    b = _Builder(where)
    p = b.condition(until)
    outside = b.no(_union(b, locations))
    latch_monitor, goal = _release_latch(ident, p, fluents)
    return _result(
        "past_avoidance", b.until(outside, p), label=label, ident=ident,
        safety=[b.weak_until(outside, p)], guarantees=[goal], monitors=[latch_monitor],
        meaning=f"keep out of {_names(locations)} until {p}, which must happen",
    )


def past_avoidance_any(
    locations: Sequence[Location], until: Condition, *, fluents: Mapping[str, Fluent] = {},
    ident: str = "past_avoidance_any", label: str | None = None,
    where: SourceLocation | None = None,
) -> CompiledPattern:
    """Past avoidance, "at least one of": ``\\/ (!l_i U p)`` == ``\\/ (!l_i W p) && <> p``."""
    locations = _locations("past_avoidance_any", locations)
    b = _Builder(where)
    p = b.condition(until)
    template = b.any([b.until(b.no(b.arrival(loc)), p) for loc in locations])
    safety = b.any([b.weak_until(b.no(b.arrival(loc)), p) for loc in locations])
    latch_monitor, goal = _release_latch(ident, p, fluents)
    return _result(
        "past_avoidance_any", template, label=label, ident=ident, safety=[safety],
        guarantees=[goal], monitors=[latch_monitor],
        meaning=f"keep out of at least one of {_names(locations)} until {p}, which must happen",
    )


def future_avoidance(
    trigger: Condition, locations: Sequence[Location], *, ident: str = "future_avoidance",
    label: str | None = None, where: SourceLocation | None = None,
) -> CompiledPattern:
    """Future avoidance: ``[](c -> [] !l)`` — once ``c`` has held, never enter ``l`` (safety)."""
    locations = _locations("future_avoidance", locations)
    b = _Builder(where)
    c = b.condition(trigger)
    template = b.always(b.implies(c, b.always(b.no(_union(b, locations)))))
    return _result("future_avoidance", template, label=label, ident=ident, safety=[template],
                   meaning=f"once {c} has happened, never enter {_names(locations)}")


def future_avoidance_any(
    trigger: Condition, locations: Sequence[Location], *,
    ident: str = "future_avoidance_any", label: str | None = None,
    where: SourceLocation | None = None,
) -> CompiledPattern:
    """Future avoidance, "at least one of": ``\\/ [](c -> [] !l_i)`` (safety)."""
    locations = _locations("future_avoidance_any", locations)
    b = _Builder(where)
    c = b.condition(trigger)
    template = b.any([
        b.always(b.implies(c, b.always(b.no(b.arrival(loc))))) for loc in locations
    ])
    return _result(
        "future_avoidance_any", template, label=label, ident=ident, safety=[template],
        meaning=f"once {c} has happened, never enter at least one of {_names(locations)}",
    )


def _times(what: str, times: int, least: int) -> None:
    if isinstance(times, bool) or not isinstance(times, int) or times < least:
        raise InputError(f"{what} needs times >= {least}, got {times!r}")


def _nested_visits(b: _Builder, here: Formula, count: int) -> Formula:
    """``<>(l && X <>(l && ... X <> l))`` with ``count`` nested ``l`` (``here``)."""
    body = b.eventually(here)
    for _ in range(count - 1):
        body = b.eventually(b.and_(here, b.next(body)))
    return body


def lower_restricted_avoidance(
    location: Location, times: int, *, ident: str = "lower_restricted_avoidance",
    label: str | None = None, where: SourceLocation | None = None,
) -> CompiledPattern:
    """At least ``times`` visits: template ``<>(l && X <>(l && ...))`` (``times`` nested ``l``);
    a saturating visit counter with the goal ``[]<> (count = times)``. (Under the weak ``X`` the
    template alone already holds after one visit when ``l`` is its whole alphabet; the compiled
    form asks for the intended ``times`` visits, which implies it.)"""
    _times("lower_restricted_avoidance", times, 1)
    b = _Builder(where)
    here = b.arrival(location)
    counter = visit_counter(f"{ident} visits", arrivals(location), times,
                            value=f"{ident}.enough", at_most=False)
    return _result(
        "lower_restricted_avoidance", _nested_visits(b, here, times), label=label, ident=ident,
        guarantees=[Atom(f"{ident}.enough")], monitors=[counter],
        meaning=f"visit {describe(location)} at least {times} time(s)",
    )


def exact_restricted_avoidance(
    location: Location, times: int, *, ident: str = "exact_restricted_avoidance",
    label: str | None = None, where: SourceLocation | None = None,
) -> CompiledPattern:
    """Exactly ``times`` visits: template ``!l U (l && X(!l U (l && ... X [] !l)))`` with
    ``times`` copies of ``l``; a visit counter whose ``times + 1``-th visit is a violation and the
    goal ``[]<> (count = times)``."""
    _times("exact_restricted_avoidance", times, 1)
    b = _Builder(where)
    here = b.arrival(location)
    body = b.until(b.no(here), b.and_(here, b.next(b.always(b.no(here)))))
    for _ in range(times - 1):
        body = b.until(b.no(here), b.and_(here, b.next(body)))
    counter = visit_counter(f"{ident} visits", arrivals(location), times,
                            value=f"{ident}.enough", at_most=True)
    return _result(
        "exact_restricted_avoidance", body, label=label, ident=ident,
        guarantees=[Atom(f"{ident}.enough")], monitors=[counter],
        meaning=f"visit {describe(location)} exactly {times} time(s)",
    )


def upper_restricted_avoidance(
    location: Location, times: int, *, ident: str = "upper_restricted_avoidance",
    label: str | None = None, where: SourceLocation | None = None,
) -> CompiledPattern:
    """At most ``times`` visits: template ``!<>(l && X <>(l && ...))`` with ``times + 1`` nested
    ``l``; a visit counter whose ``times + 1``-th visit is a violation (safety only)."""
    _times("upper_restricted_avoidance", times, 0)
    b = _Builder(where)
    here = b.arrival(location)
    counter = visit_counter(f"{ident} visits", arrivals(location), times, value=None,
                            at_most=True)
    return _result(
        "upper_restricted_avoidance", b.no(_nested_visits(b, here, times + 1)), label=label,
        ident=ident, monitors=[counter],
        meaning=f"visit {describe(location)} at most {times} time(s)",
    )


# ==================================================================================================
# Triggers
# ==================================================================================================
def _reaction(
    pattern: str, template: Callable[[_Builder, Formula, Formula], Formula], meaning: str,
    trigger: Condition, reaction: Condition, ident: str | None, label: str | None,
    where: SourceLocation | None,
) -> CompiledPattern:
    b = _Builder(where)
    p, r = b.condition(trigger), b.condition(reaction)
    formula = template(b, p, r)
    return _result(pattern, formula, label=label, ident=ident or pattern, safety=[formula],
                   meaning=meaning.format(p=p, r=r))


def instantaneous_reaction(
    trigger: Condition, reaction: Condition, *, ident: str | None = None,
    label: str | None = None, where: SourceLocation | None = None,
) -> CompiledPattern:
    """Instantaneous reaction ``[](p -> r)``: whenever ``p`` holds, ``r`` holds too (safety)."""
    return _reaction("instantaneous_reaction",
                     lambda b, p, r: b.always(b.implies(p, r)),
                     "whenever {p}, also {r}", trigger, reaction, ident, label, where)


def prompt_reaction(
    trigger: Condition, reaction: Condition, *, ident: str | None = None,
    label: str | None = None, where: SourceLocation | None = None,
) -> CompiledPattern:
    """Prompt reaction ``[](p -> X r)``: after ``p``, ``r`` at the next action of the formula's
    alphabet (safety)."""
    return _reaction("prompt_reaction",
                     lambda b, p, r: b.always(b.implies(p, b.next(r))),
                     "after {p}, {r} next", trigger, reaction, ident, label, where)


def bound_reaction(
    trigger: Condition, reaction: Condition, *, ident: str | None = None,
    label: str | None = None, where: SourceLocation | None = None,
) -> CompiledPattern:
    """Bound reaction ``[](p <-> r)``: ``r`` exactly when ``p`` (safety)."""
    return _reaction("bound_reaction",
                     lambda b, p, r: b.always(b.iff(p, r)),
                     "{r} exactly when {p}", trigger, reaction, ident, label, where)


def bound_delay(
    trigger: Condition, reaction: Condition, *, ident: str | None = None,
    label: str | None = None, where: SourceLocation | None = None,
) -> CompiledPattern:
    """Bound delay ``[](p <-> X r)``: ``r`` next exactly when ``p`` now (safety)."""
    return _reaction("bound_delay",
                     lambda b, p, r: b.always(b.iff(p, b.next(r))),
                     "{r} next exactly after {p}", trigger, reaction, ident, label, where)


def delayed_reaction(
    trigger: Condition, reaction: Condition, *, fluents: Mapping[str, Fluent] = {},
    ident: str = "delayed_reaction", label: str | None = None,
    where: SourceLocation | None = None,
) -> CompiledPattern:
    """Delayed reaction ``[](p -> <> r)``: every ``p`` is answered by a later (or simultaneous)
    ``r``; a pending bit (:func:`assured.planning.automata.monitors.compile_response`) and the goal
    ``[]<> !pending``."""
    b = _Builder(where)
    p, r = b.condition(trigger), b.condition(reaction)
    value = f"{ident}.pending"
    monitor = compile_response(p, r, fluents, f"{ident} pending", value)
    return _result(
        "delayed_reaction", b.always(b.implies(p, b.eventually(r))), label=label, ident=ident,
        guarantees=[b.no(Atom(value))], monitors=[monitor],
        meaning=f"after {p}, {r} sooner or later",
    )


def occupancy_fluent(name: str, location: Location, grid: Grid) -> Fluent:
    """"The robot's last arrival was in ``location``": ``<{at.c : c in l}, {at.c : c not in l},
    start in l>`` over the free cells of ``grid`` (a failed move changes nothing: the robot is
    back where it was)."""
    inside = arrivals(location)
    cells = location.cells if isinstance(location, Region) else (location,)
    others = frozenset(arrive_label(*c) for c in grid.free_cells()) - inside
    return Fluent(name, inside, others, grid.start in cells)


def wait(
    location: Location, until: Condition, *, grid: Grid, fluents: Mapping[str, Fluent] = {},
    ident: str = "wait", label: str | None = None, where: SourceLocation | None = None,
) -> CompiledPattern:
    """Wait ``l U p``: the robot remains in ``l`` (it arrives nowhere else) until ``p``, and ``p``
    must happen. ``l`` is the fluent of :func:`occupancy_fluent`; safety ``l W p`` and a latch
    set by ``p`` with the goal ``[]<> latch``."""
    b = _Builder(where)
    p = b.condition(until)
    inside = occupancy_fluent(f"{ident}.inside", location, grid)
    known = {**fluents, inside.name: inside}
    latch_monitor, goal = _release_latch(ident, p, known)
    stays = b.atom(inside.name)
    return _result(
        "wait", b.until(stays, p), label=label, ident=ident, safety=[b.weak_until(stays, p)],
        guarantees=[goal], monitors=[latch_monitor], fluents=[inside],
        meaning=f"stay in {describe(location)} until {p}, which must happen",
    )


# ==================================================================================================
# The paper's alert zone, and failing moves
# ==================================================================================================
def alert_fluent(where: SourceLocation | None = None) -> Fluent:
    """``Alert = <{alert.on}, {alert.off}, false>``."""
    return Fluent(ALERT, frozenset({ALERT_ON}), frozenset({ALERT_OFF}), False, where=where)


def alert_in(
    zone: Collection[Cell], grid: Grid, *, ident: str = "alert_in", label: str | None = None,
    where: SourceLocation | None = None,
) -> CompiledPattern:
    """Prompt reaction of the paper's worked example: the alert is on exactly while in the zone.

    ``InAlertZone = <{at.c : c in Z}, {go.c : c not in Z}, start in Z>``,
    ``OutOfAlertZone = <{at.c : c not in Z}, {go.c : c in Z}, start not in Z>``,
    ``Alert = <{alert.on}, {alert.off}, false>`` and the safety formula
    ``[]((InAlertZone && !Alert) -> X alert.on) && []((OutOfAlertZone && Alert) -> X alert.off)``,
    one formula as the paper's phi3, so that ``X`` means the next motion or alert action.
    """
    free = grid.free_cells()
    inside = [c for c in free if c in zone]
    outside = [c for c in free if c not in zone]
    start_inside = grid.start in zone

    def actions(label_of: Callable[[int, int], str], cells: Iterable[Cell]) -> frozenset[str]:
        return frozenset(label_of(*c) for c in cells)

    in_zone = Fluent(IN_ZONE, actions(arrive_label, inside), actions(move_label, outside),
                     start_inside, where=where)
    out_of_zone = Fluent(OUT_OF_ZONE, actions(arrive_label, outside), actions(move_label, inside),
                         not start_inside, where=where)
    b = _Builder(where)
    turn_on = b.always(b.implies(b.and_(b.atom(IN_ZONE), b.no(b.atom(ALERT))),
                                 b.next(b.atom(ALERT_ON))))
    turn_off = b.always(b.implies(b.and_(b.atom(OUT_OF_ZONE), b.atom(ALERT)),
                                  b.next(b.atom(ALERT_OFF))))
    formula = b.and_(turn_on, turn_off)
    return _result("alert_in", formula, label=label, ident=ident, safety=[formula],
                   fluents=[in_zone, out_of_zone, alert_fluent(where)],
                   meaning="alert on while in the alert zone, off outside it")


def move_progress(
    grid: Grid, *, other_actions: Collection[str] = (), ident: str = "can_fail",
    label: str | None = None, where: SourceLocation | None = None,
) -> CompiledPattern:
    """The environment assumption of ``can_fail`` motion: retried moves do not fail forever.

    ``MoveFailed = <{fail.c}, {at.c} + other_actions, false>`` over the free cells, and the
    assumption ``[]<> !MoveFailed``. ``other_actions`` are the controllable actions that are not
    moves (``alert.on``, ``alert.off``): ``MoveFailed`` says "the last failed move has not been
    followed by an arrival or by anything but another attempt". The assumption thus says that
    the environment cannot make every move fail forever while the robot keeps retrying, and the
    controller cannot falsify it on its own:

    * by never moving, ``MoveFailed`` stays false (with ``[]<> at.*`` instead the controller
      would win by idling: the classic vacuity);
    * by idling after a failure, ``other_actions`` clear it (with only ``{at.c}`` clearing it,
      one failure would let the controller toggle the alert forever and win without its goals).

    The price: a controller that relies on the assumption retries without doing anything else
    in between.
    """
    free = grid.free_cells()
    clear = frozenset(arrive_label(*c) for c in free) | frozenset(other_actions)
    fluent = Fluent(MOVE_FAILED, frozenset(fail_label(*c) for c in free), clear, False,
                    where=where)
    b = _Builder(where)
    assumption = b.no(b.atom(MOVE_FAILED))
    return _result("move_progress", b.always(b.eventually(assumption)), label=label,
                   ident=ident, assumptions=[assumption], fluents=[fluent],
                   meaning="a move that is retried again and again does not fail forever")


# ==================================================================================================
# Regions in formulas, and the wider fragment of raw formulas
# ==================================================================================================
def expand_regions(formula: Formula, regions: Mapping[str, Region]) -> Formula:
    """``formula`` with every atom that names a region replaced by its arrival event
    (``at.c1 || at.c2 || ...``), keeping source locations. Linear in the formula."""
    if isinstance(formula, Atom):
        region = regions.get(formula.name)
        return _Builder(formula.where).arrival(region) if region is not None else formula
    if isinstance(formula, Const):
        return formula
    kids = formula.children()
    new = tuple(expand_regions(k, regions) for k in kids)
    if all(a is b for a, b in zip(new, kids, strict=True)):
        return formula
    w = formula.where
    if isinstance(formula, Not):
        return Not(new[0], where=w)
    if isinstance(formula, Next):
        return Next(new[0], where=w)
    if isinstance(formula, Always):
        return Always(new[0], where=w)
    if isinstance(formula, Eventually):
        return Eventually(new[0], where=w)
    for kind in (And, Or, Implies, Iff, Until, WeakUntil):
        if isinstance(formula, kind):
            return kind(new[0], new[1], where=w)
    raise TypeError(f"not a formula node: {formula!r}")  # pragma: no cover


def compile_formula(
    formula: Formula, kind: analysis.Kind, fluents: Mapping[str, Fluent], *, label: str,
    ident: str,
) -> Objective:
    """A raw formula as an objective: :func:`assured.planning.logic.analysis.classify`, then one
    monitor per liveness part of the wider fragment (value ``<ident>.done`` for a co-safety
    formula and ``[]<>`` of one, ``<ident>.pending`` for a response; suffixed ``_j`` when there
    are several).

    Raises :class:`~assured.errors.UnsupportedFormulaError` as ``classify`` does."""
    parts = analysis.classify(formula, kind)
    monitors: list[Monitor] = []
    guarantees = list(parts.guarantees)
    assumptions = list(parts.assumptions)
    for j, live in enumerate(parts.liveness):
        name = ident if len(parts.liveness) == 1 else f"{ident}_{j + 1}"
        goal: Formula
        if live.kind == "response":
            assert live.trigger is not None
            value = f"{name}.pending"
            monitors.append(compile_response(live.trigger, live.body, fluents,
                                             f"{name} {live.formula}", value))
            goal = Not(Atom(value), where=live.formula.where)
        else:
            value = f"{name}.done"
            monitors.append(compile_cosafety(live.body, fluents, f"{name} {live.formula}", value,
                                             recurrent=live.kind == "recurrence"))
            goal = Atom(value, where=live.formula.where)
        (assumptions if live.role == "assumption" else guarantees).append(goal)
    return Objective(label, parts.safety, tuple(guarantees), tuple(assumptions), (),
                     tuple(monitors))
