"""The schema of mission files (paper, Sect. "User Specification" and "Assumptions": the second
pass of reading a mission file).

The shapes of the plain data a mission file holds, declared once and checked by a small
validator written here (no validation library on the start-up path of every command): the
workspace, the capabilities, user fluents, regions, raw formulas and the shapes of mission
entries (a list of locations, ``{if:, then:}``, ``{location:, times:}`` ...). Unknown keys are
errors, values are not coerced (``"2"`` is no integer, ``1`` no boolean), and ``key:`` with
nothing after it means an empty section. Each mapping is a read-only class whose ``schema`` (a
:class:`Record`) names its keys and their shapes; its annotated attributes without a default are
the required keys. (Plain classes, not dataclasses: each dataclass costs
a few hundred microseconds to build at import, and every command reads a mission.)

Which keys a mission entry may have is not written here: :mod:`assured.planning.mission.registry`
declares each pattern with the shape of its entry, and :func:`mission_model` builds the schema of
the whole file from those declarations. Every refused value becomes a
:class:`~assured.planning.mission.messages.Problem` (all of them, not only the first), worded by
:mod:`assured.planning.mission.messages`; :meth:`MissionSchema.validate` raises them together as
a :class:`SchemaError`, which the compiler turns into one message with positions.

Linear in the number of values in the file: long lists of cells (obstacles, regions) are checked
in one pass over the list, and one item at a time only when that pass finds a bad one.
"""

from __future__ import annotations

import keyword
import math
from collections.abc import Callable, Mapping, Sequence
from types import MappingProxyType
from typing import Any, ClassVar, Protocol, Self, TypeVar

from assured import config
from assured.planning.mission import messages
from assured.planning.mission.messages import Problem, expected, show_value
from assured.planning.mission.source import KeyPath

__all__ = [
    "CELL",
    "CONDITION",
    "LOCATION",
    "MAX_GRID_SIDE",
    "AlertOptions",
    "CapabilitySpec",
    "Check",
    "EntrySpec",
    "FluentSpec",
    "FormulasSpec",
    "FutureAvoidanceSpec",
    "Locations",
    "MissionSchema",
    "MissionSpec",
    "MotionOptions",
    "PastAvoidanceSpec",
    "ReactionSpec",
    "Record",
    "RestrictedSpec",
    "SchemaError",
    "WaitSpec",
    "WorkspaceSpec",
    "ZoneSpec",
    "check_of",
    "mission_model",
]

#: Largest grid side a mission file may ask for (the environment grows with rows x cols).
MAX_GRID_SIDE = 512

Cell = tuple[int, int]


class SchemaError(ValueError):
    """Every value of a file the schema refuses; the compiler turns it into a
    :class:`~assured.errors.MissionError` with positions (it never reaches the user as is)."""

    def __init__(self, problems: list[Problem]) -> None:
        super().__init__("; ".join(f"{p.path}: {p.message}" for p in problems))
        self.problems = problems


class _Invalid:
    """What a check returns for a value it refused (after recording why)."""

    def __repr__(self) -> str:
        return "INVALID"


INVALID: Any = _Invalid()


class Check(Protocol):
    """The shape of one value: :meth:`check` returns the value as the compiler reads it, or
    :data:`INVALID` after appending to ``problems`` why it is not of this shape."""

    def check(self, value: Any, path: KeyPath, problems: list[Problem]) -> Any: ...


# ==================================================================================================
# Scalars
# ==================================================================================================
def _bounds(value: float, path: KeyPath, problems: list[Problem], *, gt: float | None,
            ge: float | None, le: float | None) -> Any:
    """``value`` when it is inside the bounds, else :data:`INVALID` with the bound it breaks."""
    if gt is not None and not value > gt:
        relation, bound = "greater than", gt
    elif ge is not None and not value >= ge:
        relation, bound = "at least", ge
    elif le is not None and not value <= le:
        relation, bound = "at most", le
    else:
        return value
    problems.append(Problem(path, messages.out_of_bounds(relation, bound, value)))
    return INVALID


