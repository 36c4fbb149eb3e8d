"""The ``assured`` command: a thin layer that wires the package's layers together.

Exit codes (each outcome its own): 0 success (realizable, check passed, run completed); 1 a check
that found violations (``check``, a monitored run that broke a formula or an assumption, a run
that did not complete); 2 bad input (what, where and how to fix it), or an optional dependency
missing; 3 unrealizable; 4 a limit reached (a game too large, or no verdict within the limits);
5 a runtime fault stopped the robot (lost camera, stale pose, lost link, SIGINT) or a part could
not be connected; 6 a result the data cannot support (``identify`` or ``tune --log`` on a step
log that does not determine the plant); 130 interrupted (Ctrl-C) while no run was going (a run
that is interrupted stops the robot: 5). :data:`EXIT_CODES` is the whole set.
"""

from __future__ import annotations

import contextlib
import copy
import gc
import inspect
import json
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, cast

import typer

from assured import cli_types as checked
from assured import config
from assured.errors import (
    AssuredError,
    GameTooLargeError,
    InputError,
    RigSetupError,
    UntrustworthyResultError,
)
from assured.memory import limit_memory, release_memory_limit
from assured.textfile import file_is_fsp

if TYPE_CHECKING:
    from assured.console import SafeConsole
    from assured.planning.game.problem import ControlProblem
    from assured.planning.synthesis.directed import DirectedProblem
    from assured.planning.synthesis.pipeline import SynthesisResult
    from assured.planning.synthesis.readings import MissionSynthesis
    from assured.robot.design import StepLog
    from assured.robot.params import RobotParams
    from assured.robot.serial_link import SerialConfig
    from assured.sim.report import SimReport
    from assured.web.hub import LiveHub

EXIT_OK = 0
EXIT_VIOLATION = 1
EXIT_BAD_INPUT = 2
EXIT_UNREALIZABLE = 3
EXIT_LIMIT = 4
EXIT_FAULT = 5
EXIT_UNTRUSTED = 6
EXIT_INTERRUPTED = 130  # the shell's convention for a process ended by SIGINT (128 + 2)
#: every exit code of the command and its meaning (docs/architecture.md lists the same)
EXIT_CODES = {
    EXIT_OK: "success", EXIT_VIOLATION: "violations, or a run that did not complete",
    EXIT_BAD_INPUT: "bad input or a missing optional dependency",
    EXIT_UNREALIZABLE: "unrealizable", EXIT_LIMIT: "a limit reached",
    EXIT_FAULT: "a runtime fault", EXIT_UNTRUSTED: "a result the data cannot support",
    EXIT_INTERRUPTED: "interrupted (Ctrl-C) outside a run",
}

#: optional dependencies by the name they are imported as, and the extra that installs them
OPTIONAL = {
    "matplotlib": ("plot", "drawing pictures"),
    "cv2": ("sim", "the camera and the detector"),
    "control": ("sim", "identification and tuning"),
}

#: the settings of the app, also used for the one-command app that :func:`main` builds
APP_SETTINGS: dict[str, object] = {
    "add_completion": False,
    "no_args_is_help": True,
    "context_settings": {"help_option_names": ["-h", "--help"]},
    "help": ("Assured robotic missions: synthesise correct-by-construction controllers and "
             "run them."),
    "pretty_exceptions_enable": False,
    # plain help and usage errors: Rich's help panels cost a Markdown parser's import (about a
    # third of `assured --help`), for no information that plain text lacks
    "rich_markup_mode": None,
}
app = typer.Typer(**APP_SETTINGS)  # type: ignore[arg-type]
# emoji off: rich would print the position "spec.lts:100:" of an error as an emoji
class _LazyConsole:
    """The console, made on first use (``--help`` and ``--version`` never import rich); user
    text (mission names, labels, paths) is printed with its control characters escaped."""

    def __init__(self, *, stderr: bool) -> None:
        self._stderr = stderr
        self._console: SafeConsole | None = None

    def __getattr__(self, name: str) -> Any:
        if self._console is None:
            from assured.console import SafeConsole

            self._console = SafeConsole(stderr=self._stderr, highlight=False, soft_wrap=True,
                                        emoji=False)
        return getattr(self._console, name)


def escape(text: str) -> str:
    """``text`` with rich markup escaped (``[motion]`` stays text)."""
    from rich.markup import escape as escape_markup

    return escape_markup(text)


out: SafeConsole = cast("SafeConsole", _LazyConsole(stderr=False))
err: SafeConsole = cast("SafeConsole", _LazyConsole(stderr=True))


def report_error(message: object) -> None:
    """``error: ...`` on stderr; the message is escaped (``[motion]`` is text, not markup)."""
    err.print(f"[bold red]error:[/] {escape(str(message))}", markup=True, highlight=False)


@contextmanager
def clean_errors() -> Iterator[None]:
    """Turn every error a user can cause into a message and its exit code (never a traceback)."""
    try:
        yield
    except InputError as error:
        report_error(error)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    except GameTooLargeError as error:
        report_error(error)
        raise typer.Exit(EXIT_LIMIT) from None
    except MemoryError:
        budget = release_memory_limit()
        report_error(
            "out of memory: the problem needs more than the memory budget"
            f"{f' of {budget:,} MB' if budget is not None else ''} (--max-memory, by "
            f"default {config.MEMORY_BUDGET_SHARE:.0%} of this machine's memory); simplify the "
            "mission, raise --max-memory on a machine that has it, or lower --max-states "
            f"(default {config.MAX_GAME_STATES}) to stop before the big allocations"
        )
        raise typer.Exit(EXIT_LIMIT) from None
    except RigSetupError as error:
        report_error(error)
        raise typer.Exit(EXIT_FAULT) from None
    except UntrustworthyResultError as error:
        report_error(error)
        raise typer.Exit(EXIT_UNTRUSTED) from None
    except AssuredError as error:
        report_error(error)
        raise typer.Exit(EXIT_VIOLATION) from None
    except OSError as error:
        if error.filename is None:  # not about a file the user named (a socket, a device)
            raise
        report_error(f"cannot use {error.filename}: {error.strerror}; check the path, the "
                     "folder's permissions and free space")
        raise typer.Exit(EXIT_BAD_INPUT) from None
    except ModuleNotFoundError as error:
        top = (error.name or "").split(".")[0]
        if top not in OPTIONAL:
            raise
        extra, purpose = OPTIONAL[top]
        report_error(
            f"{purpose} needs the optional dependency '{top}', which is not installed; "
            f"install it with: pip install 'assured[{extra}]'"
        )
        raise typer.Exit(EXIT_BAD_INPUT) from None


def version_callback(value: bool) -> None:
    if value:
        from assured import __version__

        typer.echo(f"assured {__version__}")
        raise typer.Exit()


@app.callback()
def main_options(
    version: Annotated[
        bool, typer.Option("--version", callback=version_callback, is_eager=True,
                           help="Print the version and exit.")
    ] = False,
) -> None:
    """Assured robotic missions: synthesise correct-by-construction controllers and run them."""


