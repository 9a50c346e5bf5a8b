"""What each speed change buys: the built-ins at seed 0 with one change left out at a time.

    PYTHONPATH=src python benchmarks/speed_ablation.py OUT.jsonl        # every configuration
    PYTHONPATH=src python benchmarks/speed_ablation.py OUT.jsonl --config no-law

Configurations (each in its own process, as they patch the execution modules):

* ``full`` — everything;
* ``no-law`` — gestures at the demonstrations' learned durations, lines at fixed durations
  (``run_episode(timed=False)``);
* ``no-bg-retreat`` — a release goes home before it ends (the return home inside the action);
* ``step-sync`` — every action waits for all actions of the earlier steps (no dependency rule);
* ``jaw-full`` — a release waits for the jaw to open fully before the lift;
* ``no-handover-frame`` — the free arm of a hand-over grasps the planned point at once.

One JSON line per episode: configuration, scenario, mode, success, simulated task time, time
per ring moved, the time profile and the safety figures.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterable
from typing import Any

CONFIGS = ("full", "no-law", "no-bg-retreat", "step-sync", "jaw-full", "no-handover-frame")
RUNS = (
    ("complete", "sequential"),
    ("complete", "parallel"),
    ("c", "sequential"),
    ("c", "parallel"),
    ("a", "sequential"),
    ("a-transfer", "sequential"),
    ("b", "sequential"),
)


def _apply(config: str) -> None:
    from autosurg.execution import actions, scheduler

    if config == "step-sync":

        def step_sync(actions: list[Any], mode: str, facts: Iterable[str] = ()) -> list[set[int]]:
            return [{j for j in range(i) if actions[j].step < a.step} for i, a in enumerate(actions)]

        scheduler.dependencies = step_sync
    elif config == "jaw-full":
        # None: the jaw executor's `until` is unset, so a release waits for the jaw to open fully
        actions.RELEASE_CLEAR_ANGLE = None  # type: ignore[assignment]  # the ablation swaps the constant out
    elif config == "no-handover-frame":
        actions.HANDOVER_FRAME_WAIT_S = -1.0
    elif config == "no-bg-retreat":
        release = actions.ActionBuilder._release

        def release_home_first(self: actions.ActionBuilder, act: Any, arm_name: str) -> actions.ActionRun:
            run = release(self, act, arm_name)
            if run.retreat is not None:
                run.executors[0].parts.append(run.retreat())
                run.retreat = None
            return run

        actions.ActionBuilder._release = release_home_first  # type: ignore[method-assign]  # the ablation itself


def run(config: str, path: str) -> None:
    from autosurg.execution import default_faults, run_episode
    from autosurg.execution.profile import rings_moved, time_profile

    _apply(config)
    with open(path, "a") as out:
        for scenario, mode in RUNS:
            res = run_episode(
                scenario, mode=mode, faults=default_faults(scenario), seed=0, report=False, timed=config != "no-law"
            )
            moved = rings_moved(res.outcome)
            line = {
                "config": config,
                "scenario": scenario,
                "mode": mode,
                "success": res.success,
                "task_time_s": round(res.task_time, 3),
                "per_ring_s": round(res.task_time / max(len(moved), 1), 3),
                "profile": time_profile(res.outcome),
                "safety": res.safety,
            }
            out.write(json.dumps(line) + "\n")
            out.flush()
            print(json.dumps({k: line[k] for k in ("config", "scenario", "mode", "success", "task_time_s")}))


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[2] == "--config" and sys.argv[3] in CONFIGS:
        run(sys.argv[3], sys.argv[1])
    elif len(sys.argv) == 2:
        for c in CONFIGS:
            subprocess.run([sys.executable, __file__, sys.argv[1], "--config", c], check=True)
    else:
        sys.exit(f"usage: speed_ablation.py OUT.jsonl [--config {'|'.join(CONFIGS)}]")