class Integer:
    """An integer (``true`` is not one, nor ``2.0``), within the bounds given."""

    __slots__ = ("ge", "gt", "le")

    def __init__(self, *, gt: int | None = None, ge: int | None = None,
                 le: int | None = None) -> None:
        self.gt, self.ge, self.le = gt, ge, le

    def check(self, value: Any, path: KeyPath, problems: list[Problem]) -> Any:
        if type(value) is not int:
            problems.append(Problem(path, expected(messages.AN_INTEGER, value)))
            return INVALID
        return _bounds(value, path, problems, gt=self.gt, ge=self.ge, le=self.le)


class Number:
    """A finite number, integer or not (read as a float), greater than ``gt`` if given."""

    __slots__ = ("gt",)

    def __init__(self, *, gt: float | None = None) -> None:
        self.gt = gt

    def check(self, value: Any, path: KeyPath, problems: list[Problem]) -> Any:
        if type(value) is not float and type(value) is not int:
            problems.append(Problem(path, expected(messages.A_NUMBER, value)))
            return INVALID
        if not math.isfinite(value):
            problems.append(Problem(path, expected(messages.A_FINITE_NUMBER, value)))
            return INVALID
        checked = _bounds(value, path, problems, gt=self.gt, ge=None, le=None)
        return checked if checked is INVALID else float(checked)


class Boolean:
    """``true`` or ``false`` (YAML 1.2: ``yes`` and ``on`` are text)."""

    __slots__ = ()

    def check(self, value: Any, path: KeyPath, problems: list[Problem]) -> Any:
        if type(value) is not bool:
            problems.append(Problem(path, expected(messages.A_BOOLEAN, value)))
            return INVALID
        return value


class Text:
    """Text (a number or ``true`` is not text); with ``not_empty``, not ``''``; with ``blank``,
    the message for text that is only white space."""

    __slots__ = ("blank", "not_empty")

    def __init__(self, *, not_empty: bool = False, blank: str | None = None) -> None:
        self.not_empty, self.blank = not_empty, blank

    def check(self, value: Any, path: KeyPath, problems: list[Problem]) -> Any:
        if type(value) is not str:
            problems.append(Problem(path, expected(messages.TEXT, value)))
            return INVALID
        if self.not_empty and not value:
            problems.append(Problem(path, messages.EMPTY_TEXT))
            return INVALID
        if self.blank is not None and not value.strip():
            problems.append(Problem(path, self.blank))
            return INVALID
        return value


class Nullable:
    """Nothing (``null``), or a value of the shape ``inner``."""

    __slots__ = ("inner",)

    def __init__(self, inner: Check) -> None:
        self.inner = inner

    def check(self, value: Any, path: KeyPath, problems: list[Problem]) -> Any:
        return None if value is None else self.inner.check(value, path, problems)


