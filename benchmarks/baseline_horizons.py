"""Where the unpruned baseline's time goes: grounding and solving per horizon.

    python benchmarks/baseline_horizons.py complete sequential      # about 35 s on a 2-core host

The baseline (``autosurg.bench.baseline``: our ``domain.lp`` alone, horizons from 1) is run
horizon by horizon as ``autosurg bench planning`` runs it, with each ground and solve call timed
and clasp's conflict count per horizon; no time budget (stop it with Ctrl-C).
"""

from __future__ import annotations

import argparse
import sys
import time

from autosurg.awareness import facts_from_scenario
from autosurg.bench.baseline import add_horizon, baseline_program
from autosurg.world import InputError, load_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("mode", choices=("sequential", "parallel"))
    parser.add_argument("--optimize", action="store_true")
    args = parser.parse_args()
    try:
        facts = facts_from_scenario(load_scenario(args.scenario))
    except InputError as error:
        print(error, file=sys.stderr)
        raise SystemExit(2) from None
    start = time.perf_counter()
    ctl = baseline_program(facts, args.mode, args.optimize)
    ground = solve = 0.0
    print("horizon  result  ground (ms)  solve (ms)  conflicts")
    for t in range(1, 81):
        t0 = time.perf_counter()
        add_horizon(ctl, t, args.optimize)
        t1 = time.perf_counter()
        result = ctl.solve()
        t2 = time.perf_counter()
        ground, solve = ground + t1 - t0, solve + t2 - t1
        conflicts = int(ctl.statistics["solving"]["solvers"]["conflicts"])
        print(
            f"{t:7d}  {'SAT' if result.satisfiable else 'UNSAT':6s}  {(t1 - t0) * 1e3:11.1f}  {(t2 - t1) * 1e3:10.1f}  {conflicts:9d}"
        )
        if result.satisfiable:
            break
    print(f"total {time.perf_counter() - start:.2f} s: grounding {ground:.2f} s, solving {solve:.2f} s")


if __name__ == "__main__":
    main()
