"""Mission loading against the whole run, per grid size of the family, in one process.

For each N it prints, best of ``--repeat``: reading the file (YAML to plain data, the
``compose`` pass of ``planning/mission/source.py``), the schema check, the compilation (the
environment LTS, the patterns' fluents and monitors: ``parse_mission`` minus the two before),
the synthesis (``synthesize``: game, solver, strategy, minimisation) and the share of reading
plus checking in their sum. ``--compare`` also reads the file as the positional pass alone
does (no bulk lists: what every file cost before).

    python benchmarks/loading.py [--sizes 64 128 256 512] [--repeat 3] [--compare]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import TypeVar

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from assured.planning.mission import registry  # noqa: E402
from assured.planning.mission.compiler import parse_mission  # noqa: E402
from assured.planning.mission.source import compose  # noqa: E402
from assured.planning.synthesis.pipeline import synthesize  # noqa: E402
from family import mission_yaml  # noqa: E402

T = TypeVar("T")


def best_of(repeat: int, work: Callable[[], T]) -> tuple[float, T]:
    """The least seconds of ``repeat`` calls of ``work``, and its last value."""
    best = float("inf")
    for _ in range(repeat):
        began = time.perf_counter()
        value = work()
        best = min(best, time.perf_counter() - began)
    return best, value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[64, 128, 256, 512])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--compare", action="store_true")
    args = parser.parse_args()
    schema = registry.mission_schema()
    print(f"{'N':>4} {'read s':>8} {'check s':>8} {'compile s':>10} {'synth s':>8} "
          f"{'loading %':>10}" + (f" {'positional read s':>18}" if args.compare else ""))
    for n in args.sizes:
        text = mission_yaml(n)
        read, document = best_of(args.repeat, partial(compose, text, "m.yaml"))
        check, _ = best_of(args.repeat, partial(schema.validate, document.data))
        whole, mission = best_of(1, partial(parse_mission, text, "m.yaml"))
        solve, _ = best_of(1, partial(synthesize, mission.problem))
        compile_only = max(whole - read - check, 0.0)
        share = 100 * (read + check) / (whole + solve)
        line = (f"{n:>4} {read:>8.3f} {check:>8.3f} {compile_only:>10.3f} {solve:>8.3f} "
                f"{share:>9.1f}%")
        if args.compare:
            slow, _ = best_of(args.repeat, partial(compose, text, "m.yaml", bulk=False))
            line += f" {slow:>18.3f}"
        print(line, flush=True)


if __name__ == "__main__":
    main()
