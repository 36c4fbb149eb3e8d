"""Reading and writing controllers: JSON (ours), and Aldebaran ``.aut`` through ``export``.

The JSON form is what the Enactor loads; it keeps the alphabet and which actions are
controllable, so a controller file is self-contained.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from json.encoder import encode_basestring_ascii
from pathlib import Path
from typing import Any

from assured import config
from assured.errors import InputError
from assured.planning.automata.lts import LTS
from assured.planning.automata.printers import read_aut
from assured.textfile import read_text

FORMAT = "assured.controller"
VERSION = 1


def controller_to_json(controller: LTS, *, mission: str = "") -> str:
    """The controller as an ``assured.controller`` JSON document, exactly the text
    ``json.dumps(document, indent=1)`` gives, with the two long lists (the alphabet, a grid's
    hundreds of thousands of action names, and the transitions) joined in bulk: the encoder
    ``json`` uses for indented output works value by value in Python. O(size of the text)."""
    header = {
        "format": FORMAT,
        "version": VERSION,
        "name": controller.name,
        "mission": mission,
        "initial": controller.initial,
        "num_states": controller.num_states,
    }
    fields = [f" {json.dumps(key)}: {json.dumps(value)}" for key, value in header.items()]
    fields.append(' "actions": ' + _json_list(map(encode_basestring_ascii, controller.actions)))
    controllable = sorted(controller.controllable)
    fields.append(' "controllable": ' + _json_list(map(encode_basestring_ascii, controllable)))
    fields.append(' "transitions": ' + _json_list(
        f"[\n   {s},\n   {encode_basestring_ascii(a)},\n   {t}\n  ]"
        for s, a, t in controller.transitions()
    ))
    return "{\n" + ",\n".join(fields) + "\n}"


def _json_list(items: Iterable[str]) -> str:
    """Encoded ``items`` (JSON texts, never empty) as a list at the second level of an
    ``indent=1`` document."""
    body = ",\n  ".join(items)
    return f"[\n  {body}\n ]" if body else "[]"


#: The most states a controller file may declare: synthesis never writes a controller larger
#: than the game it comes from (``config.MAX_GAME_STATES``).
MAX_CONTROLLER_STATES = config.MAX_GAME_STATES
#: Longest integer literal a controller file may hold (a state id below 10**18).
_MAX_INT_DIGITS = 18


def _no_constant(name: str) -> Any:
    raise InputError(f"{name} is not a number a controller file may hold (JSON has no {name})")


def _bounded_int(text: str) -> int:
    if len(text.lstrip("-")) > _MAX_INT_DIGITS:
        raise InputError(f"the number {text[:12]}... has {len(text)} digits; a state id or a "
                         f"count in a controller file has at most {_MAX_INT_DIGITS}")
    return int(text)


def _count(document: dict[str, Any], key: str, low: int, high: int) -> int:
    value = document[key]
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError(f'"{key}" is {json.dumps(value)[:40]}, not a whole number')
    if not low <= value <= high:
        raise InputError(f'"{key}" is {value}, outside {low}..{high}')
    return value


def controller_from_json(text: str, source: str = "<json>") -> LTS:
    """The controller of an ``assured.controller`` JSON document.

    Every value is checked before anything is built: ``num_states`` is 1 ..
    :data:`MAX_CONTROLLER_STATES`, ``initial`` and every state id of a transition are whole
    numbers in ``0 .. num_states - 1`` (no ``true``, ``1.5``, ``"1"``, ``Infinity``, ``NaN`` or a
    number of thousands of digits), actions are text; nesting too deep for the JSON reader is
    an :class:`~assured.errors.InputError` too. O(size of the text)."""
    try:
        document: Any = json.loads(text, parse_constant=_no_constant, parse_int=_bounded_int)
    except json.JSONDecodeError as error:
        raise InputError(
            f"{source}:{error.lineno}:{error.colno}: not valid JSON ({error.msg})"
        ) from None
    except InputError as error:
        raise InputError(f"{source}: {error}; write it again with 'assured synth'") from None
    except RecursionError:
        raise InputError(
            f"{source}: the JSON nests arrays or objects too deeply to be a controller (a "
            "controller file nests three deep); write it again with 'assured synth'"
        ) from None
    if not isinstance(document, dict) or document.get("format") != FORMAT:
        raise InputError(
            f"{source}: not an assured controller (expected a JSON object with "
            f"\"format\": \"{FORMAT}\", as written by 'assured synth')"
        )
    try:
        num_states = _count(document, "num_states", 1, MAX_CONTROLLER_STATES)
        initial = _count(document, "initial", 0, num_states - 1)
        actions, controllable = document["actions"], document["controllable"]
        if not isinstance(actions, list) or not all(isinstance(a, str) for a in actions):
            raise InputError('"actions" is not a list of action names')
        if not isinstance(controllable, list) or not all(isinstance(a, str) for a in controllable):
            raise InputError('"controllable" is not a list of action names')
        transitions: list[tuple[int, str, int]] = []
        listed = document["transitions"]
        if not isinstance(listed, list):
            raise InputError('"transitions" is not a list of [source, action, target]')
        for number, item in enumerate(listed):
            if (not isinstance(item, list) or len(item) != 3 or not isinstance(item[1], str)
                    or not all(isinstance(v, int) and not isinstance(v, bool)
                               for v in (item[0], item[2]))):
                raise InputError(f"transition {number} is {json.dumps(item)[:60]}, not "
                                 "[source state, action name, target state]")
            if not (0 <= item[0] < num_states and 0 <= item[2] < num_states):
                raise InputError(f"transition {number} ({item[0]}, {item[1]}, {item[2]}) names "
                                 f"a state outside 0..{num_states - 1}")
            transitions.append((item[0], item[1], item[2]))
        return LTS.from_transitions(
            transitions, actions=actions, controllable=controllable, initial=initial,
            num_states=num_states, name=str(document.get("name", "C")),
        )
    except InputError as error:
        raise InputError(f"{source}: {error}; write it again with 'assured synth'") from None
    except KeyError as error:
        raise InputError(
            f"{source}: malformed controller (no {error} key); write it again with "
            "'assured synth'"
        ) from None


#: The controller formats :func:`read_controller_file` tells apart, and how they are named.
FORMATS = {
    "json": "assured's JSON controller",
    "aut": "an Aldebaran .aut LTS",
    "mtsa": "MTSA's printed controller (FSP)",
}


def controller_format(text: str) -> str:
    """Which format ``text`` is in, from its content rather than a file name (MTSA saves the
    controllers it prints as ``.txt``): ``json`` when it starts with ``{``, ``aut`` when it
    starts with Aldebaran's ``des`` header, ``mtsa`` otherwise (a listing such as
    ``Q0 = (a -> Q1)``, with or without MTSA's ``Process:`` header). O(1)."""
    head = text.lstrip("\ufeff \t\r\n")
    if head.startswith("{"):
        return "json"
    if head.startswith("des") and head[3:].lstrip().startswith("("):
        return "aut"
    return "mtsa"


def read_controller_file(
    path: str | Path, *, controllable: frozenset[str] = frozenset(), alphabet: tuple[str, ...] = ()
) -> tuple[LTS, str]:
    """A controller file in any of :data:`FORMATS`, recognised by its content
    (:func:`controller_format`), and the format it was in. For ``aut`` and ``mtsa`` the caller
    gives the controllable actions and the alphabet (a printed controller does not list actions
    that label no transition)."""
    file = Path(path)
    text = read_text(file, "controller file")
    kind = controller_format(text)
    if kind == "aut":
        return read_aut(text, controllable=controllable, source=str(file)), kind
    if kind == "mtsa":
        from assured.planning.fsp import read_mtsa_controller

        return read_mtsa_controller(
            text, controllable=controllable, alphabet=alphabet, source=str(file)
        ), kind
    return controller_from_json(text, str(file)), kind


def read_controller(
    path: str | Path, *, controllable: frozenset[str] = frozenset(), alphabet: tuple[str, ...] = ()
) -> LTS:
    """The controller of :func:`read_controller_file`, whatever its format."""
    return read_controller_file(path, controllable=controllable, alphabet=alphabet)[0]
