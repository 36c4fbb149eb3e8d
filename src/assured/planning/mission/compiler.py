"""Mission files (paper, Sect. "User Specification"): a YAML description compiled into a
:class:`~assured.planning.game.problem.ControlProblem`.

The user names the workspace, the robot's capabilities and the mission in terms of the paper's
patterns (patrol, global avoidance, prompt reaction to an alert zone), and may add fluents and raw
FLTL formulas with MTSA's semantics. The file::

    name: Patrol two locations, avoid obstacles, alert in the bottom rows
    workspace: {rows: 4, cols: 5, cell_mm: 400, cell_px: 60, start: [0, 0], obstacles: [[1, 2]]}
    capabilities: [motion, alert]          # or [{motion: {can_fail: true}}, alert]
    fluents:
      AtBot: {on: [at.1.0], off: [go.0.0], initially: false}
    regions: {dock: [[3, 3], [3, 4]]}      # named sets of cells, usable as locations
    mission:
      - patrol: [[0, 0], [3, 4]]            # []<> at.0.0, []<> at.3.4
      - avoid: [[0, 3]]                     # [] !at.0.3
      - alert_in: {rows: [2, 3]}            # prompt reaction: alert on inside, off outside
      - sequenced_patrolling: [[0, 0], dock, [0, 2]]
      - delayed_reaction: {if: "alert.on", then: dock}
      - upper_restricted_avoidance: {location: [2, 0], times: 2}
    formulas: {safety: ["[] !at.0.4"], goals: ["[]<> at.1.1"], assumptions: []}

Every pattern of the catalogue (:mod:`assured.planning.mission.patterns`) is an entry whose key is
the pattern's name in snake case; ``patrol``, ``patrol_any``, ``avoid``, ``avoid_any`` and
``alert_in`` are shorthands. A location is a cell ``[r, c]`` or a region name; a condition
(``if``, ``then``, ``until``) is a cell, or text: an action, a fluent (``Alert`` with the alert
capability), a region, or a boolean combination of them.

Every pattern is declared once in :mod:`assured.planning.mission.registry`, which generates the
schema of mission entries and tells this compiler how to compile each. Reading happens in three
passes, each linear in the size of the file:

1. :mod:`~assured.planning.mission.source`: the YAML text is composed so that every value keeps
   its line and column;
2. :mod:`~assured.planning.mission.schema`: the plain data is checked against the declared
   shapes, which forbid unknown keys; :mod:`~assured.planning.mission.messages` words every
   problem at the YAML node it came from;
3. this module: the validated file is compiled: cells are checked against the grid, each mission
   entry becomes one :class:`~assured.planning.game.problem.Objective` (by its pattern's compile
   function), raw formulas are parsed at their real position in the file, classified and their
   names resolved against the environment.

Every problem raises :class:`~assured.errors.MissionError` whose message starts with
``file:line:column: key.path[i]:`` and says what is wrong and how to fix it.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path, PurePath
from typing import Literal

import yaml

from assured import config
from assured.errors import (
    FormulaSyntaxError,
    InputError,
    MissionError,
    SourceLocation,
    WorkspaceError,
    caret_excerpt,
)
from assured.planning.automata.labels import arrive_label, normalise_label
from assured.planning.game.problem import ControlProblem, Objective
from assured.planning.logic import analysis, parser
from assured.planning.logic.formula import (
    Always,
    Atom,
    Fluent,
    Formula,
    Not,
    Or,
    atoms,
    conjuncts,
)
from assured.planning.mission import patterns, registry
from assured.planning.mission.environment import robot_environment
from assured.planning.mission.messages import validation_error
from assured.planning.mission.patterns import CompiledPattern, Reading, Region
from assured.planning.mission.registry import Entry, Policy
from assured.planning.mission.schema import EntrySpec, MissionSpec, SchemaError, ZoneSpec
from assured.planning.mission.source import Document, KeyPath, compose, format_path
from assured.textfile import looks_like_fsp
from assured.workspace.grid import Cell, Grid

__all__ = [
    "ALERT_FLUENT",
    "IN_ZONE_FLUENT",
    "OUT_OF_ZONE_FLUENT",
    "WORKED_EXAMPLE",
    "Capabilities",
    "Mission",
    "load_mission",
    "parse_mission",
]

#: The paper's worked example written with patterns (for the examples in the docstrings).
WORKED_EXAMPLE = """\
name: worked example
workspace: {rows: 2, cols: 3, start: [0, 0]}
capabilities: [motion, alert]
mission:
  - patrol: [[0, 0], [1, 2]]
  - avoid: [[0, 2]]
  - alert_in: {rows: [1]}