class CellShape:
    """A ``[row, col]`` pair of integers, read as a tuple (whether it is inside the grid is the
    compiler's check)."""

    __slots__ = ()

    def check(self, value: Any, path: KeyPath, problems: list[Problem]) -> Any:
        if (isinstance(value, list | tuple) and len(value) == 2
                and all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
            return (value[0], value[1])
        problems.append(Problem(
            path, f"a cell is a [row, col] pair of integers, got {show_value(value)}"
        ))
        return INVALID


CELL = CellShape()


class CellOrText:
    """A ``[row, col]`` cell or text; anything else gets ``message`` and what it was."""

    __slots__ = ("message",)

    def __init__(self, message: str) -> None:
        self.message = message

    def check(self, value: Any, path: KeyPath, problems: list[Problem]) -> Any:
        if isinstance(value, str):
            return value
        if isinstance(value, list | tuple):
            return CELL.check(value, path, problems)
        problems.append(Problem(path, f"{self.message}, got {show_value(value)}"))
        return INVALID


#: A location is a ``[row, col]`` cell or the name of a region.
LOCATION = CellOrText(
    "a location is a [row, col] cell or the name of a region (regions: at the top level)"
)
#: A condition is a ``[row, col]`` cell or text (an action, fluent, region or formula).
CONDITION = CellOrText(
    "a condition is a [row, col] cell or text: an action (alert.on), a fluent (Alert), a "
    "region, or a boolean combination of them (\"Alert && !at.1.2\")"
)


# ==================================================================================================
# Collections
# ==================================================================================================
def _all_cells(items: list[Any]) -> list[Cell] | None:
    """The cells of a list whose items are all ``[row, col]`` pairs of integers, in one pass
    (a 512 x 512 grid lists 26,000 obstacles); None when some item is not one."""
    try:
        pairs = [(row, col) for row, col in items]
    except (TypeError, ValueError):  # an item that is no pair
        return None
    if all(type(row) is int and type(col) is int for row, col in pairs) and all(
        type(item) is list or type(item) is tuple for item in items
    ):
        return pairs
    return None


class ListOf:
    """A list whose items have the shape ``item``, with at least ``min_length`` of them; with
    ``null_is_empty``, ``key:`` with nothing after it is an empty list."""

    __slots__ = ("item", "min_length", "null_is_empty")

    def __init__(self, item: Check, *, min_length: int = 0, null_is_empty: bool = True) -> None:
        self.item, self.min_length, self.null_is_empty = item, min_length, null_is_empty

    def check(self, value: Any, path: KeyPath, problems: list[Problem]) -> Any:
        if value is None and self.null_is_empty:
            value = []
        if type(value) is not list:
            problems.append(Problem(path, expected(messages.A_LIST, value)))
            return INVALID
        if len(value) < self.min_length:
            problems.append(Problem(path, messages.too_short(self.min_length)))
            return INVALID
        if self.item is CELL:
            cells = _all_cells(value)
            if cells is not None:
                return cells
        before = len(problems)
        items = [self.item.check(v, (*path, i), problems) for i, v in enumerate(value)]
        return items if len(problems) == before else INVALID


class MappingOf:
    """A mapping from names to values of the shape ``value``; ``key:`` with nothing after it is
    an empty mapping."""

    __slots__ = ("value",)

    def __init__(self, value: Check) -> None:
        self.value = value

    def check(self, value: Any, path: KeyPath, problems: list[Problem]) -> Any:
        if value is None:
            value = {}
        if type(value) is not dict:
            problems.append(Problem(path, expected(messages.A_MAPPING, value)))
            return INVALID
        before = len(problems)
        items = {k: self.value.check(v, (*path, k), problems) for k, v in value.items()}
        return items if len(problems) == before else INVALID


# ==================================================================================================
# Mappings
# ==================================================================================================
def _attribute(key: str) -> str:
    """The attribute of a key: ``if`` -> ``if_`` (a Python keyword), else the key."""
    return f"{key}_" if keyword.iskeyword(key) else key


#: The default of a mapping-valued key (shared, so read-only).
_NO_ITEMS: Mapping[str, Any] = MappingProxyType({})


class _Spec:
    """Base of the mappings of a mission file: read-only objects whose attributes are the
    annotated names of the class and its bases (those with a class-level value are optional and
    default to it). :func:`_record` sets ``schema``."""

    schema: ClassVar[Record]
    _names: ClassVar[tuple[str, ...]] = ()

    def __init_subclass__(cls) -> None:
        super().__init_subclass__()
        # a class's own annotations (Python >= 3.10 never hands down those of a base)
        own = tuple(name for name, annotation in cls.__annotations__.items()
                    if not str(annotation).startswith("ClassVar"))
        cls._names = (*cls._names, *own)

    def __init__(self, **values: Any) -> None:
        unknown = set(values).difference(self._names)
        if unknown:
            raise TypeError(f"{type(self).__name__} has no attribute {', '.join(sorted(unknown))}")
        self.__dict__.update(values)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"{type(self).__name__} is read-only; use replace()")

    def _values(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in self._names}

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and other._values() == self._values()

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        given = ", ".join(f"{k}={v!r}" for k, v in self._values().items())
        return f"{type(self).__name__}({given})"

    def replace(self, **changes: Any) -> Self:
        """A copy with the attributes ``changes`` replaced."""
        return type(self)(**{**self._values(), **changes})

    def problem(self) -> str | None:
        """What is wrong with the keys together, once each is valid (None: nothing)."""
        return None


