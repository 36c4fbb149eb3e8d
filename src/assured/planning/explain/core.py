"""The minimal unrealizable core of a mission (``assured explain``, step 1): which mission
entries are already impossible together.

:func:`find_core` deletes entries one at a time (linear deletion, each check a full synthesis)
and keeps each deletion that leaves the rest unrealizable; entries that only add environment
assumptions, and the parts of the problem that belong to no entry, are kept in every check.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from assured import config
from assured.errors import InputError
from assured.planning.automata.automaton import VIOLATION
from assured.planning.game.problem import ControlProblem, Objective
from assured.planning.synthesis.pipeline import SynthesisResult, synthesize

__all__ = ["Core", "entries_and_assumed", "find_core", "unrealizable_core"]

_ASSUMED_LABEL = "(the environment's assumptions and the parts outside the mission entries)"


@dataclass(frozen=True)
class Core:
    """A minimal unrealizable core and what finding it cost.

    ``core`` are mission entries (:class:`Objective`) of the problem: together with ``assumed``
    (entries that only add environment assumptions, and parts of the problem that belong to no
    entry: these are facts about the environment, kept in every check) they are unrealizable,
    and removing any one of them makes the rest realizable. An empty ``core`` means that the
    environment alone (with its assumptions) already has no controller. ``result`` is the
    synthesis of the core, ``checks`` the number of syntheses run.
    """

    problem: ControlProblem
    core: tuple[Objective, ...]
    assumed: tuple[Objective, ...]
    result: SynthesisResult
    checks: int
    seconds: float

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(o.label for o in self.core)


def _is_assumption_only(objective: Objective) -> bool:
    """Entries that only tell what the environment does (assumptions), never what it must not."""
    violating = any(bool(np.any(m.table == VIOLATION)) for m in objective.monitors)
    return bool(objective.assumptions) and not (
        objective.safety or objective.guarantees or violating
    )


def _without(items: Sequence[Any], removed: Iterable[Any]) -> list[Any]:
    """Multiset difference (by ``==``; monitors compare by identity)."""
    rest = list(items)
    for item in removed:
        for index, candidate in enumerate(rest):
            if candidate is item or candidate == item:
                del rest[index]
                break
    return rest


def entries_and_assumed(
    problem: ControlProblem,
) -> tuple[tuple[Objective, ...], tuple[Objective, ...]]:
    """``(entries, assumed)``: the entries a core is chosen from, and the parts always kept."""
    objectives = problem.objectives
    if not objectives:  # a problem built by hand: the whole problem is one entry
        whole = Objective(
            f"the whole problem {problem.name}", problem.safety, problem.guarantees,
            problem.assumptions, (), problem.monitors,
        )
        return (whole,), ()
    residual = Objective(
        _ASSUMED_LABEL,
        tuple(_without(problem.safety, (f for o in objectives for f in o.safety))),
        tuple(_without(problem.guarantees, (f for o in objectives for f in o.guarantees))),
        tuple(_without(problem.assumptions, (f for o in objectives for f in o.assumptions))),
        (),
        tuple(_without(problem.monitors, (m for o in objectives for m in o.monitors))),
    )
    assumed = tuple(o for o in objectives if _is_assumption_only(o))
    if residual.safety or residual.guarantees or residual.assumptions or residual.monitors:
        assumed = (residual, *assumed)
    entries = tuple(o for o in objectives if not _is_assumption_only(o))
    return entries, assumed


def _subproblem(
    problem: ControlProblem, assumed: tuple[Objective, ...], entries: Sequence[Objective]
) -> ControlProblem:
    # Every fluent of the problem is passed on: user fluents are declared apart from the
    # entries, and a raw formula may read a fluent that another entry (alert_in) defines.
    return ControlProblem.from_objectives(
        problem.name, problem.environment, (*assumed, *entries), problem.fluents
    )


def find_core(problem: ControlProblem, *, max_states: int = config.MAX_GAME_STATES,
              progress: Callable[[str, int], None] | None = None) -> Core:
    """A minimal unrealizable core of ``problem``'s mission entries, by linear deletion.

    Algorithm: check the whole problem (it must be unrealizable) and the environment alone
    (with its assumptions; if that is unrealizable the core is empty); then drop the entries one
    by one, keeping each drop that leaves the rest unrealizable. Each check is a full
    :func:`~assured.planning.synthesis.synthesize` (without minimising the controller), so the
    search costs n + 2 syntheses for n entries, each of the cost given there; results are
    memoised per subset.

    Entries that constrain only the controller (safety, guarantees, monitors with violations)
    make realizability monotone: a subset of a realizable set is realizable, so a core from
    which no single entry can be dropped has *every* proper subset realizable. An entry that
    also adds assumptions breaks that monotonicity; when the core holds one, each single
    deletion is checked again directly and the deletion restarts from any that stays
    unrealizable, so the core is still minimal under the removal of any one entry.

    Raises :class:`InputError` when ``problem`` is realizable.
    """
    began = time.perf_counter()
    entries, assumed = entries_and_assumed(problem)
    memo: dict[frozenset[int], SynthesisResult] = {}

    def check(chosen: Sequence[int]) -> SynthesisResult:
        key = frozenset(chosen)
        found = memo.get(key)
        if found is None:
            sub = _subproblem(problem, assumed, [entries[i] for i in sorted(key)])
            found = memo[key] = synthesize(sub, minimise_controller=False, max_states=max_states)
            if progress is not None:
                progress("core", len(memo))
        return found

    everything = list(range(len(entries)))
    full = check(everything)
    if full.realizable:
        raise InputError(
            f"mission '{problem.name}' is realizable: a controller exists, so there is nothing to "
            "explain; run 'assured synth' to build it"
        )
    core: list[int]
    alone = check([])
    if not alone.realizable:
        core, result = [], alone
    else:
        core, result = everything, full
        while True:
            index = 0
            while index < len(core):
                trial = core[:index] + core[index + 1:]
                outcome = check(trial)
                if outcome.realizable:
                    index += 1
                else:
                    core, result = trial, outcome
            if not any(entries[i].assumptions for i in core):
                break
            smaller: list[int] | None = None
            for dropped in core:
                rest = [k for k in core if k != dropped]
                if not check(rest).realizable:
                    smaller = rest
                    break
            if smaller is None:
                break
            core, result = smaller, check(smaller)
    return Core(
        problem, tuple(entries[i] for i in core), assumed, result, len(memo),
        time.perf_counter() - began,
    )


def unrealizable_core(problem: ControlProblem) -> tuple[Objective, ...]:
    """The mission entries of a minimal unrealizable core of ``problem`` (see :func:`find_core`).

    Empty when the environment alone has no controller (e.g. a robot that cannot move at all).
    Raises :class:`InputError` when ``problem`` is realizable.
    """
    return find_core(problem).core
