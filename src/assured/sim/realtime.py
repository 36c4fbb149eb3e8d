"""A mission in real time on a serial robot, the real one or the virtual Arduino (paper, Sect.
"Validation": the Arduino robot under the ceiling camera, the onboard computer running the
Enactor and the hybrid modules).

:func:`run_in_real_time` is what ``assured run MISSION --robot serial:PORT --camera ...`` does,
and ``--robot virtual --camera zenoh/KEY`` too (the robot is then the virtual Arduino on a pty,
which ``camera-serve`` draws). It takes the parts already built: a robot, a pose source on the
wall clock, and a way to read the first camera frame. Before anything moves, with the rig set up:

1. the first frame is read: the obstacles are found in it (the controller is synthesised for
   them, as in the paper's missions 2 and 3) and so is the robot, whose cell must be the
   mission's start (:func:`~assured.rig.start.start_cell_seen`; a mismatch is bad input, exit 2);
2. the controller is synthesised and the rig armed; the tracker reads frames on its thread, the
   Enactor ticks on its own, the rig watches the health of the parts;
3. the run ends after the patrol rounds, at the time limit, or at the first fault; the report is
   the one ``assured sim`` prints (:class:`~assured.sim.report.SimReport`), its geometry judged
   on the true pose where one exists (the virtual robot) and on the tracked pose otherwise.

:func:`open_local_camera` builds the pose source of a camera on this computer (a device index, a
video file, a stream URL): OpenCV capture, the detector of a calibration file (required: the
homography and colours of a real camera are measured, never assumed), and the tracker.
"""

from __future__ import annotations

import contextlib
import json
import time
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from assured import config
from assured.clock import Clock
from assured.enactor.enactor import ActionRecord, Enactor, EnactorStatus
from assured.enactor.observers import LiveMonitor
from assured.errors import InputError, MissionError, RigSetupError
from assured.geometry import Pose
from assured.outputs import OutputSet
from assured.perception.camera import Camera, Frame
from assured.perception.detector import Detector
from assured.perception.source import PoseSource
from assured.perception.tracker import Tracker
from assured.planning.automata.lts import LTS
from assured.planning.mission.compiler import Mission, load_mission
from assured.planning.mission.environment import cell_of_action
from assured.planning.synthesis.readings import synthesize_mission
from assured.rig.core import Rig
from assured.rig.remote import RemoteEnactor
from assured.rig.start import start_cell_seen
from assured.robot.protocol import Robot
from assured.robot.serial_link import SerialConfig
from assured.sim.report import (
    SimReport,
    Trajectory,
    check_alert,
    clearance_px,
    count_rounds,
    forbidden_entries,
)
from assured.telemetry import TelemetryBus
from assured.workspace.grid import Cell

__all__ = [
    "FirstLook",
    "PacedCamera",
    "RealTimeConfig",
    "RealTimeRun",
    "RoundCounter",
    "open_local_camera",
    "plan_for_obstacles",
    "read_first_frame",
    "run_in_real_time",
]

#: what a real-time run writes into its output folder (the files of a simulated run)
RUN_FILES = ("trace.jsonl", "trajectory.png", "summary.json")


@dataclass(frozen=True)
class RealTimeConfig:
    """When a real-time run ends and how it is judged; defaults from :mod:`assured.config`."""

    rounds: int = config.SIM_ROUNDS
    max_seconds: float = 60.0 * config.MISSION_MAX_MINUTES
    footprint_radius_px: float = config.FOOTPRINT_RADIUS_PX
    alert_latency_bound_s: float = config.ALERT_LATENCY_BOUND_S
    first_frame_timeout_s: float = config.FIRST_FRAME_TIMEOUT_S
    enactor_process: bool = False


@dataclass(frozen=True)
class FirstLook:
    """How a run reads its first frame: ``read`` gives a frame or None (not yet), ``detector``
    finds the obstacles and the robot in it, ``describe`` names the camera in messages;
    ``start_pose`` (optional) gives the robot's pose from elsewhere (poses detected on the
    camera host) instead of from the frame."""

    read: Callable[[], Frame | None]
    detector: Detector
    describe: str
    start_pose: Callable[[], Pose | None] | None = None


@dataclass
class RealTimeRun:
    """A finished real-time run: the report and what the run planned with."""

    report: SimReport
    mission: Mission
    detected_obstacles: frozenset[Cell]
    start_cell: Cell
    wheels_at_end: tuple[float, float] = (0.0, 0.0)
    files: dict[str, str] = field(default_factory=dict)


