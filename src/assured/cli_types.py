"""Validated values of the ``assured`` command's options (the command line of the system).

Each option of :mod:`assured.cli` names its kind here with ``typer.Option(parser=...)``: a number
is finite (NaN and the infinities are refused) and inside its range from :mod:`assured.config`,
a seed is a whole number in range, an output file's folder exists and can be written, and a
picture is a file name ending in ``.png`` (never a folder). A value that does not fit ends the
command before any work with exit code 2 and a message that names the option (click adds
``Invalid value for '--damping':``), the value, what is allowed and how to fix it, never a
traceback.

>>> Finite(config.TUNING_DAMPING_RANGE, "the damping ratio")("0.5")
0.5
>>> try:
...     Finite(config.TUNING_DAMPING_RANGE, "the damping ratio")("nan")
... except typer.BadParameter as error:
...     print(error.message)
'nan' is not a finite number; give the damping ratio as a number with 0.01 <= value <= 1
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import typer

from assured import config
from assured.config import Range
from assured.terminal import printable

__all__ = ["Finite", "Folder", "OutputFile", "Whole"]


def _refused(message: str) -> typer.BadParameter:
    # the message quotes the user's value (a path, a number's text): control characters escaped
    return typer.BadParameter(printable(message))


def _number(text: object) -> float | None:
    if isinstance(text, bool):
        return None
    if isinstance(text, int | float):
        return float(text)
    try:
        return float(str(text).strip())
    except ValueError:
        return None


def _path_text(text: object) -> str:
    return os.fspath(text) if isinstance(text, os.PathLike) else str(text)


@dataclass(frozen=True)
class Finite:
    """A finite number in ``allowed``; ``what`` names it in the message."""

    allowed: Range
    what: str
    unit: str = ""

    def __call__(self, text: object) -> float:
        value = _number(text)
        wanted = f"give {self.what} as a number with {self.allowed}" + (
            f" ({self.unit})" if self.unit else "")
        if value is None:
            raise _refused(f"{text!r} is not a number; {wanted}")
        if not math.isfinite(value):
            raise _refused(f"{text!r} is not a finite number; {wanted}")
        if value not in self.allowed:
            raise _refused(f"{text} is out of range; {wanted}")
        return value


@dataclass(frozen=True)
class Whole:
    """A whole number in ``allowed`` (a seed, a count, a port)."""

    allowed: Range
    what: str

    def __call__(self, text: object) -> int:
        wanted = f"give {self.what} as a whole number with {self.allowed}"
        try:
            value = text if isinstance(text, int) and not isinstance(text, bool) else int(
                str(text).strip())
        except ValueError:
            raise _refused(f"{text!r} is not a whole number; {wanted}") from None
        if value not in self.allowed:
            raise _refused(f"{text} is out of range; {wanted}")
        return value


def _writable_place(path: Path, text: str) -> None:
    """The folder that will hold ``path`` exists, is a folder and may be written."""
    parent = path.parent
    if not parent.exists():
        raise _refused(f"{text}: the folder {parent} does not exist; create it first or give a "
                       "path in an existing folder")
    if not parent.is_dir():
        raise _refused(f"{text}: {parent} is a file, not a folder; give a path in a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise _refused(f"{text}: the folder {parent} cannot be written (permission denied); "
                       "give a path in a folder you may write")


@dataclass(frozen=True)
class OutputFile:
    """A file to write: not a folder, in an existing writable folder, and ending in
    ``suffix`` (``.png``) when one is given; ``example`` is the file name a fix suggests."""

    suffix: str = ""
    example: str = "out"

    def __call__(self, text: object) -> Path:
        raw = _path_text(text)
        path = Path(raw)
        wanted = f"{self.example}{self.suffix}"
        if not raw.strip():
            raise _refused(f"an empty path; give a file name such as {wanted}")
        if path.is_dir() or raw.endswith(("/", os.sep)):
            raise _refused(f"{raw} is a folder; give a file name in it, such as "
                           f"{path / wanted}")
        if self.suffix and (path.suffix.lower() != self.suffix or path.stem in ("", ".")):
            raise _refused(f"{raw}: the file is written as {self.suffix[1:].upper()}; give a "
                           f"name ending in {self.suffix}, such as "
                           f"{path.with_name(wanted) if path.name else wanted}")
        if path.exists() and not os.access(path, os.W_OK):
            raise _refused(f"{raw} cannot be written (permission denied); give another path")
        _writable_place(path, raw)
        return path


@dataclass(frozen=True)
class Folder:
    """An output folder: not a file, and its parent folder exists (so a mistyped path is told,
    not created with every missing folder on the way)."""

    def __call__(self, text: object) -> Path:
        raw = _path_text(text)
        path = Path(raw)
        if not raw.strip():
            raise _refused("an empty path; give an output folder such as out")
        if path.exists() and not path.is_dir():
            raise _refused(f"{raw} is a file, not a folder; give a folder for the outputs")
        if path.exists():
            if not os.access(path, os.W_OK | os.X_OK):
                raise _refused(f"the folder {raw} cannot be written (permission denied); give "
                               "another folder")
            return path
        _writable_place(path, raw)
        return path


#: every option kind of the commands, built once from the ranges in config
folder = Folder()
#: a picture (``--plot``, ``--png``, ``--overlay``): a PNG file name, never a folder
picture = OutputFile(".png", "picture")
FSP_FILE = OutputFile(example="mission.lts")
CALIBRATION_FILE = OutputFile(example="calibration.json")
STEP_LOG_FILE = OutputFile(example="step.csv")
SEED = Whole(config.SEED_RANGE, "the seed")
MEMORY_MB = Whole(config.MEMORY_BUDGET_RANGE_MB, "the memory budget in MB")
PORT = Whole(config.PORT_RANGE, "the port")
WATCHDOG_MS = Whole(config.WATCHDOG_RANGE_MS, "the firmware's watchdog timeout in ms")
LINK_TIMEOUT_S = Finite(config.SERIAL_LINK_TIMEOUT_RANGE_S, "the serial link timeout",
                        "seconds")
ROUNDS = Whole(config.SIM_ROUNDS_RANGE, "the number of patrol rounds")
SIM_MINUTES = Finite(config.SIM_MINUTES_RANGE, "the simulated time limit", "minutes")
RUN_SECONDS = Finite(config.RUN_SECONDS_RANGE, "the duration", "seconds")
FOOTPRINT_PX = Finite(config.FOOTPRINT_RANGE_PX, "the footprint radius", "px")
FAIL_RATE = Finite(config.FAIL_RATE_RANGE, "the chance that a move fails")
PLANT_K = Finite(config.PLANT_GAIN_K_RANGE, "the plant gain K", "rad/s^2 per unit of PWM")
PLANT_D = Finite(config.PLANT_POLE_D_RANGE, "the plant pole D", "1/s")
KP = Finite(config.HEADING_KP_RANGE, "the heading gain Kp")
DAMPING = Finite(config.TUNING_DAMPING_RANGE, "the damping ratio")
STEP_U = Finite(config.STEP_LOG_U_RANGE, "the step's differential command", "PWM")
STEP_SECONDS = Finite(config.STEP_LOG_SECONDS_RANGE, "the length of the step", "seconds")
CAMERA_FPS = Finite(config.CAMERA_FPS_RANGE, "the frame rate", "frames per second")
FRAME_COUNT = Whole(config.FRAME_COUNT_RANGE, "the number of frames (0: no end)")
JPEG_QUALITY = Whole(config.JPEG_QUALITY_RANGE, "the JPEG quality")
CAMERA_TIMEOUT_S = Finite(config.CAMERA_TIMEOUT_RANGE_S, "the camera timeout", "seconds")
CALIBRATION_FRAMES = Whole(config.CALIBRATION_FRAMES_RANGE, "the number of frames")
