"""Output folders: one run at a time, the set replaced together, nothing stale left behind."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from assured import outputs as outputs_module
from assured.enactor.observers import read_trace
from assured.errors import InputError
from assured.outputs import (
    MANIFEST,
    OutputBusyError,
    OutputSet,
    read_manifest,
    staging_folder,
    write_atomic,
)

ROOT = Path(__file__).resolve().parent.parent
MISSION3 = ROOT / "missions" / "paper" / "mission3.yaml"
ASSURED = [sys.executable, "-m", "assured"]


def complete_set(folder: Path) -> dict[str, object]:
    """The manifest, after checking that every file it lists is there with its hash."""
    manifest = read_manifest(folder)
    assert manifest is not None, f"{folder} holds no complete run"
    files = manifest["files"]
    assert isinstance(files, dict)
    for name, entry in files.items():
        data = (folder / name).read_bytes()
        assert hashlib.sha256(data).hexdigest() == entry["sha256"], name
    return manifest


def test_a_set_is_replaced_together_and_its_stale_files_go(tmp_path: Path) -> None:
    with OutputSet(tmp_path, "test", owned=("a.txt", "b.txt")) as outputs:
        outputs.write("a.txt", "first a")
        outputs.write("b.txt", "first b")
        assert not (tmp_path / "a.txt").exists()  # nothing in place before the commit
        outputs.commit()
    (tmp_path / "notes.md").write_text("mine")  # a file of the user's, never touched
    with OutputSet(tmp_path, "test", owned=("a.txt", "b.txt")) as outputs:
        outputs.write("a.txt", "second a")
        outputs.commit()
    assert (tmp_path / "a.txt").read_text() == "second a"
    assert not (tmp_path / "b.txt").exists()  # an earlier run's file, not this one's
    assert (tmp_path / "notes.md").read_text() == "mine"
    assert sorted(complete_set(tmp_path)["files"]) == ["a.txt"]  # type: ignore[arg-type]


def test_a_run_that_does_not_commit_leaves_the_previous_set(tmp_path: Path) -> None:
    with OutputSet(tmp_path, "test", owned=("a.txt",)) as outputs:
        outputs.write("a.txt", "complete")
        outputs.commit()
    with pytest.raises(RuntimeError), OutputSet(tmp_path, "test", owned=("a.txt",)) as outputs:
        outputs.write("a.txt", "half")
        raise RuntimeError("the run failed")
    assert (tmp_path / "a.txt").read_text() == "complete"
    assert (tmp_path / "a.partial.txt").read_text() == "half"  # kept, clearly named
    complete_set(tmp_path)


def test_a_second_run_into_a_held_folder_is_refused(tmp_path: Path) -> None:
    with OutputSet(tmp_path, "first run"):
        with pytest.raises(OutputBusyError, match=r"another assured run \(pid \d+, first run\)"):
            OutputSet(tmp_path, "second run").__enter__()
        done = subprocess.run([*ASSURED, "synth", str(MISSION3), "-o", str(tmp_path)],
                              capture_output=True, text=True, timeout=120, check=False)
        assert done.returncode == 2, done.stderr
        assert "is writing to" in done.stderr and "Traceback" not in done.stderr
    with OutputSet(tmp_path, "third run"):  # free again once the first is over
        pass


def test_an_unwritable_place_is_a_clear_error(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("")
    with pytest.raises(InputError, match="cannot write"):
        write_atomic(tmp_path / "file" / "x.json", "{}")
    with pytest.raises(InputError, match="cannot create output folder"):
        OutputSet(tmp_path / "file" / "out", "test").__enter__()


def test_an_unrealizable_resynthesis_removes_the_earlier_controller(tmp_path: Path) -> None:
    def synth(mission: Path) -> int:
        return subprocess.run([*ASSURED, "synth", str(mission), "-o", str(tmp_path)],
                              capture_output=True, timeout=120, check=False).returncode

    assert synth(MISSION3) == 0 and (tmp_path / "controller.json").exists()
    assert synth(ROOT / "missions" / "unrealizable" / "walled_in.yaml") == 3
    assert not list(tmp_path.glob("controller.*"))
    manifest = complete_set(tmp_path)
    assert manifest["realizable"] is False and manifest["files"] == {}


def test_a_rerun_killed_midway_leaves_the_earlier_complete_run(tmp_path: Path) -> None:
    first = subprocess.run([*ASSURED, "sim", str(MISSION3), "-o", str(tmp_path), "--rounds", "1"],
                           capture_output=True, text=True, timeout=300, check=False)
    assert first.returncode == 0, first.stderr
    before = complete_set(tmp_path)
    assert before["status"] == "completed"
    rerun = subprocess.Popen([*ASSURED, "sim", str(MISSION3), "-o", str(tmp_path)],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    partial = tmp_path / "trace.partial.jsonl"
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline:
            if partial.exists() and partial.stat().st_size > 20_000:
                break
            time.sleep(0.05)
        assert rerun.poll() is None, "the rerun ended before it could be killed"
        os.kill(rerun.pid, signal.SIGKILL)
        rerun.wait(30)
    finally:
        rerun.kill()
    assert complete_set(tmp_path) == before  # the earlier run's set, whole
    assert read_trace(tmp_path / "trace.jsonl")[-1]["kind"] == "stop"
    assert partial.exists()  # the killed run's trace, under its own name
    assert (tmp_path / MANIFEST).exists()


# -- concurrency, interruption and write errors ----------------------------------------------------
MISSION1 = ROOT / "missions" / "paper" / "mission1.yaml"
CONTROLLER_FILES = ("controller.json", "controller.dot", "controller.fsp", "controller.aut")
SIM_FILES = ("trace.jsonl", "trajectory.png", "summary.json")


def old_or_new_set(folder: Path, owned: tuple[str, ...],
                   sets: list[dict[str, object]]) -> dict[str, object]:
    """The folder holds one complete set, one of ``sets`` (or a new one when the list is open):
    every listed file whole, no file of the command that the manifest does not list."""
    manifest = complete_set(folder)
    files = manifest["files"]
    assert isinstance(files, dict)
    present = {name for name in owned if (folder / name).exists()}
    assert present == set(files) & set(owned), (present, files)  # never a mix
    if sets:
        assert any(manifest["files"] == s["files"] for s in sets), manifest
    if "trace.jsonl" in files:
        trace = read_trace(folder / "trace.jsonl")
        assert trace[0]["kind"] == "trace" and trace[-1]["kind"] == "stop"
    return manifest


#: a small mission whose simulated run takes a second or two: one round between two cells
SMALL = """\
name: two cells
workspace: {rows: 2, cols: 2, start: [0, 0]}
capabilities: [motion]
mission:
  - patrol: [[0, 0], [1, 1]]
