"""Error messages for mission files that break the schema (paper, Sect. "User Specification":
the second pass of reading a mission file, as the user sees it).

The schema (:mod:`assured.planning.mission.schema`) records each value it refuses as a
:class:`Problem`: the key path of the value (or of the key) at fault and a message worded by the
functions here. :func:`validation_error` turns them into one line each,
``file:line:column: key.path: message``, at the position of the YAML node the path names
(:mod:`assured.planning.mission.source` keeps them): unknown keys list the allowed ones and
suggest the closest, missing keys say what the mapping needs, wrong types say what was expected
and what was found. Linear in the number of problems times the depth of the file.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from typing import Any, NamedTuple

from assured.errors import MissionError, caret_excerpt
from assured.planning.mission.source import Document, KeyPath, format_path

__all__ = [
    "AN_INTEGER",
    "A_BOOLEAN",
    "A_FINITE_NUMBER",
    "A_LIST",
    "A_MAPPING",
    "A_NUMBER",
    "EMPTY_TEXT",
    "TEXT",
    "Problem",
    "expected",
    "missing_key",
    "out_of_bounds",
    "show_value",
    "too_short",
    "unknown_capability",
    "unknown_key",
    "validation_error",
]

_MAX_REPORTED = 5

#: What a value of each kind is called in "expected ..., got ..." messages.
AN_INTEGER = "an integer"
TEXT = "text (quote it if it looks like a number or true/false)"
A_BOOLEAN = "true or false"
A_NUMBER = "a number"
A_FINITE_NUMBER = "a finite number"
A_LIST = "a list ([a, b] or one '- ' item per line)"
A_MAPPING = "a mapping (key: value)"
EMPTY_TEXT = "must not be empty"


class Problem(NamedTuple):
    """One value of a mission file the schema refuses: the key path of the value, or with
    ``at_key`` the path of the key at fault (its last part, in the mapping ``path[:-1]``)."""

    path: KeyPath
    message: str
    at_key: bool = False


def validation_error(document: Document, problems: Sequence[Problem]) -> MissionError:
    """One message per problem of ``document`` (in file order, at most five), each with its
    position; the first with the line and a caret."""
    found: list[tuple[tuple[int, int], str]] = []
    for problem in problems:
        where = document.location(problem.path, key=problem.at_key)
        shown = problem.path[:-1] if problem.at_key else problem.path
        found.append(((where.line, where.column), f"{where}: {format_path(shown)}: "
                       f"{problem.message}"))
    found.sort(key=lambda p: p[0])  # stable: problems at one place keep the schema's order
    first = found[0][0]
    lines = [found[0][1], caret_excerpt(document.text, first[0], first[1])]
    lines += [text for _, text in found[1:_MAX_REPORTED]]
    if len(found) > _MAX_REPORTED:
        lines.append(f"... and {len(found) - _MAX_REPORTED} more problems")
    return MissionError("\n".join(lines))


def expected(what: str, value: Any) -> str:
    """``expected an integer, got 'four'``: ``what`` is one of the names above."""
    return f"expected {what}, got {show_value(value)}"


def out_of_bounds(relation: str, bound: float, value: Any) -> str:
    """``must be at least 1, got 0``; ``relation`` is "at least", "greater than", "at most"."""
    return f"must be {relation} {bound}, got {show_value(value)}"


def too_short(min_length: int) -> str:
    return f"needs at least {min_length} item(s), got an empty list"


def missing_key(key: str, what: str, required: Sequence[str]) -> str:
    """A required key absent from the mapping ``what`` (``workspace``, ``a fluent`` ...)."""
    return f"missing key '{key}' ({what} needs: {', '.join(required)}); add it"


def unknown_key(key: str, allowed: Sequence[str]) -> str:
    """A key the mapping does not have, the keys it has, and the closest of them."""
    close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
    hint = f"; did you mean '{close[0]}'?" if close else ""
    return f"unknown key '{key}' (allowed: {', '.join(allowed) or '?'}){hint}"


def unknown_capability(name: str, allowed: Sequence[str]) -> str:
    """A bare name in ``capabilities:`` that is no capability."""
    return f"unknown capability {show_value(name)} (allowed: {', '.join(allowed)})"


def show_value(value: Any) -> str:
    """A value as the user wrote it, shortened."""
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        text = repr(value)
    elif isinstance(value, dict):
        text = "a mapping {" + ", ".join(str(k) for k in value) + "}"
    elif isinstance(value, list | tuple):
        more = ", ..." if len(value) > 6 else ""
        text = "[" + ", ".join(show_value(v) for v in value[:6]) + more + "]"
    else:
        text = str(value)
    return text if len(text) <= 60 else text[:57] + "..."
