"""Typed events and telemetry, and the publish/subscribe bus they travel on.

What a run says about itself comes in two kinds (paper, Fig. "hybrid control architecture": the
discrete side and the continuous side of the hybrid layer):

* **events** of the discrete controller, told by the Enactor: the run started, an action was
  taken, an assumption was violated, the run resumed, a fault stopped it, it stopped. Events are
  never dropped: the trace is the record of what the controller did.
* **telemetry** of the continuous side, published by the tracker and the Motion Handler: the pose
  with the time it was measured, the wheel commands, the motion phase and target cell, the camera
  frame. Telemetry is a stream of samples; a subscriber that cannot keep up gets the latest sample
  of each kind instead of every one (coalescing), so a slow consumer never holds up the robot.

Every message is a frozen dataclass with ``t`` (seconds on the run's clock) and a ``kind``; its
:meth:`~Message.to_record` is the JSON object written to ``trace.jsonl`` (schema
:data:`SCHEMA_VERSION`, stated by the trace's first line) and :func:`message_from_record` reads it
back.

:class:`TelemetryBus` hands each published message to every :class:`Subscription`: a bounded
queue and a worker thread per subscriber, so publishing costs one lock and an append, and no
subscriber — the trace log, the live monitor, the dashboard — runs on the control thread.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

from assured.errors import InputError
from assured.faults import RuntimeFault
from assured.logs import package_logger

__all__ = [
    "SCHEMA_VERSION",
    "ActionTaken",
    "AssumptionViolated",
    "FaultRaised",
    "FrameCaptured",
    "Message",
    "MotionState",
    "PoseMeasured",
    "Replanned",
    "RunPaused",
    "RunResumed",
    "RunStarted",
    "RunStopped",
    "Subscription",
    "TelemetryBus",
    "TraceHeader",
    "WheelCommand",
    "message_from_record",
]

_log = package_logger(__name__)

#: Version of the trace file's records. 1: untyped lines (no header); 2: a ``trace`` header line,
#: typed faults, telemetry records.
SCHEMA_VERSION = 2

_KINDS: dict[str, type[Message]] = {}


def _time(t: float) -> float | None:
    # JSON has no NaN or infinity; a clock that returns one is written as null.
    return t if math.isfinite(t) else None


@dataclass(frozen=True)
class Message:
    """Base of every event and telemetry sample: ``t`` is when it happened, on the run's clock."""

    t: float

    kind: ClassVar[str] = ""
    #: events are lossless; telemetry (False) may be coalesced for a slow subscriber
    lossless: ClassVar[bool] = True

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.kind:
            _KINDS[cls.kind] = cls

    def to_record(self) -> dict[str, object]:
        """The JSON object of this message (``t``, ``kind``, then its fields)."""
        record: dict[str, object] = {"t": _time(self.t), "kind": self.kind}
        for item in fields(self):
            if item.name != "t" and item.metadata.get("record", True):
                value = getattr(self, item.name)
                record[item.name] = list(value) if isinstance(value, tuple) else value
        return record

    @classmethod
    def _from_record(cls, record: Mapping[str, Any]) -> Message:
        values = {
            item.name: record.get(item.name)
            for item in fields(cls) if item.name != "t" and item.metadata.get("record", True)
        }
        t = record.get("t")
        return cls(t=float(t) if t is not None else math.nan, **values)

    @property
    def coalesce_key(self) -> tuple[str, str]:
        """Telemetry samples with the same key replace each other in a full queue."""
        return (self.kind, str(getattr(self, "source", "")))


# ---- events of the discrete controller (lossless) ----------------------------------------------


@dataclass(frozen=True)
class TraceHeader(Message):
    """The first line of a trace file: which schema its records follow, and what ran."""

    schema: int = SCHEMA_VERSION
    controller_states: int = 0
    note: str = ""
    kind: ClassVar[str] = "trace"


@dataclass(frozen=True)
class RunStarted(Message):
    state: int = 0
    kind: ClassVar[str] = "start"


@dataclass(frozen=True)
class ActionTaken(Message):
    """``state_before --action--> state_after``; controllable actions happen at dispatch."""

    action: str = ""
    controllable: bool = False
    state_before: int = 0
    state_after: int = 0
    kind: ClassVar[str] = "action"

    def to_record(self) -> dict[str, object]:
        return {"t": _time(self.t), "kind": self.kind, "action": self.action,
                "controllable": self.controllable, "from": self.state_before,
                "to": self.state_after}

    @classmethod
    def _from_record(cls, record: Mapping[str, Any]) -> Message:
        t = record.get("t")
        return cls(float(t) if t is not None else math.nan, str(record.get("action", "")),
                   bool(record.get("controllable", False)), int(record.get("from", 0)),
                   int(record.get("to", 0)))


@dataclass(frozen=True)
class AssumptionViolated(Message):
    """An uncontrollable event the controller's state does not accept."""

    event: str = ""
    state: int = 0
    reason: str = ""
    kind: ClassVar[str] = "violation"


