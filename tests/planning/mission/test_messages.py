"""Schema errors of mission files as messages: each problem the schema finds, at the YAML node it
came from, with the key path, what was expected, the allowed or needed keys and the closest known
key."""

from __future__ import annotations

import pytest

from assured.errors import MissionError
from assured.planning.mission.compiler import parse_mission
from support.missions import BASE, assert_mission_error

BAD = [
    # (description, text, expected substring)
    ("unknown entry key", BASE.replace("- patrol", "- patroll"),
     "m.yaml:5:5: mission[0]: unknown key 'patroll' (allowed: visit, visit_any, "),
    ("unknown top-level key", BASE + "obstacles: []\n",
     "m.yaml:6:1: top level: unknown key 'obstacles' (allowed: name, workspace, regions, "
     "capabilities, "
     "fluents, mission, formulas)"),
    ("unknown workspace key", BASE.replace("cols: 5", "cols: 5, colz: 3"),
     "m.yaml:2:31: workspace: unknown key 'colz' (allowed: rows, cols, cell_mm, cell_px, start, "
     "obstacles)"),
    ("missing workspace", "name: no grid\nmission:\n  - patrol: [[0, 0]]\n",
     "m.yaml:1:1: top level: missing key 'workspace' (a mission file needs: workspace)"),
    ("missing rows", BASE.replace("rows: 4, ", ""),
     "m.yaml:2:12: workspace: missing key 'rows' (workspace needs: rows, cols)"),
    ("cell not a pair", BASE.replace("[3, 4]]", "[3]]"),
     "m.yaml:5:22: mission[0].patrol[1]: a cell is a [row, col] pair of integers, got [3]"),
    ("cell of text", BASE.replace("[3, 4]]", "[3, x]]"),
     "mission[0].patrol[1]: a cell is a [row, col] pair of integers, got [3, 'x']"),
    ("two keys in one entry", BASE + "  - {patrol: [[0, 1]], avoid: [[0, 3]]}\n",
     "m.yaml:6:5: mission[1]: each mission entry has exactly one key (one pattern, such as "
     "patrol, avoid or alert_in), "
     "got avoid, patrol"),
    ("entry is a bare word", BASE + "  - patrol\n",
     "m.yaml:6:5: mission[1]: expected a mapping (key: value), got 'patrol'"),
    ("empty patrol", BASE.replace("[[0, 0], [3, 4]]", "[]"),
     "m.yaml:5:13: mission[0].patrol: needs at least 1 item(s)"),
    ("rows zero", BASE.replace("rows: 4", "rows: 0"),
     "m.yaml:2:19: workspace.rows: must be at least 1, got 0"),
    ("rows text", BASE.replace("rows: 4", "rows: four"),
     "m.yaml:2:19: workspace.rows: expected an integer, got 'four'"),
    ("unknown capability", BASE.replace("[motion, alert]", "[motion, alrt]"),
     "m.yaml:3:24: capabilities[1]: unknown capability 'alrt' (allowed: motion, alert)"),
    ("capability option type", BASE.replace("[motion, alert]", "[{motion: {can_fail: yes}}]"),
     "m.yaml:3:36: capabilities[0].motion.can_fail: expected true or false, got 'yes'"),
    ("unknown capability option", BASE.replace("[motion, alert]", "[{motion: {fails: true}}]"),
     "m.yaml:3:26: capabilities[0].motion: unknown key 'fails' (allowed: can_fail)"),
    ("alert zone empty", BASE + "  - alert_in: {}\n",
     "m.yaml:6:15: mission[1].alert_in: the alert zone is empty"),
    ("unknown zone key", BASE + "  - alert_in: {row: [2]}\n",
     "m.yaml:6:16: mission[1].alert_in: unknown key 'row' (allowed: rows, cols, cells)"),
    ("fluent missing off", BASE + "fluents:\n  F: {on: [at.0.0]}\n",
     "m.yaml:7:6: fluents.F: missing key 'off' (a fluent needs: on, off)"),
    ("formula not text", BASE + "formulas:\n  goals: [3]\n",
     "m.yaml:7:11: formulas.goals[0]: expected text"),
    ("unknown formulas key", BASE + "formulas:\n  liveness: []\n",
     "m.yaml:7:3: formulas: unknown key 'liveness' (allowed: safety, goals, assumptions)"),
    ("blank name", BASE.replace("test mission", "'   '"),
     "m.yaml:1:7: name: the mission name is blank"),
]


@pytest.mark.parametrize(("text", "expected"), [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_values_raise_mission_error_with_place_and_key(text: str, expected: str) -> None:
    assert_mission_error(text, expected)


def test_several_schema_problems_are_reported_in_file_order() -> None:
    text = "name: 3\nworkspace: {rows: a, cols: b, q: 1}\nmission: 5\n"
    with pytest.raises(MissionError) as caught:
        parse_mission(text, "m.yaml")
    lines = [line for line in str(caught.value).splitlines() if line.startswith("m.yaml:")]
    assert lines == [
        "m.yaml:1:7: name: expected text (quote it if it looks like a number or true/false), "
        "got 3",
        "m.yaml:2:19: workspace.rows: expected an integer, got 'a'",
        "m.yaml:2:28: workspace.cols: expected an integer, got 'b'",
        "m.yaml:2:31: workspace: unknown key 'q' (allowed: rows, cols, cell_mm, cell_px, start, "
        "obstacles)",
        "m.yaml:3:10: mission: expected a list ([a, b] or one '- ' item per line), got 5",
    ]