@contextmanager
def progress_display(enabled: bool, what: str = "synthesis"
                     ) -> Iterator[Callable[[str, int], None] | None]:
    """A progress line on stderr for long work (:class:`~assured.progress.ProgressLine`): only
    on a terminal, never with --json, and drawn once the work has lasted a second."""
    if not enabled or not sys.stderr.isatty():
        yield None
        return
    from assured.progress import ProgressLine

    line = ProgressLine(sys.stderr, what, delay_s=config.PROGRESS_DELAY_S)
    try:
        yield line
    finally:
        line.close()


MissionArg = Annotated[Path, typer.Argument(help="Mission file (.yaml).", show_default=False)]
SpecArg = Annotated[
    Path,
    typer.Argument(help="Mission file (.yaml) or MTSA FSP specification (.lts, .fsp).",
                   show_default=False),
]
FSP_SUFFIXES = (".lts", ".fsp")
ViewOpt = Annotated[
    bool, typer.Option("--view", help="Watch the run live in a browser (the dashboard).")
]
HostOpt = Annotated[
    str, typer.Option("--host", help="Dashboard address; other than loopback needs a token.")
]
PortOpt = Annotated[int, typer.Option("--port", parser=checked.PORT,
                                      help="Dashboard port (0: any free port).")]
MaxMemoryOpt = Annotated[
    int | None, typer.Option("--max-memory", parser=checked.MEMORY_MB, metavar="MB",
                             help="Give up (exit 4) past this much memory (default: "
                             f"{config.MEMORY_BUDGET_SHARE:.0%} of this machine's).")
]


#: commands that run once and exit: the entry point switches the cyclic garbage collector off
#: for them (synthesis makes no reference cycles worth collecting, and full collections over the
#: ~10^6 objects that numpy, typer and lark leave after start-up cost 30-80 ms of a run that
#: lasts half a second). Never done inside the library or for in-process calls of the app.
ONE_SHOT = frozenset({"synth", "check", "export", "show", "explain"})
#: set by the entry point for those commands: only then is ``--max-memory`` made the process's
#: data limit (an in-process call of the app, as in a test, keeps its process's own limits)
ONE_SHOT_PROCESS = threading.Event()


def budget_memory(budget_mb: int | None) -> None:
    """``--max-memory`` as the process's data limit, in the ``assured`` process only."""
    if ONE_SHOT_PROCESS.is_set():
        limit_memory(budget_mb)


def load_problem(path: Path, max_states: int = config.MAX_GAME_STATES,
                 progress: Callable[[str, int], None] | None = None,
                 ) -> tuple[str, ControlProblem]:
    """The control problem of a YAML mission, or of an FSP file's controller definition (its
    processes and their composition bounded by ``max_states``)."""
    if file_is_fsp(path, FSP_SUFFIXES):  # by content: MTSA users name files as they like
        from assured.planning.fsp import load_fsp

        model = load_fsp(path, max_states=max_states, progress=progress)
        problem = model.control_problem()
        for warning in model.warnings:  # what MTSA also reads with a warning
            err.print(warning, markup=False)
        return problem.name, problem
    from assured.planning.mission.compiler import load_mission

    loaded = load_mission(path)
    return loaded.name, loaded.problem


def load_checked(path: Path, max_states: int,
                 progress: Callable[[str, int], None] | None = None,
                 ) -> tuple[ControlProblem, tuple[str, ...]]:
    """What ``check`` verifies: a YAML mission as written, every entry in its exact form (not
    the sound strengthening synthesis may have solved), with one line per such entry."""
    if file_is_fsp(path, FSP_SUFFIXES):
        return load_problem(path, max_states, progress)[1], ()
    from assured.planning.mission.compiler import load_mission

    loaded = load_mission(path)
    lines = tuple(
        f"{entry.label}: checked exact, as written (one two-state monitor per location; "
        f"synthesis solves its sound strengthening)" for entry in loaded.strengthened
    )
    return loaded.checked_problem, lines


def synthesize_spec(
    path: Path, *, max_states: int, minimise_controller: bool,
    progress: Callable[[str, int], None] | None,
) -> tuple[str, ControlProblem, SynthesisResult, MissionSynthesis | None]:
    """Synthesise a YAML mission (through its entries' readings: exact, or a sound
    strengthening, :mod:`assured.planning.synthesis.readings`) or an FSP specification.
    Returns the name, the problem solved, the result and, for a mission, which readings."""
    from assured.planning.synthesis.pipeline import synthesize

    if file_is_fsp(path, FSP_SUFFIXES):
        name, problem = load_problem(path, max_states, progress)
        result = synthesize(problem, minimise_controller=minimise_controller,
                            progress=progress, max_states=max_states)
        return name, problem, result, None
    from assured.planning.mission.compiler import load_mission
    from assured.planning.synthesis.readings import synthesize_mission

    loaded = load_mission(path)
    done = synthesize_mission(loaded, minimise_controller=minimise_controller,
                              progress=progress, max_states=max_states)
    return loaded.name, done.result.problem, done.result, done


def load_directed(path: Path) -> tuple[str, DirectedProblem]:
    """The problem of ``path`` for directed synthesis: an FSP plant stays as its components;
    a YAML mission's environment is one component."""
    from assured.planning.synthesis.directed import DirectedProblem, Plant

    if path.suffix.lower() in FSP_SUFFIXES:
        from assured.planning.fsp import load_fsp

        model = load_fsp(path)
        directed = model.directed_problem()
        for warning in model.warnings:
            err.print(warning, markup=False)
        return directed.problem.name, directed
    name, problem = load_problem(path)
    return name, DirectedProblem(problem, Plant.of_lts(problem.environment))


