"""Output folders written safely: one run at a time, each file whole, the set replaced together.

The files a run leaves (the controller of ``synth``, the trace, plot and summary of ``sim`` and
``run``) are what the paper's workflow hands on from the Synthesis Algorithm to the Enactor and
from a run to its review; a command that writes into a folder (``synth -o``, ``sim -o``,
``run -o``) does it through an :class:`OutputSet`:

* the folder is locked (``fcntl.flock`` on ``.assured.lock`` in it) for the whole run; a second
  run into the same folder is refused at once with the holder's pid, instead of interleaving;
* each new file is written beside its final name as ``STEM.partial.EXT`` (the trace streams there,
  flushed line by line, so it can be read while the run goes on and is whole after a crash);
* :meth:`OutputSet.commit` switches the folder from the previous set to the new one in one atomic
  step: it builds the folder as it is to be in a staging folder beside it
  (``.NAME.assured-staging``: hard links of every file it keeps, this run's files under their
  final names, the manifest ``.assured-run.json`` listing the complete files with the size and
  SHA-256 of each), then exchanges the two folders with ``renameat2(RENAME_EXCHANGE)`` and
  removes the old one. The files the command owns that this run did not write (the controller of
  an earlier realizable synthesis, after an unrealizable one) are not carried over; files of
  other commands (``synth`` and then ``sim`` in ``run``) and of the user are;
* where the exchange is not available (not Linux, a file system without it, a folder that is a
  mount point or whose parent cannot be written), the commit renames file by file in the folder
  instead, keeping each replaced file aside until the end so that a write error rolls back; a
  kill *during those renames* can then leave a mix, which the missing manifest marks;
* an interrupt (SIGINT, SIGTERM) during the commit waits the few milliseconds until the switch
  is done; a run that never commits (killed, or failed before its outputs were complete) leaves
  the previous run's set untouched, and its own partial files clearly named; a staging folder
  left by a SIGKILL is removed by the next run into the folder.

A reader that wants to know what a folder holds reads the manifest; a file that is not listed
there, or whose hash differs, is not part of the last complete run.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import hashlib
import json
import os
import re
import shutil
import signal
import threading
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from types import TracebackType
from typing import IO

from assured.errors import InputError

__all__ = ["MANIFEST", "OutputBusyError", "OutputSet", "read_manifest", "staging_folder",
           "write_atomic"]

MANIFEST = ".assured-run.json"
LOCK = ".assured.lock"
PARTIAL = ".partial"
STAGING = ".assured-staging"

#: errors that say the atomic exchange cannot be done here (rather than that the disk is full):
#: no renameat2 or no RENAME_EXCHANGE on this file system, no hard links, a parent folder that
#: cannot be written, a folder that is a mount point
_NO_EXCHANGE = frozenset({errno.ENOSYS, errno.EINVAL, errno.EOPNOTSUPP, errno.EXDEV,
                          errno.EPERM, errno.EACCES, errno.EROFS, errno.EBUSY, errno.EMLINK})
#: what a crashed write leaves (``write_atomic``'s temporary, a file set aside in place)
_LEFTOVER = re.compile(r"\..+\.(\d+\.tmp|previous)")
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def _partial_name(name: str) -> str:
    # the extension stays last, so writers that go by it (a PNG) still know the format
    stem, dot, suffix = name.rpartition(".")
    return f"{stem}{PARTIAL}.{suffix}" if dot and stem else name + PARTIAL


def staging_folder(folder: Path) -> Path:
    """Where a commit into ``folder`` builds the new set (beside it, so on the same file system;
    hidden; readers ignore it)."""
    real = folder.resolve()
    return real.with_name(f".{real.name}{STAGING}")


class OutputBusyError(InputError):
    """Another run holds the output folder."""


class _NoExchange(Exception):
    """The folder cannot be switched in one step here (see ``_NO_EXCHANGE``)."""


def exchange_folders(first: Path, second: Path) -> None:
    """Swap two directory entries in one atomic step (Linux ``renameat2`` with
    ``RENAME_EXCHANGE``, glibc >= 2.28): a reader sees one or the other, never neither.

    Raises ``_NoExchange`` where that is not available, ``OSError`` for any other failure."""
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        raise _NoExchange from None
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                          ctypes.c_uint]
    renameat2.restype = ctypes.c_int
    if renameat2(_AT_FDCWD, os.fsencode(first), _AT_FDCWD, os.fsencode(second),
                 _RENAME_EXCHANGE) != 0:
        code = ctypes.get_errno()
        if code in _NO_EXCHANGE:
            raise _NoExchange
        raise OSError(code, os.strerror(code), str(first), None, str(second))


def write_atomic(path: Path, data: str | bytes) -> None:
    """Write ``path`` whole or not at all: a temporary file beside it, synced, then renamed."""
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with temporary.open("wb") as file:
            file.write(data.encode("utf-8") if isinstance(data, str) else data)
            file.flush()
            os.fsync(file.fileno())
        os.replace(temporary, path)
    except OSError as error:
        with contextlib.suppress(OSError):
            temporary.unlink()
        raise InputError(f"cannot write {path}: {error.strerror}; check the folder's "
                         "permissions and free space") from None


def read_manifest(folder: Path) -> dict[str, object] | None:
    """The manifest of the last complete run in ``folder``, or None."""
    try:
        data = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _fingerprint(path: Path) -> dict[str, object]:
    data = path.read_bytes()
    return {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def _sync_folder(folder: Path) -> None:
    with contextlib.suppress(OSError):
        handle = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(handle)
        finally:
            os.close(handle)


def _remove_tree(folder: Path) -> None:
    if folder.is_dir() and not folder.is_symlink():
        shutil.rmtree(folder, ignore_errors=True)


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """SIGINT and SIGTERM received inside the block take effect when it ends.

    The commit lasts milliseconds; an interrupt in its middle would leave a staging folder
    behind (or, renaming in place, a mix), so it is held until the switch is done and then acts
    as it would have (KeyboardInterrupt, or the termination). Only the main thread can set
    handlers; elsewhere the block runs as it is."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []
    held = (signal.SIGINT, signal.SIGTERM)
    previous = {number: signal.signal(number, lambda number, _: received.append(number))
                for number in held}
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
        for caught in dict.fromkeys(received):
            signal.raise_signal(caught)


