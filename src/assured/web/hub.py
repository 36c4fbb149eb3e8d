"""The live side of the dashboard: a telemetry-bus subscriber that keeps what the page shows, and
the fan-out of updates to the connected browsers (paper, Fig. "hybrid control architecture": an
observer of the Enactor and of the hybrid layer, outside the control loop).

Data flow, and why nothing here can slow the robot:

1. the bus (:class:`~assured.telemetry.TelemetryBus`) hands each message to the hub's own
   subscription, on the subscription's worker thread (the control loop only appends to its queue;
   if the hub lags, telemetry is coalesced there);
2. :meth:`LiveHub.take` folds the message into a :class:`RobotView` (pose, trail, controller state,
   events, alert, the live FLTL verdicts, rounds, faults) under a lock, JPEG-encodes at most
   ``frame_hz`` camera frames a second, and asks the event loop for an update;
3. on the event loop, at most ``update_hz`` times a second, one JSON text with every robot's state
   is built and offered to each :class:`Client`: a bounded queue that keeps the newest updates
   (each is a whole snapshot, so a skipped one loses nothing but a trail point) and one task that
   sends them; a client that took nothing for ``stall_s`` is dropped, never waited for.

Commands from the page (pause, resume, emergency stop) arrive as small JSON objects, checked by
:func:`parse_command`, and go to the robot's :class:`RobotLink` (for a rig: :class:`RigLink`,
through the Enactor).
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import json
import math
import threading
import time
from collections import deque
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

from assured import config
from assured.enactor.observers import LiveMonitor
from assured.faults import FaultKind, RuntimeFault
from assured.logs import package_logger
from assured.planning.mission.environment import cell_of_action
from assured.sim.report import count_rounds
from assured.telemetry import (
    ActionTaken,
    AssumptionViolated,
    FaultRaised,
    FrameCaptured,
    Message,
    MotionState,
    PoseMeasured,
    RunPaused,
    RunResumed,
    RunStarted,
    RunStopped,
    Subscription,
    TelemetryBus,
    WheelCommand,
)
from assured.web.scene import robot_colour

if TYPE_CHECKING:
    from assured.planning.mission.compiler import Mission
    from assured.rig.core import Rig
    from assured.workspace.grid import Cell

__all__ = [
    "COMMANDS",
    "Client",
    "Command",
    "DashboardConfig",
    "LiveHub",
    "Refused",
    "RigLink",
    "RobotLink",
    "RobotView",
    "describe_event",
    "parse_command",
]

_log = package_logger("assured.web")

#: What the page may ask for.
COMMANDS = ("pause", "resume", "estop")
#: WebSocket close codes the dashboard refuses with (RFC 6455 sect. 7.4.1; 1013 is in IANA's
#: registry of close codes): a message against the rules, a binary message, one too big, and a
#: browser dropped for not keeping up.
CLOSE_POLICY = 1008
CLOSE_UNSUPPORTED = 1003
CLOSE_TOO_BIG = 1009
CLOSE_TRY_LATER = 1013


@dataclass(frozen=True)
class DashboardConfig:
    """How the dashboard serves; every default comes from :mod:`assured.config`.

    ``token`` None means: a random one when ``host`` is not loopback, none on loopback; a string
    forces that token. ``client_queue`` is how many updates wait for a slow browser (the
    oldest are skipped past it); ``trail_points`` how much of each robot's path is kept for a
    page that connects late; ``events_sent`` how many of the last events each update carries.
    """

    host: str = config.DASHBOARD_HOST
    port: int = config.DASHBOARD_PORT
    token: str | None = None
    update_hz: float = config.DASHBOARD_UPDATE_HZ
    frame_hz: float = config.DASHBOARD_FRAME_HZ
    stall_s: float = config.DASHBOARD_STALL_S
    max_message_bytes: int = config.DASHBOARD_MAX_MESSAGE_BYTES
    client_queue: int = 4
    trail_points: int = 4000
    events_sent: int = 25
    jpeg_quality: int = 70


# ---- what the page may ask ---------------------------------------------------------------------


class Refused(ValueError):
    """A message from a browser that is not a valid command: ``code`` is the close code."""

    def __init__(self, detail: str, code: int = CLOSE_POLICY) -> None:
        super().__init__(detail)
        self.code = code


@dataclass(frozen=True)
class Command:
    command: str
    robot: str | None  # None: every robot (the keyboard's emergency stop)


def parse_command(text: str | bytes, *, max_bytes: int, robots: Sequence[str]) -> Command:
    """The command in a browser's message, or :class:`Refused` saying what is wrong with it.

    A command is ``{"type": "command", "command": "pause" | "resume" | "estop", "robot": name}``
    (``robot`` omitted or null: every robot), at most ``max_bytes`` long.
    """
    size = len(text.encode() if isinstance(text, str) else text)
    if size > max_bytes:
        raise Refused(f"message of {size} bytes is over the limit of {max_bytes}", CLOSE_TOO_BIG)
    if isinstance(text, bytes):
        raise Refused("binary messages are not commands (send JSON text)", CLOSE_UNSUPPORTED)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise Refused(f"not JSON ({error.msg} at column {error.colno})") from None
    if not isinstance(data, dict) or data.get("type") != "command":
        raise Refused('expected a JSON object with "type": "command"')
    command = data.get("command")
    if command not in COMMANDS:
        raise Refused(f"unknown command {command!r} (known: {', '.join(COMMANDS)})")
    robot = data.get("robot")
    if robot is not None and (not isinstance(robot, str) or robot not in robots):
        known = ", ".join(robots) or "none"
        raise Refused(f"unknown robot {robot!r} (robots on this page: {known})")
    return Command(str(command), robot)


class RobotLink(Protocol):
    """What the page can do to one robot's run, and what it reads of it live."""

    def pause(self) -> None:
        ...

    def resume(self) -> None:
        ...

    def emergency_stop(self) -> None:
        ...

    def snapshot(self) -> dict[str, Any]:
        """``status``, ``state``, ``offered``, ``expected``, ``reason`` of the run now."""
        ...


