"""``group_rows`` numbers equal rows as ``np.unique(..., axis=0)`` does, with the first row of
each group, through both of its paths (a counting pass over a small key range, a sort of a
sparse one) and the renumbering of keys that would grow too large."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from assured.planning.automata.lts import group_rows


@st.composite
def tables(draw: st.DrawFn) -> tuple[list[np.ndarray], list[int], int]:
    rows = draw(st.integers(0, 40))
    # small bounds (a counting pass), huge ones (sparse keys: a sort), and enough columns of
    # bound 2**20 that the packed key must be renumbered on the way
    bounds = draw(st.lists(st.sampled_from([1, 2, 3, 7, 2**20, 2**33]), min_size=1, max_size=5))
    columns = [np.array(draw(st.lists(st.integers(0, min(b - 1, 5) if b < 2**20 else b - 1),
                                      min_size=rows, max_size=rows)), dtype=np.int64)
               for b in bounds]
    return columns, bounds, rows


@settings(max_examples=300, deadline=None)
@given(tables())
def test_groups_are_numbered_as_numpy_unique_numbers_rows(
    case: tuple[list[np.ndarray], list[int], int]
) -> None:
    columns, bounds, rows = case
    group, first = group_rows(columns, bounds, rows)
    if rows == 0:
        assert len(group) == 0 and len(first) == 0
        return
    matrix = np.stack(columns, axis=1)
    unique, inverse = np.unique(matrix, axis=0, return_inverse=True)
    assert group.tolist() == np.asarray(inverse).reshape(-1).tolist()
    assert matrix[first].tolist() == unique.tolist()
    assert all(group[f] == g and not (group[:f] == g).any() for g, f in enumerate(first.tolist()))
