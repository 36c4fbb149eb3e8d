"""A progress line for long planning work (synthesis, checking, explanation, FSP composition).

The planning layer reports progress through a plain callback, ``progress(stage, count)``, called
at stage boundaries and once per breadth-first layer or fixpoint round (never per state), and only
when a caller passed one: with ``progress=None`` nothing is called and nothing costs. The command
line passes a :class:`ProgressLine`, which writes one line on stderr, rewritten in place
(``synthesis: game 1,204,331 states (3.2 s)``), and only once the work has lasted
:data:`~assured.config.PROGRESS_DELAY_S`, so that a run of a second leaves no trace of it; it is
wiped when the work ends. It is our own few lines (no rich, whose import alone costs more than
the short runs it would decorate). The clock is injected, so tests never sleep.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TextIO

from assured import config

__all__ = ["UNITS", "Progress", "ProgressLine"]

Progress = Callable[[str, int], None]

#: what the count of each stage counts
UNITS = {
    "game": "states", "directed": "states explored", "solve": "fixpoint iterations",
    "check": "closed-loop states", "core": "sub-missions solved", "compose": "product states",
}

_CLEAR = "\r\x1b[K"  # back to the start of the line, erase it


class ProgressLine:
    """``progress(stage, count)`` drawn as one line on ``stream`` (see the module docstring)."""

    def __init__(self, stream: TextIO, what: str, *, clock: Callable[[], float] = time.monotonic,
                 delay_s: float = config.PROGRESS_DELAY_S,
                 redraw_s: float = config.PROGRESS_REDRAW_S) -> None:
        self.stream, self.what, self.clock = stream, what, clock
        self.delay_s, self.redraw_s = delay_s, redraw_s
        self.began = clock()
        self.drawn_at: float | None = None
        self.stage = ""

    def __call__(self, stage: str, count: int) -> None:
        now = self.clock()
        if now - self.began < self.delay_s:
            return
        if self.drawn_at is not None and now - self.drawn_at < self.redraw_s \
                and stage == self.stage:
            return
        self.stage, self.drawn_at = stage, now
        unit = UNITS.get(stage, "")
        self.stream.write(f"{_CLEAR}{self.what}: {stage} {count:,} {unit} "
                          f"({now - self.began:.1f} s)")
        self.stream.flush()

    def close(self) -> None:
        """Wipe the line, if it was ever drawn."""
        if self.drawn_at is not None:
            self.stream.write(_CLEAR)
            self.stream.flush()
            self.drawn_at = None
