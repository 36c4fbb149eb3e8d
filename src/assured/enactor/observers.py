"""Observers of the Enactor: the trace log, the live FLTL monitor, and a fan-out that isolates them.

The Enactor (paper, Fig. "hybrid control architecture") runs the controller; everything that
only *watches* the run — the JSON Lines trace, the live check of the mission's formulas, the
dashboard — hooks in as an :class:`EnactorObserver` instead of living inside the Enactor (the
py_trees "tick handler" idea). The Enactor tells observers, through an :class:`ObserverList` so a
crashing observer never stops it, after it has dispatched what the controller offers; an
observer wrapped in a :class:`QueuedObserver` is told on a thread of its own (a bounded queue,
see :class:`assured.telemetry.Subscription`), so a slow one never delays the robot either.
"""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, Any, Protocol, runtime_checkable

from assured.errors import InputError
from assured.faults import RuntimeFault
from assured.logs import package_logger
from assured.planning.logic.formula import Fluent, Formula
from assured.planning.logic.trace_semantics import ProgressionMonitor, Verdict
from assured.telemetry import (
    SCHEMA_VERSION,
    ActionTaken,
    AssumptionViolated,
    FaultRaised,
    Message,
    RunPaused,
    RunResumed,
    RunStarted,
    RunStopped,
    Subscription,
    TraceHeader,
    message_from_record,
)
from assured.textfile import read_text

__all__ = [
    "EnactorObserver",
    "FormulaViolation",
    "LiveMonitor",
    "ObserverFailure",
    "ObserverList",
    "QueuedObserver",
    "QuietObserver",
    "TraceLog",
    "deliver",
    "read_events",
    "read_trace",
]

_log = package_logger(__name__)


@runtime_checkable
class EnactorObserver(Protocol):
    """What the Enactor tells about a run; ``t`` is the time on the Enactor's clock (s).

    ``status`` in :meth:`on_stop` is an ``EnactorStatus`` (a ``str`` enum: ``"stopped"``,
    ``"fault"``...). Subclass :class:`QuietObserver` to implement only the calls you need.
    """

    def on_start(self, t: float, state: int) -> None:
        """The run begins in controller state ``state`` (the modules are set up)."""
        ...

    def on_action(
        self, t: float, action: str, controllable: bool, state_before: int, state_after: int
    ) -> None:
        """The controller moved ``state_before --action--> state_after``: a controllable action
        was dispatched, or an uncontrollable event was accepted."""
        ...

    def on_violation(self, t: float, event: str, state: int, reason: str) -> None:
        """Event ``event`` is not accepted in controller state ``state``: an environment
        assumption is broken. Every module has been halted; the run is suspended."""
        ...

    def on_resume(self, t: float, state: int, redispatched: str | None) -> None:
        """The run goes on from ``state`` after a violation; ``redispatched`` is the controllable
        action sent again to its (halted) module, if the state was waiting for its outcome."""
        ...

    def on_fault(self, t: float, fault: RuntimeFault) -> None:
        """A module reported a fault (or raised); every module has been halted."""
        ...

    def on_stop(self, t: float, status: str, reason: str) -> None:
        """The run is over with ``status``; nothing more will be reported."""
        ...


class QuietObserver:
    """An :class:`EnactorObserver` that ignores everything: subclass it and override a few."""

    def on_start(self, t: float, state: int) -> None:
        """Ignored."""

    def on_action(
        self, t: float, action: str, controllable: bool, state_before: int, state_after: int
    ) -> None:
        """Ignored."""

    def on_violation(self, t: float, event: str, state: int, reason: str) -> None:
        """Ignored."""

    def on_pause(self, t: float, state: int, reason: str) -> None:
        """Ignored (an optional call: observers without it are not told about pauses)."""

    def on_resume(self, t: float, state: int, redispatched: str | None) -> None:
        """Ignored."""

    def on_fault(self, t: float, fault: RuntimeFault) -> None:
        """Ignored."""

    def on_stop(self, t: float, status: str, reason: str) -> None:
        """Ignored."""


