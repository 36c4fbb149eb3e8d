"""The benchmark mission family of the planning issue, as mission files.

N x N grid; patrol of three corners (0,0), (N-1,N-1), (0,N-1); 10 % obstacles drawn with a seeded
generator, redrawn cell by cell so the patrol cells stay free and reachable from the start; the
alert zone is the bottom half of the rows.
"""

from __future__ import annotations

import random
from collections import deque
from pathlib import Path

Cell = tuple[int, int]


def corners(n: int) -> list[Cell]:
    return [(0, 0), (n - 1, n - 1), (0, n - 1)]


def reachable(n: int, blocked: set[Cell], start: Cell) -> set[Cell]:
    seen = {start}
    queue = deque([start])
    while queue:
        r, c = queue.popleft()
        for nxt in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            if 0 <= nxt[0] < n and 0 <= nxt[1] < n and nxt not in blocked and nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
    return seen


def obstacles(n: int, fraction: float = 0.10, seed: int = 0) -> list[Cell]:
    """About ``fraction`` of the cells, never a patrol cell, never cutting a patrol cell off."""
    rng = random.Random(seed * 1_000_003 + n)
    keep = set(corners(n))
    cells = [(r, c) for r in range(n) for c in range(n) if (r, c) not in keep]
    rng.shuffle(cells)
    wanted = round(fraction * n * n)
    chosen: set[Cell] = set()
    for cell in cells:
        if len(chosen) >= wanted:
            break
        chosen.add(cell)
    # repair: drop obstacles until every patrol cell is reachable from the start (rarely needed)
    ordered = sorted(chosen)
    rng.shuffle(ordered)
    while not keep <= reachable(n, chosen, (0, 0)):
        chosen.discard(ordered.pop())
    return sorted(chosen)


def mission_yaml(n: int, *, seed: int = 0, alert: bool = True, can_fail: bool = False) -> str:
    blocked = obstacles(n, seed=seed)
    motion = "{motion: {can_fail: true}}" if can_fail else "motion"
    capabilities = f"[{motion}, alert]" if alert else f"[{motion}]"
    lines = [
        f"name: Benchmark {n} x {n}, patrol of three corners, 10 % obstacles (seed {seed})",
        f"workspace: {{rows: {n}, cols: {n}, start: [0, 0], "
        f"obstacles: [{', '.join(f'[{r}, {c}]' for r, c in blocked)}]}}",
        f"capabilities: {capabilities}",
        "mission:",
        f"  - patrol: [{', '.join(f'[{r}, {c}]' for r, c in corners(n))}]",
    ]
    if alert:
        lines.append(f"  - alert_in: {{rows: [{', '.join(str(r) for r in range(n // 2, n))}]}}")
    return "\n".join(lines) + "\n"


def write_family(
    directory: Path, sizes: list[int], *, seed: int = 0, can_fail: bool = False
) -> dict[int, Path]:
    directory.mkdir(parents=True, exist_ok=True)
    paths = {}
    for n in sizes:
        path = directory / f"grid{n}{'-fail' if can_fail else ''}.yaml"
        path.write_text(mission_yaml(n, seed=seed, can_fail=can_fail), encoding="utf-8")
        paths[n] = path
    return paths
