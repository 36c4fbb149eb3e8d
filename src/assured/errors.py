"""The exceptions of ``assured``.

Every error a user can cause by bad input is an :class:`InputError` (a :class:`ValueError`) whose
message says what is wrong, where, and how to fix it. The command line turns these into a clean
message and exit code 2, never a traceback.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SourceLocation:
    """A place in a text: file (or a label such as ``<formula>``), 1-based line and column."""

    source: str
    line: int
    column: int

    def __str__(self) -> str:
        return f"{self.source}:{self.line}:{self.column}"


def caret_excerpt(text: str, line: int, column: int) -> str:
    """The line ``line`` of ``text`` with a caret under ``column`` (both 1-based)."""
    lines = text.splitlines() or [""]
    line = min(max(line, 1), len(lines))
    body = lines[line - 1].expandtabs(1)
    return f"    {body}\n    {' ' * max(column - 1, 0)}^"


class AssuredError(Exception):
    """Base of every error raised on purpose by ``assured``."""


class InputError(AssuredError, ValueError):
    """Bad input: a mission file, a formula, a grid or a command-line value."""


class FormulaSyntaxError(InputError):
    """An FLTL formula or fluent declaration that does not parse."""

    def __init__(self, message: str, location: SourceLocation, excerpt: str = "") -> None:
        self.location = location
        self.excerpt = excerpt
        text = f"{location}: {message}"
        if excerpt:
            text += "\n" + excerpt
        super().__init__(text)


class UnknownNameError(InputError):
    """A formula names an action or fluent that the environment does not have."""


class UnsupportedFormulaError(InputError):
    """A formula outside the fragment the synthesiser compiles; the message names the part."""


class WorkspaceError(InputError):
    """A grid, cell or obstacle that does not make sense (outside the grid, a blocked start...)."""


class MissionError(InputError):
    """A mission file that cannot be read or validated; the message names file and key path."""


class GameTooLargeError(AssuredError, RuntimeError):
    """The product game would exceed the configured state limit."""


class UndecidedError(GameTooLargeError):
    """No verdict within the limits: a sound strengthening of the mission was unrealizable and
    the exact problem is beyond them (a limit reached, like :class:`GameTooLargeError`)."""


class UntrustworthyResultError(AssuredError, RuntimeError):
    """A result computed from the user's data that the data cannot support (an identification
    from a log that did not excite the plant, a poor fit, uncertain parameters); the message
    lists why and what to record instead."""


class RigSetupError(AssuredError, RuntimeError):
    """A part of the running system (robot, camera) could not be connected, or not in time."""


class RobotLinkError(RigSetupError):
    """The serial link to the robot's board could not be opened, or its board does not answer
    with the assured protocol; the message names the port and what to check."""


class ProtocolVersionError(RobotLinkError):
    """The robot's firmware speaks another version of the serial protocol."""


class MessageFormatError(InputError):
    """Bytes from the network that are not a message this version reads (wrong magic, version,
    kind or a damaged header); the receiver drops them and counts them."""


class StartCellError(InputError):
    """The robot the camera sees does not stand where the mission says it starts (or is not
    seen on the grid at all before the run): the controller was synthesised for that start."""
