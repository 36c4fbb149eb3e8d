"""``python -m assured`` and the ``assured`` script: the command line.

The command's modules are imported inside the Ctrl-C guard, so an interrupt while the command is
still starting ends it with the documented exit code and one line, never a traceback."""

from __future__ import annotations

import sys

#: as ``assured.cli.EXIT_INTERRUPTED`` (not imported from there: that import is what is guarded)
EXIT_INTERRUPTED = 130


def run() -> None:
    """Entry point of the ``assured`` script and of ``python -m assured``."""
    try:
        from assured.cli import main
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        sys.exit(EXIT_INTERRUPTED)
    main()


if __name__ == "__main__":
    run()
