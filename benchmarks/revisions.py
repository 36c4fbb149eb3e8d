"""Side by side: ``assured synth`` of two source trees on the same missions, in one run.

This machine's speed drifts with load, so a revision is never compared with figures taken at
another time: the trees are run alternately (A, B, A, B, ...), each run a fresh process pinned
to one core, and the ratio of the best and of the median runs is printed per grid size. The
solver's own seconds (``seconds`` of the JSON summary: synthesis without loading) and the whole
process are both reported, with the peak memory.

    python benchmarks/revisions.py --tree before=/path/to/old/src --tree after=src \\
        [--sizes 64 128] [--repeat 5] [--can-fail]

``--can-fail`` runs the family with moves that may fail (the "delayed" family). ``cpu s`` is the
child's user + system time (best run), steadier than wall time on a loaded machine.

A tree is the ``src`` folder of a checkout (``git worktree add /tmp/old REV`` makes one); the
interpreter is this one, so both trees run with the same dependencies.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from family import write_family  # noqa: E402
from synthesis import _has_taskset, compile_tree, run_measured  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tree", action="append", required=True,
                        help="NAME=PATH of a source tree (give two)")
    parser.add_argument("--sizes", type=int, nargs="+", default=[64, 128])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--can-fail", action="store_true", help="moves may fail (delayed)")
    args = parser.parse_args()
    trees = dict(item.split("=", 1) for item in args.tree)
    if len(trees) != 2:
        parser.error("give exactly two trees: --tree before=PATH --tree after=PATH")
    for name, path in trees.items():
        if not (Path(path) / "assured" / "__init__.py").is_file():
            parser.error(f"{name}: {path} is not a source tree (no assured/__init__.py in it)")
        compile_tree(Path(path))
    pin = ["taskset", "-c", "0"] if _has_taskset() else []
    names = list(trees)
    print(f"{'N':>4} {'tree':>8} {'game states':>12} {'solver s':>9} {'process s':>10} "
          f"{'median s':>9} {'cpu s':>7} {'peak MB':>8}")
    with tempfile.TemporaryDirectory() as folder:
        paths = write_family(Path(folder), args.sizes, can_fail=args.can_fail)
        for n in args.sizes:
            runs: dict[str, list[tuple[float, float, float, float]]] = {
                name: [] for name in names}
            states: dict[str, object] = {}
            for _ in range(args.repeat):
                for name in names:  # alternate, so drift hits both alike
                    env = dict(os.environ, PYTHONPATH=str(Path(trees[name]).resolve()))
                    seconds, cpu, peak, code, text = run_measured(
                        [*pin, sys.executable, "-m", "assured", "synth", str(paths[n]),
                         "--json"], timeout=900, env=env)
                    if code != 0:
                        print(f"{n:>4} {name:>8} assured synth exited {code}")
                        continue
                    summary = json.loads(text)
                    states[name] = summary["game_states"]
                    runs[name].append((float(summary["seconds"]), seconds, peak, cpu))
            for name in names:
                if not runs[name]:
                    continue
                solver = min(r[0] for r in runs[name])
                whole = min(r[1] for r in runs[name])
                median = statistics.median(r[1] for r in runs[name])
                peak = max(r[2] for r in runs[name])
                cpu = min(r[3] for r in runs[name])
                print(f"{n:>4} {name:>8} {states[name]:>12,} {solver:>9.3f} {whole:>10.3f} "
                      f"{median:>9.3f} {cpu:>7.3f} {peak:>8.1f}")
            if all(runs[name] for name in names):
                a, b = names
                best = [min(r[0] for r in runs[x]) for x in names]
                whole = [min(r[1] for r in runs[x]) for x in names]
                print(f"{n:>4} {b + '/' + a:>8} solver {best[1] / best[0]:.3f}x, "
                      f"process {whole[1] / whole[0]:.3f}x (below 1: {b} is faster)", flush=True)


if __name__ == "__main__":
    main()