class RigLink:
    """A :class:`RobotLink` to a :class:`~assured.rig.Rig`: pause and resume go to its Enactor;
    the emergency stop is a typed fault through the rig (the motors stop at once, then the
    Enactor halts every module and ends the run, the trace saying why). ``commands`` records
    each command with the time on the rig's clock when it arrived."""

    def __init__(self, rig: Rig) -> None:
        self.rig = rig
        self.commands: list[tuple[str, float]] = []

    def pause(self) -> None:
        self.commands.append(("pause", self.rig.clock.now()))
        if self.rig.enactor is not None:
            self.rig.enactor.pause("paused from the dashboard")

    def resume(self) -> None:
        self.commands.append(("resume", self.rig.clock.now()))
        if self.rig.enactor is not None:
            self.rig.enactor.resume()

    def emergency_stop(self) -> None:
        self.commands.append(("estop", self.rig.clock.now()))
        if self.rig.enactor is None or self.rig.enactor.status.finished:
            self.rig.robot.stop()
            return
        self.rig.fault(RuntimeFault(
            FaultKind.EMERGENCY_STOP, "dashboard",
            "emergency stop pressed on the dashboard: the motors were stopped"))

    def snapshot(self) -> dict[str, Any]:
        enactor = self.rig.enactor
        if enactor is None:
            return {"status": "ready", "state": None, "offered": None, "expected": [],
                    "reason": ""}
        over = enactor.status.finished
        return {"status": str(enactor.status), "state": enactor.state,
                "offered": None if over else enactor.offered,
                "expected": [] if over else list(enactor.expected), "reason": enactor.reason}


# ---- one robot's state -------------------------------------------------------------------------


