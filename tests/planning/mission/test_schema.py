"""The schema of mission files (:mod:`assured.planning.mission.schema`): unknown keys are errors,
values are not coerced, empty sections mean nothing, every problem is found (not only the first),
and the schema of a whole file is built from the entry shapes it is given."""

from __future__ import annotations

import subprocess
import sys
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from assured.planning.mission.messages import Problem
from assured.planning.mission.schema import (
    CELL,
    ListOf,
    Locations,
    ReactionSpec,
    SchemaError,
    WorkspaceSpec,
    ZoneSpec,
    mission_model,
)

WORKSPACE = {"rows": 2, "cols": 3}


def _problems(validate: Any, data: Any) -> list[Problem]:
    with pytest.raises(SchemaError) as caught:
        validate(data)
    return caught.value.problems


def test_values_are_not_coerced_and_unknown_keys_are_errors() -> None:
    workspace = WorkspaceSpec.schema.validate(WORKSPACE)
    assert (workspace.start, tuple(workspace.obstacles), workspace.cell_px) == ((0, 0), (), 60)
    validate = WorkspaceSpec.schema.validate
    assert _problems(validate, {"rows": "2", "cols": 3}) == [
        Problem(("rows",), "expected an integer, got '2'")]
    assert _problems(validate, {"rows": True, "cols": 2.0})[1].path == ("cols",)
    assert _problems(validate, {**WORKSPACE, "colz": 3}) == [Problem(
        ("colz",), "unknown key 'colz' (allowed: rows, cols, cell_mm, cell_px, start, obstacles)"
        "; did you mean 'cols'?", at_key=True)]
    assert _problems(validate, {**WORKSPACE, "start": [True, 0]}) == [
        Problem(("start",), "a cell is a [row, col] pair of integers, got [true, 0]")]
    assert WorkspaceSpec.schema.validate({**WORKSPACE, "cell_mm": 250}).cell_mm == 250.0
    # what was read is read-only; a changed copy is made with replace
    with pytest.raises(AttributeError, match="read-only"):
        workspace.rows = 3  # type: ignore[misc]
    moved = workspace.replace(start=(1, 1))
    assert (moved.start, moved.rows, workspace.start) == ((1, 1), 2, (0, 0))
    assert moved != workspace and moved == workspace.replace(start=(1, 1))
    assert workspace == WorkspaceSpec(rows=2, cols=3, start=(0, 0))  # a default given or not


def test_every_problem_is_found_and_missing_keys_name_what_is_needed() -> None:
    problems = _problems(WorkspaceSpec.schema.validate,
                         {"cols": 0, "cell_mm": float("inf"), "obstacles": [[0, 0], [1], "x"]})
    assert problems == [
        Problem((), "missing key 'rows' (workspace needs: rows, cols); add it"),
        Problem(("cols",), "must be at least 1, got 0"),
        Problem(("cell_mm",), "expected a finite number, got inf"),
        Problem(("obstacles", 1), "a cell is a [row, col] pair of integers, got [1]"),
        Problem(("obstacles", 2), "a cell is a [row, col] pair of integers, got 'x'"),
    ]


def test_the_model_of_a_file_has_the_entry_keys_it_is_given() -> None:
    model = mission_model({"here": Locations, "react": ReactionSpec, "zone": ZoneSpec})
    assert model.entries == ("here", "react", "zone")
    spec = model.validate({
        "workspace": WORKSPACE,
        "mission": [{"here": [[0, 1], "dock"]}, {"react": {"if": "a", "then": [1, 1]}},
                    {"zone": {"rows": [1]}}],
    })
    assert [e.kind for e in spec.mission] == ["here", "react", "zone"]
    assert spec.mission[0].value == [(0, 1), "dock"]
    assert spec.mission[1].value.if_ == "a" and spec.mission[1].value.then == (1, 1)
    [unknown] = _problems(model.validate, {"workspace": WORKSPACE,
                                           "mission": [{"patrol": [[0, 0]]}]})
    assert unknown == Problem(("mission", 0, "patrol"),
                              "unknown key 'patrol' (allowed: here, react, zone)", at_key=True)
    [two] = _problems(model.validate, {"workspace": WORKSPACE,
                                       "mission": [{"here": [[0, 0]], "zone": {"rows": [0]}}]})
    assert two.path == ("mission", 0) and "exactly one key" in two.message
    assert "got here, zone" in two.message
    # 'key:' with nothing after it: an empty mapping, whose missing keys are then named
    missing = _problems(model.validate, {"workspace": WORKSPACE, "mission": [{"react": None}]})
    assert [p.message for p in missing] == [
        "missing key 'if' (a reaction needs: if, then); add it",
        "missing key 'then' (a reaction needs: if, then); add it",
    ]


def test_empty_sections_mean_nothing() -> None:
    model = mission_model({"here": Locations})
    spec = model.validate({"workspace": WORKSPACE, "mission": None, "fluents": None,
                           "regions": None, "formulas": None})
    assert spec.mission == [] and spec.fluents == {} and spec.regions == {}
    assert not spec.formulas.safety and not spec.formulas.goals
    assert [c.name for c in spec.capabilities] == ["motion"]


_ITEMS = st.one_of(
    st.lists(st.integers(-3, 600), min_size=2, max_size=2),  # a cell
    st.tuples(st.integers(0, 9), st.integers(0, 9)),
    st.lists(st.one_of(st.integers(0, 9), st.booleans(), st.floats(0, 9), st.text(max_size=2)),
             max_size=3),
    st.text(max_size=3), st.integers(), st.none(),
    st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
)


@given(st.lists(_ITEMS, max_size=40))
def test_a_list_of_cells_checked_at_once_is_checked_as_item_by_item(items: list[Any]) -> None:
    # the oracle: each item on its own
    expected_problems: list[Problem] = []
    one_by_one = [CELL.check(item, ("cells", i), expected_problems) for i, item in enumerate(items)]
    problems: list[Problem] = []
    result = ListOf(CELL).check(items, ("cells",), problems)
    assert problems == expected_problems
    if not expected_problems:
        assert result == one_by_one
        assert all(type(cell) is tuple for cell in result)


def test_reading_a_mission_imports_no_validation_library() -> None:
    """A fresh interpreter reads a good and a bad mission with no validation library loaded (it
    was a large part of every command's start-up)."""
    script = (
        "import sys\n"
        "from assured.planning.mission.compiler import WORKED_EXAMPLE, parse_mission\n"
        "parse_mission(WORKED_EXAMPLE, 'good.yaml')\n"
        "try:\n"
        "    parse_mission('workspace: {rows: two}\\n', 'bad.yaml')\n"
        "except ValueError as err:\n"
        "    print(str(err).splitlines()[0])\n"
        "print(sorted({m.split('.')[0] for m in sys.modules}\n"
        "             & {'pydantic', 'pydantic_core', 'msgspec', 'attrs', 'cattrs'}))\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, check=True)
    assert done.stdout.splitlines() == [
        "bad.yaml:1:12: workspace: missing key 'cols' (workspace needs: rows, cols); add it",
        "[]"]