class OutputSet:
    """The files one run writes into ``folder`` (see the module docstring)."""

    def __init__(self, folder: Path, command: str, owned: Iterable[str] = ()) -> None:
        self.folder = folder
        self.command = command
        self.owned = frozenset(owned)  # the names this command writes (or leaves stale)
        self._names: list[str] = []
        self._lock: IO[str] | None = None
        self.committed = False

    def __enter__(self) -> OutputSet:
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            lock = (self.folder / LOCK).open("a+", encoding="utf-8")
        except OSError as error:
            raise InputError(f"cannot create output folder {self.folder}: {error.strerror}; "
                             "give a folder you can write to") from None
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            lock.seek(0)
            holder = lock.read().strip() or "another process"
            lock.close()
            raise OutputBusyError(
                f"another assured run ({holder}) is writing to {self.folder}; wait for it to end "
                "or give another output folder") from None
        lock.seek(0)
        lock.truncate()
        lock.write(f"pid {os.getpid()}, {self.command}")
        lock.flush()
        self._lock = lock
        _remove_tree(staging_folder(self.folder))  # left by a run killed while committing
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        if self._lock is not None:
            with contextlib.suppress(OSError):
                self._lock.truncate(0)
            self._lock.close()  # closing releases the lock
            self._lock = None

    def partial(self, name: str) -> Path:
        """Where this run writes ``name`` until :meth:`commit` (streamed files: the trace)."""
        if name not in self._names:
            self._names.append(name)
        return self.folder / _partial_name(name)

    def write(self, name: str, data: str | bytes) -> Path:
        """Write the whole of ``name`` (under its partial name until the commit)."""
        write_atomic(self.partial(name), data)
        return self.folder / name

    def commit(self, **facts: object) -> list[Path]:
        """Put this run's files in place of the previous run's, with the manifest, in one step.

        A write error on the way (a full disk, a file system gone read-only) leaves the folder
        as it was; the error then says the folder still holds the previous run."""
        previous = read_manifest(self.folder)
        try:
            with _signals_deferred():
                try:
                    files = self._commit_exchanged(previous, facts)
                except _NoExchange:
                    files = self._commit_in_place(previous, facts)
        except (OSError, InputError) as error:
            reason = error.strerror if isinstance(error, OSError) else str(error)
            raise InputError(f"cannot complete the outputs in {self.folder}: {reason}; the "
                             "folder still holds the previous run's files (check the "
                             "folder's permissions and free space)") from None
        self.committed = True
        return [self.folder / name for name in files]

    def _manifest(self, previous: dict[str, object] | None, files: dict[str, dict[str, object]],
                  facts: dict[str, object], present: Path) -> str:
        """The manifest text: this run's files, and the files of other commands the previous
        manifest listed that are still in ``present`` (the folder being built)."""
        old = previous.get("files", {}) if previous else {}
        kept: dict[str, object] = {}
        if isinstance(old, dict):
            kept = {name: entry for name, entry in old.items()
                    if name not in files and name not in self.owned
                    and (present / name).is_file()}
        manifest = {"command": self.command, "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                    "files": {**kept, **files}, **facts}
        return json.dumps(manifest, indent=1) + "\n"

    def _commit_exchanged(self, previous: dict[str, object] | None,
                          facts: dict[str, object]) -> dict[str, dict[str, object]]:
        """The folder as it is to be, built beside it, then exchanged with it in one step."""
        folder = self.folder.resolve()
        staging = staging_folder(folder)
        _remove_tree(staging)
        mine = {_partial_name(name) for name in self._names}
        skipped = mine | self.owned | set(self._names) | {MANIFEST}
        try:
            try:
                staging.mkdir()
                for entry in os.scandir(folder):
                    name = entry.name
                    if name in skipped or _LEFTOVER.fullmatch(name):
                        continue  # this run's, replaced, or a crashed write's leftover
                    if entry.is_symlink():
                        os.symlink(os.readlink(entry.path), staging / name)
                    elif entry.is_dir():
                        shutil.copytree(entry.path, staging / name, symlinks=True,
                                        copy_function=os.link)
                    else:
                        os.link(entry.path, staging / name)
            except shutil.Error as error:
                raise _NoExchange from error
            except OSError as error:
                if error.errno in _NO_EXCHANGE:
                    raise _NoExchange from None
                raise
            files: dict[str, dict[str, object]] = {}
            for name in self._names:
                source = folder / _partial_name(name)
                if source.exists():
                    os.link(source, staging / name)
                    files[name] = _fingerprint(staging / name)
            write_atomic(staging / MANIFEST, self._manifest(previous, files, facts, staging))
            shutil.copymode(folder, staging)
            _sync_folder(staging)
            exchange_folders(folder, staging)
            _sync_folder(folder.parent)
        finally:
            _remove_tree(staging)  # the new set not used, or the old set after the exchange
        return files

    def _commit_in_place(self, previous: dict[str, object] | None,
                         facts: dict[str, object]) -> dict[str, dict[str, object]]:
        """File by file in the folder: each replaced file kept aside as ``.NAME.previous`` until
        the manifest is written, and put back on a write error."""
        with contextlib.suppress(FileNotFoundError):
            (self.folder / MANIFEST).unlink()  # from here the folder is not a complete set
        moved: list[tuple[Path, Path | None]] = []  # (a file put in place, what it replaced)

        def set_aside(target: Path) -> Path | None:
            if not target.exists():
                return None
            backup = target.with_name(f".{target.name}.previous")
            os.replace(target, backup)
            return backup

        files: dict[str, dict[str, object]] = {}
        try:
            for name in self._names:
                source = self.folder / _partial_name(name)
                if not source.exists():
                    continue
                target = self.folder / name
                moved.append((target, set_aside(target)))
                os.replace(source, target)
                files[name] = _fingerprint(target)
            for name in sorted(self.owned - set(files)):  # stale: an earlier run's
                stale = self.folder / name
                if stale.exists():
                    moved.append((stale, set_aside(stale)))
            write_atomic(self.folder / MANIFEST,
                         self._manifest(previous, files, facts, self.folder))
        except (OSError, InputError):
            self._roll_back(moved, previous)
            raise
        for _, backup in moved:
            if backup is not None:
                with contextlib.suppress(OSError):
                    backup.unlink()
        return files

    def _roll_back(self, moved: list[tuple[Path, Path | None]],
                   previous: dict[str, object] | None) -> None:
        """Undo a commit that failed part way: the files as they were, the old manifest."""
        for target, backup in reversed(moved):
            with contextlib.suppress(OSError):
                if target.exists() and target.name in self._names:
                    # this run's file goes back under its partial name (kept, clearly named)
                    os.replace(target, self.folder / _partial_name(target.name))
                if backup is not None:
                    os.replace(backup, target)
        if previous is not None:
            with contextlib.suppress(OSError, InputError):
                write_atomic(self.folder / MANIFEST, json.dumps(previous, indent=1) + "\n")
