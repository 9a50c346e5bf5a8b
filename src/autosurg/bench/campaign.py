"""``autosurg bench campaign``: how fast campaigns run, locally and on Ray.

The same ``N`` episodes (``--repeat``, default 4: the built-in ``smoke`` spec's first ``N``,
dvrk profile, camera perception, calibration at start, one random disturbance) run three
times through :func:`autosurg.campaign.run_campaign`, each into a fresh directory:

* ``episode_throughput``: one worker process; ``realtime_factor`` = simulated time
  (calibration and task) / the episodes' wall time, perception included; ``median_s`` the
  median episode wall time;
* ``workers/2``: two worker processes; ``median_s`` = the batch's wall time per episode,
  ``1_worker_median_s`` the same for one worker, ``speedup_vs_1_worker`` their ratio;
* ``ray/2``: a local Ray cluster started by the driver (``ray.init(address="local")`` with
  two CPUs and a fresh token) and two tasks in flight; ``local_median_s`` is ``workers/2``'s
  per-episode batch time and ``overhead_vs_local`` = ray / local - 1 (a fraction).

Batch times include everything a campaign pays: worker start-up, each episode's plan, the
results file, the report. Every run's records are checked to carry the same traces (the
three backends ran the same episodes).
"""

from __future__ import annotations

import os
import secrets
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

TABLE_COLUMNS = [
    "name",
    "runs",
    "median_s",
    "realtime_factor",
    "1_worker_median_s",
    "speedup_vs_1_worker",
    "local_median_s",
    "overhead_vs_local",
    "successes",
]


def _spec(episodes: int) -> Any:
    from autosurg.campaign import load_spec, parse_spec

    base = load_spec("smoke")
    return parse_spec({**base.data, "name": "bench-campaign", "episodes": episodes, "reports": "none"}, "bench spec")


def _batch(spec: Any, workers: int, ray_address: str | None) -> tuple[float, list[dict]]:
    from autosurg.campaign import ResultsStore, run_campaign

    with tempfile.TemporaryDirectory(prefix="autosurg-bench-campaign-") as tmp:
        t0 = time.perf_counter()
        run_campaign(spec, Path(tmp) / "out", workers=workers, ray_address=ray_address)
        wall = time.perf_counter() - t0
        recs = ResultsStore(Path(tmp) / "out" / "results.jsonl").load()
    return wall, [recs[i] for i in sorted(recs)]


def run(repeat: int | None, console: Any) -> list[dict]:
    """The rows (module docstring); ``repeat`` episodes per batch (default 4)."""
    n = max(2, repeat or 4)
    spec = _spec(n)
    console.print(f"bench campaign: {n} smoke episodes (dvrk, camera) with 1 worker, 2 workers and Ray with 2 CPUs")
    w1, r1 = _batch(spec, 1, None)
    console.print(f"1 worker: {w1:.1f} s")
    w2, r2 = _batch(spec, 2, None)
    console.print(f"2 workers: {w2:.1f} s")
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    os.environ.setdefault("RAY_AUTH_MODE", "token")
    os.environ.setdefault("RAY_AUTH_TOKEN", secrets.token_hex(16))
    wr, rr = _batch(spec, 2, "local")
    console.print(f"Ray, 2 tasks: {wr:.1f} s")
    traces = [[r.get("trace_sha256") for r in rs] for rs in (r1, r2, rr)]
    same = traces[0] == traces[1] == traces[2]
    sims = sum(r["sim_time_s"] or 0.0 for r in r1)
    walls = sum(r["wall_s"] for r in r1)
    ok = sum(r["success"] for r in r1)
    return [
        {
            "name": "episode_throughput",
            "median_s": float(statistics.median(r["wall_s"] for r in r1)),
            "runs": n,
            "realtime_factor": round(sims / walls, 4) if walls else None,
            "sim_time_s": round(sims, 3),
            "wall_time_s": round(walls, 3),
            "successes": ok,
        },
        {
            "name": "workers/2",
            "median_s": round(w2 / n, 4),
            "runs": n,
            "1_worker_median_s": round(w1 / n, 4),
            "speedup_vs_1_worker": round(w1 / n, 4) / round(w2 / n, 4),
            "successes": sum(r["success"] for r in r2),
            "same_traces": same,
        },
        {
            "name": "ray/2",
            "median_s": round(wr / n, 4),
            "runs": n,
            "local_median_s": round(w2 / n, 4),
            "overhead_vs_local": round(wr / w2 - 1.0, 4),
            "successes": sum(r["success"] for r in rr),
            "same_traces": same,
        },
    ]


__all__ = ["TABLE_COLUMNS", "run"]
