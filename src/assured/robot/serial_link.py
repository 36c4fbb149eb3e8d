"""The host end of the serial link to the Arduino (paper, Sect. "Robot": the onboard computer
sends wheel and alert commands to the Arduino over USB serial), on pyserial.

:class:`SerialLink` opens the port, waits for the firmware's hello (the UNO resets when the port
opens), checks the protocol version, configures the watchdog and the dead band, and then runs
one I/O thread that reads every frame, keeps the latest :class:`Status`, sends the heartbeat,
re-sends unacknowledged commands (with a fresh sequence number: the firmware ignores a frame
whose number it has seen), and watches the link. What it finds goes into :attr:`fault` as a typed
:class:`RuntimeFault`, latched until the link is opened again:

* ``LOST_LINK``: the port closed or failed (a USB cable pulled), no valid frame for
  ``link_timeout_s`` (a board hung or off; garbage on the line), or the board restarted;
* ``WATCHDOG``: the firmware cut the motors because wheel commands stopped coming;
* ``LOW_SUPPLY``: the battery (where the divider is wired) is below ``low_supply_mv``.

After a lost port the thread tries to open it again every ``reconnect_s`` (a board plugged
back in); the fault stays latched until :meth:`SerialLink.open` is called again.
"""

from __future__ import annotations

import contextlib
import errno
import os
import select
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from assured import config
from assured.errors import ProtocolVersionError, RobotLinkError
from assured.faults import FaultKind, RuntimeFault
from assured.logs import package_logger
from assured.robot.params import RobotParams
from assured.robot.serial_protocol import (
    PROTOCOL_VERSION,
    SUPPLY_NOT_WIRED,
    FrameDecoder,
    FrameType,
    Hello,
    Result,
    Status,
    config_payload,
    encode_frame,
)

log = package_logger(__name__)
MODULE = "robot"


@dataclass(frozen=True)
class SerialConfig:
    """Settings of the serial link; every default comes from :mod:`assured.config`."""

    baud: int = config.SERIAL_BAUD
    watchdog_ms: int = config.WATCHDOG_MS
    #: the firmware's dead-band compensation, as a duty (the simulated robot's dead band)
    dead_band: float = field(default_factory=lambda: RobotParams().dead_band)
    boot_wait_s: float = config.SERIAL_BOOT_WAIT_S
    heartbeat_s: float = config.SERIAL_HEARTBEAT_S
    link_timeout_s: float = config.SERIAL_LINK_TIMEOUT_S
    ack_timeout_s: float = config.SERIAL_ACK_TIMEOUT_S
    retries: int = config.SERIAL_RETRIES
    reconnect_s: float = config.SERIAL_RECONNECT_S
    low_supply_mv: int = config.LOW_SUPPLY_MV


def _serial() -> Any:
    try:
        import serial
    except ImportError as error:  # pragma: no cover - pyserial is a dependency
        raise RobotLinkError("the serial robot needs pyserial: pip install pyserial") from error
    return serial


def open_port(port: str, baud: int) -> Any:
    """Open ``port`` exclusively (pyserial raises DTR, which resets an UNO), or raise a
    :class:`RobotLinkError` that says what is wrong: missing, busy, not permitted."""
    serial = _serial()
    try:
        return serial.Serial(port, baud, timeout=0.01, write_timeout=0.5, exclusive=True)
    except serial.SerialException as error:
        code = getattr(error, "errno", None)
        text = str(error)
        if code == errno.ENOENT or "No such file" in text:
            raise RobotLinkError(
                f"no serial port {port}: is the Arduino plugged in? (list the ports with "
                "`ls /dev/ttyACM* /dev/ttyUSB*`)"
            ) from None
        if code in (errno.EBUSY, errno.EAGAIN) or "lock" in text.lower() or "busy" in text.lower():
            raise RobotLinkError(
                f"the serial port {port} is busy: another program has it open (a serial monitor, "
                "another assured run); close it and try again"
            ) from None
        if code == errno.EACCES or "Permission" in text:
            raise RobotLinkError(
                f"no permission to open {port}: add yourself to the group that owns it "
                "(usually `sudo usermod -aG dialout $USER`, then log in again)"
            ) from None
        raise RobotLinkError(f"cannot open the serial port {port}: {text}") from None


#: How long one read of the I/O thread waits for a first byte (its period on a quiet line).
READ_WAIT_S = 0.01
#: The most one read takes from the port: more than the firmware's whole reply buffer.
READ_SIZE = 4096
#: How long a write may wait for room in the port's output buffer before the link is lost.
WRITE_TIMEOUT_S = 0.5


