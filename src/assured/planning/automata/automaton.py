"""Deterministic automata over actions: fluents and safety monitors as the game product sees them.

A :class:`Monitor` reads every action of the environment. Actions it does not list fall into
class 0; the listed ones into classes ``1..``. ``table[state, class]`` is the next state, or
:data:`VIOLATION` when that action violates the safety property the monitor stands for. Fluents
are two-state monitors whose state is the fluent's value; a safety monitor's states carry the
values of the fluents its formula reads, so goals can be evaluated on any monitor state.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from itertools import repeat
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from assured.errors import GameTooLargeError
from assured.planning.logic.formula import Fluent, Formula

VIOLATION = -1

IntTable = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True, eq=False)
class Monitor:
    """A complete deterministic automaton over action classes.

    Parameters
    ----------
    name:
        What it stands for (a fluent name, or the text of a safety formula).
    classes:
        Action -> class id (``>= 1``); every other action is class 0.
    table:
        ``(num_states, num_classes)`` array of next states, :data:`VIOLATION` for a violation.
    initial:
        Initial state.
    values:
        Fluent name -> boolean array over states: the fluent's value in each monitor state.
    source:
        The formula compiled into this monitor, if any.
    """

    name: str
    classes: Mapping[str, int]
    table: IntTable
    initial: int = 0
    values: Mapping[str, BoolArray] = field(default_factory=dict)
    source: Formula | None = None

    @property
    def num_states(self) -> int:
        return int(self.table.shape[0])

    @property
    def num_classes(self) -> int:
        return int(self.table.shape[1])

    @property
    def alphabet(self) -> frozenset[str]:
        """The actions that may change this monitor's state."""
        return frozenset(self.classes)

    def class_of(self, action: str) -> int:
        return self.classes.get(action, 0)

    def step(self, state: int, action: str) -> int:
        """Next state after ``action`` from ``state`` (:data:`VIOLATION` for a violation)."""
        return int(self.table[state, self.class_of(action)])

    def class_array(self, actions: tuple[str, ...]) -> npt.NDArray[np.int64]:
        """Class id of each action of an environment alphabet (distinct names), for vectorised
        stepping. A monitor of a few actions (an action atom) finds them by a scan of the
        alphabet rather than looking every name of a grid's alphabet up."""
        if len(self.classes) > _SCANNED_ACTIONS:
            return np.fromiter(map(self.classes.get, actions, repeat(0)), dtype=np.int64,
                               count=len(actions))
        array = np.zeros(len(actions), dtype=np.int64)
        for name, number in self.classes.items():
            if name in actions:
                array[actions.index(name)] = number
        return array


#: Up to this many listed actions, :meth:`Monitor.class_array` scans the alphabet for each.
_SCANNED_ACTIONS = 4


def fluent_monitor(fluent: Fluent) -> Monitor:
    """Two states, the fluent's value: class 1 initiates, class 2 terminates, others stay.

    An action in both sets initiates (MTSA gives the initiating set priority)."""
    classes = {a: 2 for a in fluent.terminating}
    classes.update({a: 1 for a in fluent.initiating})
    table = np.array([[0, 1, 0], [1, 1, 0]], dtype=np.int64)
    return Monitor(
        fluent.name, classes, table, int(fluent.initial),
        {fluent.name: np.array([False, True])},
    )


def action_monitor(action: str) -> Monitor:
    """The fluent "``action`` just happened": true after it, false after any other action."""
    table = np.array([[0, 1], [0, 1]], dtype=np.int64)
    return Monitor(action, {action: 1}, table, 0, {action: np.array([False, True])})


State = TypeVar("State", bound=Hashable)


def explore(
    start: State,
    kinds: Sequence[Any],
    step: Callable[[State, Any], State | None],
    *,
    max_states: int,
    what: str,
) -> tuple[list[list[int]], list[State]]:
    """Breadth-first construction of a deterministic automaton from ``start``.

    ``step(state, class)`` is the next state (``None`` for a violation). Returns the table rows
    (``VIOLATION`` where ``step`` gave None) and the states in the order they were numbered.
    O(|states| |kinds|) calls of ``step``."""
    index: dict[State, int] = {start: 0}
    order = [start]
    rows: list[list[int]] = []
    head = 0
    while head < len(order):
        state = order[head]
        head += 1
        row: list[int] = []
        for cls in kinds:
            key = step(state, cls)
            if key is None:
                row.append(VIOLATION)
                continue
            target = index.get(key)
            if target is None:
                target = index[key] = len(order)
                order.append(key)
                if len(order) > max_states:
                    raise GameTooLargeError(
                        f"{what} has more than {max_states} states, the limit of one monitor; "
                        "split it into smaller formulas or entries"
                    )
            row.append(target)
        rows.append(row)
    return rows, order