def deliver(observer: EnactorObserver, message: Message) -> None:
    """Tell ``observer`` about ``message`` through the matching ``on_*`` call (telemetry and
    kinds it has no call for are ignored)."""
    match message:
        case ActionTaken():
            observer.on_action(message.t, message.action, message.controllable,
                               message.state_before, message.state_after)
        case RunStarted():
            observer.on_start(message.t, message.state)
        case AssumptionViolated():
            observer.on_violation(message.t, message.event, message.state, message.reason)
        case RunPaused():
            on_pause = getattr(observer, "on_pause", None)  # optional: added after the others
            if callable(on_pause):
                on_pause(message.t, message.state, message.reason)
        case RunResumed():
            observer.on_resume(message.t, message.state, message.redispatched)
        case FaultRaised():
            observer.on_fault(message.t, message.fault)
        case RunStopped():
            observer.on_stop(message.t, message.status, message.reason)
        case _:
            pass


#: the ``on_*`` call each event kind is delivered through (for failure reports)
_METHOD = {"start": "on_start", "action": "on_action", "violation": "on_violation",
           "pause": "on_pause", "resume": "on_resume", "fault": "on_fault", "stop": "on_stop"}


class QueuedObserver(Subscription):
    """``observer`` told on a worker thread of its own, through a bounded queue.

    The Enactor only appends to the queue (O(1), never blocking); the worker delivers the events
    in order (events are never dropped; see :class:`~assured.telemetry.Subscription`). Call
    :meth:`close` at the end of the run to hand over what is still queued. The wrapped
    observer's calls then all come from one thread, so it needs no locks of its own.
    """

    def __init__(self, observer: EnactorObserver, *, capacity: int = 256) -> None:
        self.observer = observer
        super().__init__(lambda message: deliver(observer, message), capacity=capacity,
                         name=type(observer).__name__)


# ---- fan-out ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class ObserverFailure:
    """One exception an observer raised: which observer, in which call, and the error text."""

    observer: str
    method: str
    error: str

    def __str__(self) -> str:
        return f"observer {self.observer} failed in {self.method}: {self.error}"


class ObserverList(QuietObserver):
    """Tells every observer, in order; an observer that raises is reported, never propagated.

    A failure is logged (logger ``assured.enactor.observers``, level ERROR, with the traceback),
    counted, and kept in :attr:`failures` (the first ``keep`` of them), and the other observers
    are still told. The failing observer stays subscribed: a transient error (a full disk) must not
    silence it for the rest of the mission. Cost: one call per observer per notification.
    """

    def __init__(
        self, observers: Sequence[EnactorObserver | QueuedObserver] = (), *, keep: int = 100
    ) -> None:
        self._observers: list[EnactorObserver | QueuedObserver] = list(observers)
        self._keep = keep
        self._failures: list[ObserverFailure] = []
        self.failure_count = 0

    @property
    def observers(self) -> tuple[EnactorObserver | QueuedObserver, ...]:
        return tuple(self._observers)

    @property
    def failures(self) -> tuple[ObserverFailure, ...]:
        """The first ``keep`` failures, oldest first (:attr:`failure_count` counts them all)."""
        return tuple(self._failures)

    def add(self, observer: EnactorObserver | QueuedObserver) -> None:
        self._observers.append(observer)

    def __len__(self) -> int:
        return len(self._observers)

    def tell(self, message: Message) -> None:
        """Tell every observer about ``message`` (a queued one only gets it queued)."""
        for observer in self._observers:
            try:
                if isinstance(observer, QueuedObserver):
                    observer.offer(message)
                else:
                    deliver(observer, message)
            except Exception as error:  # an observer must never stop the robot
                self._failed(observer, _METHOD.get(message.kind, message.kind), error)

    def _failed(self, observer: object, method: str, error: Exception) -> None:
        self.failure_count += 1
        failure = ObserverFailure(
            type(observer).__name__, method, f"{type(error).__name__}: {error}"
        )
        if len(self._failures) < self._keep:
            self._failures.append(failure)
        _log.error("%s (the run goes on)", failure, exc_info=True)

    def _tell(self, method: str, *args: Any) -> None:
        for observer in self._observers:
            try:
                if isinstance(observer, QueuedObserver):
                    raise TypeError("a queued observer is told with tell(message)")
                call: Callable[..., None] = getattr(observer, method)
                call(*args)
            except Exception as error:  # an observer must never stop the robot
                self._failed(observer, method, error)

    def on_start(self, t: float, state: int) -> None:
        self._tell("on_start", t, state)

    def on_action(
        self, t: float, action: str, controllable: bool, state_before: int, state_after: int
    ) -> None:
        self._tell("on_action", t, action, controllable, state_before, state_after)

    def on_violation(self, t: float, event: str, state: int, reason: str) -> None:
        self._tell("on_violation", t, event, state, reason)

    def on_resume(self, t: float, state: int, redispatched: str | None) -> None:
        self._tell("on_resume", t, state, redispatched)

    def on_fault(self, t: float, fault: RuntimeFault) -> None:
        self._tell("on_fault", t, fault)

    def on_stop(self, t: float, status: str, reason: str) -> None:
        self._tell("on_stop", t, status, reason)