S = TypeVar("S", bound=_Spec)


class Record:
    """A mapping with the keys ``keys`` (in the order messages list them), read as an instance
    of ``cls``; ``what`` names it in "missing key" messages. The required keys are the annotated
    attributes of ``cls`` without a class-level default; unknown keys are errors; with
    ``null_is_empty`` (mission entries), ``key:`` with nothing after it is an empty mapping,
    whose missing keys are then named."""

    __slots__ = ("attributes", "cls", "keys", "null_is_empty", "required", "what")

    def __init__(self, cls: type[_Spec], what: str, keys: Mapping[str, Check], *,
                 null_is_empty: bool = False) -> None:
        self.cls, self.what, self.keys = cls, what, dict(keys)
        self.null_is_empty = null_is_empty
        self.attributes = {key: _attribute(key) for key in self.keys}
        self.required = [key for key, name in self.attributes.items() if not hasattr(cls, name)]

    def check(self, value: Any, path: KeyPath, problems: list[Problem]) -> Any:
        if value is None and self.null_is_empty:
            value = {}
        if type(value) is not dict:
            problems.append(Problem(path, expected(messages.A_MAPPING, value)))
            return INVALID
        before = len(problems)
        given: dict[str, Any] = {}
        for key, shape in self.keys.items():
            if key in value:
                given[self.attributes[key]] = shape.check(value[key], (*path, key), problems)
            elif key in self.required:
                problems.append(Problem(path, messages.missing_key(key, self.what, self.required)))
        _unknown_keys(value, self.keys, path, problems)
        if len(problems) > before:
            return INVALID
        result = self.cls(**given)
        problem = result.problem()
        if problem is not None:
            problems.append(Problem(path, problem))
            return INVALID
        return result

    def validate(self, value: Any) -> Any:
        """``value`` read as an instance of ``cls``; raises :class:`SchemaError` with every
        problem found."""
        problems: list[Problem] = []
        result = self.check(value, (), problems)
        if problems:
            raise SchemaError(problems)
        return result


def _unknown_keys(value: Mapping[str, Any], keys: Mapping[str, Check], path: KeyPath,
                  problems: list[Problem]) -> None:
    """A problem at each key of ``value`` that is not one of ``keys``."""
    for key in value:
        if key not in keys:
            problems.append(Problem((*path, key), messages.unknown_key(key, list(keys)),
                                    at_key=True))


def _record(what: str, keys: Mapping[str, Check]) -> Callable[[type[S]], type[S]]:
    """Declare the keys of a mapping class (see :class:`Record`)."""

    def declare(cls: type[S]) -> type[S]:
        cls.schema = Record(cls, what, keys)
        return cls

    return declare


def check_of(shape: Any) -> Check:
    """The check of an entry shape: a mapping class's :class:`Record`, or ``shape`` itself
    (such as :data:`Locations`)."""
    if isinstance(shape, type) and issubclass(shape, _Spec):
        return shape.schema
    checked: Check = shape
    return checked


# ==================================================================================================
# The mappings of a mission file
# ==================================================================================================
_SIDE = Integer(ge=1, le=MAX_GRID_SIDE)


@_record("workspace", {
    "rows": _SIDE, "cols": _SIDE, "cell_mm": Number(gt=0.0), "cell_px": Integer(gt=0),
    "start": CELL, "obstacles": ListOf(CELL),
})
class WorkspaceSpec(_Spec):
    """``workspace:`` — the grid (paper: 4 x 5 cells of 400 mm / 60 px)."""

    rows: int
    cols: int
    cell_mm: float = config.CELL_MM
    cell_px: int = config.CELL_PX
    start: Cell = (0, 0)
    obstacles: Sequence[Cell] = ()


@_record("this mapping", {"can_fail": Boolean()})
class MotionOptions(_Spec):
    """``{motion: {can_fail: true}}``: a move may end in ``fail.r.c`` instead of ``at.r.c``."""

    can_fail: bool = False