"""

#: Fluents that ``alert_in`` defines; a user fluent may not take these names when it is used.
ALERT_FLUENT = patterns.ALERT
IN_ZONE_FLUENT = patterns.IN_ZONE
OUT_OF_ZONE_FLUENT = patterns.OUT_OF_ZONE

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_QUOTED_CELL = re.compile(r"^\s*\[\s*\d+\s*,\s*\d+\s*\]\s*$")


# ==================================================================================================
# Public types
# ==================================================================================================
@dataclass(frozen=True)
class Capabilities:
    """What the robot can do (paper, Sect. "Assumptions"): move (possibly failing) and alert."""

    motion: bool = True
    alert: bool = False
    can_fail: bool = False

    def names(self) -> list[str]:
        """``["motion", "alert"]``, as a mission file lists them (for display)."""
        found: list[str] = []
        if self.motion:
            found.append("motion (can fail)" if self.can_fail else "motion")
        if self.alert:
            found.append("alert")
        return found


@dataclass(frozen=True)
class Mission:
    """A validated mission: the workspace, the capabilities and the compiled control problem.

    ``patrol_cells``, ``avoid_cells`` and ``alert_cells`` are for display: the cells of the
    patrolling / global avoidance / ``alert_in`` entries (region locations of patrols excluded,
    avoided regions included), plus cells that raw formulas patrol (``[]<> at.r.c``) or avoid
    (``[] !at.r.c``). The alert zone holds every cell of the entry, obstacles included; the
    fluents only use its free cells. ``regions`` maps each region name to its cells (obstacles
    included); ``patterns`` holds the compiled mission entries, in file order, with their FLTL
    templates. ``patrol_targets`` are what one patrol round visits: one set of cells per
    patrolled location (a cell, or the free cells of a region: arriving in any of them visits
    it; a ``*_any`` entry is one target of all its locations), in file order, raw formulas'
    ``[]<> at.r.c`` last.
    """

    name: str
    source: str
    grid: Grid
    capabilities: Capabilities
    problem: ControlProblem
    patrol_cells: frozenset[Cell]
    avoid_cells: frozenset[Cell]
    alert_cells: frozenset[Cell]
    obstacles: frozenset[Cell]
    regions: Mapping[str, frozenset[Cell]] = field(default_factory=dict)
    patterns: tuple[CompiledPattern, ...] = ()
    patrol_targets: tuple[frozenset[Cell], ...] = ()
    #: where some entry was compiled to a sound strengthening (``problem`` is what synthesis
    #: solves), the problem with every entry in its exact form; None when ``problem`` is exact
    exact_problem: ControlProblem | None = None

    @property
    def checked_problem(self) -> ControlProblem:
        """The mission as written, every entry exact: what a controller is checked against."""
        return self.exact_problem or self.problem

    @property
    def readings(self) -> tuple[tuple[str, Reading], ...]:
        """``(entry label, reading)`` of each entry with two readings (fair visit and fair
        patrolling), in file order."""
        return tuple((p.label, p.reading) for p in self.patterns if p.reading is not None)

    def read_exactly(self) -> Mission:
        """This mission with ``problem`` the exact one (for an explanation of a verdict that was
        decided on the exact problem)."""
        return replace(self, problem=self.checked_problem, exact_problem=None)

    @property
    def strengthened(self) -> tuple[CompiledPattern, ...]:
        """The entries compiled to their sound strengthening."""
        return tuple(p for p in self.patterns if p.original is not None)


def load_mission(
    path: str | Path, *, obstacles: Iterable[Cell] | None = None, start: Cell | None = None,
    fair_exact_locations: int = config.FAIR_EXACT_LOCATIONS,
) -> Mission:
    """Read and compile the mission file at ``path`` (see :func:`parse_mission`).

    A file that cannot be read is a :class:`MissionError` that says why:

    >>> load_mission("missions/no_such_mission.yaml")
    Traceback (most recent call last):
    ...
    assured.errors.MissionError: missions/no_such_mission.yaml: no such mission file; check the path
    """
    file = Path(path)
    source = str(path)
    try:
        raw = file.read_bytes()
    except FileNotFoundError:
        raise MissionError(f"{source}: no such mission file; check the path") from None
    except IsADirectoryError:
        raise MissionError(f"{source}: is a directory, not a mission file") from None
    except OSError as err:
        raise MissionError(f"{source}: cannot read the mission file ({err.strerror})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = raw[: err.start].count(b"\n") + 1
        column = err.start - (raw.rfind(b"\n", 0, err.start) + 1) + 1
        raise MissionError(
            f"{source}:{line}:{column}: the file is not UTF-8 text (byte 0x{raw[err.start]:02x}); "
            "save it as UTF-8"
        ) from None
    if looks_like_fsp(text):
        raise MissionError(
            f"{source}: this is an FSP specification (MTSA's language), not a YAML mission; this "
            "command needs a YAML mission (its grid, cells and regions); `assured synth` and "
            "`assured check` read FSP specifications"
        )
    return parse_mission(text, source, obstacles=obstacles, start=start,
                         fair_exact_locations=fair_exact_locations)


def parse_mission(
    text: str, source: str, *, obstacles: Iterable[Cell] | None = None,
    start: Cell | None = None, fair_exact_locations: int = config.FAIR_EXACT_LOCATIONS,
) -> Mission:
    """Validate and compile a mission written in YAML; ``source`` names it in error messages.

    Linear in the length of the text plus the size of the environment LTS (which is linear in
    the number of free cells). Raises :class:`MissionError` (an :class:`InputError`) for any
    problem, with file, line, column and key path. ``obstacles``, when given, replaces the
    file's ``workspace.obstacles`` (the simulation plans with the obstacles the camera found);
    ``start``, when given, replaces ``workspace.start`` (a run planned again mid-way starts
    where the robot stands). Fair visit and fair patrolling over more than
    ``fair_exact_locations`` locations compile their sound strengthening (``Mission.readings``).

    The paper's worked example (rows 0..1, columns 0..2), written with patterns:

    >>> print(WORKED_EXAMPLE)
    name: worked example
    workspace: {rows: 2, cols: 3, start: [0, 0]}
    capabilities: [motion, alert]
    mission:
      - patrol: [[0, 0], [1, 2]]
      - avoid: [[0, 2]]
      - alert_in: {rows: [1]}
    <BLANKLINE>
    >>> mission = parse_mission(WORKED_EXAMPLE, "example.yaml")
    >>> [p.label for p in mission.patterns]
    ['mission[0] patrol', 'mission[1] avoid', 'mission[2] alert_in']
    >>> [str(goal) for goal in mission.problem.guarantees]
    ['at.0.0', 'at.1.2']
    >>> sorted(mission.alert_cells), mission.problem.environment.num_states
    ([(1, 0), (1, 1), (1, 2)], 24)

    A cell outside the grid is an error at its line and column, with the fix:

    >>> parse_mission(WORKED_EXAMPLE.replace("[1, 2]]", "[2, 2]]"), "example.yaml")
    ... # doctest: +NORMALIZE_WHITESPACE
    Traceback (most recent call last):
    ...
    assured.errors.MissionError: example.yaml:5:22: mission[0].patrol[1]: patrol cell (2, 2) is
    outside the 2 x 3 grid (rows 0..1, cols 0..2)
          - patrol: [[0, 0], [2, 2]]
                             ^
    """
    document = compose(text, source)
    schema = registry.mission_schema()
    try:
        spec = schema.validate(document.data)
    except SchemaError as err:
        raise validation_error(document, err.problems) from None
    workspace = spec.workspace
    if obstacles is not None:
        workspace = workspace.replace(obstacles=sorted((int(r), int(c)) for r, c in obstacles))
    if start is not None:
        workspace = workspace.replace(start=(int(start[0]), int(start[1])))
    if workspace is not spec.workspace:
        spec = spec.replace(workspace=workspace)
    return _Compiler(document, spec, fair_exact_locations).compile()


# ==================================================================================================
# Pass 3: compilation
# ==================================================================================================
_KINDS: dict[str, Literal["safety", "goal", "assumption"]] = {
    "safety": "safety", "goals": "goal", "assumptions": "assumption",
}

class _Compiler:
    """Compiles a validated :class:`MissionSpec` into a :class:`Mission`.

    Linear in the number of cells named by the file plus the size of the environment.
    """

    def __init__(self, document: Document, spec: MissionSpec,
                 fair_exact_locations: int = config.FAIR_EXACT_LOCATIONS) -> None:
        self.fair_exact_locations = fair_exact_locations
        self.document = document
        self.spec = spec
        self.source = document.source
        self.capabilities = self.read_capabilities()
        self.grid = self.read_grid()
        self.environment = robot_environment(
            self.grid, motion=self.capabilities.motion, alert=self.capabilities.alert,
            can_fail=self.capabilities.can_fail,
        )
        self.actions = frozenset(self.environment.actions)
        #: Index of the (only) alert_in entry, if any: it reserves the alert fluents' names.
        self.alert_entry = next(
            (i for i, e in enumerate(spec.mission) if e.kind == "alert_in"), None
        )
        self.zone_cells: set[Cell] = set()

    def error(self, path: KeyPath, message: str, *, key: bool = False) -> MissionError:
        return self.document.error(path, message, key=key)

    def where(self, path: KeyPath) -> SourceLocation:
        return self.document.location(path)

    # -- the whole file -------------------------------------------------------------------------
    def compile(self) -> Mission:
        """Every entry, fluent and formula in file order; the first problem found raises."""
        user_fluents = self.user_fluents()
        self.regions = self.read_regions({f.name for f in user_fluents})
        #: Fluents that conditions and formulas may read: the user's, the alert (with the alert
        #: capability, unless the user defines their own) and those of the alert_in entry.
        self.known: dict[str, Fluent] = {f.name: f for f in user_fluents}
        builtin: dict[str, Fluent] = {}
        if self.capabilities.alert and ALERT_FLUENT not in self.known:
            builtin[ALERT_FLUENT] = patterns.alert_fluent()
        compiled: dict[int, CompiledPattern] = {}
        specs = [registry.find(entry.kind) for entry in self.spec.mission]
        # early entries first (the alert zone): the others' conditions may read their fluents
        for index, entry in enumerate(self.spec.mission):
            if getattr(specs[index], "early", False):
                compiled[index] = self.pattern(("mission", index, entry.kind), entry)
                for fluent in compiled[index].fluents:
                    self.known.setdefault(fluent.name, fluent)
        self.builtin = {n: f for n, f in builtin.items() if n not in self.known}
        self.known.update(self.builtin)
        self.used_builtin: set[str] = set()

        patrol: set[Cell] = set()
        avoid: set[Cell] = set()
        targets: list[frozenset[Cell]] = []
        for index, entry in enumerate(self.spec.mission):
            if index not in compiled:
                compiled[index] = self.pattern(("mission", index, entry.kind), entry)
            shows = getattr(specs[index], "shows", None)
            if shows == "patrolled":
                patrol |= self.cells_of(entry.value, regions=False)
                targets += self.visited_by(
                    entry.value, each=getattr(specs[index], "targets", "each") == "each")
            elif shows == "avoided":
                avoid |= self.cells_of(entry.value, regions=True)
        entries = tuple(compiled[i] for i in sorted(compiled))
        objectives = [c.objective for c in entries]
        for objective in self.formulas(self.known):
            objectives.append(objective)
            patrol.update(_patrolled_cells(objective.guarantees))
            targets += [frozenset({c}) for c in sorted(_patrolled_cells(objective.guarantees))]
            avoid.update(_avoided_cells(objective.safety))

        if not objectives:
            raise self.error(
                (), "the mission asks for nothing; add entries under 'mission:' "
                "(patrol, avoid, alert_in or another pattern) or formulas under 'formulas:'",
            )
        if self.capabilities.can_fail:
            objectives.insert(0, self.move_progress().objective)
        # a mission without a name is called after its file
        name = self.spec.name or PurePath(self.source).stem
        extra = tuple(self.builtin[n] for n in sorted(self.used_builtin))
        problem = ControlProblem.from_objectives(
            name, self.environment, tuple(objectives), (*user_fluents, *extra)
        )
        originals = {id(c.objective): c.original for c in entries if c.original is not None}
        exact_problem = ControlProblem.from_objectives(
            name, self.environment, tuple(originals.get(id(o), o) for o in objectives),
            (*user_fluents, *extra),
        ) if originals else None
        return Mission(
            name=name,
            source=self.source,
            grid=self.grid,
            capabilities=self.capabilities,
            problem=problem,
            patrol_cells=frozenset(patrol),
            avoid_cells=frozenset(avoid),
            alert_cells=frozenset(self.zone_cells),
            obstacles=self.grid.obstacles,
            regions={n: frozenset(c) for n, c in self.region_cells.items()},
            patterns=entries,
            patrol_targets=tuple(dict.fromkeys(targets)),
            exact_problem=exact_problem,
        )

    def visited_by(
        self, items: Sequence[tuple[int, int] | str], *, each: bool
    ) -> list[frozenset[Cell]]:
        """What a patrol of ``items`` visits in a round: each location (a cell, or a region's
        free cells, any of which is an arrival in it), or with ``each`` false one target of
        all of them (``patrol_any``)."""
        visits = [frozenset({(item[0], item[1])}) if not isinstance(item, str)
                  else frozenset(self.regions[item].cells) for item in items]
        return visits if each else [frozenset().union(*visits)]

    def cells_of(self, items: Sequence[tuple[int, int] | str], *, regions: bool) -> set[Cell]:
        """The cells of a list of locations (regions' cells too, with ``regions``), for
        ``assured show`` and the simulation."""
        found: set[Cell] = set()
        for item in items:
            if not isinstance(item, str):
                found.add((item[0], item[1]))
            elif regions:
                found |= set(self.regions[item].cells)
        return found

    # -- capabilities and workspace --------------------------------------------------------------
    def read_capabilities(self) -> Capabilities:
        seen: dict[str, int] = {}
        motion = alert = can_fail = False
        for index, item in enumerate(self.spec.capabilities):
            name = item.name
            if name in seen:
                raise self.error(
                    ("capabilities", index),
                    f"capability '{name}' is listed twice (also capabilities[{seen[name]}]); "
                    "keep one",
                )
            seen[name] = index
            if name == "motion":
                motion = True
                can_fail = item.motion is not None and item.motion.can_fail
            else:
                alert = True
        return Capabilities(motion=motion, alert=alert, can_fail=can_fail)

    def read_grid(self) -> Grid:
        workspace = self.spec.workspace
        probe = Grid(workspace.rows, workspace.cols)
        obstacles: dict[Cell, int] = {}
        for index, cell in enumerate(workspace.obstacles):
            path: KeyPath = ("workspace", "obstacles", index)
            self.inside(probe, path, cell, "obstacle")
            self.unique(obstacles, cell, index, path, "workspace.obstacles")
        self.inside(probe, ("workspace", "start"), workspace.start, "start cell")
        if workspace.start in obstacles:
            raise self.error(
                ("workspace", "start"),
                f"start cell {workspace.start} is an obstacle "
                f"(workspace.obstacles[{obstacles[workspace.start]}]); "
                "move the start or remove the obstacle",
            )
        try:
            return Grid(
                workspace.rows, workspace.cols, frozenset(obstacles), workspace.start,
                cell_mm=float(workspace.cell_mm), cell_px=workspace.cell_px,
            )
        except WorkspaceError as err:
            raise self.error(("workspace",), str(err)) from None

    def refuse_quoted_cell(self, path: KeyPath, value: str, *, arrival: bool) -> None:
        """A cell written in quotes ("[1, 2]") is text: say so, with a fix that is valid here
        (the cell without quotes, and with ``arrival`` its arrival event, which conditions take
        but lists of locations do not; or that the cell is off the grid)."""
        if not _QUOTED_CELL.match(value):
            return
        row, col = (int(part) for part in value.strip()[1:-1].split(","))
        if not self.grid.contains((row, col)):
            raise self.error(path, f"{value!r} is text, not a cell, and the cell ({row}, {col}) "
                             f"would be outside {self.grid.describe_bounds()}; give a cell "
                             "inside it, without quotes")
        event = f" or name its arrival ({arrive_label(row, col)})" if arrival else ""
        raise self.error(path, f"{value!r} is text, not a cell; write the cell without quotes "
                         f"([{row}, {col}]){event}")

    def inside(self, grid: Grid, path: KeyPath, cell: Cell, what: str) -> None:
        if not grid.contains(cell):
            raise self.error(path, f"{what} {cell} is outside {grid.describe_bounds()}")

    def unique(
        self, seen: dict[Cell, int], cell: Cell, index: int, path: KeyPath, listing: str
    ) -> None:
        if cell in seen:
            raise self.error(
                path, f"cell {cell} is listed twice (also {listing}[{seen[cell]}]); "
                "remove the duplicate or fix the typo",
            )
        seen[cell] = index

    def require_motion(self, path: KeyPath, what: str) -> None:
        if not self.capabilities.motion:
            raise self.error(
                path, f"{what} needs the 'motion' capability; add 'motion' to capabilities"
            )

    # -- regions, locations and conditions -------------------------------------------------------
    def read_regions(self, fluent_names: set[str]) -> dict[str, Region]:
        """``regions:``: names checked, cells inside the grid, each region with a free cell."""
        regions: dict[str, Region] = {}
        self.region_cells: dict[str, tuple[Cell, ...]] = {}
        reserved = {ALERT_FLUENT, IN_ZONE_FLUENT, OUT_OF_ZONE_FLUENT, patterns.MOVE_FAILED}
        for name, cells in self.spec.regions.items():
            path: KeyPath = ("regions", name)
            if not _NAME.match(name):
                raise self.error(
                    path, f"region name {name!r} is not a name; use letters, digits and '_', "
                    "starting with a letter (e.g. dock)", key=True,
                )
            keyword = parser.reserved_word(name)
            if keyword is not None:
                raise self.error(path, f"region name {keyword}; rename the region (e.g. "
                                 f"{name}_zone)", key=True)
            clash = (
                "an action of the environment" if name in self.actions
                else "a fluent (fluents:)" if name in fluent_names
                else "the name of a built-in fluent" if name in reserved else ""
            )
            if clash:
                raise self.error(path, f"region name '{name}' is also {clash}; rename the region",
                                 key=True)
            seen: dict[Cell, int] = {}
            for index, cell in enumerate(cells):
                here = (*path, index)
                self.inside(self.grid, here, cell, f"cell of region '{name}'")
                self.unique(seen, cell, index, here, format_path(path))
            free = tuple(c for c in cells if c not in self.grid.obstacles)
            if not free:
                raise self.error(
                    path, f"every cell of region '{name}' is an obstacle, so the robot can never "
                    "arrive in it; add a free cell", key=True,
                )
            regions[name] = Region(name, free)
            self.region_cells[name] = tuple(cells)
        return regions

    def region(self, path: KeyPath, name: str) -> Region:
        found = self.regions.get(name)
        if found is not None:
            return found
        self.refuse_quoted_cell(path, name, arrival=False)
        if self.regions:
            known = f"; the regions are {', '.join(sorted(self.regions))}"
            close = difflib.get_close_matches(name, list(self.regions), n=1, cutoff=0.6)
            known += f" (did you mean '{close[0]}'?)" if close else ""
        else:
            known = (
                f"; declare it at the top level (regions: {{{name}: [[r, c], ...]}}) or give a "
                "cell [r, c]"
            )
        raise self.error(path, f"unknown region '{name}'{known}")

    def locations(
        self, path: KeyPath, items: Sequence[tuple[int, int] | str], what: str, *,
        policy: Policy, avoiding: bool = False,
    ) -> list[patterns.Location]:
        """The locations of an entry: cells inside the grid and free, regions declared.

        ``unique``: no location twice; ``repeat``: locations may repeat (sequenced patterns);
        ``disjoint``: no cell in two locations (ordered patterns)."""
        grid = self.grid
        result: list[patterns.Location] = []
        cells_seen: dict[Cell, int] = {}
        regions_seen: dict[str, int] = {}
        listing = format_path(path)
        for index, item in enumerate(items):
            here = (*path, index)
            if isinstance(item, str):
                region = self.region(here, item)
                if policy == "unique" and item in regions_seen:
                    raise self.error(
                        here, f"region '{item}' is listed twice (also {listing}"
                        f"[{regions_seen[item]}]); remove the duplicate",
                    )
                regions_seen.setdefault(item, index)
                if policy == "disjoint":
                    for cell in region.cells:
                        self.disjoint(cells_seen, cell, index, here, listing, what)
                result.append(region)
                continue
            cell = (item[0], item[1])
            self.inside(grid, here, cell, f"{what} cell")
            if cell in grid.obstacles:
                fix = (
                    f"the robot never enters obstacles anyway; remove it from {what}" if avoiding
                    else f"remove it from {what} or from obstacles"
                )
                raise self.error(here, f"{what} cell {cell} is an obstacle; {fix}")
            if policy == "unique":
                self.unique(cells_seen, cell, index, here, listing)
            elif policy == "disjoint":
                self.disjoint(cells_seen, cell, index, here, listing, what)
            result.append(cell)
        return result

    def disjoint(
        self, seen: dict[Cell, int], cell: Cell, index: int, path: KeyPath, listing: str, what: str
    ) -> None:
        if cell in seen and seen[cell] != index:
            raise self.error(
                path, f"cell {cell} is also in {listing}[{seen[cell]}]; the locations of "
                f"{what} must be disjoint (an arrival there would count for both); to come back "
                f"to a location use {what.replace('strict_', '').replace('ordered', 'sequenced')}",
            )
        seen.setdefault(cell, index)

    def condition(self, path: KeyPath, value: tuple[int, int] | str) -> Formula:
        """A cell (its arrival event), or text: a state formula over actions, fluents, regions."""
        if not isinstance(value, str):
            cell = (value[0], value[1])
            self.inside(self.grid, path, cell, "condition cell")
            if cell in self.grid.obstacles:
                raise self.error(
                    path, f"condition cell {cell} is an obstacle, so the robot never arrives "
                    "there; choose a free cell",
                )
            return Atom(arrive_label(*cell), where=self.where(path))
        self.refuse_quoted_cell(path, value, arrival=True)
        formula = self.parse(path, value)
        if not analysis.is_state_formula(formula):
            raise self.error(
                path, f"a condition is a boolean combination of actions, fluents and regions "
                f"(e.g. Alert, at.1.2, dock && !Alert), but '{formula}' has a temporal "
                "operator; write temporal properties under formulas:",
            )
        return self.resolve(path, formula)

    def resolve(self, path: KeyPath, formula: Formula) -> Formula:
        """Regions expanded to their arrival events; every other atom a fluent or an action."""
        expanded = patterns.expand_regions(formula, self.regions)
        try:
            analysis.resolve_atoms(expanded, self.known, self.actions)
        except InputError as err:
            names = atoms(expanded)
            if ALERT_FLUENT in names and ALERT_FLUENT not in self.known:
                raise self.error(
                    path, f"'{ALERT_FLUENT}' is the fluent of the alert module; add 'alert' to "
                    "capabilities (capabilities: [motion, alert]) or define the fluent",
                ) from None
            raise self.error(path, _strip_location(err)) from None
        self.used_builtin |= atoms(expanded) & set(self.builtin)
        return expanded

    # -- mission patterns ----------------------------------------------------------------------
    @property
    def fluents(self) -> Mapping[str, Fluent]:
        """The fluents conditions may read (for :class:`~registry.EntryContext`)."""
        return self.known

    def pattern(self, path: KeyPath, entry: EntrySpec) -> CompiledPattern:
        """One mission entry compiled by the compile function its pattern registered."""
        kind = entry.kind
        spec = registry.find(kind)
        if spec is None:  # the schema only has registered keys; the pattern left meanwhile
            raise self.error(path, f"mission pattern '{kind}' is not registered", key=True)
        item = Entry(
            kind, path, entry.value, ident=f"{kind}_{path[1]}",
            label=f"{format_path(path[:2])} {kind}", where=self.where(path),
        )
        try:
            return spec.compile(self, item)
        except MissionError:
            raise
        except InputError as err:  # a pattern's own check (the entry was validated before)
            raise self.error(path, _strip_location(err)) from None

    def move_progress(self) -> CompiledPattern:
        """The assumption of motion that can fail: moves do not fail forever."""
        index = next(
            i for i, item in enumerate(self.spec.capabilities) if item.name == "motion"
        )
        others = sorted(a for a in self.environment.controllable
                        if not a.startswith("go."))
        return patterns.move_progress(
            self.grid, other_actions=others, label=f"capabilities[{index}] motion can_fail",
            where=self.where(("capabilities", index)),
        )

    def zone(self, path: KeyPath, spec: ZoneSpec) -> set[Cell]:
        """The alert zone: the union of the listed rows, columns and cells."""
        if not self.capabilities.alert:
            raise self.error(
                path, "alert_in needs the 'alert' capability; add 'alert' to capabilities "
                "(capabilities: [motion, alert])",
            )
        self.require_motion(path, "alert_in")
        assert self.alert_entry is not None
        if path[1] != self.alert_entry:
            raise self.error(
                path, f"only one alert_in entry is allowed (the first is "
                f"mission[{self.alert_entry}]); merge the zones into one entry",
            )
        grid = self.grid
        cells: set[Cell] = set()
        for axis, limit in (("rows", grid.rows), ("cols", grid.cols)):
            seen: set[int] = set()
            for index, value in enumerate(getattr(spec, axis)):
                here = (*path, axis, index)
                if not 0 <= value < limit:
                    raise self.error(
                        here, f"{axis[:-1]} {value} is outside {grid.describe_bounds()}"
                    )
                if value in seen:
                    raise self.error(here, f"{axis[:-1]} {value} is listed twice; remove one")
                seen.add(value)
                cells.update(
                    (value, c) if axis == "rows" else (c, value)
                    for c in range(grid.cols if axis == "rows" else grid.rows)
                )
        seen_cells: dict[Cell, int] = {}
        for index, cell in enumerate(spec.cells):
            here = (*path, "cells", index)
            self.inside(grid, here, cell, "alert zone cell")
            self.unique(seen_cells, cell, index, here, format_path((*path, "cells")))
            cells.add(cell)
        if not cells - grid.obstacles:
            raise self.error(
                path, "every cell of the alert zone is an obstacle, so the robot can never be "
                "in it; choose rows or cells the robot can reach",
            )
        self.zone_cells = cells
        return cells

    # -- fluents and raw formulas ---------------------------------------------------------------
    def user_fluents(self) -> list[Fluent]:
        reserved = (
            {ALERT_FLUENT, IN_ZONE_FLUENT, OUT_OF_ZONE_FLUENT} if self.alert_entry is not None
            else set()
        )
        if self.capabilities.can_fail and patterns.MOVE_FAILED in self.spec.fluents:
            raise self.error(
                ("fluents", patterns.MOVE_FAILED),
                f"fluent name '{patterns.MOVE_FAILED}' is reserved: motion that can fail defines "
                f"it (the assumption []<> !{patterns.MOVE_FAILED}); rename this fluent",
                key=True,
            )
        result: list[Fluent] = []
        for name, spec in self.spec.fluents.items():
            path: KeyPath = ("fluents", name)
            if not _NAME.match(name):
                raise self.error(
                    path, f"fluent name {name!r} is not a name; use letters, digits and '_', "
                    "starting with a letter (e.g. AtBot)", key=True,
                )
            keyword = parser.reserved_word(name)
            if keyword is not None:
                raise self.error(path, f"fluent name {keyword}; rename the fluent (e.g. "
                                 f"{name}_on)", key=True)
            if name in reserved:
                raise self.error(
                    path, f"fluent name '{name}' is reserved: alert_in "
                    f"(mission[{self.alert_entry}]) defines {ALERT_FLUENT}, {IN_ZONE_FLUENT} and "
                    f"{OUT_OF_ZONE_FLUENT}; rename this fluent or drop the alert_in entry",
                    key=True,
                )
            if name in self.actions:
                raise self.error(
                    path, f"fluent name '{name}' is also an action of the environment; rename it",
                    key=True,
                )
            on = self.labels((*path, "on"), spec.on)
            off = self.labels((*path, "off"), spec.off)
            fluent = Fluent(name, frozenset(on), frozenset(off), spec.initially,
                            where=self.document.location(path, key=True))
            try:
                analysis.check_fluent(fluent, self.actions)
            except InputError as err:
                raise self.error(path, _strip_location(err), key=True) from None
            result.append(fluent)
        return result

    def labels(self, path: KeyPath, labels: Sequence[str]) -> list[str]:
        result: list[str] = []
        for index, label in enumerate(labels):
            try:
                result.append(normalise_label(label))
            except InputError as err:
                raise self.error((*path, index), str(err)) from None
        return result

    def formulas(self, fluents: Mapping[str, Fluent]) -> list[Objective]:
        """Raw formulas: regions expanded, names resolved, classified; liveness parts of the
        wider fragment get their monitors (:func:`patterns.compile_formula`)."""
        objectives: list[Objective] = []
        for key, kind in _KINDS.items():
            for index, text in enumerate(getattr(self.spec.formulas, key)):
                path: KeyPath = ("formulas", key, index)
                formula = self.resolve(path, self.parse(path, text))
                try:
                    objectives.append(patterns.compile_formula(
                        formula, kind, fluents, label=format_path(path), ident=f"{key}_{index}",
                    ))
                except InputError as err:
                    raise self.error(path, _strip_location(err)) from None
        return objectives

    def parse(self, path: KeyPath, text: str) -> Formula:
        """Parse a formula at its real place in the file, so errors point into the YAML."""
        node = self.document.values[path]
        body, line, column = _formula_text(self.document.text, node, text)
        try:
            return parser.parse_formula(
                body, source=self.source, line_offset=line, column_offset=column
            )
        except FormulaSyntaxError as err:
            message = _strip_location(err)
            where = err.location
            excerpt = caret_excerpt(self.document.text, where.line, where.column)
            raise MissionError(f"{where}: {format_path(path)}: {message}\n{excerpt}") from None
        except InputError as err:
            raise self.error(path, _strip_location(err)) from None


def _formula_text(text: str, node: yaml.Node, value: str) -> tuple[str, int, int]:
    """The formula as written in the file, with the 0-based (line, column) of its first character.

    YAML folds lines and strips indentation, which shifts positions inside multi-line scalars.
    FLTL does not care about the kind of white space, so when the raw text of the scalar differs
    from its value only in white space, the raw text is parsed: every position is then exact
    (it begins at the scalar's content; later lines keep their indentation, so their columns are
    file columns). Otherwise (escapes in a double-quoted scalar) the value is parsed from the
    scalar's start and positions past the first line are approximate.
    """
    start, end = node.start_mark, node.end_mark
    style = getattr(node, "style", None)
    line, column, first, last = start.line, start.column, start.index, end.index
    if style in ("'", '"'):
        column, first, last = column + 1, first + 1, last - 1
    elif style in ("|", ">"):
        # The content begins on the line after the indicator, indentation included.
        newline = text.find("\n", first)
        first = newline + 1 if 0 <= newline < last else last
        line, column = line + 1, 0
    raw = text[first:max(first, last)]
    if " ".join(raw.split()) == " ".join(value.split()):
        return raw, line, column
    return value, start.line, start.column + (1 if style in ("'", '"') else 0)


def _strip_location(err: Exception) -> str:
    """The message of ``err`` without a leading ``file:line:col: `` (we add our own)."""
    text = str(err)
    location = getattr(err, "location", None)
    if location is not None:
        prefix = f"{location}: "
        if text.startswith(prefix):
            text = text[len(prefix):]
        text = text.split("\n", 1)[0]
    return text


def _patrolled_cells(guarantees: Iterable[Formula]) -> set[Cell]:
    """Cells ``c`` with a guarantee that is exactly the atom ``at.c`` (i.e. ``[]<> at.c``)."""
    return {cell for g in guarantees if (cell := _at_cell(g)) is not None}


def _avoided_cells(safety: Iterable[Formula]) -> set[Cell]:
    """Cells of safety formulas ``[] !at.c``, ``[] !(at.a || ...)`` or ``[] (!at.a && ...)``."""
    found: set[Cell] = set()
    for formula in safety:
        if not isinstance(formula, Always):
            continue
        for part in conjuncts(formula.operand):
            if isinstance(part, Not):
                cells = [_at_cell(d) for d in _disjuncts(part.operand)]
                found.update(c for c in cells if c is not None)
    return found


def _disjuncts(formula: Formula) -> list[Formula]:
    if isinstance(formula, Or):
        return _disjuncts(formula.left) + _disjuncts(formula.right)
    return [formula]


def _at_cell(formula: Formula) -> Cell | None:
    if isinstance(formula, Atom):
        parts = formula.name.split(".")
        if len(parts) == 3 and parts[0] == "at" and parts[1].isdigit() and parts[2].isdigit():
            return (int(parts[1]), int(parts[2]))
    return None
