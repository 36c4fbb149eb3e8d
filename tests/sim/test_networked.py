"""Missions end to end over the network: `assured camera-serve` renders the simulated world in a
second process, the robot side (virtual robot in real time, rig, Enactor) gets its frames (or the
poses detected on the camera host) over Zenoh on loopback and completes a patrol round."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("zenoh", reason="the [net] extra (eclipse-zenoh) is not installed")

from tests.transport.loopback import free_endpoint, start_camera_serve

from assured.errors import InputError
from assured.robot.serial_link import SerialConfig
from assured.sim.networked import parse_camera_spec, run_over_network
from assured.sim.realtime import RealTimeConfig
from assured.transport.zenoh_transport import ZenohEndpoints, ZenohTransport

#: A test machine shared by parallel test workers can starve the camera process for over a
#: second; that stops the robot by design (the 1 s default; see the lost-camera tests), so these
#: runs, which test the mission over the network, allow a longer stall.
SHARED_MACHINE_CAMERA_TIMEOUT_S = 5.0
#: and the serial link to the virtual Arduino the same slack (tests/robot/test_virtual_run.py)
PATIENT = SerialConfig(link_timeout_s=3.0, watchdog_ms=1500)


@pytest.mark.slow
def test_assured_run_completes_mission_3_with_camera_serve_in_a_second_process(
        missions_dir: Path, tmp_path: Path) -> None:
    mission = missions_dir / "paper" / "mission3.yaml"
    endpoint = free_endpoint()
    server = start_camera_serve(endpoint, "test/e2e", "--camera", "sim", "--mission",
                                str(mission))
    try:
        result = subprocess.run(
            [sys.executable, "-m", "assured", "run", str(mission), "--robot", "virtual",
             "--camera", "zenoh/test/e2e", "--connect", endpoint, "--rounds", "1",
             "--camera-timeout", str(SHARED_MACHINE_CAMERA_TIMEOUT_S),
             "--watchdog-ms", str(PATIENT.watchdog_ms),
             "--link-timeout", str(PATIENT.link_timeout_s), "-o", str(tmp_path)],
            capture_output=True, text=True, timeout=300)
    finally:
        server.kill()
        server.wait(10)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "completed" in result.stdout and "forbidden cells    0 entries" in result.stdout
    assert "0 violations" in result.stdout
    assert (tmp_path / "trace.jsonl").stat().st_size > 0


#: a round of four moves (mission 3's takes twenty): the obstacle at (0, 1) leaves one way
#: between the patrolled corners
CORNERS_MISSION = """\
name: Corners - patrol two corners of a 2 x 2 grid with one cell blocked
workspace: {rows: 2, cols: 2, cell_mm: 400, cell_px: 60, start: [0, 0], obstacles: [[0, 1]]}
capabilities: [motion]
mission:
  - patrol: [[0, 0], [1, 1]]
"""


@pytest.mark.slow
def test_a_patrol_completes_with_poses_detected_on_the_camera_host(tmp_path: Path) -> None:
    # mission 3 over the network is the test above; this one is about the poses-only stream
    mission = tmp_path / "corners.yaml"
    mission.write_text(CORNERS_MISSION)
    endpoint = free_endpoint()
    server = start_camera_serve(endpoint, "test/e2e", "--camera", "sim", "--mission",
                                str(mission), "--poses")
    transport = ZenohTransport(ZenohEndpoints(connect=[endpoint]))
    try:
        run = run_over_network(mission, transport, key="test/e2e", poses=True,
                               settings=RealTimeConfig(rounds=1, max_seconds=120.0),
                               serial=PATIENT, camera_timeout_s=SHARED_MACHINE_CAMERA_TIMEOUT_S)
    finally:
        transport.close()
        server.kill()
        server.wait(10)
    report = run.report
    assert report.status == "completed", run.lines()
    assert report.rounds >= 1 and report.forbidden_entries == 0
    assert report.monitor_violations == 0
    assert report.obstacles_detected == report.obstacles_placed == [(0, 1)]
    assert run.clock_offset_s is not None and abs(run.clock_offset_s) < 0.05
    assert run.received > 100


def test_a_camera_spec_is_zenoh_and_a_key() -> None:
    assert parse_camera_spec("zenoh/assured/camera") == "assured/camera"
    for bad in ("zenoh/", "sim", "tcp/127.0.0.1:7447"):
        with pytest.raises(InputError, match="zenoh/KEY"):
            parse_camera_spec(bad)


def test_the_network_tracker_reports_late_frames_as_a_stale_pose() -> None:
    from tests.transport.loopback import LateCamera, ShiftedClock

    from assured.faults import FaultKind
    from assured.perception.detector import Detector
    from assured.sim.networked import NetworkTracker
    from assured.transport.protocol import InProcessTransport
    from assured.transport.receive import NetworkCamera
    from assured.transport.serve import CameraServer, open_camera

    transport = InProcessTransport()
    clock = ShiftedClock()
    camera, release = open_camera("sim", clock, transport, key="test/late")
    server = CameraServer(transport, LateCamera(camera, 0.5), clock, key="test/late")
    server.setup()
    calibration = camera.calibration  # type: ignore[attr-defined]
    tracker = NetworkTracker(NetworkCamera(transport, clock, key="test/late"),
                             Detector(calibration), clock)
    tracker.setup()
    try:
        for _ in range(3):
            frame = server.step()
            assert frame is not None
            assert tracker.network_camera.stream.wait_for_seq(frame.index, 5.0)
            assert tracker.poll() is None  # a late frame counts as none
        clock.jump(1.5)
        frame = server.step()
        assert frame is not None and tracker.network_camera.stream.wait_for_seq(frame.index, 5.0)
        fault = tracker.health()
        assert fault is not None and fault.kind is FaultKind.STALE_POSE
    finally:
        tracker.shutdown()
        server.shutdown()
        release()
        transport.close()


@pytest.mark.parametrize(("options", "words"), [
    (["--camera", "zenoh/"], "zenoh/KEY"),
    (["--camera", "rtsp://camera"], "the simulated robot is not in front of it"),
    (["--camera", "0", "--robot", "virtual"], "use --robot serial:PORT for the real robot"),
    (["--camera", "0", "--robot", "serial:/dev/ttyACM0"], "--calibration FILE"),
])
def test_run_refuses_a_camera_or_robot_it_cannot_use(missions_dir: Path, options: list[str],
                                                     words: str) -> None:
    from typer.testing import CliRunner

    from assured.cli import app

    result = CliRunner().invoke(app, ["run", str(missions_dir / "paper" / "mission3.yaml"),
                                      *options])
    assert result.exit_code == 2, result.output
    assert words in result.output and "Traceback" not in result.output