@app.command()
def synth(
    mission: SpecArg,
    output: Annotated[
        Path | None, typer.Option("-o", "--output", parser=checked.folder,
                                  help="Write the controller here.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    no_minimise: Annotated[
        bool, typer.Option("--no-minimise", help="Keep the strategy as extracted.")
    ] = False,
    max_states: Annotated[
        int, typer.Option("--max-states", min=1,
                          help="Give up (exit 4) on a game (or an FSP composition) larger "
                          "than this.")
    ] = config.MAX_GAME_STATES,
    max_memory: MaxMemoryOpt = None,
    with_explanation: Annotated[
        bool, typer.Option("--explain",
                           help="When unrealizable, also find why (as assured explain does).")
    ] = False,
    directed: Annotated[
        bool, typer.Option("--directed/--full",
                           help="Non-blocking problems: explore the composition on the fly "
                           "towards marked states and stop once the verdict is known (MTSA's "
                           "directed synthesis; the controller covers the explored part).")
    ] = config.SYNTH_DIRECTED,
) -> None:
    """Synthesise a controller for MISSION; exit 0 if realizable, 3 if not, 2 on bad input.

    An unrealizable verdict is given as soon as the solver knows it; the minimal core and the
    environment's winning play cost a check per mission entry (docs/explain.md), so they come
    with --explain (or from assured explain)."""
    with clean_errors():
        budget_memory(max_memory)
        began = time.perf_counter()
        readings: tuple[str, ...] = ()
        decided: MissionSynthesis | None = None
        if directed:
            from assured.planning.synthesis.directed import synthesize_directed

            name, directed_problem = load_directed(mission)
            problem = directed_problem.problem
            with progress_display(not as_json) as progress:
                result = synthesize_directed(
                    directed_problem, minimise_controller=not no_minimise, progress=progress,
                    max_states=max_states,
                )
        else:
            with progress_display(not as_json) as progress:
                name, problem, result, decided = synthesize_spec(
                    mission, minimise_controller=not no_minimise, progress=progress,
                    max_states=max_states,
                )
                readings = decided.readings if decided is not None else ()
        written: list[str] = []
        if output is not None:
            written = write_controller_files(result.controller, output, name)
        summary = result.summary()
        if readings:
            summary["readings"] = list(readings)
        summary["total_seconds"] = round(time.perf_counter() - began, 6)
        summary["mission"] = str(mission)
        summary["files"] = written
        if not result.realizable and problem.nonblocking:
            from assured.planning.explain.nonblocking import explain_blocking

            blocking = explain_blocking(result)
            summary["explanation"] = {"kind": blocking.kind, "trace": list(blocking.trace),
                                      "reasons": [blocking.reason]}
            if not as_json:
                print_synthesis(summary)
                for line in blocking.lines():
                    out.print(line, markup=False)
        elif (not result.realizable and with_explanation
                and not file_is_fsp(mission, FSP_SUFFIXES)):
            from assured.planning.explain.explanation import explain as explain_mission
            from assured.planning.mission.compiler import load_mission

            loaded = load_mission(mission)
            if decided is not None and decided.decided_exactly:  # explain the exact problem
                loaded = loaded.read_exactly()
            why = explain_mission(loaded, max_states=max_states)
            summary["explanation"] = {"kind": why.kind, "core": list(why.core_labels),
                                      "reasons": list(why.reasons)}
            if not as_json:
                print_synthesis(summary)
                for line in why.summary():
                    out.print(line, markup=False)
        elif not as_json:
            print_synthesis(summary)
            if not result.realizable and not file_is_fsp(mission, FSP_SUFFIXES):
                out.print(f"  why: assured explain {mission} (the minimal core of the mission "
                          "and the environment's winning play)", markup=False)
        if as_json:
            print(json.dumps(summary))
    raise typer.Exit(EXIT_OK if result.realizable else EXIT_UNREALIZABLE)


CONTROLLER_FILES = ("controller.json", "controller.dot", "controller.fsp", "controller.aut")


def write_controller_files(
    controller: object | None, directory: Path, mission_name: str
) -> list[str]:
    """The controller in every format, replacing the previous set in ``directory`` as one
    (:class:`~assured.outputs.OutputSet`); with no controller (unrealizable), the files of an
    earlier controller are removed, so the folder never says there is one."""
    from assured.outputs import OutputSet
    from assured.planning.automata.controller_files import controller_to_json
    from assured.planning.automata.lts import LTS
    from assured.planning.automata.printers import to_aut, to_dot, to_fsp

    with OutputSet(directory, "synth", owned=CONTROLLER_FILES) as outputs:
        if controller is not None:
            assert isinstance(controller, LTS)
            texts = (controller_to_json(controller, mission=mission_name),
                     to_dot(controller, title=mission_name), to_fsp(controller, name="C"),
                     to_aut(controller))
            for name, text in zip(CONTROLLER_FILES, texts, strict=True):
                outputs.write(name, text)
        written = outputs.commit(mission=mission_name, realizable=controller is not None)
    return [str(path) for path in written]


def print_synthesis(summary: dict[str, object]) -> None:
    verdict = "[bold green]realizable[/]" if summary["realizable"] else "[bold red]unrealizable[/]"
    out.print(f"{escape(str(summary['name']))}: {verdict}", markup=True)
    out.print(
        f"  environment {summary['env_states']:,} states, "
        f"{summary['env_transitions']:,} transitions"
        f"\n  game        {summary['game_states']:,} states, {summary['game_transitions']:,} "
        f"transitions ({summary['monitor_states']} monitor states, "
        f"{summary['fixpoint_iterations']} fixpoint iterations)"
        + (
            f"\n  controller  {summary['controller_states']:,} states, "
            f"{summary['controller_transitions']:,} transitions "
            f"(strategy {summary['strategy_states']:,} before minimisation)"
            if summary["realizable"]
            else "\n  controller  none: no strategy meets the mission from the initial state"
        )
        + f"\n  time        {summary['seconds']:.3f} s synthesis, "
        f"{summary['total_seconds']:.3f} s with loading",
        markup=False,
    )
    for reading in summary.get("readings", ()):  # type: ignore[attr-defined]
        out.print(f"  reading     {reading}", markup=False)
    for path in summary["files"]:  # type: ignore[attr-defined]
        out.print(f"  wrote {path}", markup=False)
    for warning in summary.get("warnings", ()):  # type: ignore[attr-defined]
        out.print(f"  warning: {warning}", markup=False)


@app.command()
def check(
    mission: SpecArg,
    controller: Annotated[
        Path, typer.Argument(help="Controller: JSON (from synth), .aut, or MTSA's printed "
                             "controller (any extension: the content tells).")
    ],
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    max_states: Annotated[
        int, typer.Option("--max-states", min=1,
                          help="Give up (exit 4) on a closed loop (or an FSP composition) "
                          "larger than this.")
    ] = config.MAX_CLOSED_LOOP_STATES,
    max_memory: MaxMemoryOpt = None,
) -> None:
    """Verify CONTROLLER against MISSION independently of the synthesiser; exit 1 on violations."""
    from assured.planning.automata.controller_files import FORMATS, read_controller_file
    from assured.planning.checker.check import check_controller

    with clean_errors():
        budget_memory(max_memory)
        with progress_display(not as_json, "checking") as progress:
            problem, readings = load_checked(
                mission, max(max_states, config.MAX_GAME_STATES), progress)
            lts, kind = read_controller_file(
                controller, controllable=problem.environment.controllable,
                alphabet=problem.environment.actions,
            )
            report = check_controller(problem, lts, max_states=max_states, progress=progress)
        if as_json:
            print(json.dumps({
                "ok": report.ok,
                "controller_format": kind,
                "closed_loop_states": report.closed_loop_states,
                "closed_loop_transitions": report.closed_loop_transitions,
                "violations": [
                    {"kind": v.kind, "message": v.message, "trace": list(v.trace),
                     "loop": list(v.loop)}
                    for v in report.violations
                ],
                "seconds": report.seconds,
                **({"readings": list(readings)} if readings else {}),
            }))
        else:
            out.print(f"read {controller} as {FORMATS[kind]}", markup=False)
            out.print(report.summary(), markup=False)
            for line in readings:
                out.print(f"reading: {line}", markup=False)
    raise typer.Exit(EXIT_OK if report.ok else EXIT_VIOLATION)


@app.command()
def show(
    mission: MissionArg,
    png: Annotated[Path | None, typer.Option("--png", parser=checked.picture,
                                             help="Also draw it to this PNG.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Draw MISSION's grid in the terminal: patrol cells, obstacles, avoided cells, alert zone."""
    from assured.planning.mission.compiler import load_mission
    from assured.show import draw_png, print_mission

    with clean_errors():
        loaded = load_mission(mission)
        files = []
        if png is not None:
            files.append(str(draw_png(loaded, png)))
        if as_json:
            print(json.dumps(mission_summary(loaded) | {"files": files}))
            return
        print_mission(loaded, out)
        for path in files:
            out.print(f"wrote {path}", markup=False)


def mission_summary(mission: object) -> dict[str, object]:
    """What ``show --json`` prints: the mission's grid and its cells, as lists of [row, col]."""
    from assured.planning.mission.compiler import Mission

    assert isinstance(mission, Mission)

    def cells(found: object) -> list[list[int]]:
        return [list(cell) for cell in sorted(found)]  # type: ignore[call-overload]

    grid = mission.grid
    return {
        "name": mission.name, "rows": grid.rows, "cols": grid.cols, "cell_mm": grid.cell_mm,
        "start": list(grid.start), "obstacles": cells(mission.obstacles),
        "patrol": cells(mission.patrol_cells), "avoid": cells(mission.avoid_cells),
        "alert_zone": cells(mission.alert_cells),
        "regions": {name: cells(members) for name, members in sorted(mission.regions.items())},
        "entries": [pattern.label for pattern in mission.patterns],
        "readings": {label: reading.describe() for label, reading in mission.readings},
    }


@app.command()
def explain(
    mission: MissionArg,
    png: Annotated[Path | None, typer.Option("--png", parser=checked.picture,
                                             help="Draw the explanation here.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    max_states: Annotated[
        int, typer.Option("--max-states", min=1,
                          help="Give up (exit 4) on a game larger than this.")
    ] = config.MAX_GAME_STATES,
    max_memory: MaxMemoryOpt = None,
) -> None:
    """Why MISSION is unrealizable: a minimal core of its entries, the cause in plain words, and
    the environment's winning play (a lasso). Exit 0 when explained, and 0 with a note when the
    mission is realizable (nothing to explain)."""
    from assured.planning.explain.core import whole_check
    from assured.planning.explain.drawing import draw_png as draw_explanation
    from assured.planning.explain.explanation import explain as explain_mission
    from assured.planning.mission.compiler import load_mission
    from assured.planning.synthesis.readings import synthesize_mission

    with clean_errors():
        budget_memory(max_memory)
        loaded = load_mission(mission)
        whole: SynthesisResult | None = None
        if loaded.strengthened:  # its verdict may come from the exact reading
            decided = synthesize_mission(loaded, max_states=max_states)
            if decided.decided_exactly:  # the strengthening was unrealizable: explain the exact
                loaded = loaded.read_exactly()
            realizable = decided.result.realizable
        else:  # the core search's own first check, handed on so that it is not repeated
            whole = whole_check(loaded.problem, max_states=max_states)
            realizable = whole.realizable
        if realizable:
            if as_json:
                print(json.dumps({"name": loaded.name, "realizable": True, "explanation": None}))
            else:
                out.print(f"{loaded.name}: realizable, nothing to explain (assured synth "
                          "writes its controller)", markup=False)
            return
        with progress_display(not as_json, "explanation") as progress:
            explanation = explain_mission(loaded, max_states=max_states, whole=whole,
                                          progress=progress)
        files = []
        if png is not None:
            files.append(str(draw_explanation(loaded, explanation, png)))
        if as_json:
            print(json.dumps({
                "name": loaded.name, "realizable": False,
                "explanation": {"kind": explanation.kind, "core": list(explanation.core_labels),
                                "reasons": list(explanation.reasons),
                                "lines": explanation.lines(drawing=False)},
                "files": files,
            }))
            return
        for line in explanation.lines():
            out.print(line, markup=False)
        for path in files:
            out.print(f"wrote {path}", markup=False)


@app.command()
def export(
    mission: MissionArg,
    fsp: Annotated[
        bool, typer.Option("--fsp", help="Write MTSA's FSP (the one format so far).")
    ] = False,
    output: Annotated[
        Path | None, typer.Option("-o", "--output", parser=checked.FSP_FILE,
                                  help="Write here instead of stdout.")
    ] = None,
) -> None:
    """Export MISSION for other tools: FSP that MTSA reads (and `assured synth` reads back)."""
    from assured.planning.fsp.export import mission_to_fsp
    from assured.planning.mission.compiler import load_mission

    with clean_errors():
        if not fsp:
            raise InputError("choose an export format: 'assured export MISSION --fsp'")
        text = mission_to_fsp(load_mission(mission))
        if output is None:
            print(text, end="")
            return
        try:
            output.write_text(text, encoding="utf-8")
        except OSError as error:
            raise InputError(f"cannot write {output}: {error.strerror}") from None
        out.print(f"wrote {output}", markup=False)


@app.command()
def sim(
    mission: MissionArg,
    output: Annotated[
        Path | None, typer.Option("-o", "--output", parser=checked.folder,
                                  help="Write trace, plot and summary here.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
    rounds: Annotated[
        int, typer.Option(parser=checked.ROUNDS, help="Stop after this many patrol rounds.")
    ] = config.SIM_ROUNDS,
    minutes: Annotated[
        float, typer.Option(parser=checked.SIM_MINUTES, help="Simulated time limit.")
    ] = config.MISSION_MAX_MINUTES,
    seed: Annotated[int, typer.Option(parser=checked.SEED, help="Seed of noise and lighting.")
                    ] = 0,
    footprint_px: Annotated[
        float, typer.Option(parser=checked.FOOTPRINT_PX,
                            help="Radius of the robot's footprint for the forbidden-cell check.")
    ] = config.FOOTPRINT_RADIUS_PX,
    fail_rate: Annotated[
        float, typer.Option(parser=checked.FAIL_RATE,
                            help="With can_fail moves: chance that a move's way is blocked.")
    ] = 0.0,
    enactor_process: Annotated[
        bool, typer.Option("--enactor-process",
                           help="Run the Enactor in a process of its own, as the paper does.")
    ] = False,
    view: ViewOpt = False,
    host: HostOpt = config.DASHBOARD_HOST,
    port: PortOpt = config.DASHBOARD_PORT,
    condition: Annotated[list[str] | None, typer.Option(
        help="Camera condition to switch on (repeat for several): lens, rotation, tilt, "
             "colour_cast, exposure_drift, motion_blur, jpeg, latency, obstacle_shapes, "
             "clutter_decoys, person, target, moderate.")] = None,
    calibration: Annotated[Path | None, typer.Option(
        help="Detect with this calibration file (from assured calibrate).")] = None,
    record: Annotated[bool, typer.Option(
        help="Keep every camera frame in OUTPUT/frames (a recorded run).")] = False,
    drop_obstacle: Annotated[str | None, typer.Option(
        help="Put an obstacle down mid-run: T (seconds; on the target of the robot's next "
             "move) or T@ROW,COL. The robot stops and the mission is planned again.")] = None,
) -> None:
    """Run MISSION in the simulated world: camera, detector, hybrid modules and Enactor."""
    with clean_errors(), live_view(view, host, port) as hub:
        report = run_simulation(mission, output, rounds=rounds, minutes=minutes, seed=seed,
                                quiet=as_json, footprint_px=footprint_px, fail_rate=fail_rate,
                                enactor_process=enactor_process, hub=hub,
                                conditions=condition or [], calibration=calibration,
                                record=record, new_obstacle=dropped_obstacle(drop_obstacle))
        if as_json:
            print(json.dumps(report.to_dict()))
        else:
            for line in report.lines():
                out.print(line, markup=False)
    raise typer.Exit(run_exit_code(report.status))


def dropped_obstacle(text: str | None) -> tuple[float, tuple[int, int] | None, float] | None:
    """``--drop-obstacle T`` or ``T@ROW,COL`` as ``(T, cell or None, for good)``."""
    if text is None:
        return None
    when, _, where = text.partition("@")
    try:
        at_s = float(when)
        cell = tuple(int(part) for part in where.split(",")) if where else None
    except ValueError:
        cell, at_s = (), -1.0
    if not 0 <= at_s < float("inf") or (cell is not None and len(cell) != 2):
        raise InputError(f"--drop-obstacle {text}: write seconds, optionally with a cell, as "
                         "12.5 (the robot's next cell then) or 12.5@2,3")
    return (at_s, (cell[0], cell[1]) if cell else None, float("inf"))


def run_exit_code(status: str) -> int:
    """0 for a completed run, 5 when a runtime fault stopped it, 1 otherwise (a violation, an
    aborted run, the time limit before the rounds were done)."""
    return {"completed": EXIT_OK, "fault": EXIT_FAULT}.get(status, EXIT_VIOLATION)


def run_simulation(
    mission: Path, output: Path | None, *, rounds: int, minutes: float, seed: int, quiet: bool,
    footprint_px: float = config.FOOTPRINT_RADIUS_PX,
    fail_rate: float = 0.0,
    enactor_process: bool = False,
    hub: LiveHub | None = None,
    robot_spec: str | None = None,
    conditions: list[str] | None = None,
    calibration: Path | None = None,
    record: bool = False,
    serial: SerialConfig | None = None,
    new_obstacle: tuple[float, tuple[int, int] | None, float] | None = None,
) -> SimReport:
    from assured.perception.conditions import conditions_named
    from assured.robot.serial_link import SerialConfig
    from assured.sim.runner import Faults, SimConfig, simulate

    if rounds < 1 or minutes <= 0 or footprint_px < 0 or not 0 <= fail_rate < 1:
        raise InputError(
            f"--rounds must be at least 1, --minutes positive, --footprint-px not negative and "
            f"--fail-rate in [0, 1) (got {rounds}, {minutes}, {footprint_px}, {fail_rate})"
        )
    settings = SimConfig(rounds=rounds, max_seconds=60.0 * minutes, seed=seed,
                         footprint_radius_px=footprint_px, move_failure_probability=fail_rate,
                         enactor_process=enactor_process,
                         pace=config.DASHBOARD_PACE if hub is not None else None,
                         conditions=conditions_named(conditions or []),
                         calibration_file=calibration, record_frames=record,
                         serial_link=serial or SerialConfig())
    faults = Faults(new_obstacle=new_obstacle)
    if quiet or not err.is_terminal or hub is not None:
        return simulate(mission, sim=settings, faults=faults, output=output, view=hub,
                        robot_spec=robot_spec).report
    with err.status("simulating...") as status:

        def update(sim_seconds: float, rounds_done: int) -> None:
            status.update(f"simulated {sim_seconds:.0f} s, {rounds_done} patrol rounds")

        return simulate(mission, sim=settings, faults=faults, output=output, progress=update,
                        robot_spec=robot_spec).report


@app.command()
def run(
    mission: MissionArg,
    output: Annotated[Path, typer.Option("-o", "--output", parser=checked.folder,
                                         help="Output folder.")] = Path("out"),
    view: ViewOpt = False,
    host: HostOpt = config.DASHBOARD_HOST,
    port: PortOpt = config.DASHBOARD_PORT,
    robot: Annotated[str | None, typer.Option(
        "--robot", help="Run on a robot in real time: virtual (the serial robot over a pty to "
        "the virtual Arduino) or serial:PORT.")] = None,
    duration: Annotated[float, typer.Option(
        "--duration", parser=checked.RUN_SECONDS, help="Stop cleanly after this many seconds.",
    )] = 60.0 * config.MISSION_MAX_MINUTES,
    as_json: Annotated[bool, typer.Option(
        "--json", help="Print the run's summary as JSON.")] = False,
    camera: Annotated[str, typer.Option(
        help="'sim' (rendered frames), zenoh/KEY (the frames of `assured camera-serve --key "
             "KEY`), or with --robot serial:PORT a camera here: a device index (0), a video "
             "file or a stream URL (needs --calibration).")
    ] = "sim",
    connect: Annotated[list[str] | None, typer.Option(
        help=f"With --camera zenoh/KEY: the camera host's endpoint (repeatable; default "
             f"{config.TRANSPORT_ENDPOINT}).")] = None,
    poses: Annotated[bool, typer.Option(
        help="With --camera zenoh/KEY: take the poses camera-serve --poses detected.")] = False,
    rounds: Annotated[int, typer.Option(parser=checked.ROUNDS,
                                        help="Stop after this many patrol rounds.")] = (
        config.SIM_ROUNDS),
    camera_timeout: Annotated[float, typer.Option(
        parser=checked.CAMERA_TIMEOUT_S,
        help="With --camera zenoh/KEY: seconds without a fresh frame that stop the robot.")
    ] = config.NETWORK_CAMERA_TIMEOUT_S,
    calibration: Annotated[Path | None, typer.Option(
        help="Detect with this calibration file (from assured calibrate).")] = None,
    watchdog_ms: Annotated[int, typer.Option(
        parser=checked.WATCHDOG_MS,
        help="With --robot: the firmware stops the motors when no wheel command came for this "
             "long (ms).")] = config.WATCHDOG_MS,
    link_timeout: Annotated[float, typer.Option(
        parser=checked.LINK_TIMEOUT_S,
        help="With --robot: the link counts as lost (motors stopped, the run ends) when no "
             "valid frame came from the board for this long (s).")] = config.SERIAL_LINK_TIMEOUT_S,
) -> None:
    """The main job: show MISSION, synthesise and check its controller, then run it in the
    simulated world (or with --robot on a robot) and write the controller, trace, trajectory
    plot and summary."""
    from assured.planning.checker.check import check_controller
    from assured.planning.mission.compiler import load_mission
    from assured.planning.synthesis.readings import synthesize_mission
    from assured.show import draw_png, print_mission

    with clean_errors(), live_view(view, host, port) as hub:
        if robot is not None:
            from assured.robot.open import open_robot

            open_robot(robot)  # a bad --robot is an error before anything runs
        if not duration > 0:
            raise InputError(f"--duration must be a positive number of seconds, got {duration}")
        began = time.perf_counter()
        from assured.robot.serial_link import SerialConfig
        from assured.sim.realtime import check_run_parts

        check_run_parts(camera, robot, calibration)  # a bad camera is told before any work
        # their ranges: the options' kinds
        serial = SerialConfig(watchdog_ms=watchdog_ms, link_timeout_s=link_timeout)
        loaded = load_mission(mission)
        if not as_json:
            print_mission(loaded, out)
        with progress_display(not as_json) as progress:
            done = synthesize_mission(loaded, progress=progress)
        result = done.result
        summary = result.summary()
        if done.readings:
            summary["readings"] = list(done.readings)
        summary["total_seconds"] = round(time.perf_counter() - began, 6)
        summary["files"] = write_controller_files(result.controller, output, loaded.name)
        if not as_json:
            print_synthesis(summary)
        if result.controller is None:
            raise typer.Exit(EXIT_UNREALIZABLE)
        report = check_controller(loaded.checked_problem, result.controller)
        draw_png(loaded, output / "mission.png")
        if not as_json:
            out.print(report.summary(), markup=False)
            out.print(f"  wrote {output / 'mission.png'}", markup=False)
        if not report.ok:
            raise typer.Exit(EXIT_VIOLATION)
        if camera != "sim":
            status = run_on_robot(mission, output, camera=camera, robot=robot or "virtual",
                                  connect=connect or [config.TRANSPORT_ENDPOINT], poses=poses,
                                  rounds=rounds, duration_s=duration, calibration=calibration,
                                  camera_timeout_s=camera_timeout, as_json=as_json,
                                  serial=serial)
            raise typer.Exit(run_exit_code(status))
        where = "simulation" if robot is None else f"run on --robot {robot}"
        if not as_json:
            out.print(f"\n{where} (obstacles from the first camera frame):", markup=False)
        sim_report = run_simulation(mission, output, rounds=rounds,
                                    minutes=duration / 60.0, seed=0, quiet=as_json,
                                    hub=hub, robot_spec=robot,
                                    calibration=calibration, serial=serial)
        if as_json:
            print(json.dumps(sim_report.to_dict()))
        for line in [] if as_json else sim_report.lines():
            out.print(line, markup=False)
        if sim_report.status != "completed":
            raise typer.Exit(run_exit_code(sim_report.status))


def run_on_robot(mission: Path, output: Path, *, camera: str, robot: str, connect: list[str],
                 poses: bool, rounds: int, duration_s: float, calibration: Path | None,
                 camera_timeout_s: float, as_json: bool, serial: SerialConfig) -> str:
    """`run --robot ROBOT --camera SPEC` in real time, with the camera over the network
    (zenoh/KEY) or on this computer; prints the report, returns the run's status."""
    from assured.sim.realtime import RealTimeConfig, run_with_local_camera

    settings = RealTimeConfig(rounds=rounds, max_seconds=duration_s)
    if not as_json:
        out.print(f"\nrun on --robot {robot} with --camera {camera} in real time:", markup=False)
    if camera.startswith("zenoh/"):
        from assured.sim.networked import parse_camera_spec, run_over_network
        from assured.transport.zenoh_transport import ZenohEndpoints, ZenohTransport

        transport = ZenohTransport(ZenohEndpoints(connect=connect))
        try:
            networked = run_over_network(
                mission, transport, robot=robot, key=parse_camera_spec(camera), poses=poses,
                calibration_path=calibration, settings=settings,
                serial=serial, camera_timeout_s=camera_timeout_s, output=output)
        finally:
            transport.close()
        report, lines = networked.report, networked.lines()
    else:
        report = run_with_local_camera(mission, robot=robot, camera=camera,
                                       calibration_path=calibration, settings=settings,
                                       serial=serial, output=output).report
        lines = report.lines()
    if as_json:
        print(json.dumps(report.to_dict()))
    for line in [] if as_json else lines:
        out.print(line, markup=False)
    return report.status


@app.command()
def calibrate(
    source: Annotated[str, typer.Argument(
        help="A picture of the workspace, or a camera: device index (0), video file, URL.",
        show_default=False)],
    mission: Annotated[Path | None, typer.Option(
        help="Take the grid (rows, cols, cell size) from this mission file.")] = None,
    output: Annotated[Path, typer.Option("-o", "--output",
                                         parser=checked.CALIBRATION_FILE,
                                         help="Calibration file to write.")
                      ] = Path("calibration.json"),
    overlay: Annotated[Path, typer.Option(parser=checked.picture, help="Picture of what was found.")
                       ] = Path("calibration.png"),
    corners: Annotated[str | None, typer.Option(
        help="The grid's corners by hand instead of markers: 'x,y x,y x,y x,y' (top-left, "
             "top-right, bottom-right, bottom-left, image pixels).")] = None,
    checkerboard: Annotated[list[str] | None, typer.Option(
        help="A checkerboard picture for the lens (give 3 or more).")] = None,
    board: Annotated[str, typer.Option(help="Inner corners of the checkerboard, COLSxROWS.")
                     ] = "9x6",
    frames: Annotated[int, typer.Option(parser=checked.CALIBRATION_FRAMES,
                                        help="Frames to sample from a camera.")] = 5,
) -> None:
    """Find the workspace in SOURCE (ArUco markers or marked corners), the floor homography,
    the lens (with --checkerboard), the tag and obstacle colours and the tag geometry; write the
    calibration file and an overlay picture."""
    from assured.perception.calibrate import run_calibration
    from assured.workspace.grid import Grid

    with clean_errors():
        grid = Grid()
        if mission is not None:
            from assured.planning.mission.compiler import load_mission

            grid = load_mission(mission).grid
        try:
            points = None if corners is None else [
                (float(x), float(y)) for x, y in (item.split(",") for item in corners.split())]
            columns, rows = (int(v) for v in board.lower().split("x"))
        except ValueError:
            raise InputError(f"--corners must be 'x,y x,y x,y x,y' and --board COLSxROWS "
                             f"(got {corners!r}, {board!r})") from None
        _, lines = run_calibration(source, grid, output, overlay, frames=frames,
                                   corners_px=points, checkerboards=checkerboard or [],
                                   board=(columns, rows))
        for line in lines:
            out.print(line, markup=False)


@app.command()
def identify(
    log: Annotated[Path, typer.Argument(help="Step-response log: CSV with header t,u,heading.")],
    plot: Annotated[
        Path | None, typer.Option("--plot", parser=checked.picture,
                                  help="Write the fit here (default: LOG.png).")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Fit the heading plant K / (s (s + D)) to a step-response log (least squares, checked by
    python-control's simulation of the model)."""
    from assured.robot.design import identify as fit
    from assured.robot.design import plot_identification, read_step_log

    with clean_errors():
        t, u, heading = read_step_log(log)
        result = fit(t, u, heading)
        picture = plot_identification(t, u, result, plot or log.with_suffix(".png"))
        if as_json:
            print(json.dumps(result.to_dict() | {"files": [str(picture)]}))
        else:
            for line in [*result.lines(str(log)), f"  wrote {picture}"]:
                out.print(line, markup=False)
    raise typer.Exit(EXIT_UNTRUSTED if result.concerns() else EXIT_OK)


@app.command()
def tune(
    k: Annotated[float | None, typer.Option("--k", parser=checked.PLANT_K,
                                            help="Plant gain K.")] = None,
    d: Annotated[float | None, typer.Option("--d", parser=checked.PLANT_D,
                                            help="Plant pole D.")] = None,
    log: Annotated[
        Path | None, typer.Option("--log", help="Identify K and D from this step log instead.")
    ] = None,
    kp: Annotated[list[float] | None, typer.Option("--kp", parser=checked.KP,
                                                   help="Gains to compare.")] = None,
    damping: Annotated[
        float, typer.Option(parser=checked.DAMPING, help="Damping ratio the proposed gain gives.")
    ] = config.TUNING_DAMPING,
    plot: Annotated[Path, typer.Option("--plot", parser=checked.picture,
                                       help="Write the step responses here.")] = Path(
        "tuning.png"
    ),
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Closed-loop step response of the P heading loop for each Kp (default the paper's 3.12),
    with overshoot and settling time, and the Kp that gives the chosen damping."""
    from assured.robot.design import closed_loop_step, plot_tuning, propose_gain, read_step_log
    from assured.robot.design import identify as fit
    from assured.robot.params import RobotParams

    with clean_errors():
        if log is not None:
            result = fit(*read_step_log(log))
            if result.concerns():
                raise UntrustworthyResultError(f"{log}: the identified plant cannot be trusted, "
                                               "so no gain is designed from it: "
                                               + "; ".join(result.concerns()))
            k, d = result.K, result.D
        elif k is None or d is None:
            defaults = RobotParams()
            k = defaults.heading_gain_k if k is None else k
            d = defaults.heading_pole_d if d is None else d
        gains = kp or [config.HEADING_KP]
        proposed = propose_gain(k, d, damping)
        steps = [(gain, closed_loop_step(k, d, gain)) for gain in [*gains, proposed]]
        if as_json:
            picture = plot_tuning(k, d, plot, gains, damping=damping)
            print(json.dumps({
                "K": k, "D": d, "damping": damping, "proposed_kp": proposed,
                "gains": [{"kp": gain, "overshoot_percent": step.overshoot_percent,
                           "rise_time_s": step.rise_time_s,
                           "settling_time_s": step.settling_time_s,
                           "damping_ratio": step.damping_ratio,
                           "natural_frequency_rad_s": step.natural_frequency_rad_s}
                          for gain, step in steps],
                "files": [str(picture)],
            }))
            return
        out.print(f"plant K / (s (s + D)) with K = {k:.4f}, D = {d:.4f}", markup=False)
        for gain, step in steps:
            note = f"  <- proposed for damping {damping}" if gain == proposed else ""
            out.print(
                f"  Kp = {gain:.3f}: overshoot {step.overshoot_percent:.1f} %, rise "
                f"{step.rise_time_s:.3f} s, settling (2 %) {step.settling_time_s:.3f} s, "
                f"zeta {step.damping_ratio:.2f}, omega_n {step.natural_frequency_rad_s:.2f} "
                f"rad/s{note}",
                markup=False,
            )
        picture = plot_tuning(k, d, plot, gains, damping=damping)
        out.print(f"  wrote {picture}", markup=False)


@app.command("step-log")
def step_log(
    path: Annotated[Path, typer.Argument(parser=checked.STEP_LOG_FILE,
                                         help="Where to write the CSV log.")],
    u: Annotated[
        float, typer.Option(parser=checked.STEP_U, help="Differential command of the step.")
    ] = config.STEP_LOG_U,
    seconds: Annotated[
        float, typer.Option(parser=checked.STEP_SECONDS, help="How long the robot turns.")
    ] = config.STEP_LOG_SECONDS,
    seed: Annotated[int, typer.Option(parser=checked.SEED,
                                      help="Seed of the simulated robot's noise.")] = 0,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    robot: Annotated[str | None, typer.Option(
        "--robot", help="Log on a robot instead of the simulation: virtual or serial:PORT.",
    )] = None,
) -> None:
    """Record a step-response log (the input of `assured identify`): from the simulated robot,
    or with --robot from the virtual Arduino or the real robot over serial."""
    from assured.robot.design import simulate_step_log, write_step_log
    from assured.robot.params import RobotParams

    with clean_errors():
        params = RobotParams(seed=seed)
        if robot is None:
            t, commands, heading = simulate_step_log(params, u=u, seconds=seconds)
        else:
            t, commands, heading = record_on_robot(robot, params, u=u, seconds=seconds)
        written = write_step_log(path, t, commands, heading)
        if as_json:
            print(json.dumps({"samples": len(t), "u": u, "seconds": seconds,
                              "files": [str(written)]}))
            return
        out.print(f"wrote {written}", markup=False)


@contextmanager
def live_view(enabled: bool, host: str, port: int) -> Iterator[LiveHub | None]:
    """With ``enabled``: the dashboard's live hub, served at ``host:port`` (the URL, with its
    token off loopback, is printed); afterwards the page stays up until Ctrl-C when run from a
    terminal."""
    if not enabled:
        yield None
        return
    from assured.web.hub import DashboardConfig, LiveHub
    from assured.web.server import Dashboard

    hub = LiveHub(settings=DashboardConfig(host=host, port=port))
    dashboard = Dashboard(hub)
    url = dashboard.start()
    err.print(f"dashboard: {url}  (Esc or Space on the page: emergency stop)", markup=False)
    try:
        yield hub
        if sys.stdin.isatty():
            err.print("the run is over; the page stays up until Ctrl-C", markup=False)
            with contextlib.suppress(KeyboardInterrupt):
                while True:
                    time.sleep(3600)
    finally:
        dashboard.close()


@app.command()
def view(
    path: Annotated[Path, typer.Argument(
        help="A trace (trace.jsonl), a controller (.json, .aut) or a mission (.yaml).",
        show_default=False)],
    mission: Annotated[
        Path | None, typer.Option("--mission", help="The mission, for its grid and formulas.")
    ] = None,
    host: HostOpt = config.DASHBOARD_HOST,
    port: PortOpt = config.DASHBOARD_PORT,
) -> None:
    """Show PATH in the browser: replay a trace with a time slider, or draw a controller (states
    clickable; for an unrealizable mission, the environment's winning play on the grid)."""
    from assured.planning.mission.compiler import load_mission
    from assured.web.hub import DashboardConfig
    from assured.web.lts_view import mission_controller_data, read_controller_data
    from assured.web.replay import replay_data
    from assured.web.server import Dashboard

    with clean_errors():
        placed = load_mission(mission) if mission is not None else None
        settings = DashboardConfig(host=host, port=port)
        suffix = path.suffix.lower()
        if suffix == ".jsonl":
            dashboard = Dashboard(settings=settings, replay=replay_data(path, placed))
        elif suffix in (".yaml", ".yml"):
            data = mission_controller_data(load_mission(path), path.name)
            dashboard = Dashboard(settings=settings, controller=data)
        elif suffix in (".json", ".aut"):
            dashboard = Dashboard(settings=settings, controller=read_controller_data(path, placed))
        else:
            raise InputError(f"{path}: give a trace (.jsonl), a controller (.json, .aut) or a "
                             "mission (.yaml)")
        url = dashboard.start()
    out.print(f"dashboard: {url}  (Ctrl-C to stop)", markup=False)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        dashboard.close()


def record_on_robot(spec: str, params: RobotParams, *, u: float, seconds: float) -> StepLog:
    """The step experiment of `step-log --robot SPEC` (see robot.design.record_step_log)."""
    from assured.clock import WallClock
    from assured.robot.design import record_step_log
    from assured.robot.open import VirtualRobot, open_robot

    driven = open_robot(spec, params=params)
    if not isinstance(driven, VirtualRobot):
        raise InputError(
            f"step-log --robot {spec} needs the robot's heading from the ceiling camera, and "
            "no camera is given (step-log has no camera option in this build yet); "
            "use --robot virtual to run the experiment over the virtual Arduino"
        )
    simulated = driven.simulated
    clock = WallClock()
    driven.setup()
    try:
        return record_step_log(driven, lambda: simulated.measured_pose(t=clock.now()), clock,
                               u=u, seconds=seconds)
    finally:
        driven.shutdown()


@app.command("camera-serve")
def camera_serve(
    camera: Annotated[str, typer.Option(
        help="'sim' (the synthetic camera), a device number, a video file or a stream URL.")
    ] = "sim",
    key: Annotated[str, typer.Option(help="Publish under KEY/frames and KEY/poses.")] = (
        config.CAMERA_KEY),
    fps: Annotated[float, typer.Option(parser=checked.CAMERA_FPS, help="Frames per second.")
                   ] = config.CAMERA_FPS,
    listen: Annotated[list[str] | None, typer.Option(
        help=f"Zenoh endpoint to listen on (repeatable; default {config.TRANSPORT_ENDPOINT}).")
    ] = None,
    connect: Annotated[list[str] | None, typer.Option(
        help="Zenoh endpoint of a peer to connect to (repeatable).")] = None,
    scout: Annotated[bool, typer.Option(
        help="Find peers by UDP multicast scouting too.")] = False,
    frames: Annotated[bool, typer.Option(help="Publish the frames as JPEG.")] = True,
    poses: Annotated[bool, typer.Option(help="Detect the robot here and publish its pose.")] = (
        False),
    mission: Annotated[Path | None, typer.Option(
        help="With --camera sim: the mission whose grid and obstacles the camera shows.")
    ] = None,
    count: Annotated[int, typer.Option(parser=checked.FRAME_COUNT,
                                       help="Stop after this many frames (0: never).")] = 0,
    quality: Annotated[int, typer.Option(parser=checked.JPEG_QUALITY, help="JPEG quality 1..100.")
                       ] = config.JPEG_QUALITY,
    seed: Annotated[int, typer.Option(parser=checked.SEED, help="Seed of the synthetic camera.")
                    ] = 0,
) -> None:
    """On the camera host: read a camera and publish its frames and/or the robot's detected
    pose over Zenoh, and answer the robot computer's clock pings."""
    from assured.clock import WallClock
    from assured.perception.calibration import Calibration
    from assured.perception.detector import Detector
    from assured.transport.serve import CameraServer, open_camera
    from assured.transport.zenoh_transport import ZenohEndpoints, ZenohTransport
    from assured.workspace.grid import Grid

    with clean_errors():
        if count < 0:
            raise InputError(f"--count must be 0 or more, not {count}")
        grid, obstacles = Grid(), frozenset[tuple[int, int]]()
        if mission is not None:
            from assured.planning.mission.compiler import load_mission

            loaded = load_mission(mission)
            grid, obstacles = loaded.grid, loaded.obstacles
        endpoints = ZenohEndpoints(listen=listen or [config.TRANSPORT_ENDPOINT],
                                   connect=connect or [], scout=scout)
        clock = WallClock()
        transport = ZenohTransport(endpoints, drop_when_congested=True)
        try:
            source, release = open_camera(camera, clock, transport, key=key, grid=grid,
                                          obstacles=obstacles, seed=seed)
            detector = Detector(Calibration.centred(grid)) if poses else None
            server = CameraServer(transport, source, clock, key=key, frames=frames,
                                  detector=detector, quality=quality)
            server.setup()
            what = " and ".join(n for n, on in (("frames", frames), ("poses", poses)) if on)
            out.print(f"camera-serve: publishing {what} of {camera} under {key} at {fps:g} fps; "
                      f"listening on {', '.join(endpoints.listen)}", markup=False)
            sys.stdout.flush()
            try:
                server.run(fps, max_frames=count or None)
            except KeyboardInterrupt:
                pass
            finally:
                server.shutdown()
                release()
            out.print(f"camera-serve: published {server.published} frames", markup=False)
        finally:
            transport.close()


def command_name(command: typer.models.CommandInfo) -> str:
    """The name a user types for ``command`` (typer's rule: the function's name, dashed)."""
    if command.name:
        return command.name
    assert command.callback is not None
    return command.callback.__name__.lower().replace("_", "-")


def listed(command: typer.models.CommandInfo) -> typer.models.CommandInfo:
    """``command`` as the app's own help lists it (its name and help text), with no parameters:
    typer evaluates a command's annotations and builds its options when it builds the app, and
    ``assured --help`` shows none of them."""
    entry = copy.copy(command)
    entry.name = command_name(command)
    entry.help = command.help if command.help is not None else inspect.getdoc(command.callback)
    entry.callback = _never_run
    return entry


def _never_run() -> None:  # pragma: no cover - a listed command is never parsed into a run
    raise AssertionError("a command of the help listing was run")


def app_for(argv: list[str]) -> typer.Typer:
    """``app`` with only the command that ``argv`` names, when it names one.

    Typer builds every command's parameters (annotations evaluated, a coercion adapter per
    option) before it parses anything; a process runs one command, so it builds just that one.
    Anything else (``--help``, ``--version``, no arguments, an unknown command) runs no command,
    so it gets every command as :func:`listed`: the same messages, which list every command,
    for a third of the instructions.
    """
    wanted = [command for command in app.registered_commands
              if argv and command_name(command) == argv[0]]
    single = typer.Typer(**APP_SETTINGS)  # type: ignore[arg-type]
    single.registered_callback = app.registered_callback
    single.registered_commands = wanted or [listed(command) for command in app.registered_commands]
    return single


def main() -> None:
    """Entry point of the ``assured`` script."""
    # before numpy is first imported (OpenBLAS reads it once, when it starts its threads); a
    # value the user set is kept
    os.environ.setdefault("OPENBLAS_NUM_THREADS", str(config.BLAS_THREADS))
    if ONE_SHOT.intersection(sys.argv[1:2]):
        gc.disable()
        ONE_SHOT_PROCESS.set()
    try:
        command_app = app_for(sys.argv[1:])
        if any(command.callback is not _never_run for command in command_app.registered_commands):
            # errors of the layers (a hybrid module that raised, with its traceback) go to
            # stderr; warnings such as an assumption violation are in the command's own report
            # already. Only a command runs layers: --help and --version never import logging.
            import logging

            logging.basicConfig(level=logging.ERROR,
                                format="%(name)s: %(levelname)s: %(message)s")
        command_app()
    except KeyboardInterrupt:
        err.print("interrupted")
        sys.exit(EXIT_INTERRUPTED)
