"""The package's loggers (shared by every layer that reports through :mod:`logging`).

A library leaves the handling of its log records to the application: without a handler of its
own, Python's last-resort handler would print every warning (an Enactor's assumption violation)
to stderr, on top of the report the caller makes of it. :func:`package_logger` gives a module its
logger and puts a :class:`logging.NullHandler` on the package's logger the first time, so that
only the modules that log import :mod:`logging` (the command's ``--help`` and ``--version``, and
planning alone, never do). The ``assured`` command shows errors itself.
"""

from __future__ import annotations

import logging

__all__ = ["package_logger"]

_PACKAGE = logging.getLogger("assured")
if not any(isinstance(handler, logging.NullHandler) for handler in _PACKAGE.handlers):
    _PACKAGE.addHandler(logging.NullHandler())


def package_logger(name: str) -> logging.Logger:
    """The logger called ``name`` (a module's ``__name__``, inside the ``assured`` package)."""
    return logging.getLogger(name)
