"""Several robots on one network, one observer that sees them all.

Each robot runs its own Enactor (paper, Fig. "hybrid control architecture") and its own
:class:`~assured.telemetry.TelemetryBus`. A :class:`TelemetryRelay` forwards that bus to the
transport under ``TELEMETRY_KEY/<robot>`` (each message as a
:class:`~assured.transport.messages.TelemetryRecord`: its trace record, so camera images stay
home). On the observer, :class:`RemoteTelemetry` subscribes to ``TELEMETRY_KEY/*`` and publishes
every message it hears on a local bus wrapped with the robot's name (:class:`RobotEvent` for the
controller's lossless events, :class:`RobotSample` for telemetry, which a lagging subscriber may
coalesce per robot and kind), and :class:`FleetView` keeps the state of each robot that the
dashboard shows, one colour each.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from assured import config
from assured.clock import Clock
from assured.errors import MessageFormatError
from assured.logs import package_logger
from assured.telemetry import (
    ActionTaken,
    FaultRaised,
    Message,
    MotionState,
    PoseMeasured,
    RunStarted,
    RunStopped,
    Subscription,
    TelemetryBus,
    WheelCommand,
    message_from_record,
)
from assured.transport.messages import TelemetryRecord, decode, encode
from assured.transport.protocol import Transport, TransportSubscription, check_key

__all__ = [
    "FleetView",
    "RemoteTelemetry",
    "RobotEvent",
    "RobotSample",
    "RobotState",
    "TelemetryRelay",
    "from_robot",
]

_log = package_logger(__name__)

#: One colour per robot, in the order robots are first heard (Matplotlib's tab10).
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
           "#7f7f7f", "#bcbd22", "#17becf")


class _FromRobot(Message):
    robot: str
    message: Message

    def to_record(self) -> dict[str, object]:
        return {"t": self.t if math.isfinite(self.t) else None, "kind": self.kind,
                "robot": self.robot, "message": self.message.to_record()}

    @classmethod
    def _from_record(cls, record: Mapping[str, Any]) -> Message:
        inner = record.get("message")
        message = message_from_record(inner) if isinstance(inner, Mapping) else None
        if message is None:
            raise ValueError(f"a {cls.kind} record without a message this version knows")
        t = record.get("t")
        return cls(float(t) if t is not None else math.nan,  # type: ignore[call-arg]
                   str(record.get("robot", "")), message)

    @property
    def coalesce_key(self) -> tuple[str, str]:
        kind, source = self.message.coalesce_key
        return (self.kind, f"{self.robot}/{kind}/{source}")


@dataclass(frozen=True)
class RobotEvent(_FromRobot):
    """A controller event of robot ``robot`` (never dropped)."""

    robot: str = ""
    message: Message = field(default_factory=lambda: Message(math.nan))
    kind: ClassVar[str] = "robot_event"


@dataclass(frozen=True)
class RobotSample(_FromRobot):
    """A telemetry sample of robot ``robot`` (coalesced per robot and kind when a subscriber
    lags)."""

    robot: str = ""
    message: Message = field(default_factory=lambda: Message(math.nan))
    kind: ClassVar[str] = "robot_sample"
    lossless: ClassVar[bool] = False


def from_robot(robot: str, message: Message) -> RobotEvent | RobotSample:
    """``message`` of ``robot`` wrapped for the observer's bus."""
    if message.lossless:
        return RobotEvent(message.t, robot, message)
    return RobotSample(message.t, robot, message)


def telemetry_key(robot: str, prefix: str = config.TELEMETRY_KEY) -> str:
    return check_key(f"{prefix}/{robot}")


class TelemetryRelay:
    """Forwards what is published on a robot's ``bus`` to ``transport`` under
    ``prefix/<robot>``; ``kinds`` limits which messages go (default: all)."""

    def __init__(self, bus: TelemetryBus, transport: Transport, robot: str, *,
                 prefix: str = config.TELEMETRY_KEY, kinds: Collection[str] | None = None) -> None:
        self.bus = bus
        self.transport = transport
        self.robot = robot
        self.key = telemetry_key(robot, prefix)
        self.kinds = kinds
        self.sent = 0
        self._subscription: Subscription | None = None

    def start(self) -> None:
        if self._subscription is None:
            self._subscription = self.bus.subscribe(self._forward, kinds=self.kinds,
                                                    name=f"relay {self.robot}")

    def _forward(self, message: Message) -> None:
        self.transport.publish(self.key, encode(TelemetryRecord(self.robot,
                                                                message.to_record())))
        self.sent += 1

    def stop(self, timeout: float = 5.0) -> None:
        """Hand over what the bus still holds for the relay, then stop forwarding."""
        subscription, self._subscription = self._subscription, None
        if subscription is not None:
            self.bus.unsubscribe(subscription, timeout)


