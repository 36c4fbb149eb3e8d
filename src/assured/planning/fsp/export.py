"""A YAML mission written as MTSA's FSP (issue 5, the round trip): ``assured export --fsp``.

:func:`mission_to_fsp` prints the :class:`~assured.planning.game.problem.ControlProblem` of a
mission
as an FSP specification that MTSA reads and that :func:`assured.planning.fsp.load_fsp` reads back
into the same game (the same verdict, the same number of game states, bisimilar controllers):

* the environment (:func:`assured.planning.environment.robot_environment`) as indexed processes:
  ``Motion = Rest[r][c]`` with one guarded alternative per direction (``when (r > 0 &&
  !Blocked(r-1, c)) go[r-1][c] -> Moving[r-1][c]``) and ``Moving[r][c] = (at[r][c] ->
  Rest[r][c])`` (with ``fail[r][c]`` back to the origin when moves can fail), the obstacles as
  one function ``Blocked(r, c)``, the alert module as ``(alert.on -> alert.off -> ...)``. The text
  grows with the number of obstacles, not with the grid: a 32 x 32 grid is a page;
* the fluents (``fluent F = <{..}, {..}> initially 0``), with cell labels folded into ranges
  (``at[2..3][Col]``; obstacle cells, whose actions never happen, may be covered by a range);
* each mission entry in file order, under a comment with its label and its pattern's FLTL
  template: safety formulas as ``ltl_property``, goals and assumptions ``[]<> p`` as ``assert``
  (``p`` is what MTSA's ``liveness`` and ``assumption`` read);
* the deterministic monitors of mission patterns (counters, latches, arrival bits): a value that
  a goal reads becomes a fluent when it is one (it is set, cleared or left alone by each action
  whatever the monitor's state); a monitor with safety violations, or with more states than its
  fluents tell apart, is also printed as a ``property`` process listed under ``safety``.
  A value that depends on the monitor's state (a visit counter at n, a round just completed) has
  no FSP form, since MTSA's goals read fluents only: the entry is named in an
  :class:`~assured.errors.InputError`;
* ``controllerSpec`` and ``controller ||C = (Env)~{Spec}.``

Cost: linear in the size of the formulas, O(|Q| |C|) per monitor of |Q| states and |C| action
classes, O(rows x cols) per printed set of cell actions, and one rebuild of the environment (to
check that it is the robot environment of the mission).
"""

from __future__ import annotations

import re
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import PurePath

import numpy as np

from assured.errors import InputError
from assured.planning.automata.automaton import VIOLATION, Monitor
from assured.planning.automata.labels import ALERT_OFF, ALERT_ON, bracketed
from assured.planning.automata.lts import LTS
from assured.planning.game.problem import Objective
from assured.planning.logic.formula import (
    Fluent,
    Formula,
    atoms,
    render,
)
from assured.planning.mission.compiler import Mission
from assured.planning.mission.environment import cell_of_action, robot_environment
from assured.workspace.grid import NEIGHBOUR_STEPS, Cell, Grid

__all__ = ["mission_to_fsp"]

_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
#: Names an FSP formula would read as something else (operators, keywords, constants).
_RESERVED = frozenset({
    "X", "U", "W", "STOP", "END", "ERROR", "true", "false", "forall", "exists", "when", "if",
    "then", "else", "const", "range", "set", "def", "fluent", "assert", "ltl_property",
    "constraint", "property", "minimal", "deterministic", "controller", "heuristic",
    "controllerSpec", "checkCompatibility", "check", "compatibility", "initially",
})
#: Words of entry labels (``mission[0] patrol``) left out of the names made from them.
_LABEL_WORDS = ("mission", "formulas", "capabilities")
#: Actions whose two numeric parts are a cell: they fold into ``go[r1..r2][c1..c2]``.
_CELL_FAMILIES = ("go", "at", "fail")


