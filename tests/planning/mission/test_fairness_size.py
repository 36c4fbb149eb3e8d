"""The size of the fairness monitors (fair visit, fair patrolling): the exact one has exactly
2^n - 1 states for n disjoint locations (the minimal deterministic monitor of the template's
safety part) and is refused before it is built when that is over the monitor limit; the
strengthening used beyond the exact bound grows linearly (n + 1 states for patrolling, 2n for a
visit), and the exact form kept for the checker is n monitors of two states."""

from __future__ import annotations

import pytest

from assured import config
from assured.errors import GameTooLargeError
from assured.planning.automata.monitors import MAX_MONITOR_STATES
from assured.planning.mission.patterns import (
    EXACT,
    STRENGTHENED,
    fair_patrolling,
    fair_visit,
    fairness_bits,
    fairness_conjuncts,
    fairness_order,
)


def locations(n: int) -> list[tuple[int, int]]:
    return [(0, 2 * k) for k in range(n)]


def arrival_sets(n: int) -> list[frozenset[str]]:
    return [frozenset({f"at.0.{2 * k}"}) for k in range(n)]


@pytest.mark.parametrize("n", range(1, 9))
def test_the_minimal_fairness_monitor_has_two_to_the_n_minus_one_states(n: int) -> None:
    # tabulate minimises (Moore's refinement), so this is the size of the minimal monitor
    assert fairness_bits("f", arrival_sets(n)).num_states == 2**n - 1


def test_the_exact_fairness_over_the_monitor_limit_is_refused_before_it_is_built() -> None:
    too_many = MAX_MONITOR_STATES.bit_length()
    with pytest.raises(GameTooLargeError, match=rf"{too_many} locations.*2\^{too_many} - 1"):
        fair_patrolling(locations(too_many), exact_locations=too_many)
    with pytest.raises(GameTooLargeError, match="32 locations"):
        fair_visit(locations(32), exact_locations=32)


@pytest.mark.parametrize("n", [2, 5, 11, 32, 100])
def test_the_strengthening_grows_linearly(n: int) -> None:
    sets = arrival_sets(n)
    assert fairness_order("o", sets).num_states == n + 1
    assert fairness_order("o", sets, value="done").num_states == 2 * n
    assert [m.num_states for m in fairness_conjuncts("f", sets)] == [2] * n


def test_the_bound_switches_the_reading() -> None:
    bound = config.FAIR_EXACT_LOCATIONS
    for compile_entry in (fair_patrolling, fair_visit):
        exact = compile_entry(locations(bound))
        strengthened = compile_entry(locations(bound + 1))
        assert exact.reading is not None and exact.reading.kind == EXACT
        assert exact.original is None
        assert exact.reading.monitor_states == 2**bound - 1
        assert strengthened.reading is not None and strengthened.reading.kind == STRENGTHENED
        assert strengthened.original is not None  # the exact form, for the checker
        assert strengthened.reading.exact_states == 2 ** (bound + 1) - 1
        assert "strengthened" in strengthened.reading.describe()
        # the strengthening's monitors are linear; the exact form's are one bit per location
        assert max(m.num_states for m in strengthened.monitors) <= 2 * (bound + 1)
        assert sum(m.num_states == 2 for m in strengthened.original.monitors) >= bound + 1


def test_32_locations_compile_at_once_in_linear_size() -> None:
    patrolled = fair_patrolling(locations(32))
    assert patrolled.reading is not None and patrolled.reading.monitor_states == 33
    visited = fair_visit(locations(32))
    assert visited.reading is not None and visited.reading.monitor_states == 64
