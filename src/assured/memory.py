"""The memory budget of a command (``--max-memory``): what a user sees and sets beside the state
budget, so that a mission too large for the machine ends with exit 4 and a message instead of
swapping the machine to a halt.

The budget is the process's data limit (``RLIMIT_DATA``: on Linux the heap and every private
writable mapping, which is where numpy's arrays live). Past it an allocation raises
``MemoryError``, which the command line reports as a limit (exit 4). Only the ``assured`` command
sets it, for the commands that run once and exit; the library never does. Where the limit cannot
be set (no ``resource`` module, as on Windows) the budget is not enforced and the state budget
alone applies.
"""

from __future__ import annotations

import os

from assured import config

__all__ = ["default_budget_mb", "limit_memory", "physical_memory_mb", "release_memory_limit"]

#: the data limit before :func:`limit_memory` lowered it (restored to report the failure)
_previous: list[tuple[int, int]] = []


def physical_memory_mb() -> int | None:
    """The machine's physical memory in MB, or None where it cannot be read."""
    try:
        pages = os.sysconf("SC_PHYS_PAGES")
        page_bytes = os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None
    if pages <= 0 or page_bytes <= 0:
        return None
    return pages * page_bytes // 2**20


def default_budget_mb() -> int:
    """``config.MEMORY_BUDGET_SHARE`` of the machine's memory (at least the smallest budget).

    >>> default_budget_mb() >= config.MEMORY_BUDGET_RANGE_MB.low
    True
    """
    physical = physical_memory_mb()
    if physical is None:
        return config.MEMORY_BUDGET_FALLBACK_MB
    return max(int(config.MEMORY_BUDGET_RANGE_MB.low), int(physical * config.MEMORY_BUDGET_SHARE))


def limit_memory(budget_mb: int | None) -> None:
    """Cap this process's data at ``budget_mb`` MB (the default budget when None). A lower limit
    already set (``ulimit -d``) is kept."""
    budget = default_budget_mb() if budget_mb is None else budget_mb
    try:
        import resource
    except ImportError:  # no data limit on this system: the state budget alone applies
        return
    soft, hard = resource.getrlimit(resource.RLIMIT_DATA)
    wanted = budget * 2**20
    if hard != resource.RLIM_INFINITY:
        wanted = min(wanted, hard)
    if soft != resource.RLIM_INFINITY and soft < wanted:
        return
    resource.setrlimit(resource.RLIMIT_DATA, (wanted, hard))
    _previous.append((soft, hard))


def release_memory_limit() -> int | None:
    """Give back the limit :func:`limit_memory` set, and say what it was (MB; None if none was
    set): the budget was exceeded and the message saying so (which imports and allocates) must
    still be written. The work's arrays are gone by then."""
    if not _previous:
        return None
    import resource

    budget = resource.getrlimit(resource.RLIMIT_DATA)[0] // 2**20
    resource.setrlimit(resource.RLIMIT_DATA, _previous.pop())
    return budget
