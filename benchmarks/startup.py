"""Start-up: the whole ``assured`` process for commands that do little work, side by side.

Every command pays interpreter start-up and imports before it does anything; on a small mission
that is most of the run. This prints, per command and source tree, the best and the median wall
seconds and CPU seconds (user + system) of fresh processes, run alternately (A, B, A, B, ...) and
pinned to one core, so that load drifts hit every tree alike. CPU seconds move far less with the
machine's load than wall seconds do.

    python benchmarks/startup.py [--tree NAME=SRC[:DEPS...] ...] [--repeat 15] [--importtime]
                                 [--instructions]

With no ``--tree`` the installed package is measured. A tree may name folders after its source
(``:``-separated) that go before it on ``PYTHONPATH``: dependencies at the versions that tree
pins (``pip install --target DEPS --no-deps typer==0.29.4``), so that two trees that pin
different versions are measured side by side in one environment. ``--importtime`` then prints,
per command, the modules with the largest cumulative import time (``python -X importtime``) of
one run. ``--instructions`` prints the instructions each command executes (valgrind's callgrind,
with ``PYTHONHASHSEED=0``): a count that does not move with the machine's load, so that a cut of
a few milliseconds shows on a busy machine too.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from synthesis import _has_taskset, compile_tree, run_measured  # noqa: E402

MISSION = HERE.parent / "missions" / "paper" / "mission3.yaml"


def commands(output: Path) -> dict[str, list[str]]:
    """The measured commands by name: what a user types most often, on the paper's 4 x 5 grid."""
    return {
        "--help": ["--help"],
        "--version": ["--version"],
        "synth 4x5": ["synth", str(MISSION), "-o", str(output / "synth"), "--json"],
        "synth text": ["synth", str(MISSION)],
        "show 4x5": ["show", str(MISSION)],
        "check 4x5": ["check", str(MISSION), str(output / "synth" / "controller.json")],
    }


def import_profile(argv: list[str], env: dict[str, str], top: int) -> list[tuple[int, str]]:
    """The ``top`` modules by cumulative import microseconds in one run of ``argv``."""
    done = subprocess.run([sys.executable, "-X", "importtime", *argv], env=env,
                          capture_output=True, text=True, timeout=120)
    rows = []
    for line in done.stderr.splitlines():
        found = re.match(r"import time:\s+\d+ \|\s+(\d+) \|( *)(\S+)", line)
        if found:
            rows.append((int(found.group(1)), found.group(2) + found.group(3)))
    return sorted(rows, reverse=True)[:top]


def instructions(argv: list[str], env: dict[str, str]) -> int:
    """Instructions executed by the process ``argv`` (callgrind's ``I refs``), or -1 without
    valgrind."""
    try:
        done = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null",
                               *argv], env=dict(env, PYTHONHASHSEED="0"), capture_output=True,
                              text=True, timeout=600)
    except FileNotFoundError:
        return -1
    found = re.search(r"I\s+refs:\s+([\d,]+)", done.stderr)
    return int(found.group(1).replace(",", "")) if found else -1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tree", action="append", default=[],
                        help="NAME=PATH of a source tree (the src folder of a checkout)")
    parser.add_argument("--repeat", type=int, default=15)
    parser.add_argument("--importtime", action="store_true")
    parser.add_argument("--top", type=int, default=25)
    parser.add_argument("--instructions", action="store_true")
    args = parser.parse_args()
    trees = dict(item.split("=", 1) for item in args.tree) or {"installed": ""}
    pin = ["taskset", "-c", "0"] if _has_taskset() else []
    environments = {}
    for name, spec in trees.items():
        path, *dependencies = spec.split(os.pathsep) if spec else [""]
        if path and not (Path(path) / "assured" / "__init__.py").is_file():
            parser.error(f"{name}: {path} is not a source tree (no assured/__init__.py in it)")
        for folder in dependencies:
            compile_tree(Path(folder))
        if path:
            compile_tree(Path(path))
        else:
            import assured

            compile_tree(Path(assured.__file__).parent)
        search = [str(Path(folder).resolve()) for folder in dependencies]
        search += [str(Path(path).resolve())] if path else []
        environments[name] = (dict(os.environ, PYTHONPATH=os.pathsep.join(search)) if search
                              else dict(os.environ))
    print(f"{'command':<12} {'tree':>10} {'best s':>8} {'median s':>9} {'cpu best':>9} "
          f"{'cpu median':>10} {'exit':>5}")
    with tempfile.TemporaryDirectory() as folder:
        output = Path(folder)
        for name_of_command, tail in commands(output).items():
            runs: dict[str, list[tuple[float, float]]] = {name: [] for name in trees}
            codes: dict[str, int] = {}
            for _ in range(args.repeat):
                for name in trees:
                    seconds, cpu, _, code, _ = run_measured(
                        [*pin, sys.executable, "-m", "assured", *tail], timeout=120,
                        env=environments[name])
                    runs[name].append((seconds, cpu))
                    codes[name] = code
            for name in trees:
                walls = [wall for wall, _ in runs[name]]
                cpus = [cpu for _, cpu in runs[name]]
                print(f"{name_of_command:<12} {name:>10} {min(walls):8.3f} "
                      f"{statistics.median(walls):9.3f} {min(cpus):9.3f} "
                      f"{statistics.median(cpus):10.3f} {codes[name]:5d}")
            if len(trees) == 2:
                first, second = (runs[name] for name in trees)
                ratios = [
                    min(run[k] for run in first) / min(run[k] for run in second)
                    for k in (0, 1)
                ] + [
                    statistics.median(run[k] for run in first)
                    / statistics.median(run[k] for run in second)
                    for k in (0, 1)
                ]
                best_wall, best_cpu, median_wall, median_cpu = ratios
                print(f"{'':<12} {'ratio':>10} {best_wall:7.2f}x {median_wall:8.2f}x "
                      f"{best_cpu:8.2f}x {median_cpu:9.2f}x")
        if args.instructions:
            print(f"\n{'command':<12} " + " ".join(f"{name:>14}" for name in trees)
                  + ("   ratio" if len(trees) == 2 else ""))
            for name_of_command, tail in commands(output).items():
                counts = [instructions([sys.executable, "-m", "assured", *tail],
                                       environments[name]) for name in trees]
                print(f"{name_of_command:<12} " + " ".join(f"{c:>14,}" for c in counts)
                      + (f" {counts[0] / counts[1]:6.2f}x" if len(counts) == 2 and counts[1] > 0
                         else ""))
        if args.importtime:
            for name, env in environments.items():
                for name_of_command, tail in commands(output).items():
                    print(f"\n# {name}: assured {name_of_command}, cumulative import us")
                    for micros, module in import_profile(["-m", "assured", *tail], env,
                                                         args.top):
                        print(f"{micros:9d} {module}")


if __name__ == "__main__":
    main()