def mission_to_fsp(mission: Mission) -> str:
    """The FSP text of ``mission`` (MTSA's syntax), which :func:`load_fsp` reads back into the
    same control game.

    Raises :class:`InputError` when the mission's environment is not the robot environment of its
    grid and capabilities, or when an entry compiles to a monitor value that no fluent expresses
    (the message names the entry).
    """
    return _Writer(mission).text()


# ==================================================================================================
# Names and labels
# ==================================================================================================
class _Names:
    """One pool for the names of sets, processes, fluents and assertions, so that no two
    definitions share a name (``ltl_property`` names are both processes and assertions)."""

    def __init__(self) -> None:
        self.taken: set[str] = set()

    def claim(self, name: str) -> str:
        self.taken.add(name)
        return name

    def fresh(self, base: str) -> str:
        """``base``, or ``base_2``, ``base_3``... whichever is free first."""
        name, k = base, 1
        while name in self.taken or name in _RESERVED:
            k += 1
            name = f"{base}_{k}"
        return self.claim(name)


def _camel(text: str, default: str) -> str:
    """``arrived.dock`` -> ``ArrivedDock``; ``mission[2] fair_visit`` -> ``FairVisit2``;
    ``fair_visit_0.seen.1`` -> ``FairVisit0Seen1`` (``default`` when no letter is left)."""
    words = [w for w in re.findall(r"[A-Za-z]+|[0-9]+", text) if w not in _LABEL_WORDS]
    while words and words[0].isdigit():  # a name starts with a letter: leading numbers go last
        words.append(words.pop(0))
        if all(w.isdigit() for w in words):
            break
    name = "".join(w[:1].upper() + w[1:] for w in words)
    return name if name[:1].isalpha() else default + name


def _index_text(low: int, high: int, size: int, full: str) -> str:
    if low == 0 and high == size - 1 and size > 1:
        return f"[{full}]"
    return f"[{low}]" if low == high else f"[{low}..{high}]"


def _rectangles(cells: set[Cell], spare: set[Cell], rows: int, cols: int
                ) -> list[tuple[int, int, int, int]]:
    """Rectangles ``(r1, r2, c1, c2)`` covering ``cells`` and nothing outside ``cells | spare``.

    Each row is split into the maximal runs of columns in ``cells | spare`` that hold a cell of
    ``cells``; runs with the same columns in consecutive rows are merged. O(rows x cols).
    """
    found: list[tuple[int, int, int, int]] = []
    open_runs: dict[tuple[int, int], int] = {}
    for r in range(rows + 1):
        runs: set[tuple[int, int]] = set()
        c = 0
        while r < rows and c < cols:
            start, wanted = c, False
            while c < cols and ((r, c) in cells or (r, c) in spare):
                wanted = wanted or (r, c) in cells
                c += 1
            if wanted:
                runs.add((start, c - 1))
            c = max(c, start + 1)
        for span in [s for s in open_runs if s not in runs]:
            found.append((open_runs.pop(span), r - 1, *span))
        for span in runs:
            open_runs.setdefault(span, r)
    return sorted(found)


class _EntryNames:
    """Names of the definitions of one mission entry: ``Patrol0``, or ``Patrol0_1``,
    ``Patrol0_2``... when it has several."""

    def __init__(self, names: _Names, base: str, count: int) -> None:
        self.names = names
        self.base = base
        self.count = count
        self.serial = 0

    def next(self) -> str:
        self.serial += 1
        return self.names.fresh(self.base if self.count == 1 else f"{self.base}_{self.serial}")


