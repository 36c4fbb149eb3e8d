"""The progress line of long planning work: drawn only after a delay, throttled, wiped at the
end; the pipeline's callbacks at stage boundaries (synthesis, checking, explanation, FSP
composition)."""

from __future__ import annotations

import io
from pathlib import Path

import pytest

from assured import config
from assured.cli import progress_display
from assured.planning.checker.check import check_controller
from assured.planning.explain.explanation import explain
from assured.planning.fsp.model import load_fsp
from assured.planning.mission.compiler import load_mission
from assured.planning.synthesis.pipeline import synthesize
from assured.progress import ProgressLine

ROOT = Path(__file__).resolve().parent.parent
MISSION3 = ROOT / "missions" / "paper" / "mission3.yaml"


class Clock:
    def __init__(self) -> None:
        self.now_s = 100.0

    def __call__(self) -> float:
        return self.now_s


def test_the_line_waits_for_the_delay_then_is_throttled_and_wiped() -> None:
    clock, stream = Clock(), io.StringIO()
    line = ProgressLine(stream, "synthesis", clock=clock, delay_s=1.0, redraw_s=0.1)
    line("game", 10)
    clock.now_s += 0.9
    line("game", 20)
    assert stream.getvalue() == ""  # a short run shows nothing
    clock.now_s += 0.2
    line("game", 1234567)
    assert stream.getvalue() == "\r\x1b[Ksynthesis: game 1,234,567 states (1.1 s)"
    clock.now_s += 0.05
    line("game", 1234568)  # too soon: not redrawn
    line("solve", 1)  # a new stage: at once
    assert stream.getvalue().endswith("\r\x1b[Ksynthesis: solve 1 fixpoint iterations (1.2 s)")
    line.close()
    assert stream.getvalue().endswith("\r\x1b[K")
    quiet = io.StringIO()
    short = ProgressLine(quiet, "checking", clock=clock)
    short("check", 5)
    short.close()
    assert quiet.getvalue() == ""  # never drawn, nothing to wipe


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_display_is_off_without_a_terminal_or_with_json(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr("sys.stderr", io.StringIO())
    with progress_display(True) as progress:
        assert progress is None
    monkeypatch.setattr("sys.stderr", Terminal())
    with progress_display(False) as progress:
        assert progress is None


def test_on_a_terminal_synthesis_draws_its_stages(monkeypatch: pytest.MonkeyPatch) -> None:
    terminal = Terminal()
    monkeypatch.setattr("sys.stderr", terminal)
    monkeypatch.setattr(config, "PROGRESS_DELAY_S", 0.0)  # as if the work had lasted a while
    with progress_display(True) as progress:
        assert progress is not None
        synthesize(load_mission(MISSION3).problem, progress=progress)
    drawn = terminal.getvalue()
    assert "synthesis: game" in drawn and "states" in drawn
    assert drawn.endswith("\r\x1b[K")  # wiped at the end


def test_every_long_stage_reports_its_count() -> None:
    calls: list[tuple[str, int]] = []

    def record(stage: str, count: int) -> None:
        calls.append((stage, count))

    problem = load_mission(MISSION3).problem
    result = synthesize(problem, progress=record)
    assert {"game", "solve"} <= {stage for stage, _ in calls}
    explored = max(count for stage, count in calls if stage == "game")
    assert result.game_states - explored in (0, 1)  # the losing sink comes after the search
    calls.clear()
    assert result.controller is not None
    report = check_controller(problem, result.controller, progress=record)
    assert calls and calls[-1] == ("check", report.closed_loop_states)
    calls.clear()
    explain(load_mission(ROOT / "missions" / "unrealizable" / "walled_in.yaml"),
            progress=record)
    cores = [count for stage, count in calls if stage == "core"]
    assert cores == list(range(1, len(cores) + 1)) and len(cores) >= 2
    calls.clear()
    model = load_fsp(ROOT / "tests" / "fsp" / "buffer_with_handshake.lts", progress=record)
    model.control_problem()
    assert any(stage == "compose" and count > 0 for stage, count in calls)
