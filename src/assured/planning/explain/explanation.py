"""Why a mission has no controller (``assured explain``): a minimal unrealizable core, the
environment's winning play, and the reason in plain words, on a drawing of the grid.

When synthesis fails the user needs three things (what users of LTLMoP, TuLiP and gr1c ask for
most):

1. **which entries clash** — :func:`~assured.planning.explain.core.find_core` finds a minimal set
   of mission entries that is already unrealizable, by linear deletion (each check inferred by
   monotonicity, solved on the whole problem's game, or a synthesis of its own);
2. **how the environment wins** — a play of the environment's winning strategy against every
   controller, as a short lasso (:mod:`assured.planning.synthesis.counterstrategy`,
   :mod:`assured.planning.explain.play`);
3. **why, in words** — :mod:`assured.planning.explain.causes` recognises the common causes by
   analysing the core's entries, the grid and the game.

:func:`explain` puts them together; :meth:`Explanation.lines` is the terminal text (with the grid
drawn in characters) and :func:`~assured.planning.explain.drawing.draw_png` the same picture as
a PNG.
"""

from __future__ import annotations

import re
import textwrap
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from assured import config
from assured.errors import InputError
from assured.planning.explain.causes import Cause, Diagnosis, infer_grid, targets
from assured.planning.explain.core import entries_and_assumed, find_core
from assured.planning.explain.drawing import grid_text
from assured.planning.explain.play import play_effect
from assured.planning.game.problem import ControlProblem, Objective
from assured.planning.mission.compiler import IN_ZONE_FLUENT, Mission
from assured.planning.mission.environment import cell_of_action
from assured.planning.synthesis.counterstrategy import Lasso, counter_play, counterstrategy
from assured.planning.synthesis.gr1 import Solution
from assured.planning.synthesis.pipeline import SynthesisResult
from assured.workspace.grid import Cell, Grid

__all__ = ["Explanation", "explain"]


@dataclass(frozen=True)
class Explanation:
    """Why a mission has no controller: its core, the reasons, and the environment's play."""

    name: str
    core: tuple[Objective, ...]
    assumed: tuple[Objective, ...]
    entries: int
    causes: tuple[Cause, ...]
    lasso: Lasso
    grid: Grid | None
    checks: int
    seconds: float
    target_cells: frozenset[Cell] = frozenset()
    avoided_cells: frozenset[Cell] = frozenset()
    zone_cells: frozenset[Cell] = frozenset()
    #: how many of the ``checks`` of the core were syntheses of their own
    syntheses: int = 0

    @property
    def reasons(self) -> list[str]:
        """The reasons in plain words, the most specific first."""
        return [cause.text for cause in self.causes]

    @property
    def kind(self) -> str:
        """The kind of the first cause (one of :data:`CAUSES`)."""
        return self.causes[0].kind

    @property
    def core_labels(self) -> tuple[str, ...]:
        return tuple(o.label for o in self.core)

    def summary(self) -> list[str]:
        """A few lines for ``assured synth`` when it fails: the core, the first reason, the play."""
        lines = [f"no controller exists for '{self.name}'"]
        lines += _wrapped(f"core: {self._core_text()}", "  ")
        lines += _wrapped(f"why: {self.causes[0].text}", "  ")
        lines += _wrapped(f"the environment's play: {self.lasso.describe()}", "  ")
        lines.append("  (run 'assured explain' for the whole explanation and a drawing)")
        return lines

    def lines(self, *, drawing: bool = True) -> list[str]:
        """The whole explanation as terminal text; with ``drawing``, the grid in characters."""
        lines = [f"{self.name}: no controller exists"]
        lines += _wrapped(
            f"minimal unrealizable core ({self.checks} checks, {self.syntheses} syntheses, "
            f"{self.seconds:.2f} s): "
            + self._core_text(), "",
        )
        for objective in self.core:
            lines.append(f"  - {objective.label}")
        if self.assumed:
            lines += _wrapped(
                "kept in every check: " + ", ".join(o.label for o in self.assumed), "  ",
            )
        lines.append("why:")
        for cause in self.causes:
            lines += _wrapped(cause.text, "  - ", "    ")
        lines.append("the environment's winning play (every controller loses against it):")
        lines += _wrapped(self.lasso.describe(), "  ", "  ")
        lines += _wrapped(play_effect(self.lasso), "  ", "  ")
        if drawing and self.grid is not None:
            lines.append("")
            lines += grid_text(self)
        return lines

    def _core_text(self) -> str:
        if not self.core:
            return "the environment alone has no controller (no mission entry is needed)"
        return f"{len(self.core)} of {self.entries} entries already impossible together"


