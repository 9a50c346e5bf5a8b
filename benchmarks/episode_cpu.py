"""CPU per simulated second of whole campaign episodes, this checkout against another one.

    PYTHONPATH=src python benchmarks/episode_cpu.py [--spec smoke] [--episodes 0,1,2,3]
        [--rounds 2] [--base DIR]

Each round runs the spec's episodes (``plan_episode`` + ``run_plan``, no report) one after
the other in one fresh process, as a campaign worker does (the numeric libraries
single-threaded, ``MUJOCO_GL=egl``), and records per episode the process CPU time (all
threads: Mesa's rasteriser threads included), the wall time, the simulated time (calibration
and task) and the trace digest. With ``--base DIR`` (a checkout, e.g. ``git worktree add``
of main) the same episodes run from ``DIR/src`` in the same rounds, alternating with ours, so
both see the same host load. Before the rounds each checkout runs one episode unmeasured,
so that numba's cache is warm.

Prints one JSON object: per checkout every run, the median CPU per simulated second and the
median episode wall time, the host's load average at each episode, and whether each
episode's trace is the same in both checkouts (an optimisation that changes arithmetic at
the rounding level can change a trace: contacts and marginal perception decisions amplify it).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

_CHILD = """
import json, os, sys, time
from autosurg.campaign import load_spec
from autosurg.campaign.episodes import plan_episode, run_plan
spec = load_spec(sys.argv[1])
for i in [int(x) for x in sys.argv[2].split(",")]:
    plan = plan_episode(spec, i)
    c0, t0 = time.process_time(), time.perf_counter()
    rec = run_plan(plan, None, report=False)
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    print(json.dumps({"index": i, "sim_s": rec["sim_time_s"], "cpu_s": round(cpu, 3), "wall_s": round(wall, 3),
                      "cpu_per_sim_s": round(cpu / rec["sim_time_s"], 4), "success": rec["success"],
                      "trace": rec["trace_sha256"], "load1": round(os.getloadavg()[0], 2)}), flush=True)
"""

_THREADS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")


def _run(src: Path, spec: str, episodes: str) -> list[dict]:
    env = dict(
        os.environ, PYTHONPATH=str(src), MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"), **dict.fromkeys(_THREADS, "1")
    )
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, spec, episodes],
        env=env,
        capture_output=True,
        text=True,
        timeout=3600,
        check=True,
    )
    return [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]


def _summary(runs: list[dict]) -> dict:
    return {
        "median_cpu_per_sim_s": statistics.median(r["cpu_per_sim_s"] for r in runs),
        "median_wall_s": statistics.median(r["wall_s"] for r in runs),
        "realtime_factor_cpu": round(sum(r["sim_s"] for r in runs) / sum(r["cpu_s"] for r in runs), 3),
        "successes": sum(r["success"] for r in runs),
        "runs": runs,
    }


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--spec", default="smoke")
    ap.add_argument("--episodes", default="0,1,2,3")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--base", type=Path, default=None, help="another checkout, run side by side")
    args = ap.parse_args()
    here = Path(__file__).resolve().parents[1] / "src"
    checkouts = {"this": here} | ({"base": args.base.resolve() / "src"} if args.base else {})
    first = args.episodes.split(",")[0]
    for src in checkouts.values():
        _run(src, args.spec, first)  # warm numba's cache
    runs: dict[str, list[dict]] = {k: [] for k in checkouts}
    for _ in range(args.rounds):
        for name, src in checkouts.items():
            runs[name] += _run(src, args.spec, args.episodes)
    doc: dict = {"spec": args.spec, "episodes": args.episodes, "rounds": args.rounds}
    doc |= {name: _summary(r) for name, r in runs.items()}
    if args.base:
        a, b = doc["this"]["median_cpu_per_sim_s"], doc["base"]["median_cpu_per_sim_s"]
        doc["cpu_ratio_base_over_this"] = round(b / a, 3)
        traces = {name: {r["index"]: r["trace"] for r in rs} for name, rs in runs.items()}
        doc["same_trace"] = {i: traces["this"][i] == traces["base"][i] for i in traces["this"]}
    print(json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
