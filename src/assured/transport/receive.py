"""The robot's side of the camera link: frames and poses received over a transport.

The paper's frames reach the robot's computer over WiFi (Sect. "Perception"). What arrives is
judged on the robot's clock: each message's stamp (its capture time on the camera host) is moved
to the rig's clock with the offset :class:`~assured.transport.clock_sync.ClockSync` measures, and
a message older than the latency budget (``config.LATENCY_BUDGET_S``, 300 ms: beyond it the
heading loop oscillates) is *stale* and counts as no frame at all.

* :class:`NetworkCamera` is a :class:`~assured.perception.camera.Camera`: it keeps only the
  newest frame (older ones are replaced unread, never queued) and decodes its JPEG on
  :meth:`~NetworkCamera.read`. Put it in a :class:`~assured.perception.tracker.Tracker` to detect
  the robot on the robot's computer.
* :class:`NetworkPoseSource` is a :class:`~assured.perception.source.PoseSource` for poses the
  camera host detected itself.

Both report, through ``health()``, a :class:`~assured.faults.RuntimeFault` once nothing fresh has
arrived for the camera timeout: ``LOST_CAMERA`` when nothing arrived at all, ``STALE_POSE`` when
messages kept coming but all were late.
"""

from __future__ import annotations

import math
import threading
from typing import Generic, TypeVar

from assured import config
from assured.clock import Clock
from assured.errors import MessageFormatError
from assured.faults import FaultKind, RuntimeFault
from assured.geometry import Pose
from assured.logs import package_logger
from assured.perception.camera import Frame
from assured.transport.clock_sync import ClockSync
from assured.transport.messages import CompressedFrame, PoseStamped, decode
from assured.transport.protocol import Transport, TransportSubscription, check_key

__all__ = ["NetworkCamera", "NetworkPoseSource", "Received"]

_log = package_logger(__name__)

M = TypeVar("M", CompressedFrame, PoseStamped)


