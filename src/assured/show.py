"""Drawing a mission: the workspace grid of the paper with what the mission asks of each cell.

Two views of one picture:

* :func:`render_text` / :func:`print_mission` — the grid in box-drawing characters for the
  terminal, one letter per role (``S`` start, ``P`` patrol, ``A`` avoid, ``X`` obstacle) and ``~``
  filling the cells of the alert zone, coloured with rich when printed;
* :func:`draw_png` — the same grid as a PNG with matplotlib (imported lazily, Agg backend):
  patrol cells green, avoided cells red, obstacles dark red, the alert zone hatched, the start
  marked, row and column indices on the axes and the mission name as title.

Both take time linear in the number of cells.
"""

from __future__ import annotations

import textwrap
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from assured.errors import InputError
from assured.planning.mission.compiler import Mission
from assured.workspace.grid import Cell

if TYPE_CHECKING:
    from rich.console import Console

__all__ = ["LEGEND", "cell_letters", "draw_png", "print_mission", "render_text"]

#: Letter, meaning and rich style of each role a cell can have, in drawing order.
LEGEND: tuple[tuple[str, str, str], ...] = (
    ("S", "start", "bold cyan"),
    ("P", "patrol", "bold green"),
    ("A", "avoid", "bold red"),
    ("X", "obstacle", "bold white on dark_red"),
    ("~", "alert zone", "yellow"),
)
_STYLE = {letter: style for letter, _, style in LEGEND}
_CELL_WIDTH = 3

Segment = tuple[str, str]  # (text, rich style; "" for none)


def cell_letters(mission: Mission, cell: Cell) -> str:
    """The role letters of ``cell`` in legend order (``"SP"``, ``"X"``, ``""``), without ``~``."""
    roles = (
        (cell == mission.grid.start, "S"),
        (cell in mission.patrol_cells, "P"),
        (cell in mission.avoid_cells, "A"),
        (cell in mission.obstacles, "X"),
    )
    return "".join(letter for present, letter in roles if present)


def _cell_segments(mission: Mission, cell: Cell) -> Iterator[Segment]:
    """The three characters of one cell: its letters centred, padded with ``~`` in the zone."""
    letters = cell_letters(mission, cell)[:_CELL_WIDTH]
    fill = "~" if cell in mission.alert_cells else " "
    pad = _CELL_WIDTH - len(letters)
    left, right = pad // 2, pad - pad // 2
    zone_style = _STYLE["~"] if fill == "~" else ""
    if left:
        yield fill * left, zone_style
    for letter in letters:
        yield letter, _STYLE[letter]
    if right:
        yield fill * right, zone_style


def _segments(mission: Mission) -> Iterator[Segment]:
    """The whole drawing as styled pieces of text (``render_text`` joins the text)."""
    grid = mission.grid
    problem = mission.problem
    margin = len(str(grid.rows - 1)) + 1
    yield mission.name + "\n", "bold"
    yield (
        f"{mission.source}: {grid.rows} x {grid.cols} cells of {grid.cell_mm:g} mm "
        f"({grid.cell_px} px), start {grid.start}, "
        f"capabilities: {', '.join(mission.capabilities.names())}\n"
    ), "dim"
    yield (
        f"problem: {len(problem.safety)} safety, {len(problem.guarantees)} goals, "
        f"{len(problem.assumptions)} assumptions, {len(problem.fluents)} fluents; "
        f"environment {problem.environment.num_states} states, "
        f"{problem.environment.num_transitions} transitions\n"
    ), "dim"
    for label, reading in mission.readings:  # which compiled form a fairness entry has
        yield f"reading: {label}: {reading.describe()}\n", "dim"
    yield "\n", ""

    header = "".join(f"{col:^{_CELL_WIDTH + 1}}" for col in range(grid.cols))
    yield " " * (margin + 1) + header.rstrip() + "\n", "dim"
    bar = "─" * _CELL_WIDTH

    def rule(left: str, middle: str, right: str) -> str:
        return " " * margin + left + middle.join([bar] * grid.cols) + right + "\n"

    yield rule("┌", "┬", "┐"), "dim"
    for row in range(grid.rows):
        yield f"{row:>{margin - 1}} ", "dim"
        yield "│", "dim"
        for col in range(grid.cols):
            yield from _cell_segments(mission, (row, col))
            yield "│", "dim"
        yield "\n", ""
        if row < grid.rows - 1:
            yield rule("├", "┼", "┤"), "dim"
    yield rule("└", "┴", "┘"), "dim"

    yield " " * margin, ""
    for index, (letter, meaning, style) in enumerate(LEGEND):
        yield ("  " if index else ""), ""
        yield letter, style
        yield f" {meaning}", ""
    yield "\n", ""


def render_text(mission: Mission) -> str:
    """The mission's grid as plain text with box-drawing characters, and a legend.

    Each cell is three characters wide: its role letters (``S`` start, ``P`` patrol, ``A``
    avoid, ``X`` obstacle) centred, padded with ``~`` when the cell is in the alert zone.
    """
    return "".join(text for text, _ in _segments(mission))


def print_mission(mission: Mission, console: Console | None = None) -> None:
    """Print :func:`render_text` on ``console`` (a new rich Console if None), in colour."""
    from rich.console import Console
    from rich.text import Text

    from assured.terminal import printable

    text = Text(no_wrap=True, overflow="ignore")
    for piece, style in _segments(mission):  # the mission's name and path are the user's text
        text.append(printable(piece), style=style or None)
    (console or Console()).print(text, end="", soft_wrap=True)