class PacedCamera:
    """A camera read at most ``fps`` times a second on a real clock: the rendered camera draws
    a frame whenever asked, a real one waits for its next frame; on the tracker's own thread
    this makes the first behave as the second."""

    def __init__(self, camera: Camera, fps: float, clock: Clock) -> None:
        self.camera = camera
        self.period_s = 1.0 / fps
        self.clock = clock
        self._next_s = -float("inf")

    def setup(self) -> None:
        self.camera.setup()

    def read(self) -> Frame | None:
        wait = self._next_s - self.clock.now()
        if wait > 0:
            self.clock.sleep(wait)
        self._next_s = max(self._next_s + self.period_s, self.clock.now())
        return self.camera.read()

    def shutdown(self) -> None:
        self.camera.shutdown()


class RoundCounter:
    """Patrol rounds completed so far, read off the Enactor's history incrementally (each
    action is looked at once). ``current`` gives the Enactor of the plan in force: after a
    re-plan the new Enactor's history is read on from its start, the arrivals kept."""

    def __init__(
        self, current: Callable[[], Enactor | RemoteEnactor | None],
        patrol_targets: Collection[Collection[Cell]],
    ) -> None:
        self.current = current
        self.enactor: Enactor | RemoteEnactor | None = None
        self.patrol_targets = patrol_targets
        self.arrivals: list[Cell] = []
        self._seen = 0
        self._rounds = 0

    def count(self) -> int:
        enactor = self.current()
        if enactor is not self.enactor:  # planned again: the new Enactor's history
            self.enactor, self._seen = enactor, 0
        if enactor is None:
            return self._rounds
        new = enactor.history_since(self._seen)
        if not new:
            return self._rounds
        for record in new:
            if record.action.startswith("at."):
                cell = cell_of_action(record.action)
                if cell is not None:
                    self.arrivals.append(cell)
        self._seen += len(new)
        self._rounds = count_rounds(self.arrivals, self.patrol_targets)
        return self._rounds


def read_first_frame(look: FirstLook, clock: Clock, timeout_s: float) -> Frame:
    """The first frame ``look`` gives within ``timeout_s`` (frames may come late), or a clear
    :class:`RigSetupError`."""
    deadline = clock.now() + timeout_s
    while True:
        frame = look.read()
        if frame is not None:
            return frame
        if clock.now() >= deadline:
            raise RigSetupError(
                f"{look.describe} gave no frame within {timeout_s:.0f} s, so neither the "
                "obstacles nor the robot's start can be seen: check that the camera is on and "
                "streaming")
        clock.sleep(1.0 / config.CAMERA_FPS)


def plan_for_obstacles(mission_path: str | Path, detected: frozenset[Cell]) -> tuple[Mission, LTS]:
    """The mission with the obstacles the camera found, and its synthesised controller; a clear
    :class:`MissionError` when those obstacles make the mission invalid or unrealizable."""
    try:
        mission = load_mission(mission_path, obstacles=detected)
    except MissionError as error:
        raise MissionError(
            f"with the obstacles the camera found ({sorted(detected)}) the mission is no "
            f"longer valid: {error}") from None
    controller = synthesize_mission(mission).result.controller
    if controller is None:
        raise MissionError(
            f"{mission_path}: unrealizable with the obstacles the camera found "
            f"({sorted(detected)}); no controller to run")
    return mission, controller


def open_local_camera(spec: str, clock: Clock, calibration_path: Path | None, *,
                      bus: TelemetryBus | None = None) -> tuple[Tracker, FirstLook]:
    """The pose source of ``--camera SPEC`` on this computer (device index, video file, URL)
    with the detector of ``calibration_path``, and its first look. A video file is read at the
    camera's frame rate, as a device would give it."""
    from assured.perception.calibration_file import load_calibration
    from assured.perception.capture import CameraSpec, open_camera

    parsed = CameraSpec.parse(spec)
    if calibration_path is None:
        raise InputError(f"--camera {spec}: a real camera needs --calibration FILE "
                         "(make one with `assured calibrate`)")
    detector = load_calibration(calibration_path).detector()
    capture = open_camera(spec, clock)
    camera: Camera = PacedCamera(capture, config.CAMERA_FPS, clock) \
        if parsed.path is not None else capture
    tracker = Tracker(camera, detector, clock, bus=bus)
    return tracker, FirstLook(camera.read, detector, parsed.describe())


