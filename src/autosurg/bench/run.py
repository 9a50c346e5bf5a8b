"""``autosurg bench run``: the paper's scenarios end to end in simulation.

Rows (DESIGN.md format):

* ``episode/<scenario>/<mode>`` — one per built-in run (camera perception, the built-in
  default faults: ``a`` with the failed yellow grasp, ``a-transfer`` with the failed hand-over),
  over the seeds ``0 .. N-1`` with ``--repeat N`` (default 1; a seed fixes the faults, the
  camera noise, the RANSAC and the demonstrations, so the same seed gives the same simulated
  time and repeats of it would only time the wall clock): ``task_time_s`` (simulated time to
  the goal, median over the seeds), ``task_time_per_ring_s`` (the same divided by the rings
  moved, median, and its worst seed ``task_time_per_ring_max_s``), ``target_per_ring_s``
  (issue 12: 8 s, against Berkeley's 8.1 s per transfer) and ``meets_target`` (every seed
  succeeded within it), ``median_s`` (wall time per episode), ``successes`` of ``runs``
  (simulator ground truth), ``seeds``, plans, failures, actions, camera frames, the closest
  tool tips (mm, over the seeds) and, for seed 0, where the simulated time went
  (``time_profile``, :func:`autosurg.execution.profile.time_profile`); scenario ``c`` and
  ``complete`` run in both modes, so sequential and parallel task times compare;
* ``control_cycle`` — the supervisor's own cost per control cycle (SA update and failure
  checks, DMP steps, goal updates, logging), excluding physics, rendering, perception and the
  arms' inverse kinematics (``servo_ik_median_s`` reports that separately); target <= 1 ms.
"""

from __future__ import annotations

import statistics
from typing import Any

import numpy as np

RUNS: tuple[tuple[str, str], ...] = (
    ("a", "sequential"),
    ("a-transfer", "sequential"),
    ("b", "sequential"),
    ("c", "sequential"),
    ("c", "parallel"),
    ("complete", "sequential"),
    ("complete", "parallel"),
)
#: Columns of the printed table (the JSON rows have every key).
TABLE_COLUMNS = [
    "name",
    "median_s",
    "runs",
    "successes",
    "task_time_s",
    "task_time_per_ring_s",
    "task_time_per_ring_max_s",
    "target_per_ring_s",
    "meets_target",
    "min_tip_distance_mm",
    "p95_s",
    "servo_ik_median_s",
    "target_s",
]


def run(repeat: int | None, console: Any) -> list[dict]:
    from autosurg.execution import default_faults, gesture_library, run_episode
    from autosurg.execution.profile import TARGET_PER_RING_S, rings_moved, time_profile

    n = max(1, repeat or 1)
    seeds = list(range(n))
    for seed in seeds:
        gesture_library(seed)  # learned once per seed, outside the timings
    rows, cycles, servo = [], [], []
    for scenario, mode in RUNS:
        walls, tasks, per_ring, results = [], [], [], []
        for seed in seeds:
            res = run_episode(scenario, mode=mode, faults=default_faults(scenario), seed=seed, report=False)
            moved = rings_moved(res.outcome)
            walls.append(res.wall_s)
            tasks.append(res.task_time)
            per_ring.append(res.task_time / max(len(moved), 1))
            cycles += res.outcome.cycle_s
            servo += res.outcome.servo_s
            results.append(res)
        first = results[0].outcome
        ok = [r.success for r in results]
        rows.append(
            {
                "name": f"episode/{scenario}/{mode}",
                "median_s": statistics.median(walls),
                "runs": n,
                "seeds": seeds,
                "successes": sum(ok),
                "success": all(ok),
                "task_time_s": round(statistics.median(tasks), 3),
                "task_time_per_ring_s": round(statistics.median(per_ring), 3),
                "task_time_per_ring_max_s": round(max(per_ring), 3),
                "target_per_ring_s": TARGET_PER_RING_S,
                "meets_target": all(ok) and max(per_ring) <= TARGET_PER_RING_S,
                "rings_moved": len(rings_moved(first)),
                "plans": len(first.plans),
                "failures": len(first.failures),
                "actions": len([a for a in first.actions if not a.helper]),
                "frames": first.frames,
                "min_tip_distance_mm": min(r.safety["min_tip_distance_mm"] for r in results),
                "task_times_s": [round(t, 3) for t in tasks],
                "time_profile": time_profile(first),
            }
        )
        console.print(
            f"{scenario}/{mode}: {sum(ok)}/{n} successes, task {rows[-1]['task_time_s']:.2f} s "
            f"({rows[-1]['task_time_per_ring_s']:.2f} s per ring), wall {statistics.median(walls):.1f} s"
        )
    c = np.asarray(cycles)
    rows.append(
        {
            "name": "control_cycle",
            "median_s": float(np.median(c)),
            "runs": int(c.size),
            "p95_s": float(np.percentile(c, 95)),
            "servo_ik_median_s": float(np.median(servo)),
            "target_s": 1e-3,
        }
    )
    return rows
