"""Limits instead of tracebacks: inputs that grow deep or large end in a result or a clean error.

Missions that avoid hundreds of cells (plain, as a region, future and past avoidance) go through
synth, check, explain and export without recursion; malformed controller files are refused by
``check`` with exit 2; running out of memory is exit 4 with a message.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from assured import cli
from assured.cli import app

runner = CliRunner()
ROWS = COLS = 30
#: About 540 avoided cells: more than Python's recursion limit could walk as a chain.
AVOIDED = [[r, c] for r in range(1, ROWS - 1) for c in range(COLS - 1) if (r + c) % 3][:1200]


def invoke(*args: str) -> tuple[int, str]:
    result = runner.invoke(app, list(args))
    return result.exit_code, result.stdout + result.stderr


def avoidance_missions(tmp: Path) -> dict[str, Path]:
    cells = json.dumps(AVOIDED)
    wall = [[ROWS - 2, c] for c in range(COLS)]
    head = (f"workspace: {{rows: {ROWS}, cols: {COLS}, start: [0, 0]}}\n"
            f"regions: {{Bad: {cells}}}\nmission:\n  - patrol: [[0, 0], [{ROWS - 1}, 0]]\n")
    entries = {
        "plain": f"  - avoid: {cells}\n",
        "region": "  - avoid: [Bad]\n",
        "future": f"  - future_avoidance: {{if: [{ROWS - 1}, 0], avoid: {cells}}}\n",
        "past": f"  - past_avoidance: {{until: [{ROWS - 1}, 0], avoid: {cells}}}\n",
        # walled in: the avoided cells and a wall cut the robot off from its second patrol cell
        "walled": f"  - avoid: {cells}\n  - avoid: {json.dumps(wall)}\n",
    }
    paths = {}
    for name, entry in entries.items():
        path = tmp / f"{name}.yaml"
        path.write_text(f"name: {name}\n{head}{entry}")
        paths[name] = path
    return paths


@pytest.mark.parametrize("kind", ["plain", "region", "future", "past"])
def test_avoiding_a_thousand_cells_goes_through_every_command(tmp_path: Path, kind: str) -> None:
    mission = avoidance_missions(tmp_path)[kind]
    out = tmp_path / "out"
    code, text = invoke("synth", str(mission), "-o", str(out))
    assert code == 0, text
    code, text = invoke("check", str(mission), str(out / "controller.json"))
    assert code == 0, text
    code, text = invoke("explain", str(mission))
    assert code == 0 and "realizable, nothing to explain" in text, text
    fsp = tmp_path / f"{kind}.lts"
    code, text = invoke("export", "--fsp", str(mission), "-o", str(fsp))
    assert code == 0, text
    code, text = invoke("synth", str(fsp))
    assert code == 0 and "realizable" in text, text


def test_explaining_an_unrealizable_mission_with_a_thousand_avoided_cells(tmp_path: Path) -> None:
    mission = avoidance_missions(tmp_path)["walled"]
    code, text = invoke("synth", str(mission))
    assert code == 3, text
    code, text = invoke("explain", str(mission))
    assert code == 0 and "Traceback" not in text, text


def controller_document(tmp: Path) -> dict[str, object]:
    mission = tmp / "small.yaml"
    mission.write_text("workspace: {rows: 1, cols: 2}\nmission:\n  - patrol: [[0, 1]]\n")
    code, text = invoke("synth", str(mission), "-o", str(tmp / "c"))
    assert code == 0, text
    document: dict[str, object] = json.loads((tmp / "c" / "controller.json").read_text())
    return document


def mangled(document: dict[str, object]) -> dict[str, str]:
    text = json.dumps(document)
    transitions = document["transitions"]
    assert isinstance(transitions, list)
    first = transitions[0]

    def with_(**changes: object) -> str:
        return json.dumps(document | changes)

    return {
        "deep nesting": '{"format": "assured.controller", "x": ' + "[" * 50_000 + "]" * 50_000
                        + "}",
        "thousands of digits": text.replace('"initial": 0', '"initial": 1' + "0" * 5000),
        "Infinity": text.replace('"initial": 0', '"initial": Infinity'),
        "NaN": text.replace('"initial": 0', '"initial": NaN'),
        "zero states": with_(num_states=0, transitions=[]),
        "a state id of 10^30": with_(transitions=[[0, first[1], 10**30]]),
        "10^12 states": with_(num_states=10**12),
        "a fractional state": with_(initial=1.5),
        "a negative state": with_(initial=-1),
        "a boolean state": with_(transitions=[[True, first[1], 1]]),
        "a state out of range": with_(transitions=[[0, first[1], 7]]),
        "an unknown action": with_(transitions=[[0, "fly.away", 1]]),
        "no transitions key": json.dumps({k: v for k, v in document.items()
                                          if k != "transitions"}),
        "actions not text": with_(actions=[1, 2]),
    }


def test_check_refuses_malformed_controller_files_with_exit_2(tmp_path: Path) -> None:
    document = controller_document(tmp_path)
    mission = tmp_path / "small.yaml"
    for what, text in mangled(document).items():
        path = tmp_path / "bad.json"
        path.write_text(text)
        code, output = invoke("check", str(mission), str(path))
        assert code == 2, (what, output)
        assert output.startswith("error: ") and "Traceback" not in output, (what, output)
        assert "write it again with 'assured synth'" in output, (what, output)


def test_aut_headers_with_absurd_numbers_are_refused(tmp_path: Path) -> None:
    mission = tmp_path / "small.yaml"
    controller_document(tmp_path)
    for header in ("des (0, 1, 1" + "0" * 40 + ")", "des (0, 1, 2)\n(0, \"at.0.1\", 1" + "0" * 5000
                   + ")", "des (0, 0, 0)"):
        path = tmp_path / "bad.aut"
        path.write_text(header + "\n")
        code, output = invoke("check", str(mission), str(path))
        assert code == 2 and output.startswith("error: "), output


def test_running_out_of_memory_is_exit_4_with_a_message(tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    mission = tmp_path / "small.yaml"
    mission.write_text("workspace: {rows: 1, cols: 2}\nmission:\n  - patrol: [[0, 1]]\n")

    def exhausted(*_: object, **__: object) -> None:
        raise MemoryError

    monkeypatch.setattr(cli, "synthesize_spec", exhausted)
    code, output = invoke("synth", str(mission))
    assert code == cli.EXIT_LIMIT
    assert output.startswith("error: out of memory") and "--max-states" in output


#: a 256 x 256 grid whose moves may fail: a game of about 850,000 states, some 530 MB for
#: the whole process
LARGE = ("workspace: {rows: 256, cols: 256, start: [0, 0]}\n"
         "capabilities: [{motion: {can_fail: true}}]\n"
         "mission:\n  - patrol: [[0, 255], [255, 0], [255, 255]]\n")


@pytest.mark.parametrize("command", ["synth", "explain"])
def test_the_memory_budget_stops_a_large_mission_with_exit_4(tmp_path: Path, command: str) -> None:
    """The assured process itself, as a user runs it: past --max-memory an allocation fails, the
    limit is given back and the message written; never a traceback."""
    mission = tmp_path / "large.yaml"
    mission.write_text(LARGE)
    done = subprocess.run([sys.executable, "-m", "assured", command, str(mission),
                           "--max-memory", "300"], capture_output=True, text=True, timeout=300)
    assert done.returncode == cli.EXIT_LIMIT, done.stderr
    assert "Traceback" not in done.stderr
    assert "out of memory" in done.stderr and "memory budget of 300 MB" in done.stderr


def test_a_mission_within_the_memory_budget_is_not_disturbed(tmp_path: Path) -> None:
    mission = tmp_path / "small.yaml"
    mission.write_text("workspace: {rows: 1, cols: 2}\nmission:\n  - patrol: [[0, 1]]\n")
    done = subprocess.run([sys.executable, "-m", "assured", "synth", str(mission), "--json",
                           "--max-memory", "256"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["realizable"] is True


def test_a_count_of_thousands_exports_and_reads_back(tmp_path: Path) -> None:
    # the template of upper_restricted_avoidance nests times + 1 visits deep; the FSP printer
    # walks it without recursion
    mission = tmp_path / "upper.yaml"
    mission.write_text("workspace: {rows: 1, cols: 3}\nmission:\n  - patrol: [[0, 0]]\n"
                       "  - upper_restricted_avoidance: {location: [0, 2], times: 1500}\n")
    fsp = tmp_path / "upper.lts"
    code, text = invoke("export", "--fsp", str(mission), "-o", str(fsp))
    assert code == 0, text
    code, text = invoke("synth", str(fsp))
    assert code == 0 and "realizable" in text, text