def run_in_real_time(
    mission_path: str | Path, *, robot: Robot, pose_source: PoseSource, look: FirstLook,
    clock: Clock, settings: RealTimeConfig | None = None, output: Path | None = None,
    bus: TelemetryBus | None = None, truth: Callable[[], Pose | None] | None = None,
    alert_on: Callable[[], bool] | None = None,
) -> RealTimeRun:
    """Run the mission on ``robot`` in real time (see the module docstring). ``truth`` is the
    robot's true pose where one exists (a simulated body), which then judges the run instead
    of the tracked pose; ``alert_on`` reads the alert as the robot shows it (default: what the
    robot reports)."""
    run_settings = settings or RealTimeConfig()
    with contextlib.ExitStack() as stack:
        outputs = None
        if output is not None:
            outputs = stack.enter_context(OutputSet(output, "run", owned=RUN_FILES))
        return _run(mission_path, robot, pose_source, look, clock, run_settings, outputs,
                    bus or TelemetryBus(), truth, alert_on)


def _run(
    mission_path: str | Path, robot: Robot, pose_source: PoseSource, look: FirstLook,
    clock: Clock, settings: RealTimeConfig, outputs: OutputSet | None, bus: TelemetryBus,
    truth: Callable[[], Pose | None] | None, alert_on: Callable[[], bool] | None,
) -> RealTimeRun:
    began = time.perf_counter()
    placed = load_mission(mission_path)
    grid = placed.grid
    trace_path = outputs.partial("trace.jsonl") if outputs is not None else None
    rig = Rig(robot=robot, pose_source=pose_source, clock=clock, bus=bus, trace_path=trace_path)
    where = truth if truth is not None else pose_source.latest
    alert = alert_on if alert_on is not None else (lambda: robot.alert_on)
    samples: list[tuple[float, float, float, bool]] = []
    with rig, rig.signals():
        first = read_first_frame(look, clock, settings.first_frame_timeout_s)
        started_s = clock.now()
        seen = look.detector.detect_pose(first).pose
        if look.start_pose is not None:  # poses detected elsewhere: wait (bounded) for one
            deadline = clock.now() + settings.first_frame_timeout_s
            while (seen := look.start_pose()) is None and clock.now() < deadline:
                clock.sleep(1.0 / config.CAMERA_FPS)
        start = start_cell_seen(seen, grid, grid.start, seen_by=look.describe,
                                mission=str(mission_path))
        detected = frozenset(look.detector.detect_obstacles(first))
        mission, controller = plan_for_obstacles(mission_path, detected)
        live = LiveMonitor(mission.problem.safety, mission.problem.fluent_map)
        enactor = rig.arm(controller, mission.grid, observers=[live],
                          separate_process=settings.enactor_process)
        counter = RoundCounter(lambda: enactor, mission.patrol_targets)

        def sample() -> None:
            pose = where()
            if pose is not None:
                samples.append((clock.now() - started_s, pose.x_px, pose.y_px, alert()))

        rig.run(max_seconds=settings.max_seconds,
                until=lambda: counter.count() >= settings.rounds, progress=sample)
        status, reason, rounds = enactor.status, enactor.reason or "", counter.count()
        if status is EnactorStatus.RUNNING:
            status_text = "completed" if rounds >= settings.rounds else "timeout"
            if status_text == "timeout":
                reason = f"the time limit of {settings.max_seconds:g} s was reached"
            enactor.stop(reason or f"{rounds} patrol rounds done")
        else:
            status_text = str(status.value)
            if status.suspended:
                enactor.abort(reason)
        seconds = clock.now() - started_s
    # the rig is closed: the motors are off and every observer has been told everything
    wheels_at_end = robot.wheels
    trajectory = Trajectory.from_samples(samples)
    report = judged_report(
        mission, trajectory, status=status_text, reason=reason, rounds=rounds,
        seconds=seconds, wall_seconds=time.perf_counter() - began,
        forbidden=set(mission.avoid_cells) | set(detected) | set(placed.obstacles),
        alert_zone=mission.alert_cells - detected, footprint_radius_px=settings.footprint_radius_px,
        alert_latency_bound_s=settings.alert_latency_bound_s, monitors=[live],
        history=enactor.history,
        detected=detected, placed=placed.obstacles, controller=controller,
        tracker=pose_source if isinstance(pose_source, Tracker) else None)
    run = RealTimeRun(report, mission, detected, start, wheels_at_end)
    if outputs is not None:
        run.files = write_run_outputs(outputs, mission, trajectory, detected, report)
    return run


