"""The camera host's side: read a camera, publish its frames (JPEG) and/or the poses it detects.

This is ``assured camera-serve`` (paper, Sect. "Perception": the camera's frames go over USB to a
laptop, then over WiFi to the robot's computer). A :class:`CameraServer` reads a
:class:`~assured.perception.camera.Camera` at a fixed rate and publishes, under its key:

* ``KEY/frames``: each frame as a :class:`~assured.transport.messages.CompressedFrame`;
* ``KEY/poses``: with a detector, the robot's pose in each frame as a
  :class:`~assured.transport.messages.PoseStamped` (so the robot's computer need not decode);
* ``KEY/clock/pong/<client>``: answers to the subscribers' clock pings.

For a simulated world, :class:`SimulatedRobotView` gives the synthetic camera the pose of a robot
simulated elsewhere: the robot side publishes its true pose on ``KEY/truth`` (a
:class:`~assured.transport.messages.PoseStamped`), and until one arrives a scripted robot drives a
slow circle, so the stream shows a moving robot on its own.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING

import numpy as np

from assured import config
from assured.clock import Clock
from assured.errors import InputError, MessageFormatError
from assured.geometry import Pose
from assured.logs import package_logger
from assured.perception.camera import Camera, Frame
from assured.transport.clock_sync import ClockAnswerer
from assured.transport.messages import CompressedFrame, Header, PoseStamped, decode, encode
from assured.transport.periodic import Periodic
from assured.transport.protocol import Transport, TransportSubscription, check_key
from assured.workspace.grid import Cell, Grid

if TYPE_CHECKING:
    import cv2

    from assured.perception.detector import Detector

__all__ = ["CameraServer", "OpenCVCamera", "SimulatedRobotView", "TruthPublisher", "open_camera"]

_log = package_logger(__name__)


class CameraServer:
    """Publishes what ``camera`` sees under ``key`` (see the module docstring).

    Parameters
    ----------
    transport:
        Where to publish.
    camera:
        Where frames come from; its stamps must be on ``clock``.
    clock:
        The camera host's clock (frame stamps, clock answers, pacing).
    key:
        The key prefix.
    frames:
        Publish the frames (JPEG of ``quality``).
    detector:
        When given, detect the robot in each frame and publish its pose.
    frame_id:
        The ``header.frame_id`` of what is published.
    """

    def __init__(
        self, transport: Transport, camera: Camera, clock: Clock, *,
        key: str = config.CAMERA_KEY, frames: bool = True, detector: Detector | None = None,
        frame_id: str = "ceiling_camera", quality: int = config.JPEG_QUALITY,
    ) -> None:
        if not frames and detector is None:
            raise InputError("camera-serve publishes nothing: ask for frames, poses or both")
        if not 1 <= quality <= 100:
            raise InputError(f"JPEG quality must be 1..100, not {quality}")
        self.transport = transport
        self.camera = camera
        self.clock = clock
        self.key = check_key(key)
        self.frames = frames
        self.detector = detector
        self.frame_id = frame_id
        self.quality = quality
        self.published = 0
        self.missing = 0  # reads that gave no frame
        self.answerer = ClockAnswerer(transport, key, clock)
        self._stop = threading.Event()

    def setup(self) -> None:
        self.camera.setup()
        self.answerer.start()

    def step(self) -> Frame | None:
        """Read one frame and publish it (and its pose); the frame, or None if none came."""
        frame = self.camera.read()
        if frame is None:
            self.missing += 1
            return None
        header = Header(frame.t, self.frame_id)
        if self.frames:
            message = CompressedFrame.of(frame, frame_id=self.frame_id, quality=self.quality)
            self.transport.publish(f"{self.key}/frames", encode(message))
        if self.detector is not None:
            pose = self.detector.detect_pose(frame).pose
            self.transport.publish(f"{self.key}/poses",
                                   encode(PoseStamped(header, frame.index, pose)))
        self.published += 1
        return frame

    def run(self, fps: float = config.CAMERA_FPS, *, max_frames: int | None = None) -> int:
        """Publish at ``fps`` until :meth:`stop` (or ``max_frames``); the frames published.
        Steps keep to the schedule; a step more than one period late restarts it from now
        (frames are skipped, never sent in a burst)."""
        if not (math.isfinite(fps) and fps > 0):
            raise InputError(f"--fps must be a positive number, not {fps}")
        period = 1.0 / fps
        due = self.clock.now()
        while not self._stop.is_set() and (max_frames is None or self.published < max_frames):
            self.step()
            due += period
            now = self.clock.now()
            if now - due > period:
                due = now
            elif due > now:
                self._stop.wait(due - now)
        return self.published

    def stop(self) -> None:
        self._stop.set()

    def shutdown(self) -> None:
        self.stop()
        self.answerer.stop()
        self.camera.shutdown()


class TruthPublisher:
    """The robot side of a simulated camera host: publishes the simulated robot's true pose on
    ``KEY/truth`` for :class:`SimulatedRobotView` to render."""

    def __init__(self, transport: Transport, clock: Clock, *, key: str = config.CAMERA_KEY,
                 frame_id: str = "floor") -> None:
        self.transport = transport
        self.clock = clock
        self.key = check_key(key)
        self.frame_id = frame_id
        self.seq = 0

        self._follower: Periodic | None = None

    def publish(self, pose: Pose | None) -> None:
        self.seq += 1
        message = PoseStamped(Header(self.clock.now(), self.frame_id), self.seq, pose)
        self.transport.publish(f"{self.key}/truth", encode(message))

    def follow(self, true_pose: Callable[[], Pose | None], rate_hz: float = 2 * config.CAMERA_FPS,
               ) -> None:
        """Publish ``true_pose()`` ``rate_hz`` times a second on a thread until :meth:`stop`."""
        if self._follower is None:
            self._follower = Periodic(lambda: self.publish(true_pose()), lambda: 1.0 / rate_hz,
                                      name="truth publisher")
            self._follower.start()

    def stop(self) -> None:
        follower, self._follower = self._follower, None
        if follower is not None:
            follower.stop()


class SimulatedRobotView:
    """Where the synthetic camera draws the robot: the newest pose on ``KEY/truth`` (none: out of
    view), or, until one arrives, a scripted robot driving a circle of one cell radius about the
    grid's centre at ``speed_px_s``. Call it (no arguments) for the pose."""

    def __init__(self, transport: Transport, clock: Clock, grid: Grid, *,
                 key: str = config.CAMERA_KEY, speed_px_s: float = 40.0) -> None:
        self.clock = clock
        self.grid = grid
        self.speed_px_s = speed_px_s
        self.truth: Pose | None = None
        self.told = False  # a true pose (or "out of view") has arrived
        self.seq = 0
        self._told = threading.Condition()
        self.rejected = 0
        self._subscription: TransportSubscription | None = transport.subscribe(
            f"{check_key(key)}/truth", self._arrived)

    def _arrived(self, _key: str, payload: bytes) -> None:
        try:
            message = decode(payload)
        except MessageFormatError:
            self.rejected += 1
            return
        if isinstance(message, PoseStamped):
            with self._told:
                self.truth, self.told, self.seq = message.pose, True, message.seq
                self._told.notify_all()

    def wait_told(self, seq: int, timeout_s: float) -> bool:
        """Wait (bounded) until the true pose numbered ``seq`` or a later one arrived."""
        with self._told:
            return self._told.wait_for(lambda: self.seq >= seq, timeout_s)

    def __call__(self) -> Pose | None:
        if self.told:
            return self.truth
        size = self.grid.cell_px
        centre_x, centre_y = self.grid.cols * size / 2, self.grid.rows * size / 2
        angle = self.speed_px_s * self.clock.now() / size
        return Pose(centre_x + size * math.cos(angle), centre_y + size * math.sin(angle),
                    angle + math.pi / 2)

    def close(self) -> None:
        subscription, self._subscription = self._subscription, None
        if subscription is not None:
            subscription.close()


