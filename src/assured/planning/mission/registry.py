"""The registry of mission patterns (paper, Sect. "User Specification": the mission is given as
patterns of Menghi et al.'s catalogue, :mod:`assured.planning.mission.patterns`).

Each pattern a mission file may name is declared once, as a :class:`PatternSpec`: its mission
key, the shape of its entry (the schema of the value after the key), its family and whether it is
a safety, liveness or mixed objective, the function that compiles an entry into a
:class:`~assured.planning.mission.patterns.CompiledPattern`, and how explanations and displays
read it (targets the robot must reach, an order on its locations, cells shown as patrolled or
avoided). Everything else is generated from the registry: the schema of mission files
(:func:`mission_schema`), the compiler's dispatch (:func:`find`), the shorthand table
(:data:`SHORTHANDS`), the catalogue (:data:`CATALOGUE`) and the pattern kinds explanations look
for. Adding a pattern is one :func:`register` call::

    @register(PatternSpec("visit_twice", Locations, "coverage", "liveness", ...))
    def visit_twice(context: EntryContext, entry: Entry) -> CompiledPattern: ...

Lookups are O(1); the schema is rebuilt (O(number of patterns)) only after a registration.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, replace
from typing import Any, Literal, Protocol

from assured.errors import MissionError, SourceLocation
from assured.planning.logic.formula import Fluent, Formula
from assured.planning.mission import patterns
from assured.planning.mission.patterns import CompiledPattern, Location
from assured.planning.mission.schema import (
    FutureAvoidanceSpec,
    Locations,
    MissionSchema,
    PastAvoidanceSpec,
    ReactionSpec,
    RestrictedSpec,
    WaitSpec,
    ZoneSpec,
    mission_model,
)
from assured.planning.mission.source import KeyPath
from assured.workspace.grid import Cell, Grid

__all__ = [
    "CATALOGUE",
    "SHORTHANDS",
    "Entry",
    "EntryContext",
    "Family",
    "ObjectiveKind",
    "PatternSpec",
    "Policy",
    "find",
    "mission_schema",
    "register",
    "registered",
    "unregister",
]

#: The families of Menghi et al.'s catalogue, plus the paper's alert zone.
Family = Literal["coverage", "surveillance", "avoidance", "trigger", "zone"]
#: What a pattern constrains: only finite prefixes (safety), only infinite behaviour (liveness),
#: or both.
ObjectiveKind = Literal["safety", "liveness", "mixed"]
#: How the locations of an entry may repeat: never, freely (sequenced patterns), or not even
#: sharing a cell (ordered patterns).
Policy = Literal["unique", "repeat", "disjoint"]


@dataclass(frozen=True)
class Entry:
    """One mission entry to compile: its key, where it is (``("mission", i, key)``), its
    validated value (of the pattern's ``shape``) and the options every pattern function takes
    (``ident``, ``label``, ``where``)."""

    key: str
    path: KeyPath
    value: Any
    ident: str
    label: str
    where: SourceLocation

    @property
    def options(self) -> dict[str, Any]:
        return {"ident": self.ident, "label": self.label, "where": self.where}


class EntryContext(Protocol):
    """What the mission compiler offers a pattern's compile function: the grid, the fluents
    conditions may read, and the checks that raise :class:`MissionError` at a key path."""

    @property
    def grid(self) -> Grid: ...

    @property
    def fluents(self) -> Mapping[str, Fluent]: ...

    def error(self, path: KeyPath, message: str, *, key: bool = False) -> MissionError: ...

    def require_motion(self, path: KeyPath, what: str) -> None: ...

    def locations(
        self, path: KeyPath, items: Any, what: str, *, policy: Policy, avoiding: bool = False,
    ) -> list[Location]:
        """Cells inside the grid and free, regions declared, repeated as ``policy`` allows."""
        ...

    def condition(self, path: KeyPath, value: Any) -> Formula:
        """A cell (its arrival event) or a state formula over actions, fluents and regions."""
        ...

    def zone(self, path: KeyPath, value: ZoneSpec) -> set[Cell]:
        """The cells of an ``alert_in`` zone (rows, columns and cells checked)."""
        ...

    @property
    def fair_exact_locations(self) -> int:
        """Fair visit and fair patrolling over more locations compile their strengthening."""
        ...


Compile = Callable[[EntryContext, Entry], CompiledPattern]


def _no_compiler(context: EntryContext, entry: Entry) -> CompiledPattern:
    raise TypeError(f"pattern {entry.key!r} was registered without a compile function")


@dataclass(frozen=True)
class PatternSpec:
    """One mission pattern, declared once.

    ``name`` is the mission key (snake case); ``shape`` the schema of its value: a
    :mod:`~assured.planning.mission.schema` mapping (``ReactionSpec`` for ``{if:, then:}``) or
    a check such as :data:`~assured.planning.mission.schema.Locations`; ``family`` and
    ``objective`` what kind of pattern it is; ``compile`` turns a validated entry into a
    compiled pattern.

    For explanations and displays: ``targets`` says whether its locations must be reached
    (``"each"`` of them, or ``"any"`` one of them: the ``_any`` variations), ``order`` whether it
    keeps its locations in an ``"ordered"`` (nothing else meanwhile) or ``"sequenced"`` order,
    ``shows`` whether ``assured show`` marks its cells as ``"patrolled"`` (cells only) or
    ``"avoided"`` (regions' cells too). ``shorthand_for`` names the catalogue pattern a shorthand
    key stands for; ``early`` entries are compiled first, because conditions of the others may
    read the fluents they define (the alert zone).
    """

    name: str
    shape: Any
    family: Family
    objective: ObjectiveKind
    compile: Compile = _no_compiler
    targets: Literal["each", "any"] | None = None
    order: Literal["ordered", "sequenced"] | None = None
    shows: Literal["patrolled", "avoided"] | None = None
    shorthand_for: str | None = None
    early: bool = False


class _Registry:
    """The declared patterns in declaration order, and the schema built from them."""

    def __init__(self) -> None:
        self.specs: dict[str, PatternSpec] = {}
        self._schema: MissionSchema | None = None

    def add(self, spec: PatternSpec) -> None:
        if spec.name in self.specs:
            raise ValueError(f"mission pattern {spec.name!r} is already registered")
        if not spec.name.isidentifier() or spec.name != spec.name.lower():
            raise ValueError(f"mission key {spec.name!r} is not a snake_case name")
        self.specs[spec.name] = spec
        self._schema = None

    def remove(self, name: str) -> None:
        del self.specs[name]
        self._schema = None

    def schema(self) -> MissionSchema:
        if self._schema is None:
            self._schema = mission_model({n: s.shape for n, s in self.specs.items()})
        return self._schema


_REGISTRY = _Registry()


def register(spec: PatternSpec) -> Callable[[Compile], Compile]:
    """Declare a pattern whose compile function is the decorated one (see the module docstring).

    Raises :class:`ValueError` when the key is taken or is not a snake_case name."""

    def decorate(function: Compile) -> Compile:
        _REGISTRY.add(replace(spec, compile=function))
        return function

    return decorate


def unregister(name: str) -> None:
    """Forget the pattern ``name`` (for tests that declare a pattern of their own)."""
    _REGISTRY.remove(name)


def find(key: str) -> PatternSpec | None:
    """The pattern of a mission key (None when no pattern has that key)."""
    return _REGISTRY.specs.get(key)


def registered() -> tuple[PatternSpec, ...]:
    """Every declared pattern, in declaration order (the order messages list the keys in)."""
    return tuple(_REGISTRY.specs.values())


def mission_schema() -> MissionSchema:
    """The schema of a whole mission file, whose entries are the registered patterns."""
    return _REGISTRY.schema()


class _View(Mapping[str, Any]):
    """A read-only mapping computed from the registry on each access (so it sees patterns
    registered later)."""

    def __init__(self, table: Callable[[], dict[str, Any]]) -> None:
        self._table = table

    def __getitem__(self, key: str) -> Any:
        return self._table()[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._table())

    def __len__(self) -> int:
        return len(self._table())


#: Catalogue name -> its :class:`PatternSpec`: every pattern of Menghi et al.'s catalogue (and
#: any registered later), without the shorthands and the alert zone.
CATALOGUE: Mapping[str, PatternSpec] = _View(lambda: {
    n: s for n, s in _REGISTRY.specs.items() if s.shorthand_for is None and s.family != "zone"
})
#: Shorthand mission keys and the catalogue pattern each stands for.
SHORTHANDS: Mapping[str, str] = _View(lambda: {
    n: s.shorthand_for for n, s in _REGISTRY.specs.items() if s.shorthand_for is not None
})


# ==================================================================================================
# Compile functions by entry shape
# ==================================================================================================
def _locations(
    function: Callable[..., CompiledPattern], policy: Policy, *, avoiding: bool = False
) -> Compile:
    """A list of locations: ``function(locations, ident=, label=, where=)``."""

    def compile_entry(context: EntryContext, entry: Entry) -> CompiledPattern:
        context.require_motion(entry.path, entry.key)
        found = context.locations(entry.path, entry.value, entry.key, policy=policy,
                                  avoiding=avoiding)
        if entry.key in _FAIR:
            return function(found, exact_locations=context.fair_exact_locations,
                            **entry.options)
        return function(found, **entry.options)

    return compile_entry


#: The patterns with an exact and a strengthened reading (by their number of locations).
_FAIR = frozenset({"fair_visit", "fair_patrolling"})


def _avoided(context: EntryContext, entry: Entry) -> list[Location]:
    context.require_motion(entry.path, entry.key)
    return context.locations((*entry.path, "avoid"), entry.value.avoid, entry.key,
                             policy="unique", avoiding=True)


def _avoid_until(function: Callable[..., CompiledPattern]) -> Compile:
    """``{avoid: [...], until: COND}``: ``function(avoided, until, fluents=, ...)``."""

    def compile_entry(context: EntryContext, entry: Entry) -> CompiledPattern:
        avoided = _avoided(context, entry)
        until = context.condition((*entry.path, "until"), entry.value.until)
        return function(avoided, until, fluents=context.fluents, **entry.options)

    return compile_entry


def _if_avoid(function: Callable[..., CompiledPattern]) -> Compile:
    """``{if: COND, avoid: [...]}``: ``function(trigger, avoided, ...)``."""

    def compile_entry(context: EntryContext, entry: Entry) -> CompiledPattern:
        avoided = _avoided(context, entry)
        trigger = context.condition((*entry.path, "if"), entry.value.if_)
        return function(trigger, avoided, **entry.options)

    return compile_entry


def _restricted(function: Callable[..., CompiledPattern], least: int, *, avoiding: bool) -> Compile:
    """``{location: L, times: n}`` with ``n >= least``: ``function(location, n, ...)``."""

    def compile_entry(context: EntryContext, entry: Entry) -> CompiledPattern:
        context.require_motion(entry.path, entry.key)
        value = entry.value
        if value.times < least:
            raise context.error(
                (*entry.path, "times"), f"{entry.key} needs times >= {least}, got {value.times}"
                + ("; for no visit at all use avoid" if value.times == 0 else ""),
            )
        location = context.locations((*entry.path, "location"), [value.location], entry.key,
                                     policy="unique", avoiding=avoiding)
        return function(location[0], value.times, **entry.options)

    return compile_entry


def _reaction(function: Callable[..., CompiledPattern], *, reads_fluents: bool = False) -> Compile:
    """``{if: COND, then: COND}``: ``function(trigger, reaction, ...)`` (with the fluents when
    the pattern builds a monitor of its conditions)."""

    def compile_entry(context: EntryContext, entry: Entry) -> CompiledPattern:
        trigger = context.condition((*entry.path, "if"), entry.value.if_)
        reaction = context.condition((*entry.path, "then"), entry.value.then)
        extra = {"fluents": context.fluents} if reads_fluents else {}
        return function(trigger, reaction, **extra, **entry.options)

    return compile_entry


def _wait(context: EntryContext, entry: Entry) -> CompiledPattern:
    """``{in: L, until: COND}``: :func:`patterns.wait`."""
    context.require_motion(entry.path, entry.key)
    place = context.locations((*entry.path, "in"), [entry.value.in_], entry.key, policy="unique")
    until = context.condition((*entry.path, "until"), entry.value.until)
    return patterns.wait(place[0], until, grid=context.grid, fluents=context.fluents,
                         **entry.options)


def _alert_in(context: EntryContext, entry: Entry) -> CompiledPattern:
    """``{rows:, cols:, cells:}``: :func:`patterns.alert_in` over the zone's cells."""
    return patterns.alert_in(context.zone(entry.path, entry.value), context.grid, **entry.options)


def _declare(spec: PatternSpec, function: Compile) -> None:
    register(spec)(function)


# ==================================================================================================
# The catalogue (in the order messages list the keys)
# ==================================================================================================
for _name, _targets, _policy in (
    ("visit", "each", "unique"),
    ("visit_any", "any", "unique"),
    ("sequenced_visit", "each", "repeat"),
    ("ordered_visit", "each", "disjoint"),
    ("strict_ordered_visit", "each", "disjoint"),
    ("fair_visit", "each", "unique"),
):
    _declare(PatternSpec(
        _name, Locations, "coverage",
        "mixed" if _policy == "disjoint" or _name == "fair_visit" else "liveness",
        targets=_targets,  # type: ignore[arg-type]
        order="ordered" if _policy == "disjoint" else "sequenced" if _policy == "repeat" else None,
    ), _locations(getattr(patterns, _name), _policy))  # type: ignore[arg-type]

for _name, _targets, _policy, _shorthand in (
    ("patrol", "each", "unique", "patrolling"),
    ("patrol_any", "any", "unique", "patrolling_any"),
    ("patrolling", "each", "unique", None),
    ("patrolling_any", "any", "unique", None),
    ("sequenced_patrolling", "each", "repeat", None),
    ("ordered_patrolling", "each", "disjoint", None),
    ("strict_ordered_patrolling", "each", "disjoint", None),
    ("fair_patrolling", "each", "unique", None),
):
    _declare(PatternSpec(
        _name, Locations, "surveillance",
        "mixed" if _policy == "disjoint" or _name == "fair_patrolling" else "liveness",
        targets=_targets,  # type: ignore[arg-type]
        order="ordered" if _policy == "disjoint" else "sequenced" if _policy == "repeat" else None,
        shows="patrolled", shorthand_for=_shorthand,
    ), _locations(getattr(patterns, _name), _policy))  # type: ignore[arg-type]

for _name, _shorthand in (
    ("avoid", "global_avoidance"),
    ("avoid_any", "global_avoidance_any"),
    ("global_avoidance", None),
    ("global_avoidance_any", None),
):
    _declare(PatternSpec(
        _name, Locations, "avoidance", "safety", shorthand_for=_shorthand,
        shows="avoided" if not _name.endswith("_any") else None,
    ), _locations(getattr(patterns, _name), "unique", avoiding=True))

for _name in ("past_avoidance", "past_avoidance_any"):
    _declare(PatternSpec(_name, PastAvoidanceSpec, "avoidance", "mixed"),
             _avoid_until(getattr(patterns, _name)))
for _name in ("future_avoidance", "future_avoidance_any"):
    _declare(PatternSpec(_name, FutureAvoidanceSpec, "avoidance", "safety"),
             _if_avoid(getattr(patterns, _name)))

_declare(PatternSpec("lower_restricted_avoidance", RestrictedSpec, "avoidance", "liveness",
                     targets="each"),
         _restricted(patterns.lower_restricted_avoidance, 1, avoiding=False))
_declare(PatternSpec("exact_restricted_avoidance", RestrictedSpec, "avoidance", "mixed",
                     targets="each"),
         _restricted(patterns.exact_restricted_avoidance, 1, avoiding=False))
_declare(PatternSpec("upper_restricted_avoidance", RestrictedSpec, "avoidance", "safety"),
         _restricted(patterns.upper_restricted_avoidance, 0, avoiding=True))

for _name in ("instantaneous_reaction", "delayed_reaction", "prompt_reaction",
              "bound_reaction", "bound_delay"):
    _declare(PatternSpec(_name, ReactionSpec, "trigger",
                         "liveness" if _name == "delayed_reaction" else "safety"),
             _reaction(getattr(patterns, _name), reads_fluents=_name == "delayed_reaction"))
_declare(PatternSpec("wait", WaitSpec, "trigger", "mixed"), _wait)

# the paper's alert zone: a prompt reaction whose fluents other entries' conditions may read
_declare(PatternSpec("alert_in", ZoneSpec, "zone", "safety", early=True), _alert_in)
