"""State-budget benchmark: how tight the game-size bounds are, what they cost, and how soon a
mission over ``--max-states`` is refused (``src/assured/planning/game/estimate.py``).

For the mission family (``family.py``) at each size N: environment and joint monitor states, the
product bound, the projection bound and the game actually built; the seconds of the projection
bound, of a refusal at a budget of half the game (answered by the bound, before the game is
allocated), and of the whole synthesis (what an exploration that stops at the budget costs at
most). In-process, one run each (CPU seconds: the figure to read on a shared machine).

    python benchmarks/budget.py [--sizes 64 128 256 512]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from assured.errors import GameTooLargeError  # noqa: E402
from assured.planning.automata.monitors import compile_safety  # noqa: E402
from assured.planning.game.arena import goal_monitors, target_formulas  # noqa: E402
from assured.planning.game.estimate import projection_bound  # noqa: E402
from assured.planning.mission.compiler import parse_mission  # noqa: E402
from assured.planning.synthesis.pipeline import synthesize  # noqa: E402
from family import mission_yaml  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[64, 128, 256, 512])
    sizes = parser.parse_args().sizes
    print(f"{'N':>5} {'env':>9} {'joint':>6} {'product':>11} {'projection':>11} {'game':>10}"
          f" {'bound s':>8} {'refusal s':>9} {'synth s':>8}")
    for n in sizes:
        problem = parse_mission(mission_yaml(n), f"grid{n}.yaml").problem
        began = time.process_time()
        result = synthesize(problem, minimise_controller=False)
        synth_s = time.process_time() - began
        safety = [compile_safety(formula, problem.fluent_map) for formula in problem.safety]
        monitors = [*safety, *problem.monitors,
                    *goal_monitors(problem, (*target_formulas(problem), *problem.assumptions))]
        began = time.process_time()
        projection = projection_bound(problem.environment, monitors)
        bound_s = time.process_time() - began
        began = time.process_time()
        try:
            synthesize(problem, max_states=result.game_states // 2)
            refusal = "not refused"
        except GameTooLargeError as error:
            refusal = f"{time.process_time() - began:9.3f}"
            assert "would have up to" in str(error), "refused by the exploration"
        env = problem.environment.num_states
        joint = result.game.joint.num_states
        print(f"{n:>5} {env:>9,} {joint:>6} {env * joint + 1:>11,} {projection:>11,}"
              f" {result.game_states:>10,} {bound_s:>8.3f} {refusal:>9} {synth_s:>8.3f}")


if __name__ == "__main__":
    main()