# ---- the trace log ---------------------------------------------------------------------------


class TraceLog(QuietObserver):
    """Writes the run as JSON Lines, one object per message, flushed line by line.

    The first line is a header, ``{"t": null, "kind": "trace", "schema": 2, ...}``
    (:data:`assured.telemetry.SCHEMA_VERSION`); every other line has ``t`` (seconds on the run's
    clock) and ``kind``:

    * ``{"kind": "start", "state": s}``
    * ``{"kind": "action", "action": a, "controllable": bool, "from": s, "to": s'}``
    * ``{"kind": "violation", "event": e, "state": s, "reason": text}``
    * ``{"kind": "pause", "state": s, "reason": text}``
    * ``{"kind": "resume", "state": s, "redispatched": a | null}``
    * ``{"kind": "fault", "reason": text, "fault": {"kind": k, "module": m, "detail": text}}``
    * ``{"kind": "stop", "status": text, "reason": text}``
    * telemetry, when the log is subscribed to the bus: ``pose``, ``wheels``, ``motion``,
      ``frame`` (see :mod:`assured.telemetry` for their fields)

    Each line is flushed to the operating system as soon as it is written, so the trace is
    complete up to the last message even if the process dies right after a fault. The file
    is opened (truncated) at construction and closed on ``on_stop`` when used as an observer,
    or by :meth:`close` (the rig closes it after the last telemetry).
    """

    def __init__(self, path: str | Path, *, note: str = "") -> None:
        self.path = Path(path)
        try:
            self._file: IO[str] | None = self.path.open("w", encoding="utf-8")
        except OSError as error:
            raise InputError(
                f"cannot write the trace log {self.path}: {error.strerror}; "
                "give a path in a writable directory"
            ) from None
        self.lines = 0
        #: why the log stopped being written (a full disk), or None while it is whole
        self.failure: str | None = None
        self.write(TraceHeader(math.nan, SCHEMA_VERSION, note=note).to_record())

    def write(self, record: Mapping[str, object]) -> None:
        """Append one record (a JSON object) as a line and flush it.

        A write error (a full disk) closes the log, keeps the reason in :attr:`failure` and
        raises :class:`~assured.errors.InputError`: the lines before it stay whole."""
        if self._file is None:
            raise ValueError(f"trace log {self.path} is closed")
        try:
            self._file.write(json.dumps(record, separators=(",", ":")) + "\n")
            self._file.flush()
        except OSError as error:
            self.failure = (f"cannot write the trace log {self.path}: {error.strerror} (after "
                            f"{self.lines} lines); free space on its file system or give "
                            "another output folder")
            with contextlib.suppress(OSError):
                self._file.close()
            self._file = None
            raise InputError(self.failure) from None
        self.lines += 1

    def record(self, message: Message) -> None:
        """Append ``message`` (what a bus subscription hands over); ignored once closed."""
        if self._file is not None:
            self.write(message.to_record())

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    @property
    def closed(self) -> bool:
        return self._file is None

    def __enter__(self) -> TraceLog:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    def on_start(self, t: float, state: int) -> None:
        self.record(RunStarted(t, state))

    def on_action(
        self, t: float, action: str, controllable: bool, state_before: int, state_after: int
    ) -> None:
        self.record(ActionTaken(t, action, controllable, state_before, state_after))

    def on_violation(self, t: float, event: str, state: int, reason: str) -> None:
        self.record(AssumptionViolated(t, event, state, reason))

    def on_pause(self, t: float, state: int, reason: str) -> None:
        self.record(RunPaused(t, state, reason))

    def on_resume(self, t: float, state: int, redispatched: str | None) -> None:
        self.record(RunResumed(t, state, redispatched))

    def on_fault(self, t: float, fault: RuntimeFault) -> None:
        self.record(FaultRaised(t, RuntimeFault.coerce(fault)))

    def on_stop(self, t: float, status: str, reason: str) -> None:
        self.record(RunStopped(t, str(status), reason))
        self.close()