@dataclass(frozen=True)
class RunPaused(Message):
    """The operator paused the run: every module was halted in controller ``state``."""

    state: int = 0
    reason: str = ""
    kind: ClassVar[str] = "pause"


@dataclass(frozen=True)
class RunResumed(Message):
    state: int = 0
    redispatched: str | None = None
    kind: ClassVar[str] = "resume"


@dataclass(frozen=True)
class FaultRaised(Message):
    """A runtime fault ended the run; every module was halted before this was told."""

    fault: RuntimeFault = field(
        default_factory=lambda: RuntimeFault.coerce("unknown fault"))
    kind: ClassVar[str] = "fault"

    def to_record(self) -> dict[str, object]:
        return {"t": _time(self.t), "kind": self.kind, "reason": self.fault.detail,
                "fault": self.fault.to_record()}

    @classmethod
    def _from_record(cls, record: Mapping[str, Any]) -> Message:
        t = record.get("t")
        data = record.get("fault")
        fault = (RuntimeFault.from_record(data) if isinstance(data, Mapping)
                 else RuntimeFault.coerce(str(record.get("reason", ""))))
        return cls(float(t) if t is not None else math.nan, fault)


@dataclass(frozen=True)
class Replanned(Message):
    """A new obstacle stopped the run and the mission was synthesised again: the run goes on
    from ``cell`` with controller ``new_controller`` instead of ``old_controller`` (each named
    by :func:`assured.rig.replan.controller_identity`); ``obstacles`` are the cells the new
    controller avoids, ``reason`` why the plan changed."""

    old_controller: str = ""
    new_controller: str = ""
    cell: tuple[int, int] = (0, 0)
    reason: str = ""
    obstacles: tuple[tuple[int, int], ...] = ()
    kind: ClassVar[str] = "replan"

    def to_record(self) -> dict[str, object]:
        return {"t": _time(self.t), "kind": self.kind, "old_controller": self.old_controller,
                "new_controller": self.new_controller, "cell": list(self.cell),
                "reason": self.reason, "obstacles": [list(c) for c in self.obstacles]}

    @classmethod
    def _from_record(cls, record: Mapping[str, Any]) -> Message:
        t = record.get("t")
        cell = record.get("cell") or (0, 0)
        return cls(float(t) if t is not None else math.nan, str(record.get("old_controller", "")),
                   str(record.get("new_controller", "")), (int(cell[0]), int(cell[1])),
                   str(record.get("reason", "")),
                   tuple((int(c[0]), int(c[1])) for c in record.get("obstacles") or ()))


@dataclass(frozen=True)
class RunStopped(Message):
    status: str = ""
    reason: str = ""
    kind: ClassVar[str] = "stop"


# ---- telemetry of the continuous side (coalesced when a subscriber lags) -----------------------


@dataclass(frozen=True)
class PoseMeasured(Message):
    """The tracked pose (grid pixels, as the detector maps the image; heading in radians) and
    when its frame was captured; ``x_px`` is None when the frame showed no robot."""

    x_px: float | None = None
    y_px: float | None = None
    heading_rad: float | None = None
    measured_t: float | None = None
    frame: int = -1
    source: str = ""
    kind: ClassVar[str] = "pose"
    lossless: ClassVar[bool] = False


@dataclass(frozen=True)
class WheelCommand(Message):
    """The PWM duties the Motion Handler commanded (in [-1, 1])."""

    left: float = 0.0
    right: float = 0.0
    source: str = ""
    kind: ClassVar[str] = "wheels"
    lossless: ClassVar[bool] = False


@dataclass(frozen=True)
class MotionState(Message):
    """Motion Control's phase (``idle``, ``rotate``, ``forward``, ``arrived``) and the target."""

    phase: str = "idle"
    target: tuple[int, int] | None = None
    source: str = ""
    kind: ClassVar[str] = "motion"
    lossless: ClassVar[bool] = False

    @classmethod
    def _from_record(cls, record: Mapping[str, Any]) -> Message:
        t = record.get("t")
        target = record.get("target")
        return cls(float(t) if t is not None else math.nan, str(record.get("phase", "idle")),
                   (int(target[0]), int(target[1])) if target else None,
                   str(record.get("source", "")))


@dataclass(frozen=True)
class FrameCaptured(Message):
    """A camera frame: its index and capture time; ``image`` (BGR array) travels on the bus for
    live viewers but is never written to the trace."""

    index: int = 0
    captured_t: float = 0.0
    width: int = 0
    height: int = 0
    source: str = ""
    image: Any = field(default=None, compare=False, repr=False, metadata={"record": False})
    kind: ClassVar[str] = "frame"
    lossless: ClassVar[bool] = False


def message_from_record(record: Mapping[str, Any]) -> Message | None:
    """The typed message of a trace record, or None for a kind this version does not know."""
    cls = _KINDS.get(str(record.get("kind", "")))
    return cls._from_record(record) if cls is not None else None


# ---- the bus -----------------------------------------------------------------------------------

Handler = Callable[[Message], None]


