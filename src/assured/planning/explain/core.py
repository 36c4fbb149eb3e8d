"""The minimal unrealizable core of a mission (``assured explain``, step 1): which mission
entries are already impossible together.

:func:`find_core` deletes entries one at a time (linear deletion) and keeps each deletion that
leaves the rest unrealizable; entries that only add environment assumptions, and the parts of
the problem that belong to no entry, are kept in every check. A check is inferred by
monotonicity where it can be, solved on the whole problem's game where the entries left out only
add goals, and a synthesis of its own otherwise.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from assured import config
from assured.errors import InputError
from assured.planning.automata.automaton import VIOLATION
from assured.planning.game.problem import ControlProblem, Objective
from assured.planning.logic.formula import Const
from assured.planning.synthesis.gr1 import Solution, solve
from assured.planning.synthesis.pipeline import SynthesisResult, synthesize

__all__ = ["Core", "entries_and_assumed", "find_core", "unrealizable_core", "whole_check"]

_ASSUMED_LABEL = "(the environment's assumptions and the parts outside the mission entries)"


@dataclass(frozen=True)
class Core:
    """A minimal unrealizable core and what finding it cost.

    ``core`` are mission entries (:class:`Objective`) of the problem: together with ``assumed``
    (entries that only add environment assumptions, and parts of the problem that belong to no
    entry: these are facts about the environment, kept in every check) they are unrealizable,
    and removing any one of them makes the rest realizable. An empty ``core`` means that the
    environment alone (with its assumptions) already has no controller. ``result`` is the
    synthesis of the core, ``checks`` the number of subsets of entries decided (each by a
    synthesis, a solve of the whole problem's game, or monotonicity).
    """

    problem: ControlProblem
    core: tuple[Objective, ...]
    assumed: tuple[Objective, ...]
    result: SynthesisResult
    checks: int
    seconds: float
    #: how many of the checks were syntheses of their own (the rest: solves of the whole
    #: problem's game, or monotonicity)
    syntheses: int = 0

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


def whole_check(
    problem: ControlProblem, *, max_states: int = config.MAX_GAME_STATES
) -> SynthesisResult:
    """The first check of :func:`find_core`: every entry, as the core search builds the problem
    (a caller that needs the verdict first hands it on, and the search does not repeat it)."""
    entries, assumed = entries_and_assumed(problem)
    return synthesize(
        _subproblem(problem, assumed, entries), minimise_controller=False, max_states=max_states
    )


def find_core(
    problem: ControlProblem,
    *,
    max_states: int = config.MAX_GAME_STATES,
    whole: SynthesisResult | None = None,
    progress: Callable[[str, int], None] | None = None,
) -> Core:
    """A minimal unrealizable core of ``problem``'s mission entries, by linear deletion.

    Algorithm: check the whole problem (it must be unrealizable) and the environment alone
    (with its assumptions; if that is unrealizable the core is empty); then drop the entries one
    by one, keeping each drop that leaves the rest unrealizable. A check (:class:`_Checks`) is
    answered, from the cheapest way on: by monotonicity from the answers so far; on the game of
    the whole problem already solved, when the entries left out only add goals (one solve, no
    compile); else by a :func:`~assured.planning.synthesis.synthesize` of its own (without
    minimising the controller). Without entries that add assumptions the search decides at
    most n + 2 subsets for n entries (n + 3 when the probe before the environment alone,
    :meth:`_Checks.probe_alone`, is a subset it would not decide otherwise), each at most the
    cost of one synthesis; the core's game is always a synthesis of its own.

    Entries that constrain only the controller (safety, guarantees, monitors with violations)
    make realizability monotone: a subset of a realizable set is realizable, so a core from
    which no single entry can be dropped has *every* proper subset realizable. An entry that
    also adds assumptions breaks that monotonicity; when the core holds one, each single
    deletion is checked again directly and the deletion restarts from any that stays
    unrealizable, so the core is still minimal under the removal of any one entry.

    ``whole``, when given, is :func:`whole_check` of ``problem`` (already run by the caller).
    Raises :class:`InputError` when ``problem`` is realizable.
    """
    began = time.perf_counter()
    entries, assumed = entries_and_assumed(problem)
    everything = list(range(len(entries)))
    checks = _Checks(problem, entries, assumed, max_states, progress)
    full = checks.synthesis(everything, whole)
    if full.realizable:
        raise InputError(
            f"mission '{problem.name}' is realizable: a controller exists, so there is nothing to "
            "explain; run 'assured synth' to build it"
        )
    core: list[int]
    checks.probe_alone()
    if not checks.realizable([]):
        core = []
    else:
        core = everything
        while True:
            index = 0
            while index < len(core):
                trial = core[:index] + core[index + 1:]
                if checks.realizable(trial):
                    index += 1
                else:
                    core = trial
            if not any(entries[i].assumptions for i in core):
                break
            smaller: list[int] | None = None
            for dropped in core:
                rest = [k for k in core if k != dropped]
                if not checks.realizable(rest):
                    smaller = rest
                    break
            if smaller is None:
                break
            core = smaller
    return Core(
        problem, tuple(entries[i] for i in core), assumed, checks.synthesis(core),
        len(checks.verdicts), time.perf_counter() - began, len(checks.results),
    )


def _only_adds_goals(objective: Objective) -> bool:
    """An entry without safety formulas and without monitors that can be violated: leaving it
    out of a problem leaves the same arena, only without its guarantees and assumptions."""
    return not objective.safety and not any(
        bool(np.any(m.table == VIOLATION)) for m in objective.monitors
    )


class _Checks:
    """The verdicts of the subsets of entries :func:`find_core` asks about, each found the
    cheapest way (see there), memoised by subset.

    *Monotonicity*: a subset of a realizable set is realizable, and a superset of an
    unrealizable one unrealizable, when the entries in between add no assumptions.
    *The whole game*: its entries' monitors are complete deterministic automata, so the game of
    every entry is the game of a subset times the monitors of the entries left out; when none of
    those can be violated (they only add goals) the product only copies states, and the subset
    is realizable exactly when the whole game is won for the subset's guarantees and
    assumptions alone.
    """

    def __init__(
        self, problem: ControlProblem, entries: tuple[Objective, ...],
        assumed: tuple[Objective, ...], max_states: int,
        progress: Callable[[str, int], None] | None = None,
    ) -> None:
        self.problem = problem
        self.progress = progress
        self.entries = entries
        self.assumed = assumed
        self.max_states = max_states
        self.verdicts: dict[frozenset[int], bool] = {}
        self.results: dict[frozenset[int], SynthesisResult] = {}

    def synthesis(
        self, chosen: Sequence[int], known: SynthesisResult | None = None
    ) -> SynthesisResult:
        """The synthesis of the subset ``chosen`` (``known`` when the caller has it)."""
        key = frozenset(chosen)
        found = self.results.get(key)
        if found is None:
            found = known
            if found is None:
                chosen_entries = [self.entries[i] for i in sorted(key)]
                sub = _subproblem(self.problem, self.assumed, chosen_entries)
                found = synthesize(sub, minimise_controller=False, max_states=self.max_states)
            self.results[key] = found
            self._record(key, found.realizable)
        return found

    def realizable(self, chosen: Sequence[int]) -> bool:
        key = frozenset(chosen)
        verdict = self.verdicts.get(key)
        if verdict is None:
            verdict = self._inferred(key)
        if verdict is None:
            verdict = self._on_whole_game(key)
        if verdict is None:
            return self.synthesis(chosen).realizable
        self._record(key, verdict)
        return verdict

    def _record(self, key: frozenset[int], verdict: bool) -> None:
        """Keep a verdict; the progress line counts the subsets decided so far."""
        known = key in self.verdicts
        self.verdicts[key] = verdict
        if self.progress is not None and not known:
            self.progress("core", len(self.verdicts))

    def probe_alone(self) -> None:
        """Before the environment alone is synthesised: the entries that cannot be dropped on the
        whole game, checked there; realizable, they make the environment alone realizable too
        (when they add no assumptions), for the cost of one solve."""
        alone: frozenset[int] = frozenset()
        if alone in self.verdicts or self._inferred(alone) is not None:
            return
        kept = frozenset(i for i, o in enumerate(self.entries) if not _only_adds_goals(o))
        if not any(self.entries[i].assumptions for i in kept):
            self.realizable(sorted(kept))

    def _inferred(self, key: frozenset[int]) -> bool | None:
        def free(difference: frozenset[int]) -> bool:
            return not any(self.entries[i].assumptions for i in difference)

        for other, verdict in self.verdicts.items():
            if verdict and key <= other and free(other - key):
                return True
            if not verdict and other <= key and free(key - other):
                return False
        return None

    def _on_whole_game(self, key: frozenset[int]) -> bool | None:
        whole = self.results.get(frozenset(range(len(self.entries))))
        if whole is None or not isinstance(whole.solution, Solution):
            return None
        if not all(_only_adds_goals(o) for i, o in enumerate(self.entries) if i not in key):
            return None
        game = whole.game
        guarantees: list[int] = []
        assumptions: list[int] = []
        next_guarantee = next_assumption = 0
        for position, objective in enumerate((*self.assumed, *self.entries)):
            kept = position < len(self.assumed) or position - len(self.assumed) in key
            count_g, count_a = len(objective.guarantees), len(objective.assumptions)
            if kept:
                guarantees += range(next_guarantee, next_guarantee + count_g)
                assumptions += range(next_assumption, next_assumption + count_a)
            next_guarantee += count_g
            next_assumption += count_a
        sub = replace(  # no guarantee left: the one guarantee 'true', as build_game makes it
            game,
            guarantees=tuple(game.guarantees[k] for k in guarantees)
            or (np.ones(game.num_states, dtype=bool),),
            guarantee_formulas=tuple(game.guarantee_formulas[k] for k in guarantees)
            or (Const(True),),
            assumptions=tuple(game.assumptions[k] for k in assumptions),
            assumption_formulas=tuple(game.assumption_formulas[k] for k in assumptions),
        )
        return solve(sub).realizable(sub.initial)


def unrealizable_core(problem: ControlProblem) -> tuple[Objective, ...]:
    """The mission entries of a minimal unrealizable core of ``problem`` (see :func:`find_core`).

    Empty when the environment alone has no controller (e.g. a robot that cannot move at all).
    Raises :class:`InputError` when ``problem`` is realizable.
    """
    return find_core(problem).core
