"""Where one ``assured synth`` of the family spends its time and memory, stage by stage.

For each N, in one process per size (a fresh child, so the peak memory is that size's): reading
and compiling the mission (``load_mission``: the YAML, the schema, the environment LTS, the
patterns), then the stages ``synthesize`` times itself (monitors, game, solve, strategy,
minimise), then writing the four controller files (``write_controller_files``). Each stage is
given in CPU seconds of the process (steadier than wall seconds on a loaded machine) and with
the peak resident memory reached by the end of it. ``--profile K`` adds the K functions with the
most own time (cProfile) over the whole run.

    python benchmarks/stages.py [--sizes 128 256 512] [--can-fail] [--profile 0]
"""

from __future__ import annotations

import argparse
import gc
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from family import write_family  # noqa: E402

STAGES = ("load", "monitors", "game", "solve", "strategy", "minimise", "write")


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def measure(path: Path, profile: int) -> dict[str, object]:
    """One run in this process: CPU seconds and peak MB after each stage."""
    import cProfile
    import pstats

    from assured.cli import write_controller_files
    from assured.planning.mission.compiler import load_mission
    from assured.planning.synthesis.pipeline import synthesize

    gc.disable()  # as the command line runs synthesis
    profiler = cProfile.Profile() if profile else None
    if profiler is not None:
        profiler.enable()
    seconds: dict[str, float] = {}
    memory: dict[str, float] = {}
    began = time.process_time()
    mission = load_mission(path)
    seconds["load"], memory["load"] = time.process_time() - began, peak_mb()
    # the pipeline times its stages with perf_counter: CPU seconds here, for steadier figures
    clock = time.perf_counter
    time.perf_counter = time.process_time
    try:
        result = synthesize(mission.problem)
    finally:
        time.perf_counter = clock
    for stage in STAGES[1:-1]:
        seconds[stage] = result.timings.get(stage, 0.0)
    memory["synthesis"] = peak_mb()
    began = time.process_time()
    with tempfile.TemporaryDirectory() as folder:
        write_controller_files(result.controller, Path(folder), mission.name)
    seconds["write"], memory["write"] = time.process_time() - began, peak_mb()
    top: list[str] = []
    if profiler is not None:
        profiler.disable()
        stats = pstats.Stats(profiler)
        rows = sorted(stats.stats.items(), key=lambda item: -item[1][2])[:profile]  # type: ignore[attr-defined]
        top = [f"{own:7.3f} s  {where[0].rsplit('/', 1)[-1]}:{where[1]}({where[2]})"
               for where, (_, _, own, _, _) in rows]
    return {"states": result.game_states, "seconds": seconds, "memory": memory, "top": top}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[128, 256, 512])
    parser.add_argument("--can-fail", action="store_true", help="moves may fail (delayed)")
    parser.add_argument("--profile", type=int, default=0, help="show the K costliest functions")
    parser.add_argument("--one", type=Path, help=argparse.SUPPRESS)  # the child's job
    args = parser.parse_args()
    if args.one is not None:
        print(json.dumps(measure(args.one, args.profile)))
        return
    print(f"{'N':>4} {'game states':>12} " + " ".join(f"{s:>8}" for s in STAGES)
          + f" {'total':>7} {'load %':>6} {'peak MB':>8}  (CPU seconds)")
    with tempfile.TemporaryDirectory() as folder:
        paths = write_family(Path(folder), args.sizes, can_fail=args.can_fail)
        for n in args.sizes:
            child = subprocess.run(
                [sys.executable, __file__, "--one", str(paths[n]), "--profile", str(args.profile)],
                capture_output=True, text=True, check=True,
            )
            run = json.loads(child.stdout)
            seconds: dict[str, float] = run["seconds"]
            total = sum(seconds.values())
            print(f"{n:>4} {run['states']:>12,} "
                  + " ".join(f"{seconds[s]:>8.3f}" for s in STAGES)
                  + f" {total:>7.3f} {100 * seconds['load'] / total:>5.1f}%"
                  + f" {max(run['memory'].values()):>8.1f}", flush=True)
            print("      peak MB after load / synthesis / write: "
                  + " / ".join(f"{run['memory'][k]:.0f}" for k in ("load", "synthesis", "write")))
            for line in run["top"]:
                print(f"      {line}")


if __name__ == "__main__":
    main()
