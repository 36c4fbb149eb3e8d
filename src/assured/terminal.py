"""Printing a user's text on a terminal safely (the command line of the system).

Mission names, labels, fluent and region names, paths and values given on the command line are
the user's text; printed raw, a control character in them is a command to the terminal (an
escape sequence recolours or rewrites the screen, a carriage return overwrites the line, a bidi
override reorders what is shown). :func:`printable` shows every such character as its Python
escape (``\\x1b``, ``\\r``, ``\\u202e``) instead; line breaks and tabs stay, since the command's
own messages are laid out with them. :class:`assured.console.SafeConsole` applies it to
everything printed. Output that is data (``--json``, FSP written to stdout) is left as it is: JSON
escapes control characters itself. This module imports nothing beyond the standard library, so
the command's option checks can use it without paying for the terminal library.
"""

from __future__ import annotations

import unicodedata

__all__ = ["printable"]

_KEPT = frozenset("\n\t")


def _unsafe(character: str) -> bool:
    # Cc: C0 and C1 control characters (ESC, BEL, CR, CSI...); Cf: format characters (bidi
    # overrides and isolates, zero-width joiners); Cs: lone surrogates from undecodable bytes
    return character not in _KEPT and unicodedata.category(character) in ("Cc", "Cf", "Cs")


def printable(text: str) -> str:
    r"""``text`` with every control, format and surrogate character shown as its escape.
    O(len(text)).

    >>> printable("evil \x1b[31mred\x1b[0m\r\u202e")
    'evil \\x1b[31mred\\x1b[0m\\r\\u202e'
    >>> printable("line one\n\tline two")
    'line one\n\tline two'
    """
    if text.isprintable():
        return text
    return "".join(
        character.encode("unicode_escape", errors="backslashreplace").decode("ascii")
        if _unsafe(character) else character
        for character in text
    )