class Received(Generic[M]):
    """The newest message of one stream, moved to the local clock, and its freshness.

    Parameters
    ----------
    transport, key:
        Where the publisher is; the stream is ``key/<topic>``, the clock answers ``key/clock``.
    topic:
        ``frames`` or ``poses``.
    kind:
        The message type expected on the stream.
    clock:
        The rig's clock: arrival times and ages are read on it.
    latency_budget_s:
        A message older than this (capture to arrival) is stale.
    timeout_s:
        No fresh message for this long is a fault.
    setup_timeout_s:
        How long ``setup`` waits for the first clock answer (the publisher being reachable).
    """

    def __init__(
        self, transport: Transport, key: str, topic: str, kind: type[M], clock: Clock, *,
        latency_budget_s: float = config.LATENCY_BUDGET_S,
        timeout_s: float = config.NETWORK_CAMERA_TIMEOUT_S, setup_timeout_s: float = 5.0,
        module: str,
    ) -> None:
        for name, value in (("latency_budget_s", latency_budget_s), ("timeout_s", timeout_s)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, not {value}")
        self.transport = transport
        self.key = check_key(key)
        self.topic = topic
        self.kind: type[M] = kind
        self.clock = clock
        self.latency_budget_s = latency_budget_s
        self.timeout_s = timeout_s
        self.setup_timeout_s = setup_timeout_s
        self.module = module
        self.sync = ClockSync(transport, key, clock)
        self.received = 0
        self.stale = 0  # arrived later than the budget
        self.rejected = 0  # could not be decoded
        self.replaced = 0  # newer one arrived before this one was read
        self.newest: M | None = None
        self.newest_t: float | None = None  # capture time of ``newest`` on the local clock
        self._last_arrival_s = -math.inf
        self._last_fresh_s = -math.inf
        self._started_s = -math.inf
        self._taken_seq = -1
        self._fault: RuntimeFault | None = None
        self._changed = threading.Condition()
        self._subscription: TransportSubscription | None = None

    @property
    def stream_key(self) -> str:
        return f"{self.key}/{self.topic}"

    def setup(self) -> None:
        if self._subscription is not None:
            return
        # the stream first: once the clock answers come, the publisher knows of both
        self._subscription = self.transport.subscribe(self.stream_key, self._arrived)
        self.sync.start()
        self.sync.wait(self.setup_timeout_s)
        self._started_s = self.clock.now()

    def shutdown(self) -> None:
        subscription, self._subscription = self._subscription, None
        if subscription is not None:
            subscription.close()
        self.sync.stop()
        with self._changed:
            self._changed.notify_all()

    def _arrived(self, _key: str, payload: bytes) -> None:
        now = self.clock.now()
        try:
            message = decode(payload)
        except MessageFormatError as error:
            self.rejected += 1
            _log.warning("dropped a message on %s: %s", self.stream_key, error)
            return
        if not isinstance(message, self.kind):
            self.rejected += 1
            return
        local_t = self.sync.to_local(message.header.stamp_s)
        with self._changed:
            self.received += 1
            self._last_arrival_s = now
            if local_t is None:  # no clock answer yet: its age cannot be told
                self.stale += 1
                return
            if self.newest is not None and message.seq <= self.newest.seq:
                return  # overtaken (or repeated): the newest stays
            if self.newest is not None and self.newest.seq > self._taken_seq:
                self.replaced += 1
            # a capture cannot come after its arrival: clamp what the offset error leaves
            local_t = min(local_t, now)
            if now - local_t > self.latency_budget_s:
                self.stale += 1
            else:
                self._last_fresh_s = now
            self.newest, self.newest_t = message, local_t
            self._changed.notify_all()

    def fresh(self) -> tuple[M, float] | None:
        """The newest message and its local capture time, if it is within the budget now."""
        with self._changed:
            if self.newest is None or self.newest_t is None:
                return None
            if self.clock.now() - self.newest_t > self.latency_budget_s:
                return None
            return self.newest, self.newest_t

    def take(self, timeout_s: float) -> tuple[M, float] | None:
        """Wait (at most ``timeout_s``) for a message newer than the last one taken; it and its
        local capture time if it is fresh, else None."""
        with self._changed:
            self._changed.wait_for(
                lambda: self._subscription is None
                or (self.newest is not None and self.newest.seq > self._taken_seq),
                timeout_s)
            if self.newest is None or self.newest.seq <= self._taken_seq:
                return None
            self._taken_seq = self.newest.seq
        return self.fresh()

    def wait_for_seq(self, seq: int, timeout_s: float) -> bool:
        """Wait (bounded) until a message with sequence number ``seq`` or later arrived."""
        with self._changed:
            return self._changed.wait_for(
                lambda: self.newest is not None and self.newest.seq >= seq, timeout_s)

    def health(self) -> RuntimeFault | None:
        """A lost camera or stale poses once nothing fresh came for ``timeout_s``; latched."""
        if self._fault is not None:
            return self._fault
        now = self.clock.now()
        since = max(self._last_fresh_s, self._started_s)
        if not (math.isfinite(since) and now - since > self.timeout_s):
            return None
        silent = now - max(self._last_arrival_s, self._started_s)
        if silent > self.timeout_s:
            if self.sync.offset_s is None:
                why = (f"no answer from a camera server at {self.key!r} for {silent:.2f} s; is "
                       f"`assured camera-serve` running and are the endpoints right?")
            else:
                why = (f"nothing arrived on {self.stream_key!r} for {silent:.2f} s (limit "
                       f"{self.timeout_s:.2f} s); the camera server stopped or the network "
                       f"is down")
            self._fault = RuntimeFault(FaultKind.LOST_CAMERA, self.module, why)
        else:
            self._fault = RuntimeFault(
                FaultKind.STALE_POSE, self.module,
                f"messages on {self.stream_key!r} keep coming but none was fresh for "
                f"{now - since:.2f} s: each was older than the {self.latency_budget_s * 1000:.0f}"
                f" ms latency budget when it arrived (a slow network or a stalled camera host)")
        return self._fault


class _StreamSource(Generic[M]):
    stream: Received[M]

    def setup(self) -> None:
        self.stream.setup()

    def health(self) -> RuntimeFault | None:
        return self.stream.health()

    def shutdown(self) -> None:
        self.stream.shutdown()


class NetworkCamera(_StreamSource[CompressedFrame]):
    """A :class:`~assured.perception.camera.Camera` fed by ``camera-serve`` over a transport.

    :meth:`read` waits (at most ``read_timeout_s``) for a frame newer than the last one read and
    returns it decoded, stamped with its capture time on the rig's clock and indexed by its
    sequence number; a late frame or none gives None. Only the newest frame is ever held.
    """

    def __init__(
        self, transport: Transport, clock: Clock, *, key: str = config.CAMERA_KEY,
        latency_budget_s: float = config.LATENCY_BUDGET_S,
        timeout_s: float = config.NETWORK_CAMERA_TIMEOUT_S,
        read_timeout_s: float = config.LATENCY_BUDGET_S, setup_timeout_s: float = 5.0,
    ) -> None:
        self.stream: Received[CompressedFrame] = Received(
            transport, key, "frames", CompressedFrame, clock, latency_budget_s=latency_budget_s,
            timeout_s=timeout_s, setup_timeout_s=setup_timeout_s, module="network camera")
        self.read_timeout_s = read_timeout_s

    def read(self) -> Frame | None:
        taken = self.stream.take(self.read_timeout_s)
        if taken is None:
            return None
        message, local_t = taken
        try:
            image = message.image()
        except MessageFormatError as error:
            self.stream.rejected += 1
            _log.warning("dropped frame %d: %s", message.seq, error)
            return None
        return Frame(image, local_t, message.seq)


class NetworkPoseSource(_StreamSource[PoseStamped]):
    """A :class:`~assured.perception.source.PoseSource` of poses detected on the camera host.

    :meth:`latest` never blocks: the newest pose (``t`` = its frame's capture time on the rig's
    clock) while it is within the latency budget, else None; None too when the newest frame
    showed no robot.
    """

    def __init__(
        self, transport: Transport, clock: Clock, *, key: str = config.CAMERA_KEY,
        latency_budget_s: float = config.LATENCY_BUDGET_S,
        timeout_s: float = config.NETWORK_CAMERA_TIMEOUT_S, setup_timeout_s: float = 5.0,
    ) -> None:
        self.stream: Received[PoseStamped] = Received(
            transport, key, "poses", PoseStamped, clock, latency_budget_s=latency_budget_s,
            timeout_s=timeout_s, setup_timeout_s=setup_timeout_s, module="network poses")

    def latest(self) -> Pose | None:
        fresh = self.stream.fresh()
        if fresh is None or fresh[0].pose is None:
            return None
        message, local_t = fresh
        assert message.pose is not None
        return Pose(message.pose.x_px, message.pose.y_px, message.pose.heading_rad, local_t)