def describe_event(message: Message) -> str:
    """One line of the event log for an event of the controller."""
    match message:
        case RunStarted():
            return f"run started in controller state {message.state}"
        case ActionTaken():
            who = "controller" if message.controllable else "environment"
            return (f"{message.action} ({who}) state {message.state_before} -> "
                    f"{message.state_after}")
        case AssumptionViolated():
            return f"assumption violated: {message.reason}"
        case RunPaused():
            return f"paused in state {message.state}: {message.reason}"
        case RunResumed():
            again = f", {message.redispatched} sent again" if message.redispatched else ""
            return f"resumed in state {message.state}{again}"
        case FaultRaised():
            fault = message.fault
            return f"fault [{fault.kind}] from {fault.module}: {fault.detail}"
        case RunStopped():
            return f"run {message.status}" + (f": {message.reason}" if message.reason else "")
    return message.kind


_STATUS_AFTER = {"start": "running", "violation": "violated", "pause": "paused",
                 "resume": "running", "fault": "fault"}


def _finite(value: float | None) -> float | None:
    return value if value is not None and math.isfinite(value) else None


class RobotView:
    """What the page shows of one robot, folded from its messages (:meth:`take`).

    Poses come in grid pixels (the tracker maps the camera's pixels to the grid); they are kept
    in image pixels too, for the camera frame (``origin_px`` is the grid's corner in the image).
    Not thread-safe by itself: :class:`LiveHub` calls it under its lock.
    """

    def __init__(
        self, name: str, colour: str, *, origin_px: Sequence[float] = (0.0, 0.0),
        monitor: LiveMonitor | None = None,
        patrol_targets: tuple[frozenset[Cell], ...] = (),
        trail_points: int = 4000, events_kept: int = 200,
    ) -> None:
        self.name = name
        self.colour = colour
        self.origin_px = (float(origin_px[0]), float(origin_px[1]))
        self.monitor = monitor
        self.patrol_targets = patrol_targets
        self.trail: deque[tuple[float, float]] = deque(maxlen=trail_points)
        self.events: deque[dict[str, Any]] = deque(maxlen=events_kept)
        self.events_total = 0
        self.arrivals: list[Cell] = []
        self.rounds = 0
        self.t: float | None = None
        self.started_t: float | None = None
        self.pose: dict[str, float] | None = None
        self.image_pose: dict[str, float] | None = None
        self.phase = "idle"
        self.target: list[int] | None = None
        self.wheels = [0.0, 0.0]
        self.status = "ready"
        self.state: int | None = None
        self.reason = ""
        self.alert: bool | None = None
        self.fault: dict[str, object] | None = None

    def take(self, message: Message) -> None:
        t = _finite(message.t)
        if t is not None:
            self.t = t if self.t is None else max(self.t, t)
        match message:
            case PoseMeasured():
                if message.x_px is None or message.y_px is None:
                    self.pose = self.image_pose = None
                    return
                heading = message.heading_rad or 0.0
                x, y = message.x_px, message.y_px
                self.image_pose = {"x": x + self.origin_px[0], "y": y + self.origin_px[1],
                                   "heading": heading}
                self.pose = {"x": x, "y": y, "heading": heading}
                self.trail.append((round(x, 1), round(y, 1)))
            case WheelCommand():
                self.wheels = [message.left, message.right]
            case MotionState():
                self.phase = message.phase
                self.target = list(message.target) if message.target else None
            case FrameCaptured():
                pass
            case _:
                self._event(message)

    def _event(self, message: Message) -> None:
        self.events_total += 1
        self.events.append({"seq": self.events_total, "t": _finite(message.t),
                            "kind": message.kind, "text": describe_event(message)})
        self.status = _STATUS_AFTER.get(message.kind, self.status)
        match message:
            case RunStarted():
                self.state = message.state
                self.started_t = _finite(message.t)
            case ActionTaken():
                self.state = message.state_after
                if message.action in ("alert.on", "alert.off"):
                    self.alert = message.action == "alert.on"
                cell = cell_of_action(message.action) if message.action.startswith("at.") \
                    else None
                if cell is not None:
                    self.arrivals.append(cell)
                    self.rounds = count_rounds(self.arrivals, self.patrol_targets)
                if self.monitor is not None:
                    self.monitor.on_action(message.t, message.action, message.controllable,
                                           message.state_before, message.state_after)
            case AssumptionViolated() | RunPaused():
                self.reason = message.reason
            case RunResumed():
                self.reason = ""
            case FaultRaised():
                self.fault = message.fault.to_record()
                self.reason = message.fault.detail
            case RunStopped():
                self.status = message.status
                self.reason = message.reason or self.reason

    def to_json(self, link: RobotLink | None, events_sent: int) -> dict[str, Any]:
        live = link.snapshot() if link is not None else {}
        elapsed = (self.t - self.started_t) if self.t is not None and \
            self.started_t is not None else None
        return {
            "name": self.name, "colour": self.colour, "t": self.t, "elapsed_s": elapsed,
            "pose": self.pose, "image_pose": self.image_pose,
            "phase": self.phase, "target": self.target, "wheels": self.wheels,
            "status": live.get("status", self.status),
            "state": live.get("state", self.state),
            "offered": live.get("offered"), "expected": live.get("expected", []),
            "reason": live.get("reason", self.reason) or self.reason,
            "alert": self.alert, "fault": self.fault, "rounds": self.rounds,
            "verdicts": {formula: str(verdict.value) for formula, verdict in
                         self.monitor.verdicts.items()} if self.monitor is not None else {},
            "events": list(self.events)[-events_sent:], "events_total": self.events_total,
            "controls": link is not None,
        }