"""


def test_two_runs_into_one_folder_never_interleave(tmp_path: Path) -> None:
    """Two sims and two synths started together into one folder: each either completes or is
    refused at once (exit 2, the holder named); the folder ends with one complete set."""
    small = tmp_path / "small.yaml"
    small.write_text(SMALL)
    for command, owned in ((["sim", str(small), "--rounds", "1"], SIM_FILES),
                           (["synth", str(MISSION3)], CONTROLLER_FILES)):
        folder = tmp_path / command[0]
        runs = [subprocess.Popen([*ASSURED, *command, "-o", str(folder)],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
                for _ in range(2)]
        results = []
        for run in runs:
            try:
                _, stderr = run.communicate(timeout=300)
            finally:
                run.kill()
            results.append((run.returncode, stderr))
        assert all(code in (0, 2) for code, _ in results), results
        assert any(code == 0 for code, _ in results), results
        for code, stderr in results:
            if code == 2:
                assert "is writing to" in stderr and "Traceback" not in stderr
        old_or_new_set(folder, owned, [])


@pytest.mark.parametrize("command", ["synth", "sim"])
def test_an_interrupted_rerun_leaves_the_old_set_or_the_new_one(
    tmp_path: Path, command: str
) -> None:
    """A first run completes; reruns are stopped by SIGINT and by SIGKILL after a random
    delay (seeded) spread over the run's length, from start-up to the very end: each time the
    folder holds the previous complete set or the rerun's, whole, and its trace parses."""
    import random

    if command == "sim":
        small = tmp_path / "small.yaml"
        small.write_text(SMALL)
        args, owned = ["sim", str(small), "--rounds", "1"], SIM_FILES
    else:
        args, owned = ["synth", str(MISSION3)], CONTROLLER_FILES
    folder = tmp_path / "out"
    began = time.monotonic()
    first = subprocess.run([*ASSURED, *args, "-o", str(folder)], capture_output=True,
                           text=True, timeout=300, check=False)
    length_s = time.monotonic() - began
    assert first.returncode == 0, first.stderr
    sets = [complete_set(folder)]
    chance = random.Random(command)
    for stop in (signal.SIGINT, signal.SIGKILL):
        rerun = subprocess.Popen([*ASSURED, *args, "-o", str(folder)],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            rerun.wait(timeout=chance.uniform(0.1, 1.0) * length_s)
        except subprocess.TimeoutExpired:
            rerun.send_signal(stop)
        try:
            _, stderr = rerun.communicate(timeout=120)
        finally:
            rerun.kill()
        if stop == signal.SIGINT:
            assert "Traceback" not in stderr, stderr
            # -SIGINT: the signal came before the interpreter had set its handler (the first
            # milliseconds), and the default action ended the process before it did anything
            early = rerun.returncode == -signal.SIGINT and not stderr
            assert rerun.returncode in (0, 2, 5, 130) or early, (rerun.returncode, stderr)
        manifest = old_or_new_set(folder, owned, [])
        if manifest["files"] not in [s["files"] for s in sets]:
            sets.append(manifest)


def test_a_write_error_while_committing_keeps_the_previous_set(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A full disk at each step of the commit in turn (each rename, the manifest): the folder
    keeps the previous complete set and the error says so; through the CLI it is exit 2."""
    import errno

    from typer.testing import CliRunner

    from assured.cli import app

    runner = CliRunner()
    assert runner.invoke(app, ["synth", str(MISSION1), "-o", str(tmp_path)]).exit_code == 0
    before = complete_set(tmp_path)
    real_replace = os.replace
    for failing in range(1, 40):
        calls = 0

        def replace(source: object, target: object, *, _at: int = failing) -> None:
            nonlocal calls
            calls += 1
            if calls == _at:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            real_replace(source, target)  # type: ignore[arg-type]

        monkeypatch.setattr(os, "replace", replace)  # every rename of the run
        result = runner.invoke(app, ["synth", str(MISSION3), "-o", str(tmp_path)])
        monkeypatch.setattr(os, "replace", real_replace)
        if result.exit_code == 0:  # the commit needed fewer renames than this
            assert calls < failing
            break
        assert result.exit_code == 2, result.stderr
        assert "No space left on device" in result.stderr  # while writing or committing
        if "cannot complete the outputs" in result.stderr:
            assert "still holds the previous run" in result.stderr
        assert old_or_new_set(tmp_path, CONTROLLER_FILES, [before]) == before
    else:
        pytest.fail("the commit never got through")
    assert "Mission 3" in json.loads((tmp_path / "controller.json").read_text())["mission"]


# -- the switch from the old set to the new one is one step ----------------------------------------
KILL_AT_STEP = ROOT / "tests" / "support" / "kill_at_step.py"


def test_the_switch_exchanges_the_folder_and_keeps_what_is_not_the_commands(
    tmp_path: Path,
) -> None:
    folder = tmp_path / "out"
    with OutputSet(folder, "test", owned=("a.txt",)) as outputs:
        outputs.write("a.txt", "first")
        outputs.commit()
    (folder / "notes.md").write_text("mine")
    (folder / "draft.tmp").write_text("mine too")  # not a leftover of ours, whatever its name
    (folder / "frames").mkdir()
    (folder / "frames" / "0001.jpg").write_bytes(b"jpeg")
    before = folder.stat().st_ino
    with OutputSet(folder, "test", owned=("a.txt",)) as outputs:
        outputs.write("a.txt", "second")
        outputs.commit()
        assert folder.stat().st_ino != before  # a new folder, put in place in one rename
        assert not staging_folder(folder).exists()  # the old one, removed
        with pytest.raises(OutputBusyError):  # the lock went with the folder
            OutputSet(folder, "other").__enter__()
    assert (folder / "a.txt").read_text() == "second"
    assert (folder / "notes.md").read_text() == "mine"
    assert (folder / "draft.tmp").read_text() == "mine too"
    assert (folder / "frames" / "0001.jpg").read_bytes() == b"jpeg"
    assert not list(folder.glob("*.partial*"))
    complete_set(folder)


def test_without_the_exchange_the_commit_renames_in_place(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The portable way (no renameat2, or a folder that is a mount point) gives the same sets."""
    def unavailable(first: Path, second: Path) -> None:
        raise outputs_module._NoExchange

    monkeypatch.setattr(outputs_module, "exchange_folders", unavailable)
    test_a_set_is_replaced_together_and_its_stale_files_go(tmp_path)
    assert not staging_folder(tmp_path).exists()


class KillAtStep:
    """``kill_at_step.py`` on ``args`` into ``folder``: :meth:`kill_before` reruns the command
    killed before one step of its commit, then checks the folder holds the set it held before or
    a new complete one, never a mix (with ``same_output``, every rerun's set is the same one)."""

    def __init__(self, folder: Path, args: list[str], owned: tuple[str, ...], *,
                 same_output: bool) -> None:
        self.folder, self.owned, self.same_output = folder, owned, same_output
        self.sets = [complete_set(folder)] if read_manifest(folder) else []
        self.driver = subprocess.Popen(
            [sys.executable, str(KILL_AT_STEP), str(folder), *args], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
            env={**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"})

    def kill_before(self, step: int, stop: str = "KILL") -> dict[str, Any]:
        assert self.driver.stdin is not None and self.driver.stdout is not None
        self.driver.stdin.write(f"{step} {stop}\n")
        self.driver.stdin.flush()
        report: dict[str, Any] = json.loads(self.driver.stdout.readline())
        manifest = old_or_new_set(self.folder, self.owned, [])
        if not self.sets or manifest["files"] != self.sets[-1]["files"]:
            self.sets.append(manifest)
        if self.same_output:
            assert len(self.sets) <= 2, "a set that is neither the old one nor the new one"
        return report

    def close(self) -> None:
        if self.driver.stdin is not None:
            self.driver.stdin.close()
        try:
            assert self.driver.wait(60) == 0
        finally:
            self.driver.kill()


def synth_rerun(tmp_path: Path) -> tuple[Path, KillAtStep]:
    """A folder holding mission 3's controller, and a sweep of reruns that write another."""
    folder = tmp_path / "out"
    small = tmp_path / "small.yaml"
    small.write_text(SMALL)
    assert subprocess.run([*ASSURED, "synth", str(MISSION3), "-o", str(folder)],
                          capture_output=True, timeout=120, check=False).returncode == 0
    return folder, KillAtStep(folder, ["synth", str(small)], CONTROLLER_FILES, same_output=True)


def test_synth_killed_at_every_step_of_the_switch(tmp_path: Path) -> None:
    """SIGKILL before each file-system step of the commit in turn (every link of the staging
    folder, the manifest, the exchange, the removal of the old set), until a rerun completes:
    each time the old set or the new one, whole; a staging folder left behind is removed by the
    next run, and the last run leaves the new set alone."""
    folder, sweep = synth_rerun(tmp_path)
    try:
        reports: list[dict[str, Any]] = []
        while not reports or reports[-1]["killed"]:
            assert len(reports) < 200, "the commit never completed"
            reports.append(sweep.kill_before(len(reports) + 1))
    finally:
        sweep.close()
    done = reports[-1]
    assert done["code"] == 0 and len(reports) == done["steps"] + 1, reports  # every step
    assert 0 < done["exchange"] < done["steps"]  # kills before and after the exchange
    assert len(sweep.sets) == 2  # the old set, then the new one
    assert json.loads((folder / "controller.json").read_text())["mission"] == "two cells"
    assert not staging_folder(folder).exists()


def test_synth_interrupted_at_every_step_of_the_switch(tmp_path: Path) -> None:
    """SIGINT before each step of the commit in turn: the interrupt waits until the switch is
    done, so each time the new set is in place, no staging folder is left, and the command ends
    as interrupted (exit 130)."""
    folder, sweep = synth_rerun(tmp_path)
    try:
        reports: list[dict[str, Any]] = []
        while not reports or reports[-1]["signalled"]:
            assert len(reports) < 200, "the commit never completed"
            reports.append(sweep.kill_before(len(reports) + 1, "INT"))
            assert reports[-1]["code"] == (130 if reports[-1]["signalled"] else 0), reports
            assert json.loads((folder / "controller.json").read_text())["mission"] == "two cells"
            assert not staging_folder(folder).exists(), reports[-1]
    finally:
        sweep.close()
    assert len(reports) == reports[-1]["steps"] + 1 and len(sweep.sets) == 2, reports


def test_sim_killed_around_the_switch(tmp_path: Path) -> None:
    """The same for ``sim``, at the first step of its commit and around the exchange (a run
    costs a second or two): the folder always holds a whole set, its trace ending in the stop
    record; a kill before the exchange keeps the killed run's partial trace beside it."""
    small = tmp_path / "small.yaml"
    small.write_text(SMALL)
    folder = tmp_path / "out"
    sweep = KillAtStep(folder, ["sim", str(small), "--rounds", "1"], SIM_FILES,
                       same_output=False)
    try:
        done = sweep.kill_before(10**6)  # completes: the first set, and where the exchange is
        assert not done["killed"] and done["code"] == 0, done
        exchange = int(done["exchange"])
        for step in (1, exchange):
            assert sweep.kill_before(step)["killed"]
            assert (folder / "trace.partial.jsonl").exists()  # the killed run's, kept
        assert sweep.kill_before(exchange + 1)["killed"]
        assert not (folder / "trace.partial.jsonl").exists()  # the new set is in place
    finally:
        sweep.close()
    assert len(sweep.sets) == 2


# -- a full disk, for real -------------------------------------------------------------------------
SMALL_DISK = ROOT / "tests" / "support" / "small_disk.py"


def on_small_disk(tmp_path: Path, size: str, scenario: list[dict[str, object]]
                  ) -> tuple[Path, list[dict[str, Any]]]:
    """Run ``scenario`` (see ``small_disk.py``) on a tmpfs of ``size`` in a private mount
    namespace; skipped where this machine allows no such namespace."""
    unshare = shutil.which("unshare")
    if unshare is None:
        pytest.skip("no unshare(1): a size-limited file system cannot be mounted here")
    probe = subprocess.run([unshare, "--mount", "--map-root-user", "mount", "-t", "tmpfs",
                            "-o", "size=64k", "probe", str(tmp_path)],
                           capture_output=True, timeout=30, check=False)
    if probe.returncode != 0:
        pytest.skip("this machine allows no private mount (the injected write errors above "
                    "cover the same steps)")
    mount, result = tmp_path / "disk", tmp_path / "result"
    mount.mkdir()
    result.mkdir()
    done = subprocess.run([unshare, "--mount", "--map-root-user", sys.executable,
                           str(SMALL_DISK), size, str(mount), str(result), json.dumps(scenario)],
                          capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr
    return result, json.loads((result / "report.json").read_text())


def test_a_full_disk_keeps_the_previous_set(tmp_path: Path) -> None:
    """On a 1 MB tmpfs: a synth and a sim complete; the disk is filled but for a few kilobytes
    (for sim, a part of its trace, so the trace fails mid-run); each rerun fails with exit 2 and
    the message, and each folder still holds its previous set, whole; once space is freed, a
    rerun completes."""
    small = tmp_path / "small.yaml"
    small.write_text(SMALL)
    sim = ["sim", str(small), "--rounds", "1"]
    result, report = on_small_disk(tmp_path, "1m", [
        {"run": ["synth", str(MISSION3), "-o", "synth"]},
        {"run": [*sim, "-o", "sim"]},
        {"fill_leaving_bytes": 4096},
        {"run": ["synth", str(MISSION1), "-o", "synth"]},
        {"fill_leaving_bytes": 65536},  # room for a part of the trace: it fails mid-run
        {"run": [*sim, "--seed", "2", "-o", "sim"]},
        {"free": True},
        {"run": ["synth", str(MISSION1), "-o", "synth-again"]},
    ])
    assert [run["code"] for run in report[:2]] == [0, 0], report
    for run in report[2:4]:
        assert run["code"] == 2, run
        assert "No space left on device" in run["stderr"] and "Traceback" not in run["stderr"]
    assert re.search(r"trace log .* \(after [1-9]\d* lines\)", report[3]["stderr"]), report[3]
    assert report[4]["code"] == 0, report[4]
    controller = json.loads((result / "synth" / "controller.json").read_text())
    assert "Mission 3" in controller["mission"]
    old_or_new_set(result / "synth", CONTROLLER_FILES, [])
    assert complete_set(result / "sim")["status"] == "completed"
    old_or_new_set(result / "sim", SIM_FILES, [])