@dataclass(frozen=True)
class _Labels:
    """How actions are printed: bracketed, cell actions folded over the grid."""

    grid: Grid
    #: cells whose actions never happen (obstacles): a folded range may cover them
    spare: frozenset[Cell]

    def items(self, actions: Iterable[str], *, exact: bool = False) -> list[str]:
        """The set items naming exactly ``actions`` (plus spare cells' actions unless ``exact``):
        ``go[0][Col]``, ``at[2..3][1]``, ``alert.on``."""
        by_family: dict[str, set[Cell]] = defaultdict(set)
        others: list[str] = []
        for action in dict.fromkeys(actions):
            cell = cell_of_action(action)
            if cell is None or not self._inside(cell):
                others.append(action)
            else:
                by_family[action.split(".")[0]].add(cell)
        spare = set() if exact else set(self.spare)
        grid = self.grid
        items: list[str] = []
        for family in sorted(by_family, key=_family_order):
            for r1, r2, c1, c2 in _rectangles(by_family[family], spare, grid.rows, grid.cols):
                items.append(family + _index_text(r1, r2, grid.rows, "Row")
                             + _index_text(c1, c2, grid.cols, "Col"))
        return items + [bracketed(a) for a in sorted(others)]

    def braced(self, actions: Iterable[str], *, exact: bool = False) -> str:
        return "{" + ", ".join(self.items(actions, exact=exact)) + "}"

    def _inside(self, cell: Cell) -> bool:
        return 0 <= cell[0] < self.grid.rows and 0 <= cell[1] < self.grid.cols


def _family_order(family: str) -> int:
    return _CELL_FAMILIES.index(family)


def _render(formula: Formula, names: Mapping[str, str]) -> str:
    """MTSA text of ``formula``: fluents by their FSP names, actions bracketed (``at[1][2]``);
    binary operands parenthesised (:func:`assured.planning.logic.formula.render`, without
    recursion)."""
    return render(formula, lambda name: names.get(name) or bracketed(name))


# ==================================================================================================
# Monitors
# ==================================================================================================
@dataclass(frozen=True)
class _MonitorForm:
    """How one monitor is printed: fluents for the values goals read, maybe a property process."""

    monitor: Monitor
    reachable: list[int]
    fluents: dict[str, Fluent]  # value name -> fluent (named after the value, renamed later)
    others: bool  # whether some fluent or the process needs "every other action" (class 0)
    process: bool


def _reachable(monitor: Monitor) -> list[int]:
    """Monitor states reachable from the initial one, breadth first (over every class)."""
    seen = {monitor.initial}
    order = [monitor.initial]
    for state in order:
        for target in monitor.table[state].tolist():
            if target != VIOLATION and target not in seen:
                seen.add(target)
                order.append(target)
    return order


def _class_actions(monitor: Monitor) -> dict[int, list[str]]:
    grouped: dict[int, list[str]] = defaultdict(list)
    for action, klass in monitor.classes.items():
        grouped[klass].append(action)
    return grouped


def _as_fluent(monitor: Monitor, value: str, reachable: Sequence[int], alphabet: Sequence[str]
               ) -> Fluent | None:
    """The fluent equal to ``value`` on every run, or None when the value depends on the state.

    A class of actions initiates the fluent when it leads every reachable state to a state where
    the value holds, terminates it when it leads every one to a state where it does not, and
    leaves it unchanged when the value is the same before and after; anything else has no
    fluent. O(|Q| |C|)."""
    holds = monitor.values[value]
    table = monitor.table
    states = np.array(reachable, dtype=np.int64)
    grouped = _class_actions(monitor)
    initiating: list[str] = []
    terminating: list[str] = []
    for klass in range(monitor.num_classes):
        targets = table[states, klass]
        ok = targets != VIOLATION
        if not ok.any():
            continue
        before = holds[states[ok]]
        after = holds[targets[ok]]
        if np.array_equal(before, after):
            continue
        actions = grouped[klass] if klass else [a for a in alphabet if a not in monitor.classes]
        if after.all():
            initiating += actions
        elif not after.any():
            terminating += actions
        else:
            return None
    return Fluent(value, frozenset(initiating), frozenset(terminating),
                  bool(holds[monitor.initial]))


def _class_zero_moves(monitor: Monitor, reachable: Sequence[int]) -> bool:
    """Whether actions the monitor does not list (class 0) change its state somewhere."""
    return any(int(monitor.table[q, 0]) != q for q in reachable)


