"""The Enactor (paper, Fig. "hybrid control architecture"): the plan interpreter and event queue.

The Enactor runs a synthesised controller, an :class:`~assured.planning.lts.LTS` in which every
state offers at most one controllable action. It keeps the controller's current state and, in
each :meth:`Enactor.poll`:

1. while the current state offers a controllable action, dispatches it to the hybrid module
   registered for it and advances the state (a controllable action happens at dispatch);
2. takes the uncontrollable events the hybrid modules reported (``emit`` may be called from any
   thread) and feeds them to the controller, in the order they were emitted, each followed by
   step 1: an event the current state accepts advances it; an event it does not accept breaks
   an assumption the controller was synthesised under, so every module is halted and the run
   is suspended (status VIOLATED) until :meth:`Enactor.resume` or :meth:`Enactor.abort`.

The Enactor knows hybrid modules only through :class:`~assured.hybrid.module.HybridModule` and a
:class:`ModuleRegistry` from action names to modules, keyed by the first part of the label
(``go`` for ``go.1.2``). Observers (the trace log, the live FLTL monitor, the dashboard) are told
about every step after the dispatches of the step, as typed messages
(:mod:`assured.telemetry`), which also go to the telemetry bus when one is given; an observer
wrapped in :class:`~assured.enactor.observers.QueuedObserver` (as the rig wraps every one) runs
on its own thread, so no observer ever delays the robot.

Two ways to drive it: a simulation calls :meth:`Enactor.tick` on its own clock (every module's
``update``, then ``poll``), deterministic and as fast as it likes; or :meth:`Enactor.start` runs
the same loop in a daemon thread that sleeps on a condition variable and wakes on each new event
or at the tick period, with no busy waiting.
"""

from __future__ import annotations

import enum
import threading
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from assured import config
from assured.clock import Clock
from assured.enactor.observers import EnactorObserver, ObserverList, QueuedObserver
from assured.errors import InputError
from assured.faults import FaultKind, RuntimeFault
from assured.hybrid.module import HybridModule
from assured.logs import package_logger
from assured.planning.automata.lts import LTS
from assured.telemetry import (
    ActionTaken,
    AssumptionViolated,
    FaultRaised,
    Message,
    RunPaused,
    RunResumed,
    RunStarted,
    RunStopped,
    TelemetryBus,
)

__all__ = [
    "ActionRecord",
    "Enactor",
    "EnactorStatus",
    "ModuleRegistry",
    "Violation",
    "label_prefix",
]

_log = package_logger(__name__)


class EnactorStatus(enum.StrEnum):
    """Where a run stands. READY, RUNNING, VIOLATED and PAUSED are live; the others are final."""

    READY = "ready"  # built, modules not yet set up
    RUNNING = "running"
    VIOLATED = "violated"  # an unexpected event suspended the run; resume() or abort()
    PAUSED = "paused"  # pause(): every module halted, the run suspended; resume() or abort()
    FAULT = "fault"  # a module reported a fault (or raised): everything halted
    STOPPED = "stopped"  # stop(): the run ended normally
    ABORTED = "aborted"  # abort(): the run was cut short, everything halted
    COMPLETED = "completed"  # the controller reached a state with no transition: the plan is over

    @property
    def finished(self) -> bool:
        return self not in (EnactorStatus.READY, EnactorStatus.RUNNING, EnactorStatus.VIOLATED,
                            EnactorStatus.PAUSED)

    @property
    def suspended(self) -> bool:
        """Live but waiting for :meth:`Enactor.resume` (a violation, or the operator's pause)."""
        return self in (EnactorStatus.VIOLATED, EnactorStatus.PAUSED)


@dataclass(frozen=True)
class ActionRecord:
    """One action of the run: at time ``t``, ``state_before --action--> state_after``."""

    t: float
    action: str
    controllable: bool
    state_before: int
    state_after: int


@dataclass(frozen=True)
class Violation:
    """An assumption violation: ``event`` arrived (emitted at ``t``) in controller ``state``."""

    t: float
    event: str
    state: int
    expected: tuple[str, ...]
    reason: str


