"""``autosurg bench sim``: physics speed against real time, camera frame time.

Rows:

* ``physics``: scenario ``c`` (both arms, four rings on the board), no rendering; each run
  simulates 1 s (200 control steps of 5 ms: joint servos, jaw/grasp logic, fault hooks,
  1000 physics steps) with both arms holding their home poses.
  ``realtime_factor`` = simulated s / wall s of the median run (target >= 10).
* ``physics_servo_100hz``: the same with both arms following new servo poses at 100 Hz
  (a slow circle above their half), so inverse kinematics is in the loop.
* ``camera_frame_640x480``: one ``SimCamera.capture()`` (render RGB + depth, noise model),
  640x480, the EGL renderer when available (``backend`` says which); target <= 0.060 s.
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Any

import numpy as np

from autosurg.bench.common import time_calls
from autosurg.world import Pose, load_scenario

if TYPE_CHECKING:
    from autosurg.sim import SimWorld

SIM_SECONDS = 1.0


def _physics_hold(world: SimWorld) -> float:
    t0 = world.time
    world.step(SIM_SECONDS)
    return world.time - t0


def _physics_run(world: SimWorld) -> float:
    t0 = world.time
    homes = {a: world.home_pose(a) for a in world.arms}
    n = int(round(SIM_SECONDS / world.control_dt))
    for k in range(n):
        if k % 2 == 0:  # servo commands at 100 Hz
            for a, arm in world.arms.items():
                T = homes[a].copy()
                ph = 2 * np.pi * (world.time - t0) / SIM_SECONDS
                T[:3, 3] += 0.01 * np.array([np.cos(ph) - 1.0, np.sin(ph), 0.0])
                arm.servo_pose(Pose.from_matrix(T))
        world.step(control_steps=1)
    return world.time - t0


def run(repeat: int | None, console: Any) -> list[dict]:
    from autosurg.sim import SimWorld

    scen = load_scenario("c")
    world = SimWorld(scen)
    reps = repeat or 10
    rows = []
    for name, fn in (("physics", _physics_hold), ("physics_servo_100hz", _physics_run)):
        med, samples, simulated = time_calls(functools.partial(fn, world), reps, warmup=1)
        rows.append(
            {
                "name": name,
                "median_s": med,
                "runs": len(samples),
                "simulated_s": float(simulated),
                "realtime_factor": float(simulated / med),
                "target_realtime_factor": 10.0,
            }
        )
    cam = world.camera()
    med_c, samples_c, _ = time_calls(cam.capture, reps, warmup=2)
    rows.append(
        {
            "name": "camera_frame_640x480",
            "median_s": med_c,
            "runs": len(samples_c),
            "backend": cam.backend,
            "target_s": 0.060,
        }
    )
    cam.close()
    return rows
