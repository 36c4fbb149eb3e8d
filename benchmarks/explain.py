"""``assured explain`` of the unrealizable family, whole process, two source trees side by side.

The mission is the family of ``peers.py`` with the corner (N-1, N-1) walled in (so no controller
exists), with moves that never fail (``nominal``) and with moves that may fail, assumed not to
fail forever (``failing``). Each run is a fresh ``assured explain MISSION --json`` process pinned
to one core (``taskset -c 0`` when present), start-up included; the trees run alternately
(A, B, A, B, ...) so that the machine's drift hits them alike. Printed per size and variant:
min and median wall seconds, min CPU seconds (the figure to read on a shared machine), peak RSS,
and the ratio of the medians; the explanations of the two trees are compared (core, causes and
the play, without the checks and seconds the core cost) and a difference is printed.

    python benchmarks/explain.py --tree before=/path/to/old/src --tree after=src \\
        [--sizes 32 64 128] [--repeat 5] [--callgrind 32]

A tree is the ``src`` folder of a checkout (``git worktree add /tmp/before REV`` makes one); the
interpreter is this one, so both trees run with the same dependencies. With one ``--tree`` only
that tree is measured. ``--callgrind N ...`` also counts the instructions of one run per tree
and variant at those sizes under valgrind's callgrind (``PYTHONHASHSEED=0``; about 50 times
slower than a plain run): counts do not move with the machine's load.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from peers import family_yaml  # noqa: E402
from synthesis import _has_taskset, compile_tree, run_measured  # noqa: E402

TARGET_SECONDS = {64: 1.0}  # the failing-moves variant at 64 x 64, whole process
VARIANTS = {"nominal": False, "failing": True}
#: the cost figures of the core's line: "(4 syntheses, 5.87 s)", "(4 checks, 2 syntheses, 0.41 s)"
_COST = re.compile(r"\(\d+ [a-z0-9, ]*syntheses, \d+\.\d+ s\)")


def _tree_env(tree: Path) -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=str(tree.resolve()))


def _explanation(text: str) -> str:
    """The explanation in a run's JSON, without what finding it cost."""
    if not text.strip():
        return "(no output)"
    document = json.loads(text)
    explanation = document.get("explanation") or {}
    text = " ".join(" ".join(explanation.get("lines", ["(realizable)"])).split())
    return _COST.sub("(cost)", text)  # compared as words: a longer cost figure wraps elsewhere


def instructions(argv: list[str], env: dict[str, str], timeout: float) -> int | None:
    """Instructions of one run under callgrind (its ``Collected`` line), None if it failed."""
    run = subprocess.run(
        ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", *argv],
        env=dict(env, PYTHONHASHSEED="0"), capture_output=True, text=True, timeout=timeout,
        check=False,
    )
    found = re.search(r"Collected\s*:\s*(\d+)", run.stderr)
    return int(found.group(1)) if found else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tree", action="append", required=True,
                        help="NAME=PATH of a source tree (one or two)")
    parser.add_argument("--sizes", type=int, nargs="+", default=[32, 64, 128])
    parser.add_argument("--variants", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds per run")
    parser.add_argument("--callgrind", type=int, nargs="*", default=[],
                        help="sizes at which to count instructions too")
    args = parser.parse_args()
    trees = {name: Path(path) for name, path in (item.split("=", 1) for item in args.tree)}
    if not 1 <= len(trees) <= 2:
        parser.error("give one or two trees: --tree before=PATH --tree after=PATH")
    for name, path in trees.items():
        if not (path / "assured" / "__init__.py").is_file():
            parser.error(f"{name}: {path} is not a source tree (no assured/__init__.py in it)")
        compile_tree(path)
    pin = ["taskset", "-c", "0"] if _has_taskset() else []
    names = list(trees)
    print(f"{'N':>4} {'variant':>8} {'tree':>8} {'min s':>7} {'median s':>9} {'cpu s':>7} "
          f"{'peak MB':>8} {'exit':>5} {'ratio':>7}")
    with tempfile.TemporaryDirectory() as folder:
        for n in args.sizes:
            for variant in args.variants:
                path = Path(folder) / f"explain{n}-{variant}.yaml"
                path.write_text(family_yaml(n, True, can_fail=VARIANTS[variant]),
                                encoding="utf-8")
                argv = [sys.executable, "-m", "assured", "explain", str(path), "--json"]
                runs: dict[str, list[tuple[float, float, float, int]]] = {x: [] for x in names}
                texts: dict[str, str] = {}
                for _ in range(args.repeat):
                    for name in names:  # alternate, so drift hits both alike
                        seconds, cpu, peak, code, text = run_measured(
                            [*pin, *argv], args.timeout, env=_tree_env(trees[name]))
                        runs[name].append((seconds, cpu, peak, code))
                        texts.setdefault(name, _explanation(text) if code == 0 else "")
                medians = {x: statistics.median(r[0] for r in runs[x]) for x in names}
                for name in names:
                    measured = runs[name]
                    codes = "/".join(str(c) for c in sorted({r[3] for r in measured}))
                    ratio = (f"{medians[name] / medians[names[0]]:.3f}x"
                             if name != names[0] else "")
                    print(f"{n:>4} {variant:>8} {name:>8} {min(r[0] for r in measured):>7.3f} "
                          f"{medians[name]:>9.3f} {min(r[1] for r in measured):>7.3f} "
                          f"{max(r[2] for r in measured):>8.1f} {codes:>5} {ratio:>7}",
                          flush=True)
                target = TARGET_SECONDS.get(n)
                if target is not None and variant == "failing":
                    best = medians[names[-1]]
                    print(f"     target: under {target:.1f} s ({names[-1]} median {best:.3f} s: "
                          f"{'met' if best < target else 'not met'} on this machine now)")
                if len(names) == 2 and texts[names[0]] != texts[names[1]]:
                    print(f"     the explanations differ:\n--- {names[0]}: {texts[names[0]]}\n"
                          f"--- {names[1]}: {texts[names[1]]}")
                if n in args.callgrind:
                    counts = {x: instructions(argv, _tree_env(trees[x]), 50 * args.timeout)
                              for x in names}
                    shown = ", ".join(f"{x} {c:,}" if c is not None else f"{x} failed"
                                      for x, c in counts.items())
                    print(f"     instructions (callgrind): {shown}", flush=True)


if __name__ == "__main__":
    main()
