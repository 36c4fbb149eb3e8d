"""The ``assured`` command: exit codes, JSON output, files written, clean errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from assured.cli import app
from assured.errors import InputError
from assured.outputs import read_manifest
from assured.planning.fsp.syntax import parse_program

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "missions" / "paper"
UNREALIZABLE = ROOT / "missions" / "unrealizable"
runner = CliRunner()


def invoke(*args: str) -> tuple[int, str, str]:
    result = runner.invoke(app, list(args))
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result.exit_code, result.stdout, result.stderr


def test_synth_json_and_files(tmp_path: Path) -> None:
    code, stdout, _ = invoke("synth", str(PAPER / "mission3.yaml"), "--json", "-o", str(tmp_path))
    assert code == 0
    summary = json.loads(stdout)
    for key in ("realizable", "env_states", "game_states", "controller_states", "seconds"):
        assert key in summary
    assert summary["realizable"] is True
    assert summary["controller_states"] > 0
    written = sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith("."))
    assert written == ["controller.aut", "controller.dot", "controller.fsp", "controller.json"]
    assert sorted(read_manifest(tmp_path)["files"]) == written  # type: ignore[index]
    assert (tmp_path / "controller.aut").read_text().startswith("des (0,")
    # the written controller passes the independent check, from both formats
    code, stdout, _ = invoke("check", str(PAPER / "mission3.yaml"),
                             str(tmp_path / "controller.json"))
    assert code == 0, stdout
    code, _, _ = invoke("check", str(PAPER / "mission3.yaml"), str(tmp_path / "controller.aut"))
    assert code == 0


def test_check_finds_a_wrong_controller(tmp_path: Path) -> None:
    code, _, _ = invoke("synth", str(PAPER / "mission1.yaml"), "-o", str(tmp_path))
    assert code == 0
    code, stdout, _ = invoke("check", str(PAPER / "mission3.yaml"),
                             str(tmp_path / "controller.json"))
    assert code == 1
    assert "violat" in stdout.lower()


@pytest.mark.parametrize("path", sorted(UNREALIZABLE.glob("*.yaml")), ids=lambda p: p.stem)
def test_unrealizable_exit_code(path: Path) -> None:
    code, stdout, _ = invoke("synth", str(path))
    assert code == 3
    assert "unrealizable" in stdout


def test_human_output_names_sizes() -> None:
    code, stdout, _ = invoke("synth", str(PAPER / "worked_example.yaml"))
    assert code == 0
    assert "realizable" in stdout and "game" in stdout and "controller" in stdout


def test_bad_input_is_exit_two(tmp_path: Path) -> None:
    code, _, stderr = invoke("synth", str(tmp_path / "missing.yaml"))
    assert code == 2 and "missing.yaml" in stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nworkspace: {rows: 2, cols: 2}\nmission:\n  - patrol: [[5, 5]]\n")
    code, _, stderr = invoke("synth", str(bad))
    assert code == 2
    assert "bad.yaml" in stderr and "(5, 5)" in stderr
    # brackets in messages and excerpts are text, not terminal markup
    bad.write_text("name: b\nworkspace: {rows: 4, cols: 5}\ncapabilities: [motion]\n"
                   "mission:\n  - alert_in: {rows: [2]}  # [bold]x[/bold]\n")
    code, _, stderr = invoke("synth", str(bad))
    assert code == 2 and "[motion, alert]" in stderr and "# [bold]x[/bold]" in stderr


def test_show_draws_the_grid(tmp_path: Path) -> None:
    png = tmp_path / "m.png"
    code, stdout, _ = invoke("show", str(PAPER / "mission3.yaml"), "--png", str(png))
    assert code == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "P" in stdout


def test_installed_command_runs() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "assured", "synth", str(PAPER / "mission1.yaml"), "--json"],
        capture_output=True, text=True, check=False,
    )
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["realizable"] is True


# mission3 exercises the mission entries, the worked example its raw FLTL formulas and fluents
BASES = [(PAPER / name).read_text() for name in ("mission3.yaml", "worked_example.yaml")]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                HealthCheck.function_scoped_fixture])
@given(st.data())
def test_mangled_missions_give_clean_errors(tmp_path: Path, data: st.DataObject) -> None:
    text = data.draw(st.sampled_from(BASES))
    for _ in range(data.draw(st.integers(1, 4))):
        position = data.draw(st.integers(0, max(len(text) - 1, 0)))
        edit = data.draw(st.sampled_from(["delete", "insert", "replace"]))
        piece = data.draw(st.sampled_from([*"[]{},:-01239 .\n\"'&|!<>X", "at.9.9", "[]"]))
        if edit == "delete":
            text = text[:position] + text[position + 1:]
        elif edit == "insert":
            text = text[:position] + piece + text[position:]
        else:
            text = text[:position] + piece + text[position + 1:]
    path = tmp_path / "mangled.yaml"
    path.write_text(text)
    result = runner.invoke(app, ["synth", str(path), "--json"])
    assert isinstance(result.exception, SystemExit | None), result.exception
    assert result.exit_code in (0, 2, 3)
    if result.exit_code == 2:
        assert "error:" in result.stderr


FSP_BASES = [(ROOT / "tests" / "fsp" / f"{name}.lts").read_text()
             for name in ("paper_worked_example", "grid_patrol_avoid", "two_robots_forall")]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                HealthCheck.function_scoped_fixture])
@given(st.data())
def test_mangled_fsp_gives_clean_errors(tmp_path: Path, data: st.DataObject) -> None:
    """MTSA specifications with random edits through `assured synth`: a verdict (0 or 3) or a
    clean error (2, the message on stderr), never a traceback; a text that no longer parses
    is exit 2."""
    text = data.draw(st.sampled_from(FSP_BASES))
    for _ in range(data.draw(st.integers(1, 4))):
        position = data.draw(st.integers(0, max(len(text) - 1, 0)))
        edit = data.draw(st.sampled_from(["delete", "insert", "replace"]))
        piece = data.draw(st.sampled_from([*"[](){},:;-.=|!<>~@+*/%\\01239 \n", "when", "->",
                                           "||", "..", "Q", "go[9]"]))
        if edit == "delete":
            text = text[:position] + text[position + 1:]
        elif edit == "insert":
            text = text[:position] + piece + text[position:]
        else:
            text = text[:position] + piece + text[position + 1:]
    path = tmp_path / "mangled.lts"
    path.write_text(text)
    result = runner.invoke(app, ["synth", str(path), "--json"])
    assert isinstance(result.exception, SystemExit | None), result.exception
    assert result.exit_code in (0, 2, 3)
    if result.exit_code == 2:
        assert "error:" in result.stderr
    try:
        parse_program(text, str(path))
    except InputError:
        assert result.exit_code == 2


def test_sim_json_summary(tmp_path: Path) -> None:
    # one round is enough for the command's own work (the closed loop is tested in tests/sim)
    code, stdout, _ = invoke("sim", str(PAPER / "mission3.yaml"), "--json", "-o", str(tmp_path),
                             "--rounds", "1")
    assert code == 0
    summary = json.loads(stdout)
    for key in ("rounds", "sim_seconds", "forbidden_entries", "alert_mismatch_seconds",
                "monitor_violations", "obstacles_detected"):
        assert key in summary
    assert summary["rounds"] >= 1
    assert sorted(map(tuple, summary["obstacles_detected"])) == [
        (0, 3), (1, 1), (1, 3), (2, 1), (2, 3), (3, 1)]
    assert (tmp_path / "trajectory.png").exists() and (tmp_path / "trace.jsonl").exists()


def test_identify_and_tune_from_a_simulated_step_log(tmp_path: Path) -> None:
    log = tmp_path / "step.csv"
    code, _, _ = invoke("step-log", str(log))
    assert code == 0 and log.read_text().startswith("t,u,heading")
    code, stdout, _ = invoke("identify", str(log), "--plot", str(tmp_path / "fit.png"))
    assert code == 0
    k = float(stdout.split("K = ")[1].split()[0])
    d = float(stdout.split("D = ")[1].split()[0])
    assert abs(k - 5.0) / 5.0 < 0.1 and abs(d - 5.5) / 5.5 < 0.1  # the simulated robot's plant
    code, stdout, _ = invoke("tune", "--log", str(log), "--plot", str(tmp_path / "tune.png"))
    assert code == 0 and "Kp = 3.120" in stdout and "proposed" in stdout
    assert (tmp_path / "tune.png").read_bytes()[:4] == b"\x89PNG"
    bad = tmp_path / "bad.csv"
    bad.write_text("t,u,heading\n0,0,zero\n")
    code, _, stderr = invoke("identify", str(bad))
    assert code == 2 and "bad.csv:2" in stderr


FSP = ROOT / "tests" / "fsp"


def _expected(path: Path) -> bool:
    first = path.read_text().splitlines()[0]
    assert "expect:" in first, path
    return first.split("expect:")[1].strip() == "realizable"


@pytest.mark.parametrize("path", sorted(FSP.glob("*.lts"))[:6], ids=lambda p: p.stem)
def test_synth_reads_fsp_specifications(path: Path, tmp_path: Path) -> None:
    code, _, stderr = invoke("synth", str(path), "--json", "-o", str(tmp_path))
    assert code == (0 if _expected(path) else 3), stderr
    if code == 0:
        # the controller printed as MTSA does is read back and checked against the FSP spec
        code, out_text, _ = invoke("check", str(path), str(tmp_path / "controller.fsp"))
        assert code == 0, out_text


def test_mtsa_printed_controller_is_checked(tmp_path: Path) -> None:
    invoke("synth", str(PAPER / "worked_example.yaml"), "-o", str(tmp_path))
    code, _, _ = invoke("check", str(PAPER / "worked_example.yaml"),
                        str(tmp_path / "controller.fsp"))
    assert code == 0


@pytest.mark.parametrize(("name", "words"), [
    ("walled_in", "walled in by the obstacles"),
    ("avoided_patrol", "must be visited"),
    ("alert_contradiction", "two rules demand different actions"),
])
def test_explain_names_the_cause(name: str, words: str, tmp_path: Path) -> None:
    path = UNREALIZABLE / f"{name}.yaml"
    code, stdout, _ = invoke("explain", str(path), "--png", str(tmp_path / "why.png"))
    assert code == 0 and words in stdout.replace("\n  ", " ").replace("\n", " ")
    assert (tmp_path / "why.png").read_bytes()[:4] == b"\x89PNG"
    code, stdout, _ = invoke("synth", str(path), "--json", "--explain")
    assert code == 3
    assert json.loads(stdout)["explanation"]["core"]
    code, stdout, _ = invoke("synth", str(path), "--json")  # the quick no: no core searched
    assert code == 3 and "explanation" not in json.loads(stdout)
    code, stdout, _ = invoke("explain", str(PAPER / "mission1.yaml"))
    assert code == 0 and "realizable, nothing to explain" in stdout


def test_export_fsp_round_trips_through_synth(tmp_path: Path) -> None:
    target = tmp_path / "mission3.lts"
    code, _, _ = invoke("export", str(PAPER / "mission3.yaml"), "--fsp", "-o", str(target))
    assert code == 0
    code, from_yaml, _ = invoke("synth", str(PAPER / "mission3.yaml"), "--json")
    code_fsp, from_fsp, _ = invoke("synth", str(target), "--json")
    assert code == code_fsp == 0
    assert json.loads(from_yaml)["game_states"] == json.loads(from_fsp)["game_states"]
    code, _, stderr = invoke("export", str(PAPER / "mission3.yaml"))
    assert code == 2 and "--fsp" in stderr


# -- the small things a user hits -----------------------------------------------------------------
def test_version_and_short_help() -> None:
    from assured import __version__

    code, stdout, _ = invoke("--version")
    assert code == 0 and stdout.strip() == f"assured {__version__}"
    code, stdout, _ = invoke("-h")
    assert code == 0 and "synth" in stdout and "Usage" in stdout
    code, stdout, _ = invoke("synth", "-h")
    assert code == 0 and "--max-states" in stdout


def test_a_game_too_large_has_its_own_exit_code() -> None:
    code, _, stderr = invoke("synth", str(PAPER / "mission3.yaml"), "--max-states", "10")
    assert code == 4
    assert "state budget of 10" in stderr and "Traceback" not in stderr


def test_explain_on_a_realizable_mission_says_so_and_exits_0() -> None:
    code, stdout, _ = invoke("explain", str(PAPER / "mission3.yaml"))
    assert code == 0 and "realizable, nothing to explain" in stdout
    code, stdout, _ = invoke("explain", str(PAPER / "mission3.yaml"), "--json")
    assert code == 0 and json.loads(stdout) == {
        "name": json.loads(stdout)["name"], "realizable": True, "explanation": None}


def test_explain_json_of_an_unrealizable_mission() -> None:
    code, stdout, _ = invoke("explain", str(UNREALIZABLE / "avoided_patrol.yaml"), "--json")
    assert code == 0
    report = json.loads(stdout)
    assert report["realizable"] is False and report["explanation"]["core"]


def test_show_json_gives_the_grid_and_its_cells() -> None:
    code, stdout, _ = invoke("show", str(PAPER / "worked_example.yaml"), "--json")
    assert code == 0
    shown = json.loads(stdout)
    assert (shown["rows"], shown["cols"]) == (2, 3)
    assert [0, 2] in shown["avoid"] and [0, 0] in shown["patrol"] and [1, 2] in shown["patrol"]


def test_tune_identify_and_step_log_speak_json(tmp_path: Path) -> None:
    log = tmp_path / "step.csv"
    code, stdout, _ = invoke("step-log", str(log), "--json")
    assert code == 0 and json.loads(stdout)["files"] == [str(log)]
    code, stdout, _ = invoke("identify", str(log), "--json")
    fitted = json.loads(stdout)
    assert code == 0 and fitted["K"] > 0 and fitted["D"] > 0
    code, stdout, _ = invoke("tune", "--log", str(log), "--json", "--plot",
                             str(tmp_path / "tune.png"))
    tuned = json.loads(stdout)
    assert code == 0 and tuned["gains"][0]["kp"] == 3.12 and tuned["proposed_kp"] > 0


def test_runs_have_an_exit_code_for_each_ending() -> None:
    from assured.cli import run_exit_code

    assert [run_exit_code(s) for s in ("completed", "fault", "violated", "timeout")] == [
        0, 5, 1, 1]


def test_in_process_calls_leave_the_garbage_collector_alone() -> None:
    import gc

    assert gc.isenabled()
    invoke("synth", str(PAPER / "worked_example.yaml"), "--json")
    assert gc.isenabled()


@pytest.mark.parametrize(("blocked", "command", "extra"), [
    ("cv2", ["sim", "missions/paper/mission3.yaml"], "sim"),
    ("matplotlib", ["show", "missions/paper/mission3.yaml", "--png", "{tmp}/m.png"], "plot"),
])
def test_a_missing_optional_dependency_is_a_clean_message(
    blocked: str, command: list[str], extra: str, tmp_path: Path
) -> None:
    script = (
        "import sys\n"
        f"sys.modules[{blocked!r}] = None  # as if it were not installed\n"
        "from assured.cli import main\n"
        f"sys.argv = ['assured', *{[c.format(tmp=tmp_path) for c in command]!r}]\n"
        "main()\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          cwd=ROOT, timeout=120, check=False)
    assert done.returncode == 2, done.stderr
    assert f"pip install 'assured[{extra}]'" in done.stderr
    assert "Traceback" not in done.stderr


VACUOUS = (
    "# the assumption can be falsified by never moving\n"
    "name: vacuous\nworkspace: {rows: 3, cols: 3, obstacles: [[1, 2], [2, 1]]}\n"
    "capabilities: [motion, alert]\n"
    "fluents:\n  Arrived: {on: [at.0.0, at.0.1, at.0.2, at.1.0, at.1.1, at.2.0, at.2.2], "
    "off: [go.0.0, go.0.1, go.0.2, go.1.0, go.1.1, go.2.0, go.2.2]}\n"
    "mission:\n  - patrol: [[2, 2]]\nformulas:\n  assumptions: ['[]<> Arrived']\n"
)


def test_assured_synth_prints_the_compatibility_warning(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from assured.cli import app

    path = tmp_path / "vacuous.yaml"
    path.write_text(VACUOUS, encoding="utf-8")
    result = CliRunner().invoke(app, ["synth", str(path)])
    assert result.exit_code == 0
    assert "warning: the mission is won only by keeping the environment" in result.stdout
    result = CliRunner().invoke(app, ["synth", str(path), "--json"])
    assert json.loads(result.stdout)["warnings"]


def test_check_recognises_a_controller_by_its_content(tmp_path: Path) -> None:
    """MTSA saves the controllers it prints as .txt: the format comes from the content, and the
    report says which one was read; the same controller as .json and .aut is read as such."""
    invoke("synth", str(PAPER / "worked_example.yaml"), "-o", str(tmp_path))
    printed = tmp_path / "controller.txt"
    printed.write_text((tmp_path / "controller.fsp").read_text())
    as_json = tmp_path / "controller.data"
    as_json.write_text((tmp_path / "controller.json").read_text())
    for path, kind, words in ((printed, "mtsa", "MTSA's printed controller"),
                              (as_json, "json", "assured's JSON controller")):
        code, stdout, stderr = invoke("check", str(PAPER / "worked_example.yaml"), str(path))
        assert code == 0, stderr
        assert f"read {path} as {words}" in stdout.replace("\n", " ")
        code, stdout, _ = invoke("check", str(PAPER / "worked_example.yaml"), str(path),
                                 "--json")
        assert json.loads(stdout)["controller_format"] == kind


def test_an_error_position_is_printed_as_it_is(tmp_path: Path) -> None:
    """An error at line 100 prints as 'spec.lts:100:...' (the terminal library must not read
    ':100:' as the name of an emoji)."""
    spec = tmp_path / "spec.lts"
    spec.write_text("\n" * 99 + "P = (a -> ).\n")
    code, _, stderr = invoke("synth", str(spec))
    assert code == 2
    assert f"{spec}:100:11:" in stderr.replace("\n", "")
    assert "\N{HUNDRED POINTS SYMBOL}" not in stderr
