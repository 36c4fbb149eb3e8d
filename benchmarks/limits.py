"""Limits benchmark: the inputs that used to crash or hang ``assured synth``, with their figures.

1. *Patrol-avoid-alert on 512 x 512 with 600 avoided cells*: patrol of two far corners, 600
   avoided cells (plain ``avoid``), the alert in the bottom half (target: within 60 s and 2 GB).
2. *Avoidance of 600 cells in every form* on a 40 x 40 grid: ``avoid``, an avoided region,
   ``future_avoidance`` and ``past_avoidance`` (they used to end in a RecursionError).
3. *Counting*: ``lower``, ``exact`` and ``upper_restricted_avoidance`` with ``times: 10000`` on
   the paper's 4 x 5 grid (target: seconds, mission loading included).
4. *Fair patrolling and fair visit over 32 locations* (target: seconds): the exact monitor
   would need 2^32 - 1 states (no smaller one exists), so beyond 10 locations they are solved in
   their sound strengthening, a cyclic-order counter of n + 1 (visit: 2n) states
   (docs/semantics.md); the controller is then checked by ``assured check`` against the formula
   as written (one two-state monitor per location), and that check is a row of its own. 10
   locations (the exact reading's bound) are synthesised for comparison.

Each run is a fresh ``assured synth MISSION --json`` (or ``assured check``) process, start-up
included, one run each: wall and CPU seconds (the CPU figure is the one to read on a shared
machine), peak RSS, exit code, game/controller sizes (for a check: closed-loop states) and, for
fair entries, the reading.

    python benchmarks/limits.py [--only NAME ...] [--timeout 300]
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from synthesis import run_measured  # noqa: E402


def _cells(rows: int, cols: int, count: int, keep: set[tuple[int, int]],
           seed: int) -> list[list[int]]:
    """``count`` random cells off the first row and last column (so a way stays open)."""
    rng = random.Random(seed)
    chosen: set[tuple[int, int]] = set()
    while len(chosen) < count:
        cell = (rng.randrange(1, rows), rng.randrange(0, cols - 1))
        if cell not in keep:
            chosen.add(cell)
    return [list(c) for c in sorted(chosen)]


def missions() -> dict[str, str]:
    big = 512
    avoided_big = json.dumps(_cells(big, big, 600, {(0, 0), (big - 1, big - 1)}, 1))
    side = 40
    avoided = json.dumps(_cells(side, side, 600, {(0, 0), (side - 1, side - 1)}, 2))
    small = "workspace: {rows: 4, cols: 5, start: [0, 0]}\n"
    patrol = f"  - patrol: [[0, 0], [{side - 1}, {side - 1}]]\n"
    grid = f"workspace: {{rows: {side}, cols: {side}, start: [0, 0]}}\n"
    fair = [[r, c] for r in range(0, 8, 2) for c in range(0, 16, 2)]
    return {
        "512x512 patrol-avoid-alert, 600 avoided": (
            f"name: big\nworkspace: {{rows: {big}, cols: {big}, start: [0, 0]}}\n"
            "capabilities: [motion, alert]\nmission:\n"
            f"  - patrol: [[0, 0], [{big - 1}, {big - 1}]]\n  - avoid: {avoided_big}\n"
            f"  - alert_in: {{rows: {list(range(big // 2, big))}}}\n"
        ),
        "avoid 600 cells": f"name: a\n{grid}mission:\n{patrol}  - avoid: {avoided}\n",
        "avoid a region of 600 cells": (
            f"name: r\n{grid}regions: {{Bad: {avoided}}}\nmission:\n{patrol}  - avoid: [Bad]\n"
        ),
        "future_avoidance of 600 cells": (
            f"name: f\n{grid}mission:\n{patrol}"
            f"  - future_avoidance: {{if: [{side - 1}, {side - 1}], avoid: {avoided}}}\n"
        ),
        "past_avoidance of 600 cells": (
            f"name: p\n{grid}mission:\n{patrol}"
            f"  - past_avoidance: {{until: [{side - 1}, {side - 1}], avoid: {avoided}}}\n"
        ),
        "lower_restricted_avoidance times 10000": (
            f"name: l\n{small}mission:\n"
            "  - lower_restricted_avoidance: {location: [3, 4], times: 10000}\n"
        ),
        "exact_restricted_avoidance times 10000": (
            f"name: e\n{small}mission:\n"
            "  - exact_restricted_avoidance: {location: [3, 4], times: 10000}\n"
        ),
        "upper_restricted_avoidance times 10000": (
            f"name: u\n{small}mission:\n  - patrol: [[0, 0]]\n"
            "  - upper_restricted_avoidance: {location: [3, 4], times: 10000}\n"
        ),
        "fair_patrolling 10 locations (exact)": (
            f"name: f10\nworkspace: {{rows: 8, cols: 16, start: [0, 0]}}\nmission:\n"
            f"  - fair_patrolling: {json.dumps(fair[:10])}\n"
        ),
        "fair_patrolling 32 locations": (
            f"name: f32\nworkspace: {{rows: 8, cols: 16, start: [0, 0]}}\nmission:\n"
            f"  - fair_patrolling: {json.dumps(fair)}\n"
        ),
        "fair_visit 32 locations": (
            f"name: v32\nworkspace: {{rows: 8, cols: 16, start: [0, 0]}}\nmission:\n"
            f"  - fair_visit: {json.dumps(fair)}\n"
        ),
    }


def _reading(summary: dict[str, object]) -> str:
    """``strengthened``/``exact`` of the first fair entry, or nothing."""
    readings = summary.get("readings") or []
    assert isinstance(readings, list)
    return str(readings[0]).split(": ", 1)[1].split(" (")[0] if readings else ""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", default=None, help="substrings of the names to run")
    parser.add_argument("--timeout", type=float, default=300.0)
    args = parser.parse_args()
    print(f"{'workload':44} {'exit':>4} {'wall s':>8} {'cpu s':>8} {'peak MB':>8} "
          f"{'game states':>12} {'controller':>10}  reading")
    with tempfile.TemporaryDirectory() as folder:
        for name, text in missions().items():
            if args.only and not any(part in name for part in args.only):
                continue
            path = Path(folder) / "mission.yaml"
            path.write_text(text)
            written = Path(folder) / "out"
            seconds, cpu, peak_mb, code, out = run_measured(
                [sys.executable, "-m", "assured", "synth", str(path), "--json", "-o",
                 str(written)], args.timeout,
            )
            game = controller = "-"
            reading = ""
            if out.strip():
                summary = json.loads(out)
                game = f"{summary.get('game_states', '-'):,}" if "game_states" in summary else "-"
                controller = str(summary.get("controller_states", "-"))
                reading = _reading(summary)
            print(f"{name:44} {code:>4} {seconds:>8.2f} {cpu:>8.2f} {peak_mb:>8.0f} {game:>12} "
                  f"{controller:>10}  {reading}", flush=True)
            if reading != "strengthened" or code != 0:
                continue
            seconds, cpu, peak_mb, code, out = run_measured(
                [sys.executable, "-m", "assured", "check", str(path),
                 str(written / "controller.json"), "--json"], args.timeout,
            )
            loop = f"{json.loads(out)['closed_loop_states']:,}" if out.strip() else "-"
            print(f"{'  check against the formula as written':44} {code:>4} {seconds:>8.2f} "
                  f"{cpu:>8.2f} {peak_mb:>8.0f} {loop:>12} {'-':>10}  exact", flush=True)


if __name__ == "__main__":
    main()