class Subscription:
    """One subscriber's bounded queue and worker thread.

    :meth:`offer` never blocks and never drops an event: events always join the queue (their rate
    is the controller's, a few per second); telemetry joins while the queue holds fewer than
    ``capacity`` messages, and past that replaces the pending sample of the same kind and source
    (:attr:`coalesced` counts them). The worker hands messages to ``handler`` in order (coalesced
    samples after the queue they were held back from); an exception in the handler is logged and
    counted in :attr:`failures`, and the subscriber goes on.
    """

    def __init__(
        self, handler: Handler, *, kinds: Collection[str] | None = None, capacity: int = 256,
        name: str = "",
    ) -> None:
        if capacity < 1:
            raise ValueError(f"a subscription needs a capacity of at least 1, not {capacity}")
        self.handler = handler
        self.kinds = frozenset(kinds) if kinds is not None else None
        self.capacity = capacity
        self.name = name or getattr(handler, "__qualname__", type(handler).__name__)
        self.coalesced = 0
        self.delivered = 0
        self.failures = 0
        self._queue: deque[Message] = deque()
        self._held: dict[tuple[str, str], Message] = {}
        self._wake = threading.Condition(threading.Lock())
        self._closing = False
        self._busy = False
        self._thread = threading.Thread(target=self._work, name=f"subscriber {self.name}",
                                        daemon=True)
        self._thread.start()

    def wants(self, message: Message) -> bool:
        return self.kinds is None or message.kind in self.kinds

    def offer(self, message: Message) -> None:
        """Queue ``message`` for the worker (O(1), from any thread)."""
        if not self.wants(message):
            return
        with self._wake:
            if self._closing:
                return
            if message.lossless or len(self._queue) < self.capacity:
                self._queue.append(message)
            else:
                if message.coalesce_key in self._held:
                    self.coalesced += 1
                self._held[message.coalesce_key] = message
            self._wake.notify()

    @property
    def pending(self) -> int:
        with self._wake:
            return len(self._queue) + len(self._held) + (1 if self._busy else 0)

    def flush(self, timeout: float | None = 5.0) -> bool:
        """Wait until everything offered so far was handled; False if ``timeout`` ran out."""
        with self._wake:
            return self._wake.wait_for(
                lambda: not (self._queue or self._held or self._busy), timeout)

    def close(self, timeout: float | None = 5.0) -> bool:
        """Hand over what is queued, then stop the worker; False if it did not end in time."""
        with self._wake:
            self._closing = True
            self._wake.notify_all()
        self._thread.join(timeout)
        return not self._thread.is_alive()

    @property
    def closed(self) -> bool:
        return self._closing and not self._thread.is_alive()

    def _next(self) -> Message | None:
        # called with the lock held
        if self._queue:
            return self._queue.popleft()
        if self._held:
            key = next(iter(self._held))
            return self._held.pop(key)
        return None

    def _work(self) -> None:
        while True:
            with self._wake:
                self._busy = False
                self._wake.notify_all()
                self._wake.wait_for(lambda: bool(self._queue or self._held or self._closing))
                message = self._next()
                if message is None:  # closing and drained
                    self._wake.notify_all()
                    return
                self._busy = True
            try:
                self.handler(message)
                self.delivered += 1
            except InputError as error:  # a user's condition (a full disk): its owner says it
                self.failures += 1
                _log.info("subscriber %s stopped: %s", self.name, error)
            except Exception:
                self.failures += 1
                _log.exception("subscriber %s failed on a %s message", self.name, message.kind)


class TelemetryBus:
    """Publish/subscribe for :class:`Message` objects within one process.

    ``publish`` offers the message to every subscription (each with its own queue and thread);
    it never blocks on a subscriber. A transport (another host, the dashboard) is a subscriber
    that forwards what it is given.
    """

    def __init__(self) -> None:
        self._subscriptions: tuple[Subscription, ...] = ()
        self._lock = threading.Lock()

    def subscribe(
        self, handler: Handler, *, kinds: Collection[str] | None = None, capacity: int = 256,
        name: str = "",
    ) -> Subscription:
        subscription = Subscription(handler, kinds=kinds, capacity=capacity, name=name)
        self.attach(subscription)
        return subscription

    def attach(self, subscription: Subscription) -> None:
        with self._lock:
            self._subscriptions = (*self._subscriptions, subscription)

    def unsubscribe(self, subscription: Subscription, timeout: float | None = 5.0) -> None:
        with self._lock:
            self._subscriptions = tuple(s for s in self._subscriptions if s is not subscription)
        subscription.close(timeout)

    @property
    def subscriptions(self) -> tuple[Subscription, ...]:
        return self._subscriptions

    def publish(self, message: Message) -> None:
        for subscription in self._subscriptions:  # a tuple: no lock needed to read it
            subscription.offer(message)

    def flush(self, timeout: float | None = 5.0) -> bool:
        return all([s.flush(timeout) for s in self._subscriptions])

    def close(self, timeout: float | None = 5.0) -> bool:
        """Drain and stop every subscription; False if one did not end within ``timeout``."""
        with self._lock:
            subscriptions, self._subscriptions = self._subscriptions, ()
        return all([s.close(timeout) for s in subscriptions])
