"""The :class:`Transport` protocol: bytes published on a key reach every subscriber of that key.

The paper's camera frames travel from the camera host to the robot's computer over WiFi; several
robots tell one observer what they do. Whatever carries them (Zenoh between hosts,
:class:`InProcessTransport` inside one process) is a :class:`Transport`:

* ``publish(key, payload)`` never blocks on a subscriber;
* ``subscribe(key, callback)`` calls ``callback(key, payload)`` for each payload published on a
  key that matches ``key``, in publication order per key, on a worker thread of that
  subscription (never on the publisher's thread);
* ``close()`` ends every subscription; closing twice is harmless.

Keys are Zenoh key expressions: chunks separated by ``/``; in a subscription ``*`` stands for
exactly one chunk and ``**`` for any number of chunks (zero included).

Each subscription has an :class:`Inbox`: a bounded queue and one worker thread. A subscriber that
falls behind loses the *oldest* payloads (:attr:`Inbox.dropped` counts them), never the newest,
and never slows the publisher: a camera stream wants the latest frame, not a backlog.
Every implementation passes the contract suite ``tests/contracts/transport.py``.
"""

from __future__ import annotations

import re
import threading
from collections import deque
from collections.abc import Callable
from functools import lru_cache
from typing import Protocol, runtime_checkable

from assured import config
from assured.errors import InputError
from assured.logs import package_logger

__all__ = [
    "Callback",
    "InProcessTransport",
    "Inbox",
    "Transport",
    "TransportSubscription",
    "check_key",
    "key_matches",
]

_log = package_logger(__name__)

Callback = Callable[[str, bytes], None]

_CHUNK = re.compile(r"[^/*$?#\s]+")


def check_key(key: str, *, wildcards: bool = False) -> str:
    """``key`` if it is a valid key (``a/b/c``; with ``wildcards``, chunks may be ``*``/``**``),
    else an :class:`~assured.errors.InputError` that says what is wrong."""
    chunks = key.split("/")
    for chunk in chunks:
        if wildcards and chunk in ("*", "**"):
            continue
        if not _CHUNK.fullmatch(chunk):
            allowed = " (or a chunk '*' or '**')" if wildcards else ""
            raise InputError(
                f"bad transport key {key!r}: chunk {chunk!r} must be non-empty and free of "
                f"'/', '*', '$', '?', '#' and spaces{allowed}, e.g. 'assured/camera'"
            )
    return key


@lru_cache(maxsize=1024)
def _chunks(text: str) -> tuple[str, ...]:
    return tuple(text.split("/"))


def key_matches(expression: str, key: str) -> bool:
    """Whether the concrete ``key`` is one of the keys the key expression ``expression`` names
    (``*`` one chunk, ``**`` any number of chunks). O(len(expression) * len(key)) chunks."""
    pattern, chunks = _chunks(expression), _chunks(key)
    # reachable[j]: the pattern read so far can match the first j chunks of the key
    reachable = [True] + [False] * len(chunks)
    for part in pattern:
        if part == "**":
            for j in range(1, len(chunks) + 1):
                reachable[j] = reachable[j] or reachable[j - 1]
        else:
            reachable = [False] + [
                reachable[j] and (part == "*" or part == chunks[j])
                for j in range(len(chunks))
            ]
    return reachable[-1]


@runtime_checkable
class TransportSubscription(Protocol):
    #: the subscription's queue, with its counters (offered, delivered, dropped)
    inbox: Inbox

    def close(self) -> None:
        """Stop receiving; idempotent."""
        ...


@runtime_checkable
class Transport(Protocol):
    def publish(self, key: str, payload: bytes) -> None:
        """Hand ``payload`` to every subscriber of ``key``; never blocks on a subscriber."""
        ...

    def subscribe(self, key: str, callback: Callback) -> TransportSubscription:
        """Call ``callback(key, payload)`` for what is published on keys matching ``key``."""
        ...

    def close(self) -> None:
        """End every subscription and release the connection; idempotent."""
        ...


class Inbox:
    """One subscription's bounded queue and worker thread (see the module docstring).

    :meth:`offer` is O(1) and never blocks; past ``capacity`` queued payloads it drops the oldest.
    An exception in the callback is logged and counted in :attr:`failures`.
    """

    def __init__(self, callback: Callback, *, capacity: int = config.TRANSPORT_INBOX,
                 name: str = "") -> None:
        if capacity < 1:
            raise ValueError(f"an inbox needs a capacity of at least 1, not {capacity}")
        self.callback = callback
        self.capacity = capacity
        self.offered = 0
        self.delivered = 0
        self.dropped = 0
        self.failures = 0
        self._queue: deque[tuple[str, bytes]] = deque()
        self._wake = threading.Condition(threading.Lock())
        self._closing = False
        self._thread = threading.Thread(target=self._work, name=f"inbox {name}", daemon=True)
        self._thread.start()

    def offer(self, key: str, payload: bytes) -> None:
        with self._wake:
            if self._closing:
                return
            self.offered += 1
            if len(self._queue) >= self.capacity:
                self._queue.popleft()
                self.dropped += 1
            self._queue.append((key, payload))
            self._wake.notify()

    def close(self, timeout: float = 2.0) -> None:
        """Stop the worker (what is still queued is dropped); idempotent. A close called from
        the callback itself does not wait for its own thread."""
        with self._wake:
            self._closing = True
            self._queue.clear()
            self._wake.notify_all()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    @property
    def closed(self) -> bool:
        return self._closing

    def _work(self) -> None:
        while True:
            with self._wake:
                self._wake.wait_for(lambda: bool(self._queue or self._closing))
                if self._closing:
                    return
                key, payload = self._queue.popleft()
            try:
                self.callback(key, payload)
                self.delivered += 1
            except Exception:
                self.failures += 1
                _log.exception("transport subscriber of %s failed", key)


class _LocalSubscription:
    def __init__(self, owner: InProcessTransport, expression: str, inbox: Inbox) -> None:
        self._owner = owner
        self.expression = expression
        self.inbox = inbox

    def close(self) -> None:
        self._owner._forget(self)
        self.inbox.close()


class InProcessTransport:
    """The default :class:`Transport`: publishers and subscribers in one process.

    ``publish`` offers the payload to the inbox of every matching subscription (a lock-free read
    of a tuple plus one append each).
    """

    def __init__(self, *, inbox_capacity: int = config.TRANSPORT_INBOX) -> None:
        self.inbox_capacity = inbox_capacity
        self._subscriptions: tuple[_LocalSubscription, ...] = ()
        self._lock = threading.Lock()
        self._closed = False

    def publish(self, key: str, payload: bytes) -> None:
        if self._closed:
            raise RuntimeError("publish on a closed transport")
        for subscription in self._subscriptions:
            if key_matches(subscription.expression, key):
                subscription.inbox.offer(key, bytes(payload))

    def subscribe(self, key: str, callback: Callback) -> TransportSubscription:
        if self._closed:
            raise RuntimeError("subscribe on a closed transport")
        check_key(key, wildcards=True)
        subscription = _LocalSubscription(
            self, key, Inbox(callback, capacity=self.inbox_capacity, name=key))
        with self._lock:
            self._subscriptions = (*self._subscriptions, subscription)
        return subscription

    def close(self) -> None:
        with self._lock:
            self._closed = True
            subscriptions, self._subscriptions = self._subscriptions, ()
        for subscription in subscriptions:
            subscription.inbox.close()

    def _forget(self, subscription: _LocalSubscription) -> None:
        with self._lock:
            self._subscriptions = tuple(s for s in self._subscriptions if s is not subscription)