def label_prefix(action: str) -> str:
    """The first part of a dotted label: ``go`` for ``go.1.2``, ``alert`` for ``alert.on``."""
    return action.split(".", 1)[0]


def module_name(module: object) -> str:
    name = getattr(module, "name", None)
    return name if isinstance(name, str) and name else type(module).__name__


class ModuleRegistry:
    """Which hybrid module carries out which action, by the first part of the action's label.

    Built from each module's ``prefixes``; a prefix claimed by two modules, or one that cannot
    be the first part of a label (empty, or with a dot), is an :class:`InputError`. Lookup is
    one dictionary access.
    """

    def __init__(self, modules: Sequence[HybridModule]) -> None:
        owners: dict[str, HybridModule] = {}
        for module in modules:
            if not isinstance(module, HybridModule):
                raise InputError(
                    f"{module_name(module)} is not a hybrid module: it needs prefixes, setup, "
                    "dispatch, update, halt and shutdown (assured.hybrid.module.HybridModule)"
                )
            prefixes = module.prefixes
            if isinstance(prefixes, str) or not all(isinstance(p, str) for p in prefixes):
                raise InputError(
                    f"hybrid module {module_name(module)}: prefixes must be a tuple of strings "
                    f"such as ('go',), not {prefixes!r}"
                )
            for prefix in prefixes:
                if not prefix or "." in prefix:
                    raise InputError(
                        f"hybrid module {module_name(module)}: prefix {prefix!r} is not the first "
                        "part of a label (write 'go' for go.1.2, without dots)"
                    )
                if prefix in owners and owners[prefix] is not module:
                    raise InputError(
                        f"prefix {prefix!r} is claimed by two hybrid modules, "
                        f"{module_name(owners[prefix])} and {module_name(module)}; "
                        "give each prefix to one module"
                    )
                owners[prefix] = module
        self._owners = owners
        unique: list[HybridModule] = []
        for module in modules:  # by identity: a module need not be hashable
            if not any(module is other for other in unique):
                unique.append(module)
        self.modules: tuple[HybridModule, ...] = tuple(unique)

    @property
    def prefixes(self) -> tuple[str, ...]:
        return tuple(sorted(self._owners))

    def module_for(self, action: str) -> HybridModule | None:
        return self._owners.get(label_prefix(action))

    def require(self, actions: Iterable[str]) -> dict[str, HybridModule]:
        """The module of each of ``actions``; an :class:`InputError` lists those with none."""
        found: dict[str, HybridModule] = {}
        missing: list[str] = []
        for action in sorted(actions):
            module = self.module_for(action)
            if module is None:
                missing.append(action)
            else:
                found[action] = module
        if missing:
            wanted = sorted({label_prefix(a) for a in missing})
            registered = ", ".join(self.prefixes) if self._owners else "none"
            raise InputError(
                f"no hybrid module for the controllable actions {', '.join(missing)} "
                f"(registered prefixes: {registered}); add a module whose prefixes include "
                f"{', '.join(repr(p) for p in wanted)}"
            )
        return found


_Move = tuple[str, int, HybridModule]  # the controllable action a state offers, target, module