def draw_png(mission: Mission, path: str | Path, *, dpi: int = 100) -> Path:
    """Draw the mission's workspace into a PNG file at ``path`` and return the path.

    Patrol cells are green, avoided cells light red, obstacles dark red, the alert zone is
    hatched, the start cell carries a marker; axes show row and column indices (row 0 at the
    top, as in the camera image) and the title is the mission name. Matplotlib is imported here
    (Agg backend, no pyplot state), so importing :mod:`assured.show` stays cheap.
    Raises :class:`InputError` when the file cannot be written.
    """
    figure, _, handles = mission_figure(mission)
    return save_figure(figure, handles, path, dpi=dpi)


def mission_figure(mission: Mission) -> tuple[Any, Any, list[Any]]:
    """A matplotlib figure of the mission's grid (see :func:`draw_png`) in cell units, with its
    axes and legend handles, for other drawings (the simulated path) to add to."""
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import to_rgb
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch, Rectangle

    grid = mission.grid
    longest = max(grid.rows, grid.cols)
    side_in = 0.6 if longest <= 16 else 10.0 / longest  # big grids keep a ~10 inch figure
    width_in = max(3.5, grid.cols * side_in + 2.2)
    height_in = max(2.5, grid.rows * side_in + 1.5)
    figure = Figure(figsize=(width_in, height_in), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.add_subplot()

    colours = {
        "patrol": "#66bb6a", "avoid": "#ef9a9a", "obstacle": "#8b1a1a", "free": "#ffffff",
        "zone": "#f9a825", "start": "#1565c0", "line": "#9e9e9e",
    }
    # Cell colours as one image (fast for big grids), obstacles over avoid over patrol.
    faces = np.empty((grid.rows, grid.cols, 3))
    faces[:, :] = to_rgb(colours["free"])
    for cells, colour in ((mission.patrol_cells, "patrol"), (mission.avoid_cells, "avoid"),
                          (mission.obstacles, "obstacle")):
        for row, col in cells:
            faces[row, col] = to_rgb(colours[colour])
    axes.imshow(faces, extent=(0, grid.cols, grid.rows, 0), interpolation="nearest")
    if longest <= 100:
        axes.hlines(range(grid.rows + 1), 0, grid.cols, colors=colours["line"], linewidth=1.0)
        axes.vlines(range(grid.cols + 1), 0, grid.rows, colors=colours["line"], linewidth=1.0)
    for row, col in sorted(mission.patrol_cells & mission.avoid_cells):
        # Patrolled and avoided (an unrealizable mission): a green square inside the red.
        axes.add_patch(Rectangle((col + 0.25, row + 0.25), 0.5, 0.5,
                                 facecolor=colours["patrol"], edgecolor="none"))
    for row, first, last in _row_runs(mission.alert_cells):
        axes.add_patch(Rectangle((first, row), last - first + 1, 1, facecolor="none",
                                 hatch="///", edgecolor=colours["zone"], linewidth=0.0))
    start_row, start_col = grid.start
    axes.plot(start_col + 0.5, start_row + 0.5, marker="o", markersize=12,
              color=colours["start"], markeredgecolor="white", zorder=5)

    axes.set_xlim(0, grid.cols)
    axes.set_ylim(grid.rows, 0)  # row 0 at the top, as in the camera image
    axes.set_aspect("equal")
    step = max(1, max(grid.rows, grid.cols) // 20)
    axes.set_xticks([c + 0.5 for c in range(0, grid.cols, step)],
                    [str(c) for c in range(0, grid.cols, step)])
    axes.set_yticks([r + 0.5 for r in range(0, grid.rows, step)],
                    [str(r) for r in range(0, grid.rows, step)])
    axes.tick_params(length=0)
    axes.xaxis.tick_top()
    axes.set_xlabel("col")
    axes.xaxis.set_label_position("top")
    axes.set_ylabel("row")
    axes.set_title(textwrap.fill(mission.name, width=max(24, int(width_in * 10))), fontsize=10)

    handles = [
        Patch(facecolor=colours["patrol"], edgecolor=colours["line"], label="patrol"),
        Patch(facecolor=colours["avoid"], edgecolor=colours["line"], label="avoid"),
        Patch(facecolor=colours["obstacle"], edgecolor=colours["line"], label="obstacle"),
        Patch(facecolor="none", edgecolor=colours["zone"], hatch="///", label="alert zone"),
        Line2D([], [], marker="o", linestyle="none", markersize=9, color=colours["start"],
               label="start"),
    ]
    return figure, axes, handles


def save_figure(figure: Any, handles: list[Any], path: str | Path, *, dpi: int = 100) -> Path:
    """Add the legend and write ``figure`` as a PNG (clean :class:`InputError` on failure)."""
    figure.legend(handles=handles, loc="outside right upper", fontsize=8, frameon=False)
    target = Path(path)
    try:
        figure.savefig(target, dpi=dpi, format="png", bbox_inches="tight", pad_inches=0.15)
    except OSError as err:
        raise InputError(
            f"cannot write the PNG to {target}: {err.strerror or err}; check that the folder "
            "exists and is writable"
        ) from None
    return target


def _row_runs(cells: frozenset[Cell]) -> list[tuple[int, int, int]]:
    """``(row, first_col, last_col)`` of each maximal horizontal run of ``cells``."""
    runs: list[tuple[int, int, int]] = []
    for row, col in sorted(cells):
        if runs and runs[-1][0] == row and runs[-1][2] == col - 1:
            runs[-1] = (row, runs[-1][1], col)
        else:
            runs.append((row, col, col))
    return runs