def read_available(port: Any, wait_s: float) -> bytes:
    """Whatever the port holds now, waiting at most ``wait_s`` for the first byte: one
    ``select`` and one ``read`` on its descriptor (pyserial's ``read(in_waiting)`` costs an
    ioctl, a select per call and its timeout bookkeeping on every command). Raises OSError when
    the port failed (a pty whose other end closed reads EIO)."""
    if not wait_readable(port, wait_s):
        return b""
    try:
        data = os.read(port.fileno(), READ_SIZE)
    except BlockingIOError:  # another reader took the bytes first
        return b""
    if not data:  # readable but empty: the device went away
        raise OSError(errno.EIO, "the port reports data but reads none (device gone?)")
    return data


def wait_readable(port: Any, wait_s: float) -> bool:
    """Whether the port has bytes to read within ``wait_s``."""
    return bool(select.select((port.fileno(),), (), (), wait_s)[0])


def write_all(port: Any, data: bytes, timeout_s: float = WRITE_TIMEOUT_S) -> None:
    """Write ``data`` to the port's (non-blocking) descriptor, waiting for room at most
    ``timeout_s`` in all; raises OSError (``ETIMEDOUT``) when the line does not drain."""
    descriptor = port.fileno()
    view = memoryview(data)
    deadline: float | None = None
    while view:
        try:
            view = view[os.write(descriptor, view):]
        except BlockingIOError:
            now = time.monotonic()
            deadline = deadline if deadline is not None else now + timeout_s
            if now >= deadline or not select.select((), (descriptor,), (), deadline - now)[1]:
                raise OSError(errno.ETIMEDOUT, f"the port took no byte for {timeout_s} s") \
                    from None