@_record("this mapping", {})
class AlertOptions(_Spec):
    """``{alert: {}}``: the alert module has no options."""


@_record("a capability", {"motion": MotionOptions.schema, "alert": AlertOptions.schema})
class CapabilitySpec(_Spec):
    """One item of ``capabilities:``, naming one capability and its options."""

    motion: MotionOptions | None = None
    alert: AlertOptions | None = None

    @property
    def name(self) -> str:
        """The capability this item names (``motion`` or ``alert``)."""
        return "motion" if self.motion is not None else "alert"

    def problem(self) -> str | None:
        count = (self.motion is not None) + (self.alert is not None)
        if count != 1:
            return (f"each item names one capability (motion or alert), got {count}; "
                    "write one '- ' item per capability")
        return None


class CapabilityItem:
    """An item of ``capabilities:``: a bare name ``motion`` means ``{motion: {}}``, and
    ``{motion: }`` (null options) the default options."""

    __slots__ = ()

    def check(self, value: Any, path: KeyPath, problems: list[Problem]) -> Any:
        record = CapabilitySpec.schema
        if isinstance(value, str):
            if value not in record.keys:
                message = messages.unknown_capability(value, list(record.keys))
                problems.append(Problem(path, message))
                return INVALID
            value = {value: {}}
        elif isinstance(value, dict):
            value = {k: ({} if v is None else v) for k, v in value.items()}
        return record.check(value, path, problems)


@_record("alert_in", {"rows": ListOf(Integer()), "cols": ListOf(Integer()),
                      "cells": ListOf(CELL)})
class ZoneSpec(_Spec):
    """``alert_in:`` — the alert zone: whole rows, whole columns and single cells (their union)."""

    rows: Sequence[int] = ()
    cols: Sequence[int] = ()
    cells: Sequence[Cell] = ()

    def problem(self) -> str | None:
        if not (self.rows or self.cols or self.cells):
            return "the alert zone is empty; give rows: [...], cols: [...] or cells: [[r, c], ...]"
        return None


#: A non-empty list of locations (the value of ``patrol:``, ``avoid:`` ...).
Locations = ListOf(LOCATION, min_length=1)


@_record("past_avoidance", {"avoid": Locations, "until": CONDITION})
class PastAvoidanceSpec(_Spec):
    """``past_avoidance: {avoid: [...], until: COND}`` — ``!l U p``."""

    avoid: Sequence[Cell | str]
    until: Cell | str


@_record("future_avoidance", {"if": CONDITION, "avoid": Locations})
class FutureAvoidanceSpec(_Spec):
    """``future_avoidance: {if: COND, avoid: [...]}`` — ``[](c -> [] !l)``."""

    if_: Cell | str
    avoid: Sequence[Cell | str]


@_record("restricted avoidance", {"location": LOCATION, "times": Integer(ge=0, le=10_000)})
class RestrictedSpec(_Spec):
    """``..._restricted_avoidance: {location: L, times: n}`` — counted visits of ``L``."""

    location: Cell | str
    times: int


@_record("a reaction", {"if": CONDITION, "then": CONDITION})
class ReactionSpec(_Spec):
    """``..._reaction: {if: COND, then: COND}`` and ``bound_delay`` — the trigger patterns."""

    if_: Cell | str
    then: Cell | str


@_record("wait", {"in": LOCATION, "until": CONDITION})
class WaitSpec(_Spec):
    """``wait: {in: L, until: COND}`` — ``l U p``: stay in ``L`` until ``COND``."""

    in_: Cell | str
    until: Cell | str


class EntrySpec(_Spec):
    """One item of ``mission:``: its one pattern key and the value of that key (of the shape
    the pattern declares)."""

    #: The key (``patrol``, ``sequenced_patrolling``, ``alert_in`` ...).
    kind: str
    value: Any