_CELL_TEXT = re.compile(r"\((\d+), (\d+)\)")


def _wrapped(text: str, first: str, rest: str | None = None) -> list[str]:
    """``text`` wrapped at 100 columns, never inside a cell ``(r, c)``."""
    glued = _CELL_TEXT.sub("(\\1,\u00a0\\2)", text)  # a no-break space textwrap keeps
    lines = textwrap.wrap(
        glued, width=100, initial_indent=first,
        subsequent_indent=rest if rest is not None else first,
        break_on_hyphens=False, break_long_words=False,
    ) or [first]
    return [line.replace("\u00a0", " ") for line in lines]


# ==================================================================================================
# explain
# ==================================================================================================
def explain(
    subject: Mission | ControlProblem,
    *,
    max_states: int = config.MAX_GAME_STATES,
    whole: SynthesisResult | None = None,
    progress: Callable[[str, int], None] | None = None,
) -> Explanation:
    """Explain why ``subject`` has no controller: its core, the environment's play, the causes.

    Steps: :func:`find_core` (about n + 2 checks for n entries, each at most a synthesis); the
    environment's strategy on the core's game and one short play of it
    (:func:`~assured.planning.synthesis.counterstrategy.counter_play`);
    then the causes, each linear in the grid or the game: breadth-first searches on the grid for
    walled-in targets and broken orders, a breadth-first search of the game for the first
    situation in which every action is forbidden. The grid is the mission's, or inferred from the
    environment's actions when a bare :class:`ControlProblem` is given.

    ``whole`` is :func:`~assured.planning.explain.core.whole_check` of the problem when the
    caller has run it already. Raises :class:`InputError` when the mission is realizable.
    """
    grid: Grid | None
    if isinstance(subject, Mission):
        problem, grid = subject.problem, subject.grid
        patterns: Mapping[str, Any] = {p.label: p for p in subject.patterns}
    else:
        problem, grid, patterns = subject, infer_grid(subject), {}
    if problem.nonblocking:
        raise InputError(
            f"{problem.name} asks for the non-blocking objective; its explanation is "
            "assured.planning.explain.nonblocking.explain_blocking"
        )
    began = time.perf_counter()
    core = find_core(problem, max_states=max_states, whole=whole, progress=progress)
    solution = core.result.solution
    assert isinstance(solution, Solution)  # a GR(1) problem has a GR(1) solution
    strategy = counterstrategy(core.result.game, solution)
    lasso = counter_play(strategy)
    diagnosis = Diagnosis(core, strategy, lasso, grid, patterns)
    causes = diagnosis.causes()
    zone: set[Cell] = set()
    for objective in core.core:
        for fluent in objective.fluents:
            if fluent.name == IN_ZONE_FLUENT:
                zone |= {c for a in fluent.initiating if (c := cell_of_action(a)) is not None}
    cells = {c for o in core.core for t in targets(o) for c in t.cells}
    return Explanation(
        problem.name, core.core, core.assumed, len(entries_and_assumed(problem)[0]),
        tuple(causes), lasso,
        grid, core.checks, time.perf_counter() - began, frozenset(cells),
        frozenset(diagnosis.avoided), frozenset(zone), core.syntheses,
    )