class OpenCVCamera:
    """A device, video file or stream URL read through ``cv2.VideoCapture`` (a
    :class:`~assured.perception.camera.Camera`): each frame is stamped by ``clock`` when read."""

    def __init__(self, source: int | str, clock: Clock) -> None:
        self.source = source
        self.clock = clock
        self._capture: cv2.VideoCapture | None = None
        self._index = 0

    def setup(self) -> None:
        import cv2

        capture = cv2.VideoCapture(self.source)
        if not capture.isOpened():
            raise InputError(
                f"OpenCV cannot open the camera {self.source!r}: give a device number (0), a "
                f"video file or a stream URL that exists")
        self._capture = capture

    def read(self) -> Frame | None:
        if self._capture is None:
            raise RuntimeError("OpenCVCamera.read() called before setup()")
        ok, image = self._capture.read()
        if not ok or image is None:
            return None
        frame = Frame(np.asarray(image, dtype=np.uint8), self.clock.now(), self._index)
        self._index += 1
        return frame

    def shutdown(self) -> None:
        capture, self._capture = self._capture, None
        if capture is not None:
            capture.release()


def open_camera(
    spec: str, clock: Clock, transport: Transport, *, key: str = config.CAMERA_KEY,
    grid: Grid | None = None, obstacles: Iterable[Cell] = (), seed: int = 0,
) -> tuple[Camera, Callable[[], None]]:
    """The camera ``spec`` names (``sim``: the synthetic camera over ``grid`` with ``obstacles``
    showing the robot of :class:`SimulatedRobotView`; a number: that device; else a file or URL
    for OpenCV), and what to call when done with it."""
    if spec == "sim":
        from assured.perception.calibration import Calibration
        from assured.perception.synthetic import SyntheticCamera

        world = grid or Grid()
        view = SimulatedRobotView(transport, clock, world, key=key)
        camera = SyntheticCamera(Calibration.centred(world), frozenset(obstacles), view, clock,
                                 seed=seed)
        return camera, view.close
    source: int | str = int(spec) if spec.isdigit() else spec
    return OpenCVCamera(source, clock), lambda: None
