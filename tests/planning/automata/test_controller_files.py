"""The controller file as written: the bulk writer gives the text of ``json.dumps(indent=1)``,
and what it writes reads back as the same controller."""

from __future__ import annotations

import json

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from assured.planning.automata.controller_files import (
    FORMAT,
    VERSION,
    controller_from_json,
    controller_to_json,
)
from assured.planning.automata.lts import LTS

# names with quotes, backslashes, control characters and non-ASCII letters, as JSON escapes them
NAMES = st.text(alphabet=st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=6)


@st.composite
def controllers(draw: st.DrawFn) -> tuple[LTS, str]:
    actions = tuple(draw(st.lists(NAMES, unique=True, max_size=6)))
    num_states = draw(st.integers(1, 5))
    count = draw(st.integers(0, 8)) if actions else 0
    state = st.integers(0, num_states - 1)
    src = draw(st.lists(state, min_size=count, max_size=count))
    act = draw(st.lists(st.integers(0, max(len(actions) - 1, 0)), min_size=count, max_size=count))
    dst = draw(st.lists(state, min_size=count, max_size=count))
    controllable = frozenset(draw(st.lists(st.sampled_from(actions)))) if actions else frozenset()
    lts = LTS(actions, controllable, num_states, np.array(src, dtype=np.int64),
              np.array(act, dtype=np.int64), np.array(dst, dtype=np.int64),
              draw(state), draw(NAMES))
    return lts, draw(NAMES)


@settings(max_examples=150, deadline=None)
@given(controllers())
def test_the_text_is_what_json_dumps_with_indent_one_writes(case: tuple[LTS, str]) -> None:
    controller, mission = case
    document = {
        "format": FORMAT, "version": VERSION, "name": controller.name, "mission": mission,
        "initial": controller.initial, "num_states": controller.num_states,
        "actions": list(controller.actions), "controllable": sorted(controller.controllable),
        "transitions": [[s, a, t] for s, a, t in controller.transitions()],
    }
    text = controller_to_json(controller, mission=mission)
    assert text == json.dumps(document, indent=1)
    back = controller_from_json(text)
    assert back.actions == controller.actions and back.controllable == controller.controllable
    assert back.transitions() == controller.transitions()
    assert (back.initial, back.num_states, back.name) == (
        controller.initial, controller.num_states, controller.name)
