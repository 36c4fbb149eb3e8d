"""Start-up of the ``assured`` command: what each command imports (the command line of the system).

Every command pays for what it imports before it does any work; on the paper's 4 x 5 mission
that is most of the run (benchmarks/startup.py measures it). These tests keep the cuts from
regressing: each runs the command in a fresh interpreter, as a user does, and looks at
``sys.modules`` once it is done. Times are never asserted here (they are the benchmark's).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
MISSION = ROOT / "missions" / "paper" / "mission3.yaml"
MARK = "--- modules ---"
#: runs the command's entry point as the ``assured`` script does, then lists what it imported
PROBE = f"""
import json, os, sys
from assured.cli import main
sys.argv = ["assured", *json.loads(sys.argv[1])]
try:
    main()
except SystemExit:
    pass
print({MARK!r})
print(json.dumps({{"modules": sorted(sys.modules),
                  "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS")}}))
"""


def run_command(args: list[str], env: dict[str, str] | None = None) -> tuple[set[str], str | None]:
    """The top-level packages imported by ``assured ARGS`` and the BLAS thread setting it ran
    with."""
    done = subprocess.run([sys.executable, "-c", PROBE, json.dumps(args)], capture_output=True,
                          text=True, timeout=120, env=env)
    assert MARK in done.stdout, done.stderr
    found = json.loads(done.stdout.split(MARK, 1)[1])
    return {name.split(".")[0] for name in found["modules"]}, found["blas_threads"]


HEAVY = {"numpy", "pydantic", "scipy", "rich", "lark", "yaml"}


@pytest.mark.parametrize(("args", "heavy"), [
    (["--help"], HEAVY | {"logging"}),
    (["--version"], HEAVY | {"logging"}),
    (["synth", "--help"], HEAVY),  # a command is named: the layers' logging is set up
])
def test_help_and_version_import_no_heavy_library(args: list[str], heavy: set[str]) -> None:
    imported, _ = run_command(args)
    assert not imported & heavy, sorted(imported & heavy)
    assert "typer" in imported  # the probe did run the command line


def test_synth_of_a_yaml_mission_imports_neither_lark_nor_scipy_nor_rich(tmp_path: Path) -> None:
    """A mission of patterns has no formula text (no FLTL parser), and --json prints no
    table."""
    imported, _ = run_command(["synth", str(MISSION), "-o", str(tmp_path), "--json"])
    assert "numpy" in imported  # it did synthesise
    assert (tmp_path / "controller.json").is_file()
    assert not imported & {"lark", "scipy", "rich"}, sorted(imported & {"lark", "scipy", "rich"})


def test_the_command_keeps_blas_to_one_thread_unless_told() -> None:
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    from assured import config

    assert run_command(["--version"], env)[1] == str(config.BLAS_THREADS)
    assert run_command(["--version"], {**env, "OPENBLAS_NUM_THREADS": "3"})[1] == "3"


def test_check_of_a_small_closed_loop_imports_no_scipy(tmp_path: Path) -> None:
    run_command(["synth", str(MISSION), "-o", str(tmp_path), "--json"])
    imported, _ = run_command(["check", str(MISSION), str(tmp_path / "controller.json")])
    assert "numpy" in imported and "scipy" not in imported


@pytest.mark.parametrize("args", [["--help"], [], ["--version"], ["bogus"], ["--bogus"]])
def test_the_listing_app_says_what_the_whole_app_says(args: list[str]) -> None:
    """Where no command is named, the app without options per command prints the same text
    and exits with the same code as the whole app."""
    from typer.testing import CliRunner

    from assured.cli import app, app_for

    runner = CliRunner()
    whole, listing = runner.invoke(app, args), runner.invoke(app_for(args), args)
    assert (listing.exit_code, listing.stdout, listing.stderr) == (
        whole.exit_code, whole.stdout, whole.stderr)
    assert whole.stdout + whole.stderr  # something was said


#: the ``assured`` script's entry point, with Ctrl-C arriving while the command line is imported
INTERRUPTED_WHILE_STARTING = """
import sys

class CtrlCOnImport:
    def find_spec(self, name, path=None, target=None):
        if name == "assured.cli":
            raise KeyboardInterrupt
        return None

sys.meta_path.insert(0, CtrlCOnImport())
from assured.__main__ import run
run()
"""


def test_an_interrupt_while_the_command_starts_is_exit_130_without_a_traceback() -> None:
    done = subprocess.run([sys.executable, "-c", INTERRUPTED_WHILE_STARTING],
                          capture_output=True, text=True, timeout=120)
    assert (done.returncode, done.stderr) == (130, "interrupted\n")
