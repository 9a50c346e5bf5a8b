"""Instructions per cold plan, counted by valgrind's callgrind: a figure the host's speed does not move.

    python benchmarks/plan_instructions.py complete sequential          # one row
    python benchmarks/plan_instructions.py complete sequential --optimize
    python benchmarks/plan_instructions.py complete sequential --replan   # re-plans on a live planner

Wall-clock medians on a shared host drift by up to a factor of two over minutes; the number of
instructions a plan executes does not (it repeats to the million). Each row runs callgrind
twice, with 1 and with 3 plans from scratch (a new ``TaskPlanner`` each, freed afterwards),
and reports the difference divided by 2, so imports and start-up cancel out. The plans get an
hour's budget: under callgrind a plan runs about 50 times slower, and on a loaded host the
planner's default 10 s budget could end one early, which would count fewer instructions. Needs
``valgrind`` on the PATH (not installed by ``make``); takes about 30 s per row.

With ``--replan`` the row is ``autosurg bench planning``'s ``replan/<scenario>``: one planner
plans the scenario, then plans, in turn, the facts with one fact changed
(:func:`autosurg.bench.planning.changed_fact`) and the original facts again, 1 or 3 times; the
difference divided by 4 is the mean of a re-plan and the re-plan back (the benchmark times the
first of the two only).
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
if sys.argv[5] == "1":
    from autosurg.bench.planning import changed_fact
    changed = changed_fact(facts)
    planner = TaskPlanner(timeout=3600.0)
    planner.plan(facts, sys.argv[2], sys.argv[3] == "1")
    for _ in range(int(sys.argv[4])):
        planner.plan(changed, sys.argv[2], sys.argv[3] == "1")
        planner.plan(facts, sys.argv[2], sys.argv[3] == "1")
else:
    for _ in range(int(sys.argv[4])):
        planner = TaskPlanner(timeout=3600.0)
        planner.plan(facts, sys.argv[2], sys.argv[3] == "1")
        del planner
"""


def _collected(scenario: str, mode: str, optimize: bool, plans: int, replan: bool = False) -> int:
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
            "1" if replan else "0",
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


def instructions_per_plan(scenario: str, mode: str, optimize: bool, replan: bool = False) -> float:
    """Instructions one cold plan (or, with ``replan``, one re-plan) executes (millions)."""
    more, fewer = (_collected(scenario, mode, optimize, n, replan) for n in (3, 1))
    return (more - fewer) / (4 if replan else 2) / 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("mode", choices=("sequential", "parallel"))
    parser.add_argument("--optimize", action="store_true")
    parser.add_argument("--replan", action="store_true", help="count re-plans after one changed fact")
    args = parser.parse_args()
    if shutil.which("valgrind") is None:
        raise SystemExit("valgrind is not on the PATH; install it (apt-get install valgrind) to count instructions.")
    try:
        load_scenario(args.scenario)
    except InputError as error:
        print(error, file=sys.stderr)
        raise SystemExit(2) from None
    row = ("replan/" if args.replan else "") + f"{args.scenario}/{args.mode}" + ("/optimize" if args.optimize else "")
    what = "re-plan" if args.replan else "cold plan"
    count = instructions_per_plan(args.scenario, args.mode, args.optimize, args.replan)
    print(f"{row}: {count:.0f} M instructions per {what}")


if __name__ == "__main__":
    main()