class EntryShape:
    """A mission entry: a mapping with exactly one of the pattern keys ``keys`` (key -> check
    of its value, in the order messages list them)."""

    __slots__ = ("keys",)

    def __init__(self, keys: Mapping[str, Check]) -> None:
        self.keys = dict(keys)

    def check(self, value: Any, path: KeyPath, problems: list[Problem]) -> Any:
        if type(value) is not dict:
            problems.append(Problem(path, expected(messages.A_MAPPING, value)))
            return INVALID
        before = len(problems)
        given = {key: shape.check(value[key], (*path, key), problems)
                 for key, shape in self.keys.items() if key in value}
        _unknown_keys(value, self.keys, path, problems)
        if len(problems) > before:
            return INVALID
        if len(given) != 1:
            got = ", ".join(sorted(given)) or "none"
            problems.append(Problem(
                path, "each mission entry has exactly one key (one pattern, such as patrol, "
                f"avoid or alert_in), got {got}; start a new '- ' item for each pattern",
            ))
            return INVALID
        ((kind, checked),) = given.items()
        return EntrySpec(kind=kind, value=checked)


@_record("a fluent", {"on": ListOf(Text()), "off": ListOf(Text()), "initially": Boolean()})
class FluentSpec(_Spec):
    """``Name: {on: [...], off: [...], initially: false}`` — MTSA's ``fluent Name = <on, off>``."""

    on: Sequence[str]
    off: Sequence[str]
    initially: bool = False


@_record("formulas", {"safety": ListOf(Text()), "goals": ListOf(Text()),
                      "assumptions": ListOf(Text())})
class FormulasSpec(_Spec):
    """``formulas:`` — raw FLTL, each list item one formula (MTSA syntax and semantics)."""

    safety: Sequence[str] = ()
    goals: Sequence[str] = ()
    assumptions: Sequence[str] = ()


class MissionSpec(_Spec):
    """The whole mission file (its schema is :func:`mission_model`'s, whose entries are the
    registered patterns)."""

    workspace: WorkspaceSpec
    name: str | None = None
    regions: Mapping[str, Sequence[Cell]] = _NO_ITEMS
    #: Without ``capabilities:`` the robot moves and has no alert.
    capabilities: Sequence[CapabilitySpec] = (CapabilitySpec(motion=MotionOptions()),)
    fluents: Mapping[str, FluentSpec] = _NO_ITEMS
    mission: Sequence[EntrySpec] = ()
    formulas: FormulasSpec = FormulasSpec()


def _null_is_empty(shape: Check) -> Check:
    """The check of a mission entry's value: ``key:`` with nothing after it reads as an empty
    mapping for mapping shapes (so that the message names the missing keys)."""
    if isinstance(shape, Record):
        return Record(shape.cls, shape.what, shape.keys, null_is_empty=True)
    return shape


class MissionSchema:
    """The schema of a whole mission file; ``entries`` are the keys a mission entry may have,
    in the order messages list them."""

    __slots__ = ("entries", "record")

    def __init__(self, entries: Mapping[str, Any]) -> None:
        entry = EntryShape({key: _null_is_empty(check_of(shape))
                            for key, shape in entries.items()})
        self.entries = tuple(entries)
        self.record = Record(MissionSpec, "a mission file", {
            "name": Nullable(Text(not_empty=True, blank="the mission name is blank; describe it")),
            "workspace": WorkspaceSpec.schema,
            "regions": MappingOf(ListOf(CELL, min_length=1, null_is_empty=False)),
            "capabilities": ListOf(CapabilityItem(), min_length=1, null_is_empty=False),
            "fluents": MappingOf(FluentSpec.schema),
            "mission": ListOf(entry),
            "formulas": _null_is_empty(FormulasSpec.schema),
        })

    def validate(self, data: Any) -> MissionSpec:
        """The file's plain data as a :class:`MissionSpec`; raises :class:`SchemaError` with
        every problem found. Linear in the number of values."""
        spec: MissionSpec = self.record.validate(data)
        return spec


def mission_model(entries: Mapping[str, Any]) -> MissionSchema:
    """The schema of a whole mission file whose entries may have the keys of ``entries`` (mission
    key -> shape of its value, in the order error messages list them). O(number of keys)."""
    return MissionSchema(entries)
