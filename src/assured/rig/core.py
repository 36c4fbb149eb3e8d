"""The composition root: one running system (paper, Fig. "hybrid control architecture", whole).

A :class:`Rig` wires a robot, a pose source, a clock, the hybrid modules (the Motion Handler and
the Alert module), the Enactor, the telemetry bus and the observers, and owns their lifecycle in
the py_trees manner:

1. **build** (``Rig(...)``): nothing is touched; parts can be inspected and drawn;
2. **setup** (:meth:`Rig.setup`, or entering the ``with`` block): the robot and the pose source
   connect, each within ``setup_timeout_s`` (a part that does not answer is a clear
   :class:`~assured.errors.RigSetupError`, and whatever was connected is released);
3. **arm** (:meth:`Rig.arm`): the controller is given (it may depend on what the camera saw,
   as the obstacles of the paper's missions do) and the Enactor is built over the modules;
4. **run** (:meth:`Rig.run` or :meth:`Rig.step`): in a simulation (a ``world`` is given: it
   advances the simulated robot on a :class:`~assured.clock.SimClock`) each step moves the world
   one frame, reads the frame, and ticks the Enactor, deterministically and faster than real
   time; on real hardware the pose source reads frames on its own thread, the Enactor runs in
   its own thread, and this thread watches health, the deadline and signals;
5. **close** (:meth:`Rig.close`, or leaving the ``with`` block, whatever happened): the motors
   stop first, then the run ends, the parts disconnect and every queued observer (the trace log
   included) is drained, so nothing of the trace is lost.

**Obstacles after the start.** Given an obstacle watcher (:mod:`assured.perception.watch`, fed
by the tracker), each step takes the new obstacles it confirmed. One on the robot's next cell
(the target of the current ``go``) or on a cell the controller can still send the robot to
stops the robot (motors first) with an ``obstacle_appeared`` fault that names the cell. Given
a :class:`~assured.rig.replan.Replanner` (``arm(replan=...)``), the rig then plans again with
every obstacle known so far, from the robot's current cell: where a controller exists, the run
goes on with it (a ``replan`` record in the trace names the old and new controller, the cell and
the reason; the robot leaves its latched stop and the alert goes off, as every plan starts);
where none does, the run ends with the fault and :attr:`Rig.explanation` says why. A new
obstacle off the controller's route is only remembered, for the next plan.

Every runtime fault — a module's, the robot's own (:meth:`~assured.robot.protocol.Robot.health`),
the pose source's (a lost camera), SIGINT — goes through the Enactor, which halts every module
(the motors stop) before it tells anyone.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import FrameType, TracebackType
from typing import Protocol

from assured import config
from assured.clock import Clock, WallClock
from assured.enactor.enactor import Enactor, EnactorStatus
from assured.enactor.observers import EnactorObserver, QueuedObserver, TraceLog
from assured.errors import InputError, RigSetupError
from assured.faults import FaultKind, RuntimeFault
from assured.geometry import Pose
from assured.hybrid.alert import AlertModule
from assured.hybrid.module import HybridModule
from assured.hybrid.motion import MotionHandler
from assured.logs import package_logger
from assured.perception.source import PoseSource, SteppedPoseSource
from assured.perception.watch import ObstacleWatcher
from assured.planning.automata.lts import LTS
from assured.rig.remote import RemoteEnactor
from assured.rig.replan import Replanner, controller_identity, route_cells
from assured.robot.protocol import Robot
from assured.telemetry import Replanned, TelemetryBus
from assured.workspace.grid import Cell, Grid

__all__ = ["Rig", "RigConfig", "World"]

_log = package_logger(__name__)


class World(Protocol):
    """The simulated physics: moves the simulated robot (and the clock) ``dt`` seconds on."""

    def advance(self, dt: float) -> None:
        ...


@dataclass(frozen=True)
class RigConfig:
    """How a rig runs; every default comes from :mod:`assured.config`.

    ``frame_s`` is the control period of a simulation (one camera frame); ``tick_s`` the
    Enactor's period on real hardware (frames arrive on their own); ``setup_timeout_s`` bounds
    each part's ``setup``; ``observer_capacity`` is the queue of each observer (events are never
    dropped; telemetry is coalesced past it); ``drain_timeout_s`` bounds the wait for observers
    at the end. ``pace`` (a simulation only) runs the simulated clock at ``pace`` times real
    time, sleeping on the rig's wall clock between frames, so that a person can watch the run
    live (None, the default: as fast as the computation goes, deterministic).
    """

    frame_s: float = 1.0 / config.CAMERA_FPS
    tick_s: float = config.ENACTOR_TICK_S
    setup_timeout_s: float = config.SETUP_TIMEOUT_S
    observer_capacity: int = 256
    drain_timeout_s: float = 10.0
    trace_telemetry: bool = True
    pace: float | None = None

    def __post_init__(self) -> None:
        if self.pace is not None and not (math.isfinite(self.pace) and self.pace > 0):
            raise InputError(f"RigConfig pace must be a positive factor of real time (1.0 is "
                             f"real time), not {self.pace}")
        for name in ("frame_s", "tick_s", "setup_timeout_s", "drain_timeout_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"RigConfig {name} must be a positive number of seconds, "
                                 f"not {value}")
        if self.observer_capacity < 1:
            raise InputError(
                f"RigConfig observer_capacity must be at least 1, not {self.observer_capacity}")


@dataclass(frozen=True)
class _ArmOptions:
    """What :meth:`Rig.arm` was given besides the controller, for every later plan too."""

    modules: tuple[HybridModule, ...] = ()
    path_blocked: Callable[[Cell], bool] | None = None
    separate_process: bool = False


class Rig:
    """The running system; see the module docstring for its lifecycle.

    Parameters
    ----------
    robot, pose_source, clock:
        The parts. In a simulation ``pose_source`` is stepped (it has ``poll``) and ``world``
        advances the physics; on hardware it reads frames on its own thread (``start``).
    world:
        The simulated physics, or None on real hardware.
    bus:
        The telemetry bus (a new one by default); the tracker should publish to the same one.
    trace_path:
        Where the JSON Lines trace goes (None: no trace).
    settings:
        Periods, timeouts and queue sizes (:class:`RigConfig`).
    name:
        The robot's name in telemetry (several robots on one observer).
    wall_clock:
        The real clock a paced simulation sleeps on (:attr:`RigConfig.pace`).
    obstacle_watcher:
        Finds obstacles that appear after the first frame (it must be fed the pose source's
        frames, :meth:`~assured.perception.tracker.Tracker.watch`); None: nobody watches.

    Examples
    --------
    The simulated robot shuttling between two cells, seen by the rendered camera:

    >>> from assured.clock import SimClock
    >>> from assured.perception.calibration import Calibration
    >>> from assured.perception.detector import Detector
    >>> from assured.perception.synthetic import SyntheticCamera
    >>> from assured.perception.tracker import Tracker
    >>> from assured.planning.automata.lts import LTS
    >>> from assured.robot.sim import SimulatedRobot
    >>> from assured.sim.runner import SimulatedWorld
    >>> from assured.workspace.grid import Grid
    >>> grid, clock = Grid(rows=2, cols=3), SimClock()
    >>> robot = SimulatedRobot(grid=grid)
    >>> calibration = Calibration.centred(grid)
    >>> camera = SyntheticCamera(calibration, (), robot.true_pose, clock)
    >>> tracker = Tracker(camera, Detector(calibration), clock)
    >>> shuttle = LTS.from_transitions(
    ...     [(0, "go.0.1", 1), (1, "at.0.1", 2), (2, "go.0.0", 3), (3, "at.0.0", 0)],
    ...     controllable={"go.0.1", "go.0.0"})
    >>> world = SimulatedWorld(robot, clock, physics_steps=4)
    >>> with Rig(robot=robot, pose_source=tracker, clock=clock, world=world) as rig:
    ...     enactor = rig.arm(shuttle, grid)
    ...     _ = rig.run(max_seconds=60, until=lambda: len(enactor.history) >= 4)
    >>> [record.action for record in enactor.history[:4]]
    ['go.0.1', 'at.0.1', 'go.0.0', 'at.0.0']
    >>> enactor.status, robot.wheels
    (<EnactorStatus.STOPPED: 'stopped'>, (0.0, 0.0))
    """

    def __init__(
        self,
        *,
        robot: Robot,
        pose_source: PoseSource,
        clock: Clock,
        world: World | None = None,
        bus: TelemetryBus | None = None,
        trace_path: Path | None = None,
        settings: RigConfig | None = None,
        name: str = "",
        wall_clock: Clock | None = None,
        obstacle_watcher: ObstacleWatcher | None = None,
    ) -> None:
        self.robot = robot
        self.wall_clock = wall_clock or WallClock()
        self.pose_source = pose_source
        self.clock = clock
        self.world = world
        self.settings = settings or RigConfig()
        self.bus = bus if bus is not None else TelemetryBus()
        self.name = name
        if world is not None and not isinstance(pose_source, SteppedPoseSource):
            raise InputError(
                f"a simulated rig steps its pose source frame by frame, but "
                f"{type(pose_source).__name__} has no poll(); use a Tracker"
            )
        self.grid: Grid | None = None
        self.motion: MotionHandler | None = None
        self.alert: AlertModule | None = None
        self.modules: tuple[HybridModule, ...] = ()
        self.trace_path = trace_path
        self.trace: TraceLog | None = None
        self.enactor: Enactor | RemoteEnactor | None = None
        #: every Enactor of the run, one per plan, in order (the last is :attr:`enactor`)
        self.enactors: list[Enactor | RemoteEnactor] = []
        self.obstacle_watcher = obstacle_watcher
        #: the re-planning records of the run, in order
        self.replans: list[Replanned] = []
        #: why no plan was found after a new obstacle (empty while none was needed)
        self.explanation: tuple[str, ...] = ()
        self._replanner: Replanner | None = None
        self._arm_options = _ArmOptions()
        self._route: frozenset[Cell] = frozenset()
        self._last_pose: Pose | None = None
        self._observers: list[QueuedObserver] = []
        self._connected: list[str] = []
        self._closed = False
        self._stop_reason = ""
        self._interrupted = ""  # a signal that came before the Enactor existed
        self._lock = threading.Lock()

    # -- lifecycle ---------------------------------------------------------------------------
    def __enter__(self) -> Rig:
        self.setup()
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        reason = "" if error is None else f"the run ended with {type(error).__name__}: {error}"
        self.close(reason)

    def setup(self) -> None:
        """Connect the robot, then the pose source, each within ``setup_timeout_s``."""
        try:
            if self.trace_path is not None:
                self.trace = TraceLog(self.trace_path, note=self.name)
                kinds = None if self.settings.trace_telemetry else {
                    "start", "action", "violation", "pause", "resume", "fault", "stop",
                    "replan"}
                self.bus.subscribe(self.trace.record, kinds=kinds,
                                   capacity=self.settings.observer_capacity, name="trace log")
            self._connect("robot", self.robot.setup)
            self._connect("pose source", self.pose_source.setup)
        except BaseException:
            self.close("setup failed")
            raise

    def _connect(self, part: str, setup: Callable[[], None]) -> None:
        failure: list[BaseException] = []

        def connect() -> None:
            try:
                setup()
            except BaseException as error:
                failure.append(error)

        worker = threading.Thread(target=connect, name=f"setup {part}", daemon=True)
        worker.start()
        worker.join(self.settings.setup_timeout_s)
        if worker.is_alive():
            raise RigSetupError(
                f"the {part} did not finish connecting within {self.settings.setup_timeout_s} s; "
                "check that it is plugged in and powered (or raise the setup timeout)")
        if failure:
            error = failure[0]
            if isinstance(error, InputError | RigSetupError):
                raise error
            raise RigSetupError(
                f"the {part} could not be connected: {type(error).__name__}: {error}") from error
        self._connected.append(part)

    def arm(
        self, controller: LTS, grid: Grid, *, observers: Sequence[EnactorObserver] = (),
        modules: Sequence[HybridModule] = (),
        path_blocked: Callable[[Cell], bool] | None = None,
        separate_process: bool = False,
        replan: Replanner | None = None,
    ) -> Enactor | RemoteEnactor:
        """Build the hybrid modules for ``grid`` (the workspace the controller was synthesised
        for, with its obstacles) and the Enactor that runs ``controller``.

        ``modules`` are extra hybrid modules beside the Motion Handler and the Alert module
        (fault injection, more actuators); ``path_blocked`` is the sensor that says a way is
        blocked, for missions whose moves can fail. Each observer is told on its own thread.
        With ``separate_process`` the Enactor runs in a process of its own
        (:class:`~assured.rig.remote.RemoteEnactor`), the modules staying here. ``replan`` plans
        the run again when a new obstacle stops it (see the module docstring).
        """
        if self.enactor is not None:
            raise RuntimeError("this rig is already armed with a controller")
        self._replanner = replan
        self._arm_options = _ArmOptions(tuple(modules), path_blocked, separate_process)
        return self._build(controller, grid, observers)

    def _build(
        self, controller: LTS, grid: Grid, observers: Sequence[EnactorObserver],
    ) -> Enactor | RemoteEnactor:
        options = self._arm_options
        modules, path_blocked = options.modules, options.path_blocked
        self.grid = grid
        self.motion = MotionHandler(grid, self.robot, self.pose_source.latest, self.clock,
                                    path_blocked=path_blocked, bus=self.bus, source=self.name)
        self.alert = AlertModule(self.robot)
        self.modules = (self.motion, self.alert, *modules)
        queued = [QueuedObserver(o, capacity=self.settings.observer_capacity) for o in observers]
        self._observers += queued  # those of earlier plans are drained at the end too
        build = RemoteEnactor if options.separate_process else Enactor
        self.enactor = build(controller, self.modules, self.clock, queued, bus=self.bus)
        self.enactors.append(self.enactor)
        self._route = route_cells(controller)
        return self.enactor

    def close(self, reason: str = "") -> None:
        """Stop the motors, end the run, disconnect, drain the observers. Idempotent."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        try:
            self.robot.stop()  # the motors first, whatever else happens
        finally:
            enactor = self.enactor
            if enactor is not None and not enactor.status.finished:
                enactor.stop(reason or self._stop_reason or "the rig was closed")
                enactor.join(self.settings.drain_timeout_s)
            for part, shutdown in (("pose source", self.pose_source.shutdown),
                                   ("robot", self.robot.shutdown)):
                if part in self._connected:
                    with contextlib.suppress(Exception):
                        shutdown()
            for each in self.enactors:
                if isinstance(each, RemoteEnactor):
                    each.close()
            drained = all([observer.close(self.settings.drain_timeout_s)
                           for observer in self._observers])
            drained = self.bus.close(self.settings.drain_timeout_s) and drained
            if not drained:
                _log.error("an observer did not take everything within %.0f s of the end of the "
                           "run; what it had not taken is lost", self.settings.drain_timeout_s)
            if self.trace is not None:
                self.trace.close()
                if self.trace.failure is not None:  # the motors are stopped by now
                    raise InputError(self.trace.failure)

    # -- running -----------------------------------------------------------------------------
    @property
    def status(self) -> EnactorStatus:
        return self._armed().status

    def fault(self, fault: RuntimeFault) -> None:
        """Stop the run for ``fault`` (the Enactor halts every module first)."""
        self.robot.stop()
        self._armed().fault(fault)

    def interrupt(self, why: str = "interrupted (SIGINT)") -> None:
        """What SIGINT does: the motors stop at once, then the run ends with the reason."""
        self.fault(RuntimeFault(FaultKind.INTERRUPTED, "rig", why))

    def _interrupted_before_start(self) -> None:
        if self._interrupted:  # a signal came while the run was being prepared: the fault
            self.interrupt(self._interrupted)  # is queued, the first poll ends the run with it

    def step(self) -> bool:
        """One control period; True while the run goes on.

        Simulation: the world moves one frame, the pose source reads it, the health of the
        parts is checked, the Enactor ticks. Hardware (see :meth:`run`): only the health check.
        """
        enactor = self._armed()
        if self.world is not None:
            assert isinstance(self.pose_source, SteppedPoseSource)
            self.world.advance(self.settings.frame_s)
            self.pose_source.poll()
            self._check_health(enactor)
            enactor.tick(self.clock.now())
        else:
            self._check_health(enactor)
        return not enactor.status.finished

    def _check_health(self, enactor: Enactor | RemoteEnactor) -> None:
        pose = self.pose_source.latest()
        if pose is not None:
            self._last_pose = pose
        for fault in (self.robot.health(), self.pose_source.health(),
                      self._obstacle_fault()):
            if fault is not None and not enactor.status.finished:
                self.robot.stop()
                enactor.fault(fault)
                return

    def _obstacle_fault(self) -> RuntimeFault | None:
        """The fault of a new obstacle on the robot's next cell or route, or None."""
        if self.obstacle_watcher is None:
            return None
        target = self.motion.target_cell if self.motion is not None else None
        for new in self.obstacle_watcher.take_new():
            if new.cell != target and new.cell not in self._route:
                _log.info("a new obstacle on cell %s, off the robot's route: kept for the next "
                          "plan", new.cell)
                continue
            where = "the robot's next cell" if new.cell == target else "a cell of its route"
            return RuntimeFault(
                FaultKind.OBSTACLE_APPEARED, "obstacle watcher",
                f"a new obstacle appeared on cell {new.cell}, {where} (seen from "
                f"t={new.first_seen_s:.2f} s, confirmed at t={new.confirmed_s:.2f} s); the robot "
                "was stopped", cell=new.cell)
        return None

    def _replan(self) -> bool:
        """After a new obstacle stopped the run: plan again and arm the new controller (True),
        or say why not (:attr:`explanation`; False). False at once for any other end."""
        enactor = self._armed()
        fault = enactor.fault_info
        if (self._replanner is None or self.obstacle_watcher is None or fault is None
                or fault.kind is not FaultKind.OBSTACLE_APPEARED or self.grid is None):
            return False
        obstacles = self.obstacle_watcher.known
        pose = self._last_pose
        here = None if pose is None else self.grid.cell_at_px(pose.x_px, pose.y_px)
        if here is None or here in obstacles:
            where = "is not known" if here is None else f"is {here}, now an obstacle"
            self.explanation = (f"the robot's cell {where}: no plan can start there",)
            return False
        plan = self._replanner(obstacles, here)
        if plan.controller is None or plan.grid is None:
            self.explanation = plan.explanation or ("no controller exists",)
            return False
        record = Replanned(self.clock.now(), controller_identity(enactor.controller),
                           controller_identity(plan.controller), here, fault.detail,
                           tuple(sorted(obstacles)))
        self.replans.append(record)
        self.bus.publish(record)
        _log.info("planned again from cell %s: %s", here, fault.detail)
        self.robot.resume()  # the stop latched; the new plan drives again
        self.robot.set_alert(False)  # every plan starts with the alert off
        self.enactor = None
        self._build(plan.controller, plan.grid, plan.observers)
        return True

    def run(
        self, *, max_seconds: float = math.inf, until: Callable[[], bool] | None = None,
        progress: Callable[[], None] | None = None,
    ) -> EnactorStatus:
        """Run until the Enactor's run is over, ``until()`` holds, or ``max_seconds`` on the
        rig's clock have passed (the run is then stopped normally with that reason)."""
        enactor = self._armed()
        began = self.clock.now()
        deadline = began + max_seconds
        self._interrupted_before_start()
        if self.world is not None:
            enactor.begin()
            pace = self.settings.pace
            wall_began = self.wall_clock.now()
            while self.clock.now() < deadline:
                if not self.step():
                    if not self._replan():
                        break
                    self._armed().begin()
                if progress is not None:
                    progress()
                if until is not None and until():
                    break
                if pace is not None:  # watched live: the simulated clock keeps to real time
                    due = wall_began + (self.clock.now() - began) / pace
                    self.wall_clock.sleep(due - self.wall_clock.now())
        else:
            start = getattr(self.pose_source, "start", None)
            if callable(start):
                start()
            enactor.start(self.settings.tick_s)
            while self.clock.now() < deadline:
                if self._armed().status.finished:
                    if not self._replan():
                        break
                    self._armed().start(self.settings.tick_s)
                    continue
                self.step()
                if progress is not None:
                    progress()
                if until is not None and until():
                    break
                self.clock.sleep(self.settings.tick_s)
        enactor = self._armed()
        if not enactor.status.finished:
            reached = until is not None and until()
            self._stop_reason = "" if reached else (
                f"the time limit of {max_seconds:.0f} s was reached")
        return enactor.status

    def _armed(self) -> Enactor | RemoteEnactor:
        if self.enactor is None:
            raise RuntimeError("arm the rig with a controller (Rig.arm) before running it")
        return self.enactor

    @contextlib.contextmanager
    def signals(self) -> Iterator[None]:
        """While inside, SIGINT and SIGTERM stop the motors first, then end the run with the
        reason (the main thread only; elsewhere it does nothing)."""
        if threading.current_thread() is not threading.main_thread():
            yield
            return

        def handler(number: int, frame: FrameType | None) -> None:
            name = signal.Signals(number).name
            self.robot.stop()
            why = f"interrupted by {name}: the motors were stopped"
            if self.enactor is None:
                self._interrupted = why  # before arming: the run ends as soon as it starts
            elif not self.enactor.status.finished:
                self.interrupt(why)

        previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield
        finally:
            for sig, old in previous.items():
                signal.signal(sig, old)
