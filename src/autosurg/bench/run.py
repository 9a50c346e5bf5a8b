"""``autosurg bench run``: the paper's scenarios end to end in simulation.

Rows (DESIGN.md format):

* ``episode/<scenario>/<mode>`` — one per built-in run (camera perception, the built-in
  default faults: ``a`` with the failed yellow grasp, ``a-transfer`` with the failed hand-over):
  ``task_time_s`` (simulated time to the goal), ``median_s`` (wall time per episode),
  ``success`` (simulator ground truth), plans, failures, actions, camera frames, the closest
  tool tips (mm); scenario ``c`` and ``complete`` run in both modes, so sequential and
  parallel task times compare;
* ``control_cycle`` — the supervisor's own cost per control cycle (SA update and failure
  checks, DMP steps, goal updates, logging), excluding physics, rendering, perception and the
  arms' inverse kinematics (``servo_ik_median_s`` reports that separately); target <= 1 ms.
"""

from __future__ import annotations

import statistics
from typing import Any

import numpy as np

RUNS: tuple[tuple[str, str], ...] = (
    ("a", "sequential"), ("a-transfer", "sequential"), ("b", "sequential"),
    ("c", "sequential"), ("c", "parallel"), ("complete", "sequential"), ("complete", "parallel"),
)


def run(repeat: int | None, console: Any) -> list[dict]:
    from autosurg.execution import default_faults, gesture_library, run_episode

    n = max(1, repeat or 1)
    gesture_library(0)  # learned once, outside the timings
    rows, cycles, servo = [], [], []
    for scenario, mode in RUNS:
        walls, tasks, last = [], [], None
        for _ in range(n):
            res = run_episode(scenario, mode=mode, faults=default_faults(scenario), seed=0, report=False)
            walls.append(res.wall_s)
            tasks.append(res.task_time)
            cycles += res.outcome.cycle_s
            servo += res.outcome.servo_s
            last = res
        o = last.outcome
        rows.append({
            "name": f"episode/{scenario}/{mode}", "median_s": statistics.median(walls), "runs": n,
            "task_time_s": round(statistics.median(tasks), 3), "success": bool(last.success), "plans": len(o.plans),
            "failures": len(o.failures), "actions": len([a for a in o.actions if not a.helper]), "frames": o.frames,
            "min_tip_distance_mm": last.safety["min_tip_distance_mm"],
        })
        console.print(f"{scenario}/{mode}: {'success' if last.success else 'FAILED'}, task {rows[-1]['task_time_s']:.2f} s, wall {walls[-1]:.1f} s")
    c = np.asarray(cycles)
    rows.append({
        "name": "control_cycle", "median_s": float(np.median(c)), "runs": int(c.size),
        "p95_s": float(np.percentile(c, 95)), "servo_ik_median_s": float(np.median(servo)), "target_s": 1e-3,
    })
    return rows