# ==================================================================================================
# The writer
# ==================================================================================================
class _Writer:
    """Builds the FSP text of one mission, section by section."""

    def __init__(self, mission: Mission) -> None:
        self.mission = mission
        self.problem = mission.problem
        self.grid = mission.grid
        self.capabilities = mission.capabilities
        self.environment = self._checked_environment()
        self.used = _used_actions(self.environment)
        # cells none of whose actions can happen (obstacles, free cells out of reach): a range
        # printed in a set may cover them
        used_cells = {cell_of_action(a) for a in self.used}
        self.labels = _Labels(self.grid, frozenset(
            cell for cell in self.grid.cells() if cell not in used_cells
        ))
        self.alphabet = self.environment.actions
        # one pool of names; a user fluent keeps its name unless FSP would misread it
        self.names = _Names()
        self.fluent_names: dict[str, str] = {}
        # entries that share a fluent (one region patrolled by two entries) each list it: it is
        # defined once
        unique: dict[str, Fluent] = {}
        for fluent in self.problem.fluents:
            if unique.setdefault(fluent.name, fluent) != fluent:
                raise InputError(
                    f"two different fluents are both named {fluent.name!r}; rename one of them")
        self.fluents = tuple(unique.values())
        for fluent in self.fluents:
            if _IDENTIFIER.match(fluent.name) and fluent.name not in _RESERVED:
                self.fluent_names[fluent.name] = self.names.claim(fluent.name)
        for fluent in self.fluents:
            if fluent.name not in self.fluent_names:
                self.fluent_names[fluent.name] = self.names.fresh(_camel(fluent.name, "F"))
        self.motion_name = self.names.fresh("Motion")
        self.alert_name = self.names.fresh("AlertModule")
        self.env_name = self.names.fresh("Env")
        self.spec_name = self.names.fresh("Mission")
        self.controller_name = self.names.fresh("C")
        self.monitor_forms = self._monitor_forms()
        #: FSP names of the monitor values that become fluents
        self.value_names: dict[str, str] = {}
        for form in self.monitor_forms:
            for value in form.fluents:
                if value not in self.value_names:  # a value two entries read is named once
                    self.value_names[value] = self.names.fresh(_camel(value, "V"))
        #: the set of every action, declared when a set says "every other action", or is empty
        #: (``Alphabet \ Alphabet``: MTSA's sets have at least one element)
        self.alphabet_set = self.names.fresh("Alphabet")
        self.defined_values: set[str] = set()  # monitor values whose fluent is written
        self.alphabet_used = False
        self.safety_entries: list[str] = []
        self.liveness_entries: list[str] = []
        self.assumption_entries: list[str] = []

    # -- checks -----------------------------------------------------------------------------------
    def _checked_environment(self) -> LTS:
        """The problem's environment, after checking it is the robot environment of the mission
        (the export rebuilds it from the grid and the capabilities)."""
        env = self.problem.environment
        rebuilt = robot_environment(
            self.grid, motion=self.capabilities.motion, alert=self.capabilities.alert,
            can_fail=self.capabilities.can_fail,
        )
        same = (
            env.actions == rebuilt.actions and env.num_states == rebuilt.num_states
            and env.initial == rebuilt.initial and env.controllable == rebuilt.controllable
            and np.array_equal(env.src, rebuilt.src) and np.array_equal(env.act, rebuilt.act)
            and np.array_equal(env.dst, rebuilt.dst)
        )
        if not same:
            raise InputError(
                f"{self.mission.source}: the environment of mission '{self.mission.name}' is not "
                "the robot environment of its grid and capabilities, so it has no FSP form here; "
                "export missions read with load_mission"
            )
        return env

    def _entry_of(self, monitor: Monitor) -> str:
        for objective in self.problem.objectives:
            if any(m is monitor for m in objective.monitors):
                return objective.label
        return f"the monitor '{monitor.name}'"

    def _monitor_forms(self) -> list[_MonitorForm]:
        read = set().union(*(atoms(f) for f in (*self.problem.guarantees,
                                                 *self.problem.assumptions)))
        forms: list[_MonitorForm] = []
        for monitor in self.problem.monitors:
            reachable = _reachable(monitor)
            fluents: dict[str, Fluent] = {}
            for value in sorted(set(monitor.values) & read):
                fluent = _as_fluent(monitor, value, reachable, self.alphabet)
                if fluent is None:
                    raise InputError(
                        f"{self.mission.source}: {self._entry_of(monitor)} cannot be exported to "
                        f"FSP: its goal reads '{value}', a value of the monitor "
                        f"'{monitor.name}' that depends on the monitor's state, not only on the "
                        "last action, so no fluent expresses it (MTSA's liveness and assumption "
                        "entries read fluents and actions only); drop the entry, or write the "
                        "goal with fluents and formulas, to export the mission"
                    )
                fluents[value] = fluent
            violates = any(
                VIOLATION in monitor.table[q].tolist() for q in reachable
            )
            vectors = {tuple(bool(monitor.values[v][q]) for v in fluents) for q in reachable}
            process = violates or len(vectors) < len(reachable)
            others = any(
                f.alphabet - set(monitor.classes) for f in fluents.values()
            ) or (process and _class_zero_moves(monitor, reachable))
            forms.append(_MonitorForm(monitor, reachable, fluents, others, process))
        return forms

    # -- the text ---------------------------------------------------------------------------------
    def text(self) -> str:
        body = [self._environment(), self._fluents(), *self._objectives(), self._spec()]
        sections = [self._header(), self._grid(), *body]  # the grid declares what body uses
        return "\n\n".join(s for s in sections if s) + "\n"

    def _set(self, actions: Iterable[str], *, exact: bool = False) -> str:
        """A set of actions in braces; the empty set as ``Alphabet \\ Alphabet``. ``exact``:
        no range covers an action that is not in ``actions`` (see :meth:`_Labels.items`)."""
        items = self.labels.items(actions, exact=exact)
        if items:
            return "{" + ", ".join(items) + "}"
        self.alphabet_used = True
        return f"{self.alphabet_set} \\ {self.alphabet_set}"

    def _others(self) -> str:
        self.alphabet_used = True
        return self.alphabet_set

    def _header(self) -> str:
        mission = self.mission
        lines = [
            f"// {mission.name}",
            f"// Exported by assured from {PurePath(mission.source).name} (assured export --fsp):"
            " MTSA's FSP,",
            "// read back by 'assured synth FILE.lts' into the same control game.",
        ]
        return "\n".join(lines)

    def _grid(self) -> str:
        grid = self.grid
        lines = [
            f"const Rows = {grid.rows}",
            f"const Cols = {grid.cols}",
            "range Row = 0..Rows-1",
            "range Col = 0..Cols-1",
        ]
        if grid.obstacles and self.capabilities.motion:
            count = len(grid.obstacles)
            lines += ["", f"// the {count} obstacle{'s' if count > 1 else ''}, by row: no move "
                      "enters a cell where Blocked holds",
                      f"def Blocked(r, c) = {_blocked_expression(grid.obstacles)}"]
        if self.alphabet_used:
            lines += ["", "// every action (those of obstacle cells never happen)",
                      f"set {self.alphabet_set} = {self._family_set()}"]
        return "\n".join(lines)

    def _family_set(self) -> str:
        items = []
        if self.capabilities.motion:
            items += ["go[Row][Col]", "at[Row][Col]"]
            if self.capabilities.can_fail:
                items.append("fail[Row][Col]")
        if self.capabilities.alert:
            items += [ALERT_ON, ALERT_OFF]
        return "{" + ", ".join(items) + "}"

    def _environment(self) -> str:
        parts: list[str] = []
        components: list[str] = []
        if self.capabilities.motion:
            parts.append(self._motion())
            components.append(self.motion_name)
        if self.capabilities.alert:
            name = self.alert_name
            parts.append(
                "// the alert module: alert.on and alert.off alternate, both controllable\n"
                f"{name} = (alert.on -> alert.off -> {name})."
            )
            components.append(name)
        parts.append(f"||{self.env_name} = ({' || '.join(components)}).")
        return "\n\n".join(parts)

    def _motion(self) -> str:
        grid = self.grid
        name = self.motion_name
        can_fail = self.capabilities.can_fail
        blocked = bool(grid.obstacles)
        bounds = {(-1, 0): "r > 0", (1, 0): "r < Rows-1", (0, -1): "c > 0", (0, 1): "c < Cols-1"}
        alternatives: list[tuple[str, str]] = []
        for dr, dc in NEIGHBOUR_STEPS:
            row = "r" if dr == 0 else f"r{dr:+d}"
            col = "c" if dc == 0 else f"c{dc:+d}"
            guard = bounds[(dr, dc)] + (f" && !Blocked({row}, {col})" if blocked else "")
            target = (f"Moving[r][c][{row}][{col}]" if can_fail else f"Moving[{row}][{col}]")
            alternatives.append((f"when ({guard})", f"go[{row}][{col}] -> {target}"))
        width = max(len(g) for g, _ in alternatives)
        choice = "\n".join(
            ("  " if k else "") + " " * 19 + ("|" if k else "") + f"{g:<{width}} {a}"
            for k, (g, a) in enumerate(alternatives)
        )
        choice = choice.lstrip()
        start = f"Rest[{grid.start[0]}][{grid.start[1]}]"
        if can_fail:
            moving = ("Moving[r:Row][c:Col][tr:Row][tc:Col] = (at[tr][tc] -> Rest[tr][tc]\n"
                      "                                      |fail[tr][tc] -> Rest[r][c])")
            comment = ("// motion: go[r][c] (controllable), then at[r][c] or fail[r][c] "
                       "(uncontrollable,\n// the robot stays where it was); no other go in "
                       "between")
        else:
            moving = "Moving[r:Row][c:Col] = (at[r][c] -> Rest[r][c])"
            comment = ("// motion: go[r][c] (controllable), then at[r][c] (uncontrollable); no "
                       "other go in between")
        unreachable = self._silent_motion_actions()
        extension = f"\n  + {self.labels.braced(unreachable, exact=True)}" if unreachable else ""
        if unreachable:
            comment += ("\n// (the alphabet also holds the actions of the free cells the robot "
                        "cannot reach)")
        body = f"Rest[r:Row][c:Col] = ({choice}),"
        return f"{comment}\n{name} = {start},\n{body}\n{moving}{extension}."

    def _silent_motion_actions(self) -> list[str]:
        """Motion actions of the environment that label no reachable transition (the actions of
        free cells the robot cannot reach): FSP keeps them in the alphabet with ``+{..}``."""
        return [a for a in self.environment.actions
                if a not in self.used and cell_of_action(a) is not None]

    def _fluents(self) -> str:
        lines = ["// fluents"] if self.fluents else []
        for fluent in self.fluents:
            lines.append(self._fluent(self.fluent_names[fluent.name], fluent))
        return "\n".join(lines)

    def _fluent(self, name: str, fluent: Fluent) -> str:
        """``fluent F = <{..}, {..}> initially 0``. An action in both sets initiates (as in
        assured), so it is left out of the terminating set: MTSA wants the sets disjoint."""
        initiating = self._set(fluent.initiating)
        terminating = self._set(fluent.terminating - fluent.initiating)
        return (f"fluent {name} = <{initiating}, {terminating}> "
                f"initially {1 if fluent.initial else 0}")

    # -- mission entries ---------------------------------------------------------------------------
    def _groups(self) -> list[Objective]:
        """The problem's entries (one per mission entry); one group for all when the objectives
        do not add up to the problem (a problem assembled by hand)."""
        problem = self.problem
        objectives = problem.objectives
        if (
            tuple(f for o in objectives for f in o.safety) == problem.safety
            and tuple(f for o in objectives for f in o.guarantees) == problem.guarantees
            and tuple(f for o in objectives for f in o.assumptions) == problem.assumptions
            and tuple(m for o in objectives for m in o.monitors) == problem.monitors
        ):
            return list(objectives)
        return [Objective("the mission", problem.safety, problem.guarantees,
                          problem.assumptions, (), problem.monitors)]

    def _objectives(self) -> list[str]:
        templates = {p.label: p.template for p in self.mission.patterns}
        readings = dict(self.mission.readings)
        forms = {id(f.monitor): f for f in self.monitor_forms}
        names = {**self.fluent_names, **self.value_names}
        sections: list[str] = []
        for objective in self._groups():
            lines = [f"// {objective.label}"]
            template = templates.get(objective.label)
            if template is not None:
                lines.append(f"//   template: {_render(template, names)}")
            if objective.label in readings:  # a strengthening is written as what is solved
                lines.append(f"//   reading: {readings[objective.label].describe()}")
            entry = _EntryNames(self.names, _camel(objective.label, "Entry"), sum(
                len(part) for part in (objective.safety, objective.guarantees,
                                       objective.assumptions)
            ) + sum(forms[id(m)].process for m in objective.monitors))
            for formula in objective.safety:
                name = entry.next()
                lines.append(f"ltl_property {name} = {_render(formula, names)}")
                self.safety_entries.append(name)
            for monitor in objective.monitors:
                lines += self._monitor(forms[id(monitor)], entry)
            for formula in objective.guarantees:
                name = entry.next()
                lines.append(f"assert {name} = {_render(formula, names)}")
                self.liveness_entries.append(name)
            for formula in objective.assumptions:
                name = entry.next()
                lines.append(f"assert {name} = {_render(formula, names)}")
                self.assumption_entries.append(name)
            sections.append("\n".join(lines))
        return sections

    def _monitor(self, form: _MonitorForm, entry: _EntryNames) -> list[str]:
        """A monitor's value fluents and, when it needs one, its ``property`` process."""
        monitor = form.monitor
        # two entries may read the same monitor value (one region patrolled twice): the same
        # deterministic monitor, whose fluent is defined once
        fresh_values = {value: fluent for value, fluent in form.fluents.items()
                        if value not in self.defined_values}
        self.defined_values.update(fresh_values)
        if not fresh_values and not form.process:  # nothing new to say
            return []
        listed = frozenset(monitor.classes)
        lines = [f"// monitor: {monitor.name}"]
        others: str | None = None
        if form.others:
            others = self.names.fresh(_camel(monitor.name, "Monitor") + "Others")
            items = self.labels.items(listed, exact=True)
            lines.append(f"set {others} = {self._others()} \\ {{{', '.join(items)}}}")
        for value, fluent in fresh_values.items():
            lines.append(self._monitor_fluent(self.value_names[value], fluent, listed, others))
        if form.process:
            name = entry.next()
            lines += self._property(name, form, others)
            self.safety_entries.append(name)
        return lines

    def _monitor_fluent(self, name: str, fluent: Fluent, listed: frozenset[str],
                        others: str | None) -> str:
        """A monitor value as a fluent; "every other action" (class 0) is the others set.

        Both sets are printed exactly: the others set holds the actions of obstacle cells, so a
        range that covered one of them on the other side would make the two sets overlap."""
        def part(actions: frozenset[str]) -> str:
            own = actions & listed
            if actions - listed:  # class 0 is in this set: all the unlisted actions
                assert others is not None
                if not own:
                    return others
                return f"{{{others}, {', '.join(self.labels.items(own, exact=True))}}}"
            return self._set(own, exact=True)

        return (f"fluent {name} = <{part(fluent.initiating)}, {part(fluent.terminating)}> "
                f"initially {1 if fluent.initial else 0}")

    def _property(self, name: str, form: _MonitorForm, others: str | None) -> list[str]:
        """The monitor as a ``property`` process: state ``Qk`` per reachable state, every listed
        action that does not violate it leads on; the violating ones are left out (FSP sends
        them to ERROR)."""
        monitor = form.monitor
        number = {q: k for k, q in enumerate(form.reachable)}
        grouped = _class_actions(monitor)
        zero_moves = others is not None and _class_zero_moves(monitor, form.reachable)
        used: set[str] = set()
        lines = [f"property {name} = Q0,"]
        for k, q in enumerate(form.reachable):
            by_target: dict[int, list[str]] = defaultdict(list)
            for klass in range(1, monitor.num_classes):
                target = int(monitor.table[q, klass])
                if target != VIOLATION:
                    by_target[number[target]] += grouped[klass]
            # exact: a spare cell's action folded into two choices of one state would make the
            # property nondeterministic (two transitions on one label), which FSP refuses
            choices = [f"{self.labels.braced(actions, exact=True)} -> Q{t}"
                       if len(self.labels.items(actions, exact=True)) > 1
                       else f"{self.labels.items(actions, exact=True)[0]} -> Q{t}"
                       for t, actions in sorted(by_target.items())]
            for actions in by_target.values():
                used.update(actions)
            zero = int(monitor.table[q, 0])
            if zero_moves and zero != VIOLATION:
                choices.append(f"{{{others}}} -> Q{number[zero]}")
            end = "," if k < len(form.reachable) - 1 else ""
            one_line = " | ".join(choices)
            body = (
                "STOP" if not choices
                else f"({one_line})" if len(one_line) <= 80
                else "(" + "\n          | ".join(choices) + ")"
            )
            lines.append(f"    Q{k} = {body}{end}")
        silent = [a for a in monitor.classes if a not in used]
        if silent:
            lines[-1] += f"\n    + {self.labels.braced(silent, exact=True)}"
        lines[-1] += "."
        return lines

    # -- the controller ----------------------------------------------------------------------------
    def _spec(self) -> str:
        spec, controller = self.spec_name, self.controller_name
        controllable = [a for a in self.alphabet if a in self.environment.controllable]
        lines = [f"controllerSpec {spec} = {{"]
        for key, entries in (("safety", self.safety_entries),
                             ("assumption", self.assumption_entries),
                             ("liveness", self.liveness_entries)):
            if entries:
                lines.append(f"    {key} = {{{', '.join(entries)}}}")
        lines.append(f"    controllable = {self._set(controllable)}")
        lines.append("}")
        lines += ["", f"controller ||{controller} = ({self.env_name})~{{{spec}}}."]
        return "\n".join(lines)