class Enactor:
    """Runs ``controller`` with ``modules``, timing everything on ``clock``.

    Construction only checks and indexes (no module is touched): every controllable action of the
    controller must have a module (else :class:`InputError` naming the actions and the registered
    prefixes); every state must offer at most one controllable action and accept each event at
    most once. Indexing is O(|S| + |->|); afterwards an event costs one dictionary lookup and a
    dispatch one list access, whatever the controller's size.

    Lifecycle: :meth:`begin` sets the modules up (``setup(emit, fault)``) and reports the start;
    :meth:`poll` / :meth:`tick` advance the run (a first ``poll`` begins it if needed); or
    :meth:`start` does both in a thread. The run ends with :meth:`stop` (STOPPED), :meth:`abort`
    (ABORTED), a module fault (FAULT) or a controller state with no transition (COMPLETED); at
    the end every module is shut down and the observers are told ``on_stop``.

    Thread safety: :meth:`emit`, :meth:`fault`, :meth:`resume`, :meth:`abort` and :meth:`stop`
    may be called from any thread. Modules are only ever called from one thread at a time (the
    one that polls), so they need no locks of their own for the Enactor's sake.

    Examples
    --------
    A controller that switches the alert on and off, run with the Alert module on the simulated
    robot (a poll dispatches at most |S| + 1 controllable actions in a row):

    >>> from assured.clock import SimClock
    >>> from assured.hybrid.alert import AlertModule
    >>> from assured.planning.automata.lts import LTS
    >>> from assured.robot.sim import SimulatedRobot
    >>> blink = LTS.from_transitions([(0, "alert.on", 1), (1, "alert.off", 0)],
    ...                              controllable={"alert.on", "alert.off"})
    >>> robot = SimulatedRobot()
    >>> enactor = Enactor(blink, [AlertModule(robot)], SimClock())
    >>> enactor.tick()
    3
    >>> [record.action for record in enactor.history]
    ['alert.on', 'alert.off', 'alert.on']
    >>> robot.alert_on
    True
    >>> enactor.stop("done")
    >>> enactor.status, enactor.reason
    (<EnactorStatus.STOPPED: 'stopped'>, 'done')
    """

    def __init__(
        self,
        controller: LTS,
        modules: Sequence[HybridModule],
        clock: Clock,
        observers: Sequence[EnactorObserver | QueuedObserver] = (),
        *,
        bus: TelemetryBus | None = None,
    ) -> None:
        self.controller = controller
        self.clock = clock
        self.bus = bus
        self.registry = ModuleRegistry(modules)
        self.modules = self.registry.modules
        self.observers = ObserverList(observers)
        owner = self.registry.require(controller.controllable)
        self._moves, self._accepts = _index(controller, owner)
        # a run of more consecutive controllable actions than states must go round a cycle of
        # controllable actions only; the rest is left to the next poll so that poll always returns
        self._dispatch_budget = controller.num_states + 1

        self._status = EnactorStatus.READY
        self._state = controller.initial
        self._reason = ""
        self._fault: RuntimeFault | None = None
        self._violation: Violation | None = None
        self._history: list[ActionRecord] = []

        # what other threads hand to the polling thread, guarded by _wake's lock
        self._wake = threading.Condition(threading.Lock())
        self._events: deque[tuple[str, float]] = deque()
        self._faults: list[RuntimeFault] = []
        self._requests: list[tuple[str, str]] = []  # (resume | abort | stop, reason)

        self._poll_lock = threading.RLock()
        self._polling = False
        self._notes: list[Message] = []
        self._thread: threading.Thread | None = None
        self._period_s = config.ENACTOR_TICK_S

    # -- what the run looks like ---------------------------------------------------------------
    @property
    def status(self) -> EnactorStatus:
        return self._status

    @property
    def state(self) -> int:
        """The controller's current state."""
        return self._state

    @property
    def reason(self) -> str:
        """Why the run is suspended or over ('' while it runs normally)."""
        return self._reason

    @property
    def fault_info(self) -> RuntimeFault | None:
        """The runtime fault that ended the run (status FAULT), or None."""
        return self._fault

    @property
    def violation(self) -> Violation | None:
        """The last assumption violation, until the run is resumed (kept when the run ends)."""
        return self._violation

    @property
    def history(self) -> tuple[ActionRecord, ...]:
        """Every action of the run so far, with its time, in order."""
        return tuple(self._history)

    def history_since(self, start: int) -> tuple[ActionRecord, ...]:
        """The actions from the ``start``-th on (a watcher reads only what is new: O(new))."""
        return tuple(self._history[start:])

    @property
    def expected(self) -> tuple[str, ...]:
        """The events the current state accepts, sorted."""
        return tuple(sorted(self._accepts[self._state]))

    @property
    def offered(self) -> str | None:
        """The controllable action the current state offers, if any."""
        move = self._moves[self._state]
        return move[0] if move is not None else None

    @property
    def running_in_thread(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    # -- what modules (and tests, and the simulation) call -------------------------------------
    def emit(self, event: str, t: float | None = None) -> None:
        """Queue uncontrollable ``event`` (from any thread); it is stamped with ``t``, by default
        the clock's time now, and handled by the next poll. Events after the run is over are
        ignored."""
        if t is None:
            t = self.clock.now()
        with self._wake:
            if not self._status.finished:
                self._events.append((event, t))
                self._wake.notify()

    def fault(self, fault: RuntimeFault | str) -> None:
        """Report a runtime fault (from any thread): the next poll halts every module and ends
        the run with status FAULT and the fault's detail as reason. A bare string is taken as
        an ``other`` fault."""
        with self._wake:
            if not self._status.finished:
                self._faults.append(RuntimeFault.coerce(fault, "enactor"))
                self._wake.notify()

    # -- lifecycle -------------------------------------------------------------------------------
    def begin(self) -> None:
        """Set every module up (``setup(emit, fault)``, in order) and report the start.

        A module whose ``setup`` raises ends the run at once with status FAULT (the modules set up
        before it are halted and shut down). Calling ``begin`` again does nothing.
        """
        with self._poll_lock:
            if self._status is not EnactorStatus.READY:
                return
            self._status = EnactorStatus.RUNNING
            ready: list[HybridModule] = []
            for module in self.modules:
                try:
                    module.setup(self.emit, self.fault)
                except Exception as error:
                    fault = RuntimeFault(FaultKind.SETUP, module_name(module), (
                        f"setup of hybrid module {module_name(module)} failed: "
                        f"{type(error).__name__}: {error}"
                    ))
                    _log.error("%s", fault, exc_info=True)
                    self._note(RunStarted(self.clock.now(), self._state))
                    self._end_with_fault(fault, ready)
                    self._flush_notes()
                    return
                ready.append(module)
            self._note(RunStarted(self.clock.now(), self._state))
            self._flush_notes()

    def tick(self, now: float | None = None) -> int:
        """One step of the loop at time ``now`` (default: the clock's): every module's
        ``update(now)``, in order, then :meth:`poll`. Returns what ``poll`` returns."""
        with self._poll_lock:
            if self._status is EnactorStatus.READY:
                self.begin()
            if self._status in (EnactorStatus.RUNNING, EnactorStatus.VIOLATED,
                                EnactorStatus.PAUSED):
                at = self.clock.now() if now is None else now
                for module in self.modules:
                    try:
                        module.update(at)
                    except Exception as error:
                        self._module_raised(module, f"update({at})", error)
                        break
            return self.poll()

    def poll(self) -> int:
        """Dispatch what the controller offers, then handle every event queued so far, each
        followed by the controllable actions it enables (a state that offers a controllable action
        is the controller's turn: its action comes before the next event is read).

        Deterministic and non-blocking: it reads the events that were queued when it was called
        (events emitted meanwhile, e.g. by a module inside ``dispatch``, wait for the next poll),
        and dispatches at most |S| + 1 controllable actions in a row. Requests (``stop``,
        ``abort``, ``resume``) and faults are handled first and again at the end. Returns the
        number of actions (events accepted plus actions dispatched). A call made while this
        thread is already polling (from a module or an observer) returns 0 and leaves the work
        to the outer poll. Cost: O(events + dispatches), each O(1) besides the module's own work.
        """
        with self._poll_lock:
            if self._polling:
                return 0
            self._polling = True
            try:
                if self._status is EnactorStatus.READY:
                    self.begin()
                self._handle_control()
                with self._wake:
                    waiting = len(self._events)
                done = 0
                if self._status is EnactorStatus.RUNNING:
                    done += self._dispatch_offered()
                if self._status is EnactorStatus.RUNNING:
                    done += self._take_events(waiting)
                self._handle_control()
                if self._status is EnactorStatus.RUNNING and self._at_plan_end():
                    self._finish(EnactorStatus.COMPLETED, (
                        f"the controller reached state {self._state}, which has no transition: "
                        "the plan is over"
                    ))
                return done
            finally:
                # a request an observer makes while being told waits for the next poll
                self._flush_notes()
                self._polling = False

    def pause(self, reason: str = "paused by the operator") -> None:
        """Suspend the run (status PAUSED): halt every module (the motors stop) and keep the
        controller's state; events heard meanwhile wait. :meth:`resume` goes on as after a
        violation (the interrupted move is dispatched again), :meth:`abort` or :meth:`stop` end
        the run. Does nothing unless the run is RUNNING. Takes effect at the next poll (at once
        when no loop thread runs)."""
        self._request("pause", reason)

    def resume(self) -> None:
        """Go on after an assumption violation or a pause: drop the unexpected event (after a
        violation) and continue from the current controller state. If that state offers a
        controllable action it is dispatched; if it is waiting for the outcome of the last
        controllable action (the halted motion) and that outcome is not the next event queued,
        the action is dispatched again to its module.
        Events heard while suspended are then handled in order.
        Every module that has a ``resume()`` method is told first (a halted module takes
        dispatches again). Does nothing unless the status is VIOLATED or PAUSED. Takes effect at
        the next poll (at once when no loop thread runs)."""
        self._request("resume", "")

    def abort(self, reason: str = "aborted by the operator") -> None:
        """End the run now: halt every module (again, if a violation already halted them), shut
        them down, status ABORTED with ``reason``."""
        self._request("abort", reason)

    def stop(self, reason: str = "stopped by the operator") -> None:
        """End the run normally: shut every module down, status STOPPED with ``reason``."""
        self._request("stop", reason)

    # -- threaded mode ---------------------------------------------------------------------------
    def start(self, period_s: float = config.ENACTOR_TICK_S) -> None:
        """Run the loop in a daemon thread: :meth:`tick` every ``period_s`` seconds of the clock,
        and :meth:`poll` as soon as an event, a fault or a request arrives.

        The thread waits on a condition variable (``threading.Condition.wait`` with the time left
        to the next tick as timeout), so it uses no CPU while nothing happens. Modules are set up
        here, in the calling thread, so a setup fault is visible as soon as this returns. End it
        with :meth:`stop` (or :meth:`abort`) and :meth:`join`.
        """
        if not period_s > 0:
            raise InputError(f"the Enactor's tick period must be positive, not {period_s} s")
        if self._thread is not None:
            raise RuntimeError("this Enactor's loop thread was already started")
        self._period_s = period_s
        self.begin()
        if self._status.finished:
            return
        self._thread = threading.Thread(
            target=self._loop, name=f"enactor-{self.controller.name}", daemon=True
        )
        self._thread.start()

    def join(self, timeout: float | None = None) -> bool:
        """Wait up to ``timeout`` seconds for the loop thread to end; True when it has ended (or
        was never started)."""
        thread = self._thread
        if thread is None:
            return True
        thread.join(timeout)
        return not thread.is_alive()

    def _loop(self) -> None:
        try:
            next_tick = self.clock.now()
            while not self._status.finished:
                now = self.clock.now()
                if now >= next_tick:
                    self.tick(now)
                    next_tick += self._period_s
                    if next_tick <= now:  # fell behind: skip the missed ticks
                        next_tick = now + self._period_s
                else:
                    self.poll()
                with self._wake:
                    if self._status.finished or self._has_work():
                        continue
                    timeout = next_tick - self.clock.now()
                    if timeout > 0:
                        self._wake.wait(timeout)
        except BaseException as error:  # a bug in the loop must still stop the robot
            _log.critical("the Enactor's loop failed", exc_info=True)
            with self._poll_lock:
                if not self._status.finished:
                    self._end_with_fault(RuntimeFault(
                        FaultKind.OTHER, "enactor",
                        f"the Enactor's loop failed: {type(error).__name__}: {error}",
                    ), self.modules)
                    self._flush_notes()

    def _has_work(self) -> bool:
        """Something for the loop to do right away (called with ``_wake`` held). Events heard
        while the run is suspended wait for ``resume``, so they do not count then."""
        if self._faults or self._requests:
            return True
        if self._status is not EnactorStatus.RUNNING:
            return False
        return bool(self._events) or self._moves[self._state] is not None

    # -- inside poll -----------------------------------------------------------------------------
    def _request(self, kind: str, reason: str) -> None:
        # READY never comes back once left, so only a READY run needs the poll lock here (a
        # running loop thread may hold it for a whole poll)
        if self._status is EnactorStatus.READY:
            with self._poll_lock:
                if self._status is EnactorStatus.READY:
                    # never begun: nothing to halt or shut down, and no module is set up now
                    if kind in ("stop", "abort"):
                        status = (
                            EnactorStatus.STOPPED if kind == "stop" else EnactorStatus.ABORTED
                        )
                        self._finish(status, reason, ())
                        self._flush_notes()
                    return
        with self._wake:
            self._requests.append((kind, reason))
            self._wake.notify()
        on_loop_thread = self._thread is not None and threading.current_thread() is self._thread
        if not self.running_in_thread and not on_loop_thread:
            self.poll()

    def _handle_control(self) -> None:
        with self._wake:
            faults, self._faults = self._faults, []
            requests, self._requests = self._requests, []
        if self._status.finished:
            return
        if faults:
            self._end_with_fault(faults[0], self.modules)
            for later in faults[1:]:
                _log.error("further fault (the run ends with the first one): %s", later)
            return
        for kind, reason in requests:
            if self._status.finished:
                break
            if kind == "stop":
                self._finish(EnactorStatus.STOPPED, reason)
            elif kind == "abort":
                if not self._status.suspended:
                    self._halt_all(reason)
                self._finish(EnactorStatus.ABORTED, reason)
            elif kind == "pause" and self._status is EnactorStatus.RUNNING:
                self._status = EnactorStatus.PAUSED
                self._reason = reason
                _log.warning("run paused: %s", reason)
                self._halt_all(reason)
                self._note(RunPaused(self.clock.now(), self._state, reason))
            elif kind == "resume" and self._status.suspended:
                self._resume_now()

    def _resume_now(self) -> None:
        for part in self.modules:
            resume = getattr(part, "resume", None)
            if callable(resume):
                try:
                    resume()
                except Exception as error:
                    self._module_raised(part, "resume()", error)
        self._status = EnactorStatus.RUNNING
        self._violation = None
        self._reason = ""
        redispatched: str | None = None
        with self._wake:
            # the outcome the state waits for may have arrived while the run was suspended
            arrived = bool(self._events) and self._events[0][0] in self._accepts[self._state]
        if self._moves[self._state] is None and self._history and not arrived:
            last = self._history[-1]
            if last.controllable and last.state_after == self._state:
                module = self.registry.module_for(last.action)
                assert module is not None  # every controllable action has one (checked at init)
                try:
                    module.dispatch(last.action)
                    redispatched = last.action
                except Exception as error:
                    self._module_raised(module, f"dispatch({last.action})", error)
        self._note(RunResumed(self.clock.now(), self._state, redispatched))

    def _take_events(self, waiting: int) -> int:
        """Handle the first ``waiting`` queued events (fewer if the run stops meanwhile)."""
        accepted = 0
        for _ in range(waiting):
            if self._status is not EnactorStatus.RUNNING or self._faults:
                break
            with self._wake:
                event, t = self._events.popleft()
            target = self._accepts[self._state].get(event)
            if target is None:
                self._violate(event, t)
                break
            self._record(t, event, False, target)
            # a state that offers a controllable action is the controller's turn: take it before
            # reading the next event (in the game the environment waits for it)
            accepted += 1 + self._dispatch_offered()
        return accepted

    def _dispatch_offered(self) -> int:
        dispatched = 0
        while (
            dispatched < self._dispatch_budget
            and self._status is EnactorStatus.RUNNING
            and not self._faults
            and not self._requests
        ):
            move = self._moves[self._state]
            if move is None:
                break
            action, target, module = move
            t = self.clock.now()
            try:
                module.dispatch(action)
            except Exception as error:
                self._module_raised(module, f"dispatch({action})", error)
                break
            self._record(t, action, True, target)
            dispatched += 1
        return dispatched

    def _record(self, t: float, action: str, controllable: bool, target: int) -> None:
        before = self._state
        self._state = target
        self._history.append(ActionRecord(t, action, controllable, before, target))
        self._note(ActionTaken(t, action, controllable, before, target))

    def _violate(self, event: str, t: float) -> None:
        expected = tuple(sorted(self._accepts[self._state]))
        if not expected:
            wanted = "no event"
        elif len(expected) == 1:
            wanted = expected[0]
        else:
            wanted = "one of " + ", ".join(expected)
        reason = f"unexpected event {event} in controller state {self._state} (expected {wanted})"
        self._status = EnactorStatus.VIOLATED
        self._reason = reason
        self._violation = Violation(t, event, self._state, expected, reason)
        _log.warning("assumption violation: %s", reason)
        self._halt_all(reason)
        self._note(AssumptionViolated(t, event, self._state, reason))

    def _module_raised(self, module: HybridModule, call: str, error: Exception) -> None:
        _log.error("hybrid module %s raised in %s", module_name(module), call, exc_info=True)
        with self._wake:
            self._faults.append(RuntimeFault(
                FaultKind.MODULE_ERROR, module_name(module),
                f"hybrid module {module_name(module)} raised {type(error).__name__} in "
                f"{call}: {error}",
            ))

    def _end_with_fault(self, fault: RuntimeFault, modules: Sequence[HybridModule]) -> None:
        # the motors first: every module is halted before anyone is told
        self._status = EnactorStatus.FAULT
        self._fault = fault
        self._halt_all(fault.detail, modules)
        self._note(FaultRaised(self.clock.now(), fault))
        self._finish(EnactorStatus.FAULT, fault.detail, modules)

    def _halt_all(self, reason: str, modules: Sequence[HybridModule] | None = None) -> None:
        for module in self.modules if modules is None else modules:
            try:
                module.halt(reason)
            except Exception:  # halt the others whatever this one does
                _log.error("hybrid module %s raised in halt", module_name(module), exc_info=True)

    def _finish(
        self, status: EnactorStatus, reason: str, modules: Sequence[HybridModule] | None = None
    ) -> None:
        self._status = status
        self._reason = reason
        with self._wake:
            self._events.clear()
            self._wake.notify_all()
        for module in self.modules if modules is None else modules:
            try:
                module.shutdown()
            except Exception:
                _log.error(
                    "hybrid module %s raised in shutdown", module_name(module), exc_info=True
                )
        self._note(RunStopped(self.clock.now(), str(status), reason))

    def _at_plan_end(self) -> bool:
        return self._moves[self._state] is None and not self._accepts[self._state]

    def _note(self, message: Message) -> None:
        self._notes.append(message)

    def _flush_notes(self) -> None:
        # observers hear about a poll's steps after its dispatches: they never delay the robot
        while self._notes:
            notes, self._notes = self._notes, []
            for message in notes:
                self.observers.tell(message)
                if self.bus is not None:
                    self.bus.publish(message)


def _index(
    controller: LTS, owner: dict[str, HybridModule]
) -> tuple[list[_Move | None], list[dict[str, int]]]:
    """For each state, the controllable action it offers (with target and module) and the
    events it accepts (event -> target). O(|S| + |->|). Refuses a state offering two
    controllable actions, or accepting an event twice (the Enactor follows one plan)."""
    offsets, act, dst = controller.csr
    actions = controller.actions
    controllable = controller.controllable_mask.tolist()
    moves: list[_Move | None] = [None] * controller.num_states
    accepts: list[dict[str, int]] = [{} for _ in range(controller.num_states)]
    bounds = offsets.tolist()
    act_list, dst_list = act.tolist(), dst.tolist()
    for state in range(controller.num_states):
        offered: dict[str, int] = {}
        for k in range(bounds[state], bounds[state + 1]):
            name, target = actions[act_list[k]], dst_list[k]
            seen = offered if controllable[act_list[k]] else accepts[state]
            if seen.get(name, target) != target:
                raise InputError(
                    f"controller {controller.name}: state {state} goes to two states on "
                    f"{name} ({seen[name]} and {target}); the Enactor needs a deterministic "
                    "controller, as 'assured synth' writes"
                )
            seen[name] = target
        for name, target in offered.items():
            moves[state] = (name, target, owner[name])
        if len(offered) > 1:
            raise InputError(
                f"controller {controller.name}: state {state} offers {len(offered)} "
                f"controllable actions ({', '.join(sorted(offered))}); the Enactor needs at most "
                "one per state (a deterministic plan, as 'assured synth' writes)"
            )
    return moves, accepts
