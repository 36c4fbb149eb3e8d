"""The command's console: rich output with the user's text made safe (the command line of the
system).

:class:`SafeConsole` prints everything through :func:`assured.terminal.printable`, so a control
character in a mission name or a path is shown as its escape, never sent to the terminal. It is
kept apart from :mod:`assured.terminal` because importing the terminal library costs tens of
milliseconds, which ``--help``, ``--version`` and the option checks never pay.
"""

from __future__ import annotations

from typing import Any

from rich.console import Console

from assured.terminal import printable

__all__ = ["SafeConsole"]


class SafeConsole(Console):
    """A rich console that prints every text it is given through :func:`printable` (markup,
    when enabled, is the command's own: it contains no control character)."""

    def print(self, *objects: Any, **options: Any) -> None:
        super().print(*(printable(o) if isinstance(o, str) else o for o in objects), **options)
