"""Every command and option of ``assured`` against careless input: never a traceback, never an
exit code outside :data:`assured.cli.EXIT_CODES`, and the documented code for each class.

Driven in-process (typer's CliRunner), so it stays fast. Two properties:

* options: every option of every command (found by introspection, so a new option is covered
  the day it is added) gets a drawn value (numbers with NaN, infinities and out-of-range values,
  paths that are folders, missing, files, empty or full of control characters, whole numbers of
  any size); a value outside the option's kind is exit 2 naming the option, before any work;
* files: each input kind (YAML mission, FSP, controller as JSON / .aut / FSP-printed, step log,
  calibration file) mangled (edits, truncation, huge or non-finite numbers, deep nesting,
  binary bytes) through the commands that read it: a clean message or a verdict, never a crash.

Traces are read only by ``view``, which serves them until Ctrl-C: they go through a subprocess
(``@pytest.mark.slow``).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import typing
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import typer
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from assured import cli_types
from assured.cli import EXIT_CODES, app, command_name

ROOT = Path(__file__).resolve().parent.parent
MISSION = ROOT / "missions" / "paper" / "mission1.yaml"
FSP = ROOT / "tests" / "fsp" / "paper_worked_example.lts"
runner = CliRunner()
CLICK = typer.main.get_command(app)
COMMANDS: dict[str, Any] = CLICK.commands  # type: ignore[attr-defined]


def invoke(args: list[str]) -> tuple[int, str]:
    """Run the command in-process; a traceback or an undocumented exit code fails the test."""
    result = runner.invoke(app, args)
    assert isinstance(result.exception, SystemExit | None), (args, result.exception)
    assert result.exit_code in EXIT_CODES, (args, result.exit_code, result.stderr)
    assert "Traceback" not in result.stdout + result.stderr, args
    if result.exit_code == 2:  # bad input always says what
        assert result.stderr.strip(), (args, result.stdout)
    return result.exit_code, result.stderr


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """One valid file of each input kind, made by the commands themselves."""
    from assured.perception.calibration import Calibration
    from assured.perception.calibration_file import CameraCalibration
    from assured.workspace.grid import Grid

    folder = tmp_path_factory.mktemp("inputs")
    assert invoke(["synth", str(MISSION), "-o", str(folder / "controller")])[0] == 0
    assert invoke(["step-log", str(folder / "step.csv")])[0] == 0
    calibration = CameraCalibration(Calibration.centred(Grid()))
    calibration.save(folder / "calibration.json")
    return {
        "mission": MISSION, "fsp": FSP,
        "controller_json": folder / "controller" / "controller.json",
        "controller_aut": folder / "controller" / "controller.aut",
        "controller_fsp": folder / "controller" / "controller.fsp",
        "step_log": folder / "step.csv", "calibration": folder / "calibration.json",
        "folder": folder,
    }


# -- option values ---------------------------------------------------------------------------------
NUMBER_TEXT = st.one_of(
    st.sampled_from(["nan", "NaN", "inf", "-inf", "Infinity", "1e999", "-1e999", "", " ", "abc",
                     "0x10", "1,5", "--", "1e308", "-0", "\x1b[31m1"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-(10**30), 10**30).map(str),
)


def number_values(kind: cli_types.Finite | cli_types.Whole) -> st.SearchStrategy[str]:
    allowed = kind.allowed
    edges = [allowed.low, allowed.high, allowed.low - 1, allowed.high + 1,
             (allowed.low + allowed.high) / 2]
    if isinstance(kind, cli_types.Whole):
        inside = st.integers(int(allowed.low), int(min(allowed.high, allowed.low + 10)))
        return st.one_of(NUMBER_TEXT, inside.map(str), st.sampled_from(edges).map(
            lambda v: str(int(v))))
    inside_f = st.floats(allowed.low, allowed.high, allow_nan=False)
    return st.one_of(NUMBER_TEXT, inside_f.map(repr), st.sampled_from(edges).map(repr))


def number_is_valid(kind: cli_types.Finite | cli_types.Whole, text: str) -> bool:
    """The oracle, from the option's range (written apart from the parser's code)."""
    allowed = kind.allowed
    try:
        value = int(text.strip()) if isinstance(kind, cli_types.Whole) else float(text.strip())
    except ValueError:
        return False
    if not math.isfinite(value):
        return False
    above = value > allowed.low if allowed.low_open else value >= allowed.low
    below = value < allowed.high if allowed.high_open else value <= allowed.high
    return above and below


def path_values(base: Path, kind: cli_types.OutputFile | cli_types.Folder
                ) -> st.SearchStrategy[tuple[str, bool]]:
    """(path, whether the option's kind accepts it)."""
    (base / "a_file.txt").write_text("x")
    picture = isinstance(kind, cli_types.OutputFile) and kind.suffix == ".png"
    name = "out.png" if picture else "out_new"
    file_ok = isinstance(kind, cli_types.OutputFile)
    cases = [
        (str(base / name), True),
        (str(base), isinstance(kind, cli_types.Folder)),
        (str(base) + "/", isinstance(kind, cli_types.Folder)),
        (str(base / "missing" / name), False),
        (str(base / "a_file.txt" / name), False),
        (str(base / "a_file.txt"), file_ok and not picture),
        ("", False),
        (str(base / ".png"), isinstance(kind, cli_types.Folder) or (file_ok and not picture)),
        (str(base / "x.jpg"), not picture),
        (str(base / "\x1b[31mred\x07.png"), True),
    ]
    return st.sampled_from(cases)


#: text options that take a free string: values that must be refused or be harmless (never a
#: robot or network that a valid value would open)
TEXT_VALUES = st.sampled_from(["", "bogus", "serial:", "serial:/nonexistent/tty",
                               "zenoh/", "\x1b[2J", "a,b c", "9x", "-1", "lens", "moderate"])

#: per command: the arguments before the options, and whether a valid run does real work here
#: (else the base makes it stop with exit 2 right after the options are read, before any
#: robot, network or long simulation would start)
BASES: dict[str, Callable[[dict[str, Path]], list[str]]] = {
    "synth": lambda f: [str(MISSION)],
    "check": lambda f: [str(MISSION), str(f["controller_json"])],
    "show": lambda f: [str(MISSION)],
    "explain": lambda f: [str(MISSION)],
    "export": lambda f: [str(MISSION), "--fsp"],
    "identify": lambda f: [str(f["step_log"])],
    "tune": lambda f: [],
    "step-log": lambda f: [str(f["folder"] / "drawn.csv")],
    # these would run a mission, a camera, a dashboard: given an FSP file as the mission, they
    # stop with a clean exit 2 after the options are checked
    "sim": lambda f: [str(FSP)],
    "run": lambda f: [str(FSP)],
    "calibrate": lambda f: [str(f["folder"] / "missing.png"), "--mission", str(FSP)],
    "camera-serve": lambda f: ["--mission", str(FSP)],
    "view": lambda f: [str(f["folder"] / "not_a_trace.txt"), "--mission", str(FSP)],
}
#: options not drawn: the base gives them, or (--robot of step-log) a valid value opens a robot
FIXED = {("export", "fsp"), ("calibrate", "mission"), ("camera-serve", "mission"),
         ("view", "mission")}


def test_every_command_is_covered() -> None:
    assert set(COMMANDS) == set(BASES)


def option_name(param: Any) -> str:
    return str(max(param.opts, key=len))


def option_kinds(command: str) -> dict[str, object]:
    """The kind of each option of ``command`` (its ``typer.Option(parser=...)``, from
    :mod:`assured.cli_types`), read from the command's signature: typer's public declaration,
    not its internals, which change between versions."""
    function = next(info.callback for info in app.registered_commands
                    if command_name(info) == command)
    kinds: dict[str, object] = {}
    for name, hint in typing.get_type_hints(function, include_extras=True).items():
        for declared in getattr(hint, "__metadata__", ()):
            if isinstance(declared, typer.models.OptionInfo):
                kinds[name] = declared.parser
    return kinds


QUICK = settings(max_examples=40, deadline=None,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
SWEEP = settings(QUICK, max_examples=150)


@QUICK
@given(data=st.data())
def test_every_option_is_checked_by_kind_and_range(inputs: dict[str, Path],
                                                   data: st.DataObject) -> None:
    check_drawn_options(inputs, data)


@pytest.mark.slow
@SWEEP
@given(data=st.data())
def test_every_option_is_checked_by_kind_and_range_sweep(inputs: dict[str, Path],
                                                         data: st.DataObject) -> None:
    check_drawn_options(inputs, data)


def check_drawn_options(inputs: dict[str, Path], data: st.DataObject) -> None:
    """A command with up to three drawn options: exit 2 naming an option when a drawn value is
    outside its kind, otherwise what the command gives (never a traceback)."""
    command = data.draw(st.sampled_from(sorted(COMMANDS)), label="command")
    params = [p for p in COMMANDS[command].params
              if p.param_type_name == "option" and p.name not in ("help", "version")
              and (command, p.name) not in FIXED]
    chosen = data.draw(st.lists(st.sampled_from(params), max_size=3, unique_by=lambda p: p.name)
                       if params else st.just([]), label="options")
    args = [command, *BASES[command](inputs)]
    invalid: list[str] = []
    drawn_folder = Path(tempfile.mkdtemp(dir=inputs["folder"]))  # fresh: no earlier outputs
    kinds = option_kinds(command)
    for param in chosen:
        name = option_name(param)
        kind = kinds.get(param.name)
        if param.is_flag:
            if data.draw(st.booleans()):
                args.append(name)
            continue
        if isinstance(kind, cli_types.Finite | cli_types.Whole):
            text = data.draw(number_values(kind), label=name)
            valid = number_is_valid(kind, text)
        elif isinstance(kind, cli_types.OutputFile | cli_types.Folder):
            text, valid = data.draw(path_values(drawn_folder, kind), label=name)
        elif command == "step-log" and param.name == "robot":
            text, valid = data.draw(st.sampled_from(["bogus", "serial:"]), label=name), True
        else:
            text, valid = data.draw(TEXT_VALUES, label=name), True
        args += [name, text]
        if not valid:
            invalid.append(name)
    with contextlib.chdir(drawn_folder):  # options left out write their defaults here
        code, stderr = invoke(args)
    if invalid:
        assert code == 2, (args, code)
        assert "Invalid value for" in stderr, stderr
    elif command in ("sim", "run", "calibrate", "camera-serve", "view"):
        assert code == 2 and "Invalid value for" not in stderr, (args, stderr)


def test_option_errors_name_the_option_the_value_and_the_fix(tmp_path: Path) -> None:
    code, stderr = invoke(["tune", "--damping", "2", "--plot", str(tmp_path / "t.png")])
    assert code == 2 and "--damping" in stderr and "0.01 <= value <= 1" in stderr
    code, stderr = invoke(["sim", str(MISSION), "--minutes", "nan"])
    assert code == 2 and "not a finite number" in stderr
    code, stderr = invoke(["tune", "--plot", str(tmp_path)])
    assert code == 2 and "is a folder" in stderr and "picture.png" in stderr
    assert not (tmp_path / ".png").exists()
    code, stderr = invoke(["step-log", str(tmp_path / "s.csv"), "--seed", "-1"])
    assert code == 2 and "--seed" in stderr


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux's /proc")
def test_a_write_refused_by_the_file_system_is_a_clean_error(tmp_path: Path) -> None:
    """/proc takes no new files, whoever asks (root too): the options pass (the folder exists
    and looks writable), the write itself fails, and that is exit 2 with the file named."""
    for args in (["tune", "--plot", "/proc/tuning.png"], ["step-log", "/proc/step.csv"]):
        code, stderr = invoke(args)
        assert code == 2 and "cannot use /proc/" in stderr, (args, stderr)


def test_fail_rate_and_tiny_cells_are_refused_with_the_reason(tmp_path: Path) -> None:
    code, stderr = invoke(["sim", str(MISSION), "--fail-rate", "0.3"])
    assert code == 2 and "cannot fail" in stderr and "can_fail" in stderr
    small = tmp_path / "small.yaml"
    small.write_text(MISSION.read_text().replace("cell_px: 60", "cell_px: 8"))
    code, stderr = invoke(["sim", str(small)])
    assert code == 2 and "too small to simulate" in stderr


@pytest.mark.parametrize("command", ["show", "explain", "sim", "export", "run"])
def test_fsp_is_recognised_by_content_where_a_yaml_mission_is_needed(
    command: str, tmp_path: Path
) -> None:
    disguised = tmp_path / "spec.yaml"
    disguised.write_text(FSP.read_text())
    code, stderr = invoke([command, str(disguised), *(["--fsp"] if command == "export" else [])])
    assert code == 2 and "FSP specification" in stderr and "YAML syntax" not in stderr
    assert "assured synth" in stderr


def test_synth_and_check_read_fsp_whatever_the_file_is_called(tmp_path: Path) -> None:
    disguised = tmp_path / "spec.txt"
    disguised.write_text(FSP.read_text())
    assert invoke(["synth", str(disguised), "-o", str(tmp_path / "out")])[0] == 0
    assert invoke(["check", str(disguised), str(tmp_path / "out" / "controller.json")])[0] == 0


def test_control_characters_of_user_text_are_escaped(tmp_path: Path) -> None:
    evil = tmp_path / "evil.yaml"
    evil.write_text(MISSION.read_text().replace(
        "name: Mission 1 - patrol three locations", 'name: "evil \\e[2J\\e[31m \\r\\a"'))
    for command in ("synth", "show", "explain"):
        result = runner.invoke(app, [command, str(evil)])
        assert result.exit_code == 0
        assert "\x1b" not in result.stdout and "\r" not in result.stdout
        assert "\\x1b[2J" in result.stdout


def test_identify_exits_6_on_a_log_it_cannot_trust(inputs: dict[str, Path],
                                                   tmp_path: Path) -> None:
    rows = inputs["step_log"].read_text().splitlines()
    still = tmp_path / "still.csv"
    still.write_text("\n".join([rows[0]] + [",".join([*r.split(",")[:2], "0.25"])
                                            for r in rows[1:]]) + "\n")
    result = runner.invoke(app, ["identify", str(still), "--json", "--plot",
                                 str(tmp_path / "f.png")])
    assert result.exit_code == 6
    report = json.loads(result.stdout)
    assert report["trusted"] is False and any("did not turn" in c for c in report["concerns"])
    code, stderr = invoke(["tune", "--log", str(still), "--plot", str(tmp_path / "t.png")])
    assert code == 6 and "cannot be trusted" in stderr
    good = runner.invoke(app, ["identify", str(inputs["step_log"]), "--json", "--plot",
                               str(tmp_path / "g.png")])
    assert good.exit_code == 0 and json.loads(good.stdout)["trusted"] is True


# -- mangled files of each input kind ------------------------------------------------------------
PIECES = ["[", "]", "{", "}", ",", ":", "-", "0", "1", "9", " ", "\n", '"', "'", "(", ")", "=",
          ".", "|", "->", "||", "~", "#", "//", "des", "1e999", "NaN", "Infinity", "-Infinity",
          "9" * 400, "1" + "0" * 30, "[" * 3000, "{" * 3000, "\x00", "\x1b[31m", "\ufeff"]


@st.composite
def mangled(draw: st.DrawFn, text: str) -> bytes:
    how = draw(st.sampled_from(["edit", "truncate", "empty", "binary", "duplicate"]))
    if how == "empty":
        return b""
    if how == "binary":
        return draw(st.binary(min_size=1, max_size=200))
    if how == "truncate":
        return text[: draw(st.integers(0, max(len(text) - 1, 0)))].encode()
    if how == "duplicate":
        lines = text.splitlines(keepends=True)
        at = draw(st.integers(0, max(len(lines) - 1, 0)))
        return "".join(lines[:at] + lines[at:at + 1] * draw(st.integers(2, 50)) + lines[at:]
                       ).encode()
    for _ in range(draw(st.integers(1, 4))):
        position = draw(st.integers(0, len(text)))
        piece = draw(st.sampled_from(PIECES))
        edit = draw(st.sampled_from(["insert", "replace", "delete"]))
        if edit == "insert":
            text = text[:position] + piece + text[position:]
        elif edit == "replace":
            text = text[:position] + piece + text[position + len(piece):]
        else:
            text = text[:position] + text[position + draw(st.integers(1, 20)):]
    return text.encode("utf-8", errors="surrogatepass")


#: per input kind: the commands that read it, with the exit codes each may give
READERS: dict[str, list[tuple[Callable[[Path, dict[str, Path]], list[str]], set[int]]]] = {
    "mission": [(lambda p, f: ["synth", str(p)], {0, 2, 3, 4}),
                (lambda p, f: ["show", str(p)], {0, 2}),
                (lambda p, f: ["export", str(p), "--fsp"], {0, 2, 4}),
                (lambda p, f: ["check", str(p), str(f["controller_json"])], {0, 1, 2, 4})],
    "fsp": [(lambda p, f: ["synth", str(p)], {0, 2, 3, 4}),
            (lambda p, f: ["check", str(p), str(f["controller_json"])], {0, 1, 2, 4})],
    "controller_json": [(lambda p, f: ["check", str(MISSION), str(p)], {0, 1, 2, 4})],
    "controller_aut": [(lambda p, f: ["check", str(MISSION), str(p)], {0, 1, 2, 4})],
    "controller_fsp": [(lambda p, f: ["check", str(MISSION), str(p)], {0, 1, 2, 4})],
    "step_log": [(lambda p, f: ["identify", str(p), "--plot", str(f["folder"] / "i.png")],
                  {0, 2, 6}),
                 (lambda p, f: ["tune", "--log", str(p), "--plot", str(f["folder"] / "t.png")],
                  {0, 2, 6})],
    "calibration": [(lambda p, f: ["sim", str(MISSION), "--calibration", str(p), "--rounds",
                                   "1", "--minutes", "0.02"], {0, 1, 2, 5})],
}


@settings(QUICK, max_examples=60)
@given(data=st.data())
def test_mangled_files_of_every_kind_give_a_verdict_or_a_clean_error(
    inputs: dict[str, Path], data: st.DataObject
) -> None:
    check_mangled_file(inputs, data)


@pytest.mark.slow
@SWEEP
@given(data=st.data())
def test_mangled_files_of_every_kind_sweep(inputs: dict[str, Path], data: st.DataObject) -> None:
    check_mangled_file(inputs, data)


def check_mangled_file(inputs: dict[str, Path], data: st.DataObject) -> None:
    """One input kind, mangled, through one of the commands that read it."""
    kind = data.draw(st.sampled_from(sorted(READERS)), label="kind")
    original = inputs[kind].read_text(encoding="utf-8")
    content = data.draw(mangled(original), label="content")
    path = inputs["folder"] / f"mangled_{kind}{inputs[kind].suffix}"
    path.write_bytes(content)
    build, allowed = data.draw(st.sampled_from(READERS[kind]), label="command")
    code, _ = invoke(build(path, inputs))
    assert code in allowed, (kind, code)


@pytest.mark.slow
@settings(QUICK, max_examples=4)
@given(data=st.data())
def test_mangled_traces_through_view(tmp_path_factory: pytest.TempPathFactory,
                                     data: st.DataObject) -> None:
    """``view`` serves a trace it can read until Ctrl-C (then exit 0), and refuses one it
    cannot with exit 2; run as the installed command, interrupted once it serves."""
    folder = tmp_path_factory.mktemp("trace")
    trace = ROOT / "tests" / "golden" / "trace_sample.jsonl"
    if not trace.exists():
        assert invoke(["sim", str(MISSION), "--rounds", "1", "-o", str(folder / "run")])[0] == 0
        trace = folder / "run" / "trace.jsonl"
    path = folder / "mangled.jsonl"
    path.write_bytes(data.draw(mangled(trace.read_text())))
    process = subprocess.Popen(
        [sys.executable, "-m", "assured", "view", str(path), "--port", "0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=os.environ | {"PYTHONUNBUFFERED": "1"},
    )
    assert process.stdout is not None
    line = process.stdout.readline()  # "dashboard: URL" once it serves, or "" when it ended
    if line.startswith("dashboard:"):
        process.send_signal(signal.SIGINT)
    try:
        _, stderr = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode in EXIT_CODES, (process.returncode, stderr)
    assert "Traceback" not in stderr
    # served: stopped by Ctrl-C (0 once serving, 130 if it came while the page started)
    assert process.returncode in ((0, 130) if line.startswith("dashboard:") else (2,)), stderr
