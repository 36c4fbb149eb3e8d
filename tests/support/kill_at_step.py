"""Kill a real ``assured`` run just before each file-system step of its output commit in turn,
so that a test can look at the folder after each kill.

``python kill_at_step.py FOLDER ARGS...`` runs ``assured ARGS...`` once into a scratch folder
(so that every module the command imports is loaded), then reads steps from stdin, one a line
(``N``, or ``N INT`` to send SIGINT instead of SIGKILL): for each it forks a child that runs
``assured ARGS... -o FOLDER`` (its output discarded); the child counts the calls that change the
file system (link, rename, replace, unlink, rmdir, mkdir, symlink and the folder exchange) made
inside :meth:`~assured.outputs.OutputSet.commit` and sends itself the signal just before the
N-th. After each child the driver prints one JSON line, ``{"step": N, "killed": ..., "code":
...}``, with, for a child whose commit ended (completed, or interrupted by SIGINT:
``"signalled": true``), the number of steps its commit took and which one was the exchange.
The signal is real, on a real process (nothing in the code under test is replaced): only the
moment is chosen, as no timer can hit a window of microseconds.
"""

from __future__ import annotations

import contextlib
import gc
import io
import json
import os
import signal
import sys
import tempfile
from collections.abc import Callable
from typing import Any

from assured import outputs
from assured.cli import app_for

STEPS = ("link", "replace", "rename", "unlink", "rmdir", "mkdir", "symlink")


def run_child(kill_at: int, stop: signal.Signals, args: list[str], report: int) -> None:
    """In the child: count the commit's steps, send ``stop`` to itself before step ``kill_at``
    (SIGINT: Python raises KeyboardInterrupt there, and the commit's clean-up runs)."""
    counted: dict[str, Any] = {"inside": False, "count": 0, "exchange": 0, "signalled": False}

    def counting(real: Callable[..., Any], label: str) -> Callable[..., Any]:
        def call(*positional: Any, **named: Any) -> Any:
            if counted["inside"]:
                counted["count"] += 1
                if counted["count"] == kill_at:
                    counted["signalled"] = True
                    os.kill(os.getpid(), stop)
                if label == "exchange":
                    counted["exchange"] = counted["count"]
            return real(*positional, **named)
        return call

    for name in STEPS:
        setattr(os, name, counting(getattr(os, name), name))
    outputs.exchange_folders = counting(outputs.exchange_folders, "exchange")
    real_commit = outputs.OutputSet.commit

    def commit(self: outputs.OutputSet, **facts: object) -> list[Any]:
        counted["inside"] = True
        try:
            return real_commit(self, **facts)
        finally:
            counted["inside"] = False
            os.write(report, json.dumps({"steps": counted["count"], "exchange": counted["exchange"],
                                         "signalled": counted["signalled"]}).encode())

    outputs.OutputSet.commit = commit  # type: ignore[method-assign]
    gc.disable()  # as the entry point does for a one-shot command
    code = 0
    try:
        app_for(args)(args, prog_name="assured")
    except SystemExit as done:
        code = done.code if isinstance(done.code, int) else 1
    except KeyboardInterrupt:
        code = 130  # as the entry point exits on an interrupt
    except Exception:
        code = 70
    os._exit(code)


def run(args: list[str]) -> None:
    with contextlib.suppress(SystemExit):
        app_for(args)(args, prog_name="assured")


def main() -> None:
    folder, command = sys.argv[1], sys.argv[2:]
    with tempfile.TemporaryDirectory() as scratch, contextlib.redirect_stdout(io.StringIO()):
        run([*command, "-o", scratch])
    args = [*command, "-o", folder]
    for line in sys.stdin:
        step_text, _, signal_name = line.partition(" ")
        step, stop = int(step_text), signal.Signals[f"SIG{signal_name.strip() or 'KILL'}"]
        read_end, write_end = os.pipe()
        child = os.fork()
        if child == 0:
            os.close(read_end)
            quiet = os.open(os.devnull, os.O_WRONLY)
            os.dup2(quiet, 1)
            os.dup2(quiet, 2)
            run_child(step, stop, args, write_end)
        os.close(write_end)
        _, status = os.waitpid(child, 0)
        with os.fdopen(read_end, "rb") as pipe:
            counts = json.loads(pipe.read() or b"{}")
        killed = os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL
        code = os.WEXITSTATUS(status) if os.WIFEXITED(status) else None
        print(json.dumps({"step": step, "killed": killed, "code": code, "signalled": False,
                          **counts}), flush=True)


if __name__ == "__main__":
    main()
