"""The checker's strongly connected components against scipy's (an independent oracle)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from assured import config
from assured.planning.checker import check
from assured.planning.checker.check import _pearce_components, strong_components


def partition(label: np.ndarray) -> set[frozenset[int]]:
    groups: dict[int, set[int]] = {}
    for node, component in enumerate(label.tolist()):
        groups.setdefault(component, set()).add(node)
    return {frozenset(group) for group in groups.values()}


def scipy_partition(size: int, src: np.ndarray, dst: np.ndarray) -> tuple[int, set[frozenset[int]]]:
    graph = csr_matrix((np.ones(len(src), dtype=np.int8), (src, dst)), shape=(size, size))
    count, label = connected_components(graph, directed=True, connection="strong")
    return int(count), partition(np.asarray(label))


@st.composite
def graphs(draw: st.DrawFn) -> tuple[int, np.ndarray, np.ndarray]:
    size = draw(st.integers(1, 40))
    edges = draw(st.lists(st.tuples(st.integers(0, size - 1), st.integers(0, size - 1)),
                          max_size=3 * size))
    src = np.array([a for a, _ in edges], dtype=np.int64)
    dst = np.array([b for _, b in edges], dtype=np.int64)
    return size, src, dst


@settings(max_examples=300, deadline=None)
@given(graphs())
def test_own_components_are_scipys(graph: tuple[int, np.ndarray, np.ndarray]) -> None:
    size, src, dst = graph
    count, label = _pearce_components(size, src, dst)
    assert label.shape == (size,)
    assert sorted(set(label.tolist())) == list(range(count))  # numbered 0 .. count - 1
    assert (count, partition(label)) == scipy_partition(size, src, dst)


def test_a_long_cycle_and_a_long_chain_need_no_recursion() -> None:
    size = 50_000  # far deeper than Python's recursion limit
    chain = np.arange(size - 1, dtype=np.int64)
    assert _pearce_components(size, chain, chain + 1)[0] == size
    ring = np.arange(size, dtype=np.int64)
    assert _pearce_components(size, ring, (ring + 1) % size)[0] == 1


@pytest.mark.parametrize("limit", [0, config.CHECKER_OWN_SCC_MAX_TRANSITIONS])
def test_both_sides_of_the_size_limit_agree(monkeypatch: pytest.MonkeyPatch, limit: int) -> None:
    monkeypatch.setattr(check.config, "CHECKER_OWN_SCC_MAX_TRANSITIONS", limit)
    rng = np.random.default_rng(7)
    src, dst = rng.integers(0, 300, 600), rng.integers(0, 300, 600)
    count, label = strong_components(300, src, dst)
    assert (count, partition(label)) == scipy_partition(300, src, dst)
