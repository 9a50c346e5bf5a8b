"""Instructions per cold plan, counted by valgrind's callgrind: a figure the host's speed does not move.

    python benchmarks/plan_instructions.py complete sequential          # one row
    python benchmarks/plan_instructions.py complete sequential --optimize

Wall-clock medians on a shared host drift by up to a factor of two over minutes; the number of
instructions a plan executes does not (it repeats to the million). Each row runs callgrind
twice, with 1 and with 3 plans from scratch (a new ``TaskPlanner`` each, freed afterwards),
and reports the difference divided by 2, so imports and start-up cancel out. The plans get an
hour's budget: under callgrind a plan runs about 50 times slower, and on a loaded host the
planner's default 10 s budget could end one early, which would count fewer instructions. Needs
``valgrind`` on the PATH (not installed by ``make``); takes about 30 s per row.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys

from autosurg.world import InputError, load_scenario

_CHILD = """
import sys
from autosurg.awareness import facts_from_scenario
from autosurg.reasoning import TaskPlanner
from autosurg.world import load_scenario
facts = facts_from_scenario(load_scenario(sys.argv[1]))
for _ in range(int(sys.argv[4])):
    planner = TaskPlanner(timeout=3600.0)
    planner.plan(facts, sys.argv[2], sys.argv[3] == "1")
    del planner
"""


def _collected(scenario: str, mode: str, optimize: bool, plans: int) -> int:
    env = dict(os.environ, PYTHONHASHSEED="0", OPENBLAS_NUM_THREADS="1")
    run = subprocess.run(
        [
            "valgrind",
            "--tool=callgrind",
            "--callgrind-out-file=/dev/null",
            sys.executable,
            "-c",
            _CHILD,
            scenario,
            mode,
            "1" if optimize else "0",
            str(plans),
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    found = re.search(r"Collected : (\d+)", run.stderr)
    if run.returncode != 0 or found is None:
        said = [line for line in run.stderr.splitlines() if line.strip() and not line.startswith("==")]
        raise SystemExit(f"callgrind failed on {scenario}/{mode}: {said[-1] if said else 'no output'}")
    return int(found.group(1))


def instructions_per_plan(scenario: str, mode: str, optimize: bool) -> float:
    """Instructions one cold plan executes (millions)."""
    return (_collected(scenario, mode, optimize, 3) - _collected(scenario, mode, optimize, 1)) / 2 / 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("mode", choices=("sequential", "parallel"))
    parser.add_argument("--optimize", action="store_true")
    args = parser.parse_args()
    if shutil.which("valgrind") is None:
        raise SystemExit("valgrind is not on the PATH; install it (apt-get install valgrind) to count instructions.")
    try:
        load_scenario(args.scenario)
    except InputError as error:
        print(error, file=sys.stderr)
        raise SystemExit(2) from None
    row = f"{args.scenario}/{args.mode}" + ("/optimize" if args.optimize else "")
    print(f"{row}: {instructions_per_plan(args.scenario, args.mode, args.optimize):.0f} M instructions per cold plan")


if __name__ == "__main__":
    main()