class SerialLink:
    """One connection to the firmware: see the module docstring."""

    def __init__(self, port: str, settings: SerialConfig | None = None) -> None:
        self.port = port
        self.settings = settings if settings is not None else SerialConfig()
        self._serial: Any = None
        self._lock = threading.Lock()  # sequence numbers and writes
        self._read_lock = threading.Lock()  # reading the port and handling what it gave
        self._changed = threading.Condition()
        self._decoder = FrameDecoder()
        self._seq = 0
        self._status: Status | None = None
        #: the latest acknowledgement of each sequence number, with when it was read
        #: (``time.perf_counter``)
        self._acks: dict[int, tuple[Status, float]] = {}
        self._hello: Hello | None = None
        self._fault: RuntimeFault | None = None
        self._pending: tuple[int, int, bytes, float, int] | None = None  # seq, type, payload...
        self._desired_alert = False
        self._desired_stopped = False
        self._trips_at_open = 0
        self._last_frame_s = 0.0
        self._last_sent_s = 0.0
        #: when the oldest frame sent since the last frame received went out (None: all
        #: answered); the link is lost only when the firmware leaves a frame unanswered, so a
        #: host too busy to ping for a while is not mistaken for a dead board
        self._unanswered_since: float | None = None
        self._bad_at_last_frame = 0
        self._bytes_in = 0
        self._thread: threading.Thread | None = None
        self._running = False
        self.on_status: Callable[[Status], None] | None = None

    # -- lifecycle ----------------------------------------------------------------------------
    def open(self, *, stopped: bool = False, alert: bool = False) -> Hello:
        """Open the port, shake hands and start the I/O thread; the firmware is left with
        zero wheels and the given stop latch and alert. Raises :class:`RobotLinkError`."""
        self.close()
        self._desired_stopped = stopped
        self._desired_alert = alert
        self._fault = None
        hello = self._connect()
        self._running = True
        self._thread = threading.Thread(target=self._run, name=f"serial {self.port}",
                                        daemon=True)
        self._thread.start()
        return hello

    def close(self) -> None:
        """Stop the I/O thread and close the port. Idempotent."""
        self._running = False
        thread, self._thread = self._thread, None
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=2.0)
        self._close_port()

    @property
    def connected(self) -> bool:
        return self._serial is not None

    @property
    def status(self) -> Status | None:
        return self._status

    @property
    def hello(self) -> Hello | None:
        return self._hello

    @property
    def bad_frames(self) -> int:
        """Frames from the firmware dropped for a bad CRC or length since the port opened."""
        return self._decoder.bad_frames

    @property
    def fault(self) -> RuntimeFault | None:
        return self._fault

    # -- commands -----------------------------------------------------------------------------
    def send(self, frame_type: FrameType, payload: bytes = b"", *, track: bool = True) -> int:
        """Send one frame (a no-op when the port is not open); returns its sequence number.
        A tracked frame is re-sent when its acknowledgement does not come in time."""
        with self._lock:
            return self._send_locked(frame_type, payload, track)

    def _send_locked(self, frame_type: int, payload: bytes, track: bool, attempts: int = 0) -> int:
        self._seq = (self._seq + 1) & 0xFF
        seq = self._seq
        self._acks.pop(seq, None)
        if track:
            self._pending = (seq, int(frame_type), payload, time.monotonic(), attempts)
        self._write(encode_frame(frame_type, seq, payload))
        return seq

    def request(self, frame_type: FrameType, payload: bytes = b"",
                timeout_s: float = 0.5) -> Status | None:
        """Send a frame and wait (at most ``timeout_s``) for the status that acknowledges it."""
        timed = self.request_timed(frame_type, payload, timeout_s)
        return timed[0] if timed is not None else None

    def request_timed(self, frame_type: FrameType, payload: bytes = b"",
                      timeout_s: float = 0.5) -> tuple[Status, float, float] | None:
        """:meth:`request`, with when the frame went out and when its acknowledgement was read
        off the port (``time.perf_counter``): the link's own round trip, before the I/O thread
        hands the status to the caller."""
        sent_s = time.perf_counter()
        seq = self.send(frame_type, payload)
        deadline = time.monotonic() + timeout_s
        while True:
            acked = self._acks.get(seq)
            if acked is not None and acked[0].ack_type == frame_type:
                return acked[0], sent_s, acked[1]
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            port = self._serial
            if port is None or not self._running:  # reconnecting: the I/O thread tells
                with self._changed:
                    self._changed.wait(min(remaining, READ_WAIT_S))
                continue
            # read the answer here rather than wait for the I/O thread to hand it over: one
            # thread fewer to wake (and to get a core for) on every round trip
            with self._read_lock:
                if self._serial is port and seq not in self._acks:
                    self._receive(port, min(remaining, READ_WAIT_S))

    def wait_for_status(self, timeout_s: float) -> None:
        """Block until the next status arrives or ``timeout_s`` passes."""
        with self._changed:
            self._changed.wait(timeout_s)

    def want(self, *, alert: bool | None = None, stopped: bool | None = None,
             send: bool = True) -> None:
        """What the firmware's alert and stop latch should be; sent now (when ``send`` and the
        port is open), and again by the I/O thread until the status agrees (both are
        idempotent). Under the write lock, so a re-send never overtakes a newer wish."""
        with self._lock:
            if alert is not None:
                self._desired_alert = alert
                if send:
                    self._send_locked(FrameType.SET_ALERT, bytes((int(alert),)), True)
            if stopped is not None:
                self._desired_stopped = stopped
                if send:
                    self._send_locked(FrameType.STOP if stopped else FrameType.RESUME, b"", True)

    def write_raw(self, data: bytes) -> None:
        """Bytes straight onto the line (fault injection: garbage)."""
        with self._lock:
            self._write(data)

    # -- internals ----------------------------------------------------------------------------
    def _write(self, data: bytes) -> None:
        port = self._serial
        if port is None:
            return
        try:
            write_all(port, data)
            self._last_sent_s = time.monotonic()
            if self._unanswered_since is None:
                self._unanswered_since = self._last_sent_s
        except Exception as error:  # serial.SerialException, OSError, termios.error
            self._lost(f"writing to {self.port} failed ({error}): the port closed or the cable "
                       "is unplugged")

    def _close_port(self) -> None:
        port, self._serial = self._serial, None
        if port is not None:
            with contextlib.suppress(Exception):
                port.close()

    def _lost(self, detail: str) -> None:
        self._latch(RuntimeFault(FaultKind.LOST_LINK, MODULE, detail))
        self._close_port()

    def _latch(self, fault: RuntimeFault) -> None:
        if self._fault is None:
            self._fault = fault
            log.warning("%s: %s", self.port, fault)
        with self._changed:
            self._changed.notify_all()

    def _read_frames(self, port: Any, wait_s: float = READ_WAIT_S) -> list[tuple[int, bytes]]:
        data = read_available(port, wait_s)
        if not data:
            return []
        self._bytes_in += len(data)
        return [(frame.type, frame.payload) for frame in self._decoder.feed(data)]

    def _connect(self) -> Hello:
        """Open the port and shake hands (in the caller's thread; the I/O thread is not
        running): wait for the hello of a board that resets on open, then ask for one."""
        settings = self.settings
        port = open_port(self.port, settings.baud)
        self._decoder = FrameDecoder()
        try:
            with contextlib.suppress(Exception):
                port.reset_input_buffer()
            self._bytes_in = 0
            hello: Hello | None = None
            boot_deadline = time.monotonic() + settings.boot_wait_s
            # 1. the firmware greets once it has booted (the UNO resets on open)
            while hello is None and time.monotonic() < boot_deadline:
                for frame_type, payload in self._read_frames(port):
                    if frame_type == FrameType.HELLO:
                        hello = Hello.parse(payload)
            # 2. a hello request starts our sequence window (and wakes a board with no reset)
            hello = self._ask_hello(port) or hello
            received = self._bytes_in
            if hello is None:
                if received or self._decoder.bad_frames:
                    raise RobotLinkError(
                        f"{self.port} answers, but not in the assured protocol ({received} bytes, "
                        f"no valid frame): another firmware, or a baud rate other than "
                        f"{settings.baud}? Upload firmware/assured_robot (docs/hardware.md)"
                    )
                raise RobotLinkError(
                    f"no answer from {self.port} within {settings.boot_wait_s + 0.5:.1f} s: is "
                    "the assured firmware uploaded (firmware/assured_robot) and the board powered?"
                )
            if hello.version != PROTOCOL_VERSION:
                raise ProtocolVersionError(
                    f"the firmware on {self.port} speaks protocol version {hello.version}, this "
                    f"assured speaks version {PROTOCOL_VERSION}: upload firmware/assured_robot "
                    "from this checkout"
                )
            self._hello = hello
            self._serial = port
            self._status = None
            self._last_frame_s = time.monotonic()
            self._unanswered_since = None
            self._bad_at_last_frame = 0
            self._configure()
        except BaseException:
            self._serial = None
            with contextlib.suppress(Exception):
                port.close()
            raise
        return hello

    def _ask_hello(self, port: Any) -> Hello | None:
        for _ in range(max(1, self.settings.retries)):
            with self._lock:
                self._seq = (self._seq + 1) & 0xFF
                write_all(port, encode_frame(FrameType.HELLO_REQUEST, self._seq))
            deadline = time.monotonic() + 0.2
            while time.monotonic() < deadline:
                for frame_type, payload in self._read_frames(port):
                    if frame_type == FrameType.HELLO:
                        return Hello.parse(payload)
        return None

    def _exchange(self, frame_type: FrameType, payload: bytes = b"") -> Status:
        """One command and its acknowledgement, read synchronously (handshake only)."""
        port = self._serial
        for _ in range(max(1, self.settings.retries)):
            with self._lock:
                self._seq = (self._seq + 1) & 0xFF
                seq = self._seq
                write_all(port, encode_frame(frame_type, seq, payload))
            deadline = time.monotonic() + 0.2
            while time.monotonic() < deadline:
                for got_type, got_payload in self._read_frames(port):
                    status = Status.parse(got_payload) if got_type == FrameType.STATUS else None
                    if status is not None:
                        self._status = status
                        if status.ack_seq == seq and status.ack_type == frame_type:
                            return status
        raise RobotLinkError(
            f"the firmware on {self.port} greeted but does not acknowledge {frame_type.name}"
        )

    def _configure(self) -> None:
        settings = self.settings
        status = self._exchange(FrameType.CONFIG,
                                config_payload(settings.watchdog_ms, settings.dead_band))
        if status.result != Result.OK:
            raise RobotLinkError(
                f"the firmware on {self.port} refused the watchdog {settings.watchdog_ms} ms / "
                f"dead band {settings.dead_band} (result {status.result}): the watchdog must be "
                "20..5000 ms and the dead band 0..0.5"
            )
        self._exchange(FrameType.STOP if self._desired_stopped else FrameType.RESUME)
        self._exchange(FrameType.SET_ALERT, bytes((int(self._desired_alert),)))
        if not self._desired_stopped:
            self._exchange(FrameType.SET_WHEELS, b"\x00\x00\x00\x00")
        final = self._status
        self._trips_at_open = final.watchdog_trips if final is not None else 0
        self._pending = None

    def _run(self) -> None:
        while self._running:
            port = self._serial
            if port is None:
                self._reconnect()
                continue
            try:  # wait outside the read lock: a caller waiting for its ack may read meanwhile
                readable = wait_readable(port, READ_WAIT_S)
            except Exception as error:  # the port vanished under us
                self._failed(error)
                continue
            if readable:
                with self._read_lock:
                    if self._serial is port:
                        self._receive(port, 0.0)
            self._housekeeping(time.monotonic())

    def _receive(self, port: Any, wait_s: float) -> None:
        """Read what ``port`` holds (waiting at most ``wait_s``) and handle every frame in it;
        under the read lock, by the I/O thread or by a caller waiting for its acknowledgement."""
        try:
            frames = self._read_frames(port, wait_s)
        except Exception as error:  # the port vanished under us
            self._failed(error)
            return
        read_s = time.perf_counter()
        now = time.monotonic()
        for frame_type, payload in frames:
            self._handle(frame_type, payload, now, read_s)

    def _failed(self, error: BaseException) -> None:
        if self._running:
            self._lost(f"the serial port {self.port} failed ({error}): the cable is "
                       "unplugged or the board lost power")

    def _handle(self, frame_type: int, payload: bytes, now: float, read_s: float) -> None:
        self._last_frame_s = now
        self._unanswered_since = None
        self._bad_at_last_frame = self._decoder.bad_frames
        if frame_type == FrameType.HELLO:
            self._lost(f"the board on {self.port} restarted (a reset or a brown-out) and lost "
                       "its settings; the motors are off")
            return
        if frame_type != FrameType.STATUS:
            return
        status = Status.parse(payload)
        if status is None:
            return
        self._status = status
        if status.ack_type != 0:
            self._acks[status.ack_seq] = (status, read_s)
        pending = self._pending
        if pending is not None and status.ack_seq == pending[0] and status.ack_type != 0:
            self._pending = None
        self._check(status)
        if self.on_status is not None:
            self.on_status(status)
        with self._changed:
            self._changed.notify_all()

    def _check(self, status: Status) -> None:
        trips = (status.watchdog_trips - self._trips_at_open) & 0xFFFF
        if status.watchdog_cut and trips:
            self._latch(RuntimeFault(
                FaultKind.WATCHDOG, MODULE,
                f"the firmware's watchdog stopped the motors: no wheel command for more than "
                f"{status.watchdog_ms} ms ({trips} trip(s) since setup); the host stopped "
                "commanding (a hung control loop, a stalled link)",
            ))
        if status.supply_wired and status.supply_mv != SUPPLY_NOT_WIRED \
                and status.supply_mv < self.settings.low_supply_mv:
            self._latch(RuntimeFault(
                FaultKind.LOW_SUPPLY, MODULE,
                f"the robot's supply is at {status.supply_mv / 1000:.2f} V, below the "
                f"{self.settings.low_supply_mv / 1000:.2f} V limit: charge or replace the battery",
            ))

    def _housekeeping(self, now: float) -> None:
        settings = self.settings
        waiting = self._unanswered_since
        if waiting is not None and now - waiting > settings.link_timeout_s:
            garbage = self._decoder.bad_frames - self._bad_at_last_frame
            cause = (f"the line carries garbage ({garbage} bad frames; wrong baud rate, a noisy "
                     "cable?)" if garbage else "the board hung, lost power or the cable is loose")
            self._latch(RuntimeFault(
                FaultKind.LOST_LINK, MODULE,
                f"no valid frame from the robot on {self.port} for "
                f"{now - self._last_frame_s:.2f} s ({now - waiting:.2f} s since a frame went "
                f"unanswered): {cause}",
            ))
            self._unanswered_since = now  # report once per timeout, keep pinging
        pending = self._pending
        if pending is not None and now - pending[3] > settings.ack_timeout_s:
            with self._lock:
                if self._pending is pending:  # not superseded meanwhile by a newer command
                    _, frame_type, payload, _, attempts = pending
                    if attempts < settings.retries:
                        self._send_locked(frame_type, payload, True, attempts + 1)
                    else:
                        self._pending = None
        status = self._status
        if status is not None and status.ack_type != 0:
            with self._lock:
                if self._pending is None and status.stopped != self._desired_stopped:
                    stop = FrameType.STOP if self._desired_stopped else FrameType.RESUME
                    self._send_locked(stop, b"", True)
                elif self._pending is None and status.alert != self._desired_alert:
                    self._send_locked(FrameType.SET_ALERT, bytes((int(self._desired_alert),)),
                                      True)
        if now - self._last_sent_s >= settings.heartbeat_s:
            self.send(FrameType.PING, track=False)

    def _reconnect(self) -> None:
        deadline = time.monotonic() + self.settings.reconnect_s
        while self._running and time.monotonic() < deadline:
            time.sleep(0.01)
        if not self._running:
            return
        try:
            saved = self._fault
            with self._read_lock:  # a caller waiting for an ack must not read the handshake
                self._connect()
            self._fault = saved  # still latched: the caller decides when it is over
        except RobotLinkError:
            pass