def _used_actions(env: LTS) -> frozenset[str]:
    """The actions on transitions out of reachable states of ``env``. O(|S| + |->|)."""
    alive = np.zeros(env.num_states, dtype=bool)
    alive[env.reachable_states()] = True
    return frozenset(env.actions[a] for a in np.unique(env.act[alive[env.src]]).tolist())


def _blocked_expression(obstacles: Iterable[Cell]) -> str:
    """``r == 1 && c >= 1 && c <= 2 || r == 2 && c == 3``: one term per run of obstacles in a row,
    rows one per line."""
    by_row: dict[int, list[int]] = defaultdict(list)
    for r, c in sorted(obstacles):
        by_row[r].append(c)
    terms: list[str] = []
    for r, cols in sorted(by_row.items()):
        runs: list[tuple[int, int]] = []
        for c in cols:
            if runs and c == runs[-1][1] + 1:
                runs[-1] = (runs[-1][0], c)
            else:
                runs.append((c, c))
        parts = [f"c == {a}" if a == b else f"c >= {a} && c <= {b}" for a, b in runs]
        inner = parts[0] if len(parts) == 1 else "(" + " || ".join(
            p if "&&" not in p else f"({p})" for p in parts) + ")"
        terms.append(f"r == {r} && {inner}")
    return "\n                 || ".join(terms)
