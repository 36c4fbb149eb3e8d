"""A mission end to end through the hardware path of the rig: the serial robot, a real pty,
the virtual Arduino (the firmware's host build) and its simulated robot, in real time."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from assured.cli import app
from assured.robot.serial_link import SerialConfig
from assured.sim.runner import SimConfig, simulate

PAPER = Path(__file__).resolve().parents[2] / "missions" / "paper"


#: a test machine shares its cores with other jobs: a process may wait for one for longer than
#: a robot computer ever does, so this run allows the link and the watchdog more slack
#: (the defaults are exercised by the fault tests and by `assured run --robot virtual`)
PATIENT = SerialConfig(link_timeout_s=3.0, watchdog_ms=1500)


def test_the_worked_example_over_the_virtual_arduino(tmp_path: Path) -> None:
    settings = SimConfig(rounds=1, max_seconds=90.0, serial_link=PATIENT)
    run = simulate(PAPER / "worked_example.yaml", sim=settings, output=tmp_path,
                   robot_spec="virtual")
    report = run.report
    assert report.status == "completed", report.reason
    assert report.rounds >= 1
    assert report.forbidden_entries == 0 and report.monitor_violations == 0
    assert 0.8 < report.real_time_factor < 1.2  # real time, on the wall clock
    assert report.frames > 20 * report.sim_seconds  # the camera ran at about its rate
    assert run.wheels_at_end == (0.0, 0.0)
    assert (tmp_path / "trace.jsonl").read_text().count("\n") > 10


def test_run_rejects_robots_it_cannot_drive(tmp_path: Path) -> None:
    runner = CliRunner()
    result = runner.invoke(app, ["run", str(PAPER / "worked_example.yaml"), "--robot", "usb",
                                 "-o", str(tmp_path)])
    assert result.exit_code == 2 and "is not a robot; use virtual, or serial:PORT" in result.stderr
    result = runner.invoke(app, ["run", str(PAPER / "worked_example.yaml"), "--json",
                                 "--robot", "serial:/dev/ttyACM9", "-o", str(tmp_path)])
    assert result.exit_code == 2 and "needs the ceiling camera" in result.stderr


def test_sigint_to_assured_run_stops_the_motors_and_keeps_the_trace(tmp_path: Path) -> None:
    import json
    import re
    import signal
    import subprocess
    import sys
    import time

    from assured.enactor.observers import read_trace

    child = subprocess.Popen(
        [sys.executable, "-m", "assured", "run", str(PAPER / "worked_example.yaml"), "--robot",
         "virtual", "--watchdog-ms", str(PATIENT.watchdog_ms),
         "--link-timeout", str(PATIENT.link_timeout_s), "--json", "-o", str(tmp_path)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # interrupt once the robot is on its way: the trace (streamed as it runs) has a move
        partial = tmp_path / "trace.partial.jsonl"
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and child.poll() is None:
            if partial.exists() and re.search(r'"action":\s*"go\.', partial.read_text()):
                break
            time.sleep(0.05)  # a bounded wait on a real process's output, not a pass condition
        assert child.poll() is None, child.communicate()
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=30)
    finally:
        child.kill()
    assert child.returncode == 5, out + err  # a runtime fault stopped the robot
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["status"] == "fault"
    assert summary["reason"] == "interrupted by SIGINT: the motors were stopped"
    records = read_trace(tmp_path / "trace.jsonl")  # committed whole, though interrupted
    fault = next(r for r in records if r["kind"] == "fault")
    assert fault["fault"]["kind"] == "interrupted"
    assert [r["kind"] for r in records if r["kind"] in {"start", "fault", "stop"}] == [
        "start", "fault", "stop"]
    wheels = [r for r in records if r["kind"] == "wheels"]
    assert wheels and (wheels[-1]["left"], wheels[-1]["right"]) == (0.0, 0.0)