def read_trace(path: str | Path) -> list[dict[str, Any]]:
    """The records of a :class:`TraceLog` file, in order.

    A last line cut short (the process died while writing it) is an error that names the line,
    as is any line that is not a JSON object with ``t`` and ``kind``.
    """
    file = Path(path)
    text = read_text(file, "the trace log")
    records: list[dict[str, Any]] = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as error:
            raise InputError(
                f"{file}:{number}:{error.colno}: not a JSON line ({error.msg})"
            ) from None
        if not isinstance(record, dict) or "t" not in record or "kind" not in record:
            raise InputError(
                f"{file}:{number}: not a trace record (expected an object with \"t\" and "
                "\"kind\", as written by assured.enactor.observers.TraceLog)"
            )
        if record["kind"] == "trace" and record.get("schema", SCHEMA_VERSION) > SCHEMA_VERSION:
            raise InputError(
                f"{file}:{number}: trace schema {record.get('schema')} is newer than this "
                f"version of assured reads ({SCHEMA_VERSION}); upgrade assured"
            )
        records.append(record)
    return records


def read_events(path: str | Path) -> list[Message]:
    """The typed messages of a trace file (:func:`read_trace`), the header included; records of
    kinds this version does not know are skipped."""
    messages = (message_from_record(record) for record in read_trace(path))
    return [message for message in messages if message is not None]


# ---- the live FLTL monitor -------------------------------------------------------------------


@dataclass(frozen=True)
class FormulaViolation:
    """Formula ``formula`` (its FLTL text) became violated by ``action``, the ``position``-th
    action of the run (0-based), at time ``t``."""

    t: float
    formula: str
    action: str
    position: int

    def __str__(self) -> str:
        return (
            f"t={self.t:.3f} s: action {self.action} (#{self.position}) violates {self.formula}"
        )


class LiveMonitor(QuietObserver):
    """Checks the run, action by action, against FLTL formulas (typically the mission's safety
    formulas, ``problem.safety`` with ``problem.fluent_map``).

    Each formula has a :class:`assured.planning.traces.ProgressionMonitor` (formula progression,
    Bacchus & Kabanza 1998), an oracle that shares no code with the synthesiser's monitors: it
    reports VIOLATED as soon as no continuation of the run can satisfy the formula (for the
    safety patterns of missions, at the very action that breaks it). A formula's first
    violation is recorded in :attr:`violations`; a monitor whose verdict is final (violated or
    satisfied) is no longer stepped. Cost per action: one progression step of each formula still
    undecided (bounded independently of the run's length; see ``ProgressionMonitor``).

    The monitor only watches: it does not stop the robot. Uncontrollable events count as actions
    of the run like the controllable ones; so a broken environment assumption that the Enactor
    reports as a violation is seen here too, if it breaks a formula.
    """

    def __init__(self, formulas: Sequence[Formula], fluents: Mapping[str, Fluent]) -> None:
        self._formulas = tuple(formulas)
        self._texts = tuple(str(formula) for formula in self._formulas)
        self._monitors = [ProgressionMonitor(formula, fluents) for formula in self._formulas]
        self._violations: list[FormulaViolation] = []
        self._position = 0

    @property
    def formulas(self) -> tuple[str, ...]:
        return self._texts

    @property
    def violations(self) -> tuple[FormulaViolation, ...]:
        """The first violation of each violated formula, in the order they happened."""
        return tuple(self._violations)

    @property
    def verdicts(self) -> dict[str, Verdict]:
        """The verdict on the run so far, by formula text."""
        return {text: m.verdict for text, m in zip(self._texts, self._monitors, strict=True)}

    @property
    def ok(self) -> bool:
        return not self._violations

    @property
    def actions_seen(self) -> int:
        return self._position

    def on_action(
        self, t: float, action: str, controllable: bool, state_before: int, state_after: int
    ) -> None:
        for text, monitor in zip(self._texts, self._monitors, strict=True):
            if monitor.verdict is not Verdict.UNDECIDED:
                continue
            if monitor.step(action) is Verdict.VIOLATED:
                self._violations.append(FormulaViolation(t, text, action, self._position))
                _log.warning("live monitor: %s", self._violations[-1])
        self._position += 1
