"""The clock offset between a publisher and a subscriber, measured over the transport.

A frame's stamp is its capture time on the *camera host's* clock; the robot's computer judges
freshness on its own (paper: the heading loop tolerates about 300 ms from frame to command). The
two clocks differ by an unknown offset, which the subscriber measures as NTP does (RFC 5905,
on-wire protocol) with four timestamps per exchange:

* ``t1``: the subscriber sends a :class:`~assured.transport.messages.ClockPing` (its clock);
* ``t2``: the publisher receives it, ``t3``: the publisher answers (the publisher's clock);
* ``t4``: the subscriber receives the :class:`~assured.transport.messages.ClockPong` (its clock).

Then ``offset = ((t2 - t1) + (t3 - t4)) / 2`` (publisher minus subscriber) and
``delay = (t4 - t1) - (t3 - t2)`` (the round trip on the wire). The estimate error is at most
``delay / 2``, so of the last :data:`WINDOW` exchanges the one with the smallest delay is used
(NTP's clock filter keeps the same minimum-delay sample). A publisher stamp ``T`` is then the
subscriber time ``T - offset``.

Keys: the subscriber pings on ``KEY/clock/ping`` and hears its answers on
``KEY/clock/pong/<client>``, where ``<client>`` names it uniquely.
"""

from __future__ import annotations

import math
import threading
import uuid
from collections import deque
from dataclasses import dataclass

from assured import config
from assured.clock import Clock
from assured.errors import MessageFormatError
from assured.logs import package_logger
from assured.transport.messages import ClockPing, ClockPong, decode, encode
from assured.transport.periodic import Periodic
from assured.transport.protocol import Transport, TransportSubscription

__all__ = ["WINDOW", "ClockAnswerer", "ClockSample", "ClockSync"]

_log = package_logger(__name__)

#: Exchanges kept for the minimum-delay filter.
WINDOW = 8
#: Pings sent at once on start, before settling to one per period.
_BURST = 4


@dataclass(frozen=True)
class ClockSample:
    """One exchange: the offset (publisher minus subscriber) and the round-trip delay."""

    offset_s: float
    delay_s: float

    @classmethod
    def of(cls, t1: float, t2: float, t3: float, t4: float) -> ClockSample:
        return cls(((t2 - t1) + (t3 - t4)) / 2, (t4 - t1) - (t3 - t2))


class ClockAnswerer:
    """The publisher's side: answers every ping on ``key/clock/ping`` with its clock."""

    def __init__(self, transport: Transport, key: str, clock: Clock) -> None:
        self.transport = transport
        self.key = key
        self.clock = clock
        self.answered = 0
        self._subscription: TransportSubscription | None = None

    def start(self) -> None:
        if self._subscription is None:
            self._subscription = self.transport.subscribe(f"{self.key}/clock/ping", self._answer)

    def _answer(self, _key: str, payload: bytes) -> None:
        t2 = self.clock.now()
        try:
            ping = decode(payload)
        except MessageFormatError as error:
            _log.warning("dropped a clock ping: %s", error)
            return
        if not isinstance(ping, ClockPing):
            return
        pong = ClockPong(ping.client, ping.number, ping.t1, t2, self.clock.now())
        self.transport.publish(f"{self.key}/clock/pong/{ping.client}", encode(pong))
        self.answered += 1

    def stop(self) -> None:
        subscription, self._subscription = self._subscription, None
        if subscription is not None:
            subscription.close()


class ClockSync:
    """The subscriber's side: pings the publisher of ``key`` every ``period_s`` and keeps the
    offset estimate (:attr:`offset_s`, None until the first answer).

    Parameters
    ----------
    transport, key:
        Where the publisher answers (``key`` is the publisher's key, e.g. ``assured/camera``).
    clock:
        The subscriber's (the rig's) clock.
    period_s:
        Time between pings once the first answers came.
    """

    def __init__(self, transport: Transport, key: str, clock: Clock, *,
                 period_s: float = config.CLOCK_SYNC_PERIOD_S) -> None:
        if not (math.isfinite(period_s) and period_s > 0):
            raise ValueError(f"period_s must be a positive number, not {period_s}")
        self.transport = transport
        self.key = key
        self.clock = clock
        self.period_s = period_s
        self.client = uuid.uuid4().hex[:12]
        self.samples: deque[ClockSample] = deque(maxlen=WINDOW)
        self._sent: dict[int, float] = {}
        self._number = 0
        self._lock = threading.Condition()
        # a burst while no answer came (the publisher may not be up yet), then one per period
        self._pinger = Periodic(self._ping_round, self._pace, name=f"clock sync {key}")
        self._subscription: TransportSubscription | None = None

    @property
    def offset_s(self) -> float | None:
        """Publisher clock minus subscriber clock, from the minimum-delay exchange kept."""
        with self._lock:
            if not self.samples:
                return None
            return min(self.samples, key=lambda sample: sample.delay_s).offset_s

    @property
    def delay_s(self) -> float | None:
        with self._lock:
            return min((s.delay_s for s in self.samples), default=None)

    def to_local(self, publisher_t: float) -> float | None:
        """The subscriber time of publisher time ``publisher_t`` (None before the first answer)."""
        offset = self.offset_s
        return None if offset is None else publisher_t - offset

    def start(self) -> None:
        if self._pinger.running:
            return
        self._subscription = self.transport.subscribe(
            f"{self.key}/clock/pong/{self.client}", self._answered)
        self._pinger.start()

    def wait(self, timeout: float) -> bool:
        """Wait (at most ``timeout`` s) for the first answer; whether one came."""
        with self._lock:
            return self._lock.wait_for(lambda: bool(self.samples), timeout)

    def stop(self) -> None:
        self._pinger.stop()
        subscription, self._subscription = self._subscription, None
        if subscription is not None:
            subscription.close()

    def ping(self) -> None:
        with self._lock:
            self._number += 1
            number = self._number
            t1 = self.clock.now()
            self._sent[number] = t1
            while len(self._sent) > 4 * WINDOW:  # answers that never came
                del self._sent[min(self._sent)]
        self.transport.publish(f"{self.key}/clock/ping",
                               encode(ClockPing(self.client, number, t1)))

    def _ping_round(self) -> None:
        for _ in range(_BURST if not self.samples else 1):
            self.ping()

    def _pace(self) -> float:
        return self.period_s if self.samples else self.period_s / 10

    def _answered(self, _key: str, payload: bytes) -> None:
        t4 = self.clock.now()
        try:
            pong = decode(payload)
        except MessageFormatError as error:
            _log.warning("dropped a clock answer: %s", error)
            return
        if not isinstance(pong, ClockPong):
            return
        with self._lock:
            t1 = self._sent.pop(pong.number, None)
            if t1 is None or t1 != pong.t1:
                return  # not one of ours, or answered twice
            self.samples.append(ClockSample.of(t1, pong.t2, pong.t3, t4))
            self._lock.notify_all()
