"""Run ``assured`` commands on a real, full file system: a tmpfs of a few hundred kilobytes.

``unshare --mount --map-root-user python small_disk.py SIZE MOUNT RESULT SCENARIO`` is started by
the test in a private mount namespace (nothing is mounted for the rest of the machine, and the
mount goes when the process ends). It mounts a tmpfs of ``SIZE`` at ``MOUNT``, reads the scenario
(JSON: a list of steps, each ``{"run": [args...]}``, ``{"fill_leaving_bytes": N}`` or
``{"free": true}``), runs it, and copies the output folders to ``RESULT`` (with
``report.json``: each run's exit code and stderr) for the test to inspect after the mount is gone.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path


def fill(mount: Path, leaving_bytes: int) -> None:
    """Fill the file system, then give back ``leaving_bytes`` (whole pages)."""
    filler = mount / "filler"
    with filler.open("wb", buffering=0) as file:
        try:
            while True:
                file.write(b"\0" * 4096)
        except OSError:
            pass
    os.truncate(filler, max(0, filler.stat().st_size - leaving_bytes))


def main() -> None:
    size, mount, result = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3])
    scenario = json.loads(sys.argv[4])
    subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "assured-test", str(mount)],
                   check=True)
    report = []
    for step in scenario:
        if "run" in step:
            done = subprocess.run([sys.executable, "-m", "assured", *step["run"]],
                                  capture_output=True, text=True, timeout=300, check=False,
                                  cwd=mount)
            report.append({"code": done.returncode, "stderr": done.stderr})
        elif "fill_leaving_bytes" in step:
            fill(mount, int(step["fill_leaving_bytes"]))
        elif step.get("free"):
            (mount / "filler").unlink()
    for entry in mount.iterdir():
        if entry.is_dir():
            shutil.copytree(entry, result / entry.name, symlinks=True)
    (result / "report.json").write_text(json.dumps(report))


if __name__ == "__main__":
    main()