# ---- the browsers ------------------------------------------------------------------------------


class Client:
    """One browser: a bounded queue of updates (the newest kept) and a task that sends them.

    :meth:`offer` never blocks; a client that has taken nothing for ``stall_s`` while updates
    wait is dropped (:attr:`dropped_because` says why). ``sent`` and ``skipped`` count updates.
    """

    def __init__(
        self, send: Callable[[str], Awaitable[None]], close: Callable[[int, str], Awaitable[None]],
        *, name: str, capacity: int, stall_s: float,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.name = name
        self.stall_s = stall_s
        self._clock = clock
        self._send = send
        self._close = close
        self._queue: deque[str] = deque(maxlen=capacity)
        self._ready = asyncio.Event()
        self._last_taken = clock()
        self.sent = 0
        self.skipped = 0
        self.dropped_because: str | None = None
        self._task: asyncio.Task[None] | None = None

    def start(self) -> None:
        self._task = asyncio.get_running_loop().create_task(self._pump())

    def offer(self, text: str) -> None:
        if self.dropped_because is not None:
            return
        now = self._clock()
        if self._queue and now - self._last_taken > self.stall_s:
            self.drop(f"it took no update for {now - self._last_taken:.1f} s")
            return
        if len(self._queue) == self._queue.maxlen:
            self.skipped += 1
        elif not self._queue:
            self._last_taken = now
        self._queue.append(text)
        self._ready.set()

    def send_now(self, text: str) -> None:
        """Queue ``text`` ahead of updates (the scene, replies to commands)."""
        self._queue.appendleft(text)
        self._ready.set()

    def drop(self, why: str) -> None:
        if self.dropped_because is not None:
            return
        self.dropped_because = why
        _log.warning("dropped browser %s: %s", self.name, why)
        if self._task is not None:
            self._task.cancel()
        asyncio.get_running_loop().create_task(self._close_quietly(CLOSE_TRY_LATER, why))

    async def _close_quietly(self, code: int, why: str) -> None:
        try:
            await asyncio.wait_for(self._close(code, why[:120]), timeout=1.0)
        except Exception:  # the peer is gone or stalled: nothing more to tell it
            _log.debug("closing browser %s failed", self.name, exc_info=True)

    async def _pump(self) -> None:
        while True:
            await self._ready.wait()
            while self._queue:
                text = self._queue.popleft()
                self._last_taken = self._clock()
                await self._send(text)
                self.sent += 1
                self._last_taken = self._clock()
            self._ready.clear()

    def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()


@dataclass
class _Robot:
    view: RobotView
    link: RobotLink | None
    subscription: Subscription | None = None
    bus: TelemetryBus | None = None


@dataclass
class _Frame:
    robot: str
    index: int
    jpeg_b64: str
    width: int
    height: int
    image_pose: dict[str, float] | None = field(default=None)


class LiveHub:
    """Every robot's :class:`RobotView`, fed from telemetry buses, and the browsers watching.

    :meth:`watch` (or :meth:`watch_rig`, which a simulation calls through
    :class:`~assured.sim.runner.RunViewer`) adds a robot: a subscription on its bus, one colour,
    and optionally a :class:`RobotLink` the page's buttons act on. Several robots share a page.
    """

    def __init__(self, scene: dict[str, Any] | None = None,
                 settings: DashboardConfig | None = None) -> None:
        self.settings = settings or DashboardConfig()
        self.scene: dict[str, Any] = scene or {}
        self._robots: dict[str, _Robot] = {}
        self._clients: list[Client] = []
        self._lock = threading.Lock()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._scheduled = False
        self._last_broadcast = 0.0
        self._last_frame_wall = -math.inf
        self._frame: _Frame | None = None
        self._frame_sent: int | None = None
        self.updates = 0
        self.frames_encoded = 0
        self.changed = threading.Event()  # set on every message (for tests and waiting)

    # -- robots --------------------------------------------------------------------------------
    @property
    def robots(self) -> tuple[str, ...]:
        with self._lock:
            return tuple(self._robots)

    def link(self, robot: str) -> RobotLink | None:
        with self._lock:
            entry = self._robots.get(robot)
            return entry.link if entry is not None else None

    def watch(
        self, bus: TelemetryBus, *, name: str, link: RobotLink | None = None,
        mission: Mission | None = None, origin_px: Sequence[float] = (0.0, 0.0),
    ) -> RobotView:
        """Show the robot whose messages travel on ``bus`` under ``name``."""
        with self._lock:
            if name in self._robots:
                raise ValueError(f"a robot named {name!r} is already on this dashboard")
            monitor = LiveMonitor(mission.problem.safety, mission.problem.fluent_map) \
                if mission is not None else None
            view = RobotView(name, robot_colour(len(self._robots)), origin_px=origin_px,
                             monitor=monitor,
                             patrol_targets=mission.patrol_targets if mission else (),
                             trail_points=self.settings.trail_points)
            if mission is not None and mission.alert_cells:
                view.alert = False  # the Alert LTS, like the board, starts with the alert off
            entry = _Robot(view, link)
            self._robots[name] = entry
        entry.bus = bus
        entry.subscription = bus.subscribe(lambda message: self.take(name, message),
                                           capacity=64, name=f"dashboard {name}")
        self._announce()
        return view

    def watch_rig(self, rig: Rig, mission: Mission, origin_px: Sequence[float]) -> None:
        """Show ``rig``'s run (its buttons act on it); the scene is the mission's if none yet."""
        from assured.web.scene import mission_scene

        if not self.scene:
            self.scene = mission_scene(mission, origin_px=origin_px)
        self.watch(rig.bus, name=rig.name or "robot", link=RigLink(rig), mission=mission,
                   origin_px=origin_px)
        self._announce()

    def _announce(self) -> None:
        """Send the scene again to every browser (a robot joined, the grid is known now)."""
        loop = self._loop
        if loop is None or loop.is_closed():
            return

        def send() -> None:
            text = self.scene_message()
            for client in list(self._clients):
                client.send_now(text)
            self._kick()

        with contextlib.suppress(RuntimeError):  # the loop has closed meanwhile
            loop.call_soon_threadsafe(send)

    def take(self, robot: str, message: Message) -> None:
        """Fold ``message`` into ``robot``'s view (on the bus subscription's thread)."""
        frame = self._encode(robot, message) if isinstance(message, FrameCaptured) else None
        with self._lock:
            entry = self._robots.get(robot)
            if entry is None:
                return
            entry.view.take(message)
            if frame is not None:
                self._frame = frame
        self.changed.set()
        if not isinstance(message, FrameCaptured):  # its pose follows at once: one update
            self._kick()

    def _encode(self, robot: str, message: FrameCaptured) -> _Frame | None:
        now = time.monotonic()
        if message.image is None or now - self._last_frame_wall < 1.0 / self.settings.frame_hz:
            return None
        if not self._clients:  # nobody looks: no encoding
            return None
        import cv2

        ok, data = cv2.imencode(".jpg", message.image,
                                [int(cv2.IMWRITE_JPEG_QUALITY), self.settings.jpeg_quality])
        if not ok:
            return None
        self._last_frame_wall = now
        self.frames_encoded += 1
        return _Frame(robot, message.index, base64.b64encode(data.tobytes()).decode("ascii"),
                      message.width, message.height)

    # -- updates -------------------------------------------------------------------------------
    def scene_message(self) -> str:
        with self._lock:
            robots = [{"name": e.view.name, "colour": e.view.colour,
                       "trail": list(e.view.trail), "controls": e.link is not None}
                      for e in self._robots.values()]
        return json.dumps({"type": "scene", "mode": "live", "scene": self.scene,
                           "robots": robots})

    def update_message(self) -> str:
        """One update: every robot's state, and the newest camera frame if it is new."""
        with self._lock:
            robots = {name: entry.view.to_json(entry.link, self.settings.events_sent)
                      for name, entry in self._robots.items()}
            frame = self._frame
            if frame is not None and frame.robot in self._robots:
                # the frame's own pose is published right after it
                frame.image_pose = self._robots[frame.robot].view.image_pose
            new_frame = frame is not None and id(frame) != self._frame_sent
            self._frame_sent = id(frame) if frame is not None else None
            self.updates += 1
            seq = self.updates
        document: dict[str, Any] = {"type": "update", "seq": seq, "robots": robots}
        if new_frame and frame is not None:
            document["frame"] = {"robot": frame.robot, "index": frame.index,
                                 "jpeg": frame.jpeg_b64, "width": frame.width,
                                 "height": frame.height, "image_pose": frame.image_pose}
        return json.dumps(document, allow_nan=False, default=str)

    def _kick(self) -> None:
        loop = self._loop
        if loop is None or loop.is_closed():
            return
        with self._lock:
            if self._scheduled:
                return
            self._scheduled = True
        with contextlib.suppress(RuntimeError):  # the loop has closed meanwhile
            loop.call_soon_threadsafe(self._schedule)

    def _schedule(self) -> None:
        assert self._loop is not None
        wait = self._last_broadcast + 1.0 / self.settings.update_hz - time.monotonic()
        self._loop.call_later(max(0.0, wait), self._broadcast)

    def _broadcast(self) -> None:
        with self._lock:
            self._scheduled = False
        self._last_broadcast = time.monotonic()
        if not self._clients:
            return
        text = self.update_message()
        for client in list(self._clients):
            client.offer(text)
            if client.dropped_because is not None:
                self.remove(client)

    # -- browsers (on the event loop) ----------------------------------------------------------
    def add(self, client: Client) -> None:
        self._loop = asyncio.get_running_loop()
        self._clients.append(client)
        client.send_now(self.scene_message())
        client.start()
        self._kick()

    def remove(self, client: Client) -> None:
        client.stop()
        if client in self._clients:
            self._clients.remove(client)

    @property
    def clients(self) -> tuple[Client, ...]:
        return tuple(self._clients)

    def command(self, command: Command) -> list[str]:
        """Carry out ``command``; the names of the robots it went to."""
        with self._lock:
            targets = [(name, e.link) for name, e in self._robots.items()
                       if command.robot in (None, name) and e.link is not None]
        done: list[str] = []
        for name, link in targets:
            assert link is not None
            if command.command == "estop":
                link.emergency_stop()
            elif command.command == "pause":
                link.pause()
            else:
                link.resume()
            _log.warning("dashboard: %s for robot %s", command.command, name)
            done.append(name)
        self._kick()
        return done

    def close(self) -> None:
        """Unsubscribe from every bus (the buses themselves belong to the rigs)."""
        with self._lock:
            entries = list(self._robots.values())
        for entry in entries:
            if entry.bus is not None and entry.subscription is not None:
                entry.bus.unsubscribe(entry.subscription, timeout=1.0)