def judged_report(
    mission: Mission, trajectory: Trajectory, *, status: str, reason: str, rounds: int,
    seconds: float, wall_seconds: float, forbidden: set[Cell], alert_zone: frozenset[Cell],
    footprint_radius_px: float, alert_latency_bound_s: float, monitors: Sequence[LiveMonitor],
    history: Sequence[ActionRecord], detected: frozenset[Cell], placed: frozenset[Cell],
    controller: LTS, tracker: Tracker | None,
) -> SimReport:
    """The summary of a run (simulated or real time) judged on ``trajectory``: forbidden cells
    entered by the footprint, the alert against its zone, what the live monitors (one per plan)
    saw."""
    grid = mission.grid
    entries, touched = forbidden_entries(trajectory, forbidden, grid, footprint_radius_px)
    alert_check = check_alert(trajectory, alert_zone, grid,
                              latency_bound_s=alert_latency_bound_s) \
        if mission.alert_cells else None
    return SimReport(
        mission=mission.name, status=status, reason=reason, rounds=rounds,
        sim_seconds=seconds, wall_seconds=wall_seconds,
        real_time_factor=seconds / wall_seconds if wall_seconds > 0 else 0.0,
        forbidden_entries=entries, forbidden_cells=touched,
        footprint_radius_px=footprint_radius_px,
        clearance_px=clearance_px(trajectory, forbidden, grid),
        alert_mismatch_seconds=alert_check.mismatch_s if alert_check else 0.0,
        alert_latency_max_seconds=alert_check.latency_max_s if alert_check else 0.0,
        alert_wrong_switches=alert_check.wrong_switches if alert_check else 0,
        monitor_violations=sum(len(live.violations) for live in monitors),
        monitor_messages=[f"{v.formula} at {v.action}" for live in monitors
                          for v in live.violations],
        obstacles_detected=sorted(detected), obstacles_placed=sorted(placed),
        obstacles_match=detected == placed, actions=len(history),
        failed_moves=sum(1 for record in history if record.action.startswith("fail.")),
        controller_states=controller.num_states,
        frames=tracker.frames if tracker is not None else 0,
        pose_lost_frames=tracker.lost_frames if tracker is not None else 0,
    )


def write_run_outputs(outputs: OutputSet, mission: Mission, trajectory: Trajectory,
                      detected: frozenset[Cell], report: SimReport) -> dict[str, str]:
    """Write the plot and the summary of a run beside its trace, and commit the set."""
    from assured.sim.plot import plot_run

    folder = outputs.folder
    plot_run(mission, trajectory, outputs.partial("trajectory.png"), detected_obstacles=detected)
    report.files = {"trace": str(folder / "trace.jsonl"), "plot": str(folder / "trajectory.png"),
                    "summary": str(folder / "summary.json")}
    outputs.write("summary.json", json.dumps(report.to_dict(), indent=1) + "\n")
    outputs.commit(mission=mission.name, status=report.status)
    return report.files


def run_with_local_camera(
    mission_path: str | Path, *, robot: str, camera: str, calibration_path: Path | None,
    settings: RealTimeConfig | None = None, serial: SerialConfig | None = None,
    output: Path | None = None,
) -> RealTimeRun:
    """``assured run MISSION --robot serial:PORT --camera SPEC --calibration FILE``: the serial
    robot under a camera on this computer (see :func:`open_local_camera`)."""
    from assured.clock import WallClock
    from assured.robot.open import open_robot

    check_run_parts(camera, robot, calibration_path)
    driven = open_robot(robot, settings=serial)
    clock = WallClock()
    bus = TelemetryBus()
    tracker, look = open_local_camera(camera, clock, calibration_path, bus=bus)
    return run_in_real_time(mission_path, robot=driven, pose_source=tracker, look=look,
                            clock=clock, settings=settings, output=output, bus=bus)


def check_run_parts(camera: str, robot: str | None, calibration_path: Path | None) -> None:
    """A clear error, before any work, for a ``--camera`` and ``--robot`` that cannot run
    together: a real camera needs a real robot (and its calibration file)."""
    if camera == "sim":
        return
    if camera.startswith("zenoh/"):
        from assured.sim.networked import parse_camera_spec

        parse_camera_spec(camera)
        return
    from assured.perception.capture import CameraSpec

    described = CameraSpec.parse(camera).describe()
    if robot is None or robot.strip() == "virtual":
        raise InputError(
            f"--camera {camera} is a real camera ({described}), and the "
            f"{'simulated' if robot is None else 'virtual'} robot is not in front of it: use "
            "--robot serial:PORT for the real robot, or --camera sim (rendered frames) or "
            "--camera zenoh/KEY (`assured camera-serve --camera sim` draws the virtual robot)")
    if calibration_path is None:
        raise InputError(
            f"--camera {camera} is a real camera ({described}): give its calibration with "
            "--calibration FILE (make one with `assured calibrate`); the floor homography and "
            "the tag colours of a real camera are measured, never assumed")