class RemoteTelemetry:
    """Hears every robot under ``prefix/*`` and publishes their messages on ``bus`` as
    :class:`RobotEvent` / :class:`RobotSample`. ``rejected`` counts what could not be read."""

    def __init__(self, transport: Transport, bus: TelemetryBus, *,
                 prefix: str = config.TELEMETRY_KEY) -> None:
        self.transport = transport
        self.bus = bus
        self.prefix = check_key(prefix)
        self.received = 0
        self.rejected = 0
        self._subscription: TransportSubscription | None = None

    def start(self) -> None:
        if self._subscription is None:
            self._subscription = self.transport.subscribe(f"{self.prefix}/*", self._arrived)

    def _arrived(self, key: str, payload: bytes) -> None:
        try:
            record = decode(payload)
            if not isinstance(record, TelemetryRecord):
                raise MessageFormatError(f"{type(record).__name__} on a telemetry key")
            message = message_from_record(record.record)
        except (MessageFormatError, ValueError, TypeError, KeyError) as error:
            self.rejected += 1
            _log.warning("dropped telemetry on %s: %s", key, error)
            return
        if message is None:  # a kind this version does not know
            self.rejected += 1
            return
        self.received += 1
        self.bus.publish(from_robot(record.robot, message))

    def stop(self) -> None:
        subscription, self._subscription = self._subscription, None
        if subscription is not None:
            subscription.close()


@dataclass
class RobotState:
    """What the observer knows of one robot."""

    robot: str
    colour: str
    last_heard_s: float = math.nan
    status: str = "unknown"  # running, stopped (completed...), fault
    reason: str = ""
    pose: PoseMeasured | None = None
    wheels: WheelCommand | None = None
    motion: MotionState | None = None
    last_action: str = ""
    actions: int = 0
    messages: int = 0


class FleetView:
    """Per-robot state from the :class:`RobotEvent` / :class:`RobotSample` messages of a bus
    (subscribe :meth:`handle`). ``clock`` stamps when each robot was last heard."""

    def __init__(self, clock: Clock) -> None:
        self.clock = clock
        self.robots: dict[str, RobotState] = {}
        self._changed = threading.Condition()

    def attach(self, bus: TelemetryBus) -> Subscription:
        return bus.subscribe(self.handle, kinds=(RobotEvent.kind, RobotSample.kind),
                             name="fleet view")

    def handle(self, wrapped: Message) -> None:
        if not isinstance(wrapped, _FromRobot):
            return
        with self._changed:
            state = self.robots.get(wrapped.robot)
            if state is None:
                state = RobotState(wrapped.robot, PALETTE[len(self.robots) % len(PALETTE)])
                self.robots[wrapped.robot] = state
            state.messages += 1
            state.last_heard_s = self.clock.now()
            message = wrapped.message
            if isinstance(message, PoseMeasured):
                state.pose = message
            elif isinstance(message, WheelCommand):
                state.wheels = message
            elif isinstance(message, MotionState):
                state.motion = message
            elif isinstance(message, ActionTaken):
                state.last_action = message.action
                state.actions += 1
            elif isinstance(message, RunStarted):
                state.status, state.reason = "running", ""
            elif isinstance(message, RunStopped):
                state.status, state.reason = message.status or "stopped", message.reason
            elif isinstance(message, FaultRaised):
                state.status, state.reason = "fault", str(message.fault)
            self._changed.notify_all()

    def wait_for(self, condition: Callable[[dict[str, RobotState]], bool],
                 timeout: float) -> bool:
        """Wait (at most ``timeout`` s) until ``condition(robots)`` holds."""
        with self._changed:
            return self._changed.wait_for(lambda: condition(self.robots), timeout)
