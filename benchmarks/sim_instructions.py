"""Instructions per simulated second of physics and per camera frame, counted by callgrind.

    PYTHONPATH=src python benchmarks/sim_instructions.py [--base DIR] [--profiles ideal dvrk ...]

The host these run on is shared and its wall-clock speed drifts by up to a factor of two; the
number of instructions does not. Scene: the ``bench sim`` one (scenario ``c``: both arms,
four rings on the board). Rows: ``physics_hold`` (both arms holding their homes),
``physics_servo`` (both arms following a 10 mm circle above their half at 100 Hz, inverse
kinematics in the loop) and ``capture`` (one ``SimCamera.capture()``, EGL; its counts are not
reproducible to better than ~30 %: Mesa's llvmpipe renders with threads and a JIT, so the
README gives CPU times for the camera instead, ``benchmarks/realism_speed.py``). Each figure is the
difference between a run doing 3 units and one doing 1, halved, so start-up cancels. With
``--base DIR`` the code before the error model (``DIR/src``) is counted too, and every
profile's figure is also given as a ratio to it. Needs ``valgrind`` on the PATH.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys

_CHILD = """
import os, sys
import numpy as np
os.environ.setdefault("MUJOCO_GL", "egl")
from autosurg.sim import SimWorld
from autosurg.world import Pose, load_scenario
what, profile, units = sys.argv[1], sys.argv[2], int(sys.argv[3])
kw = {} if profile == "-" else {"realism": profile}
world = SimWorld(load_scenario("c"), seed=1, **kw)
world.step(0.1)
if what == "capture":
    cam = world.camera()
    cam.capture()
    for _ in range(units):
        cam.capture()
elif what == "physics_hold":
    for _ in range(units):
        world.step(1.0)
else:
    homes = {a: world.home_pose(a) for a in world.arms}
    t0 = world.time
    for _ in range(units * 200):
        if int(round((world.time - t0) / world.control_dt)) % 2 == 0:
            for a, arm in world.arms.items():
                T = homes[a].copy()
                ph = 2 * np.pi * (world.time - t0)
                T[:3, 3] += 0.01 * np.array([np.cos(ph) - 1.0, np.sin(ph), 0.0])
                arm.servo_pose(Pose.from_matrix(T))
        world.step(control_steps=1)
"""


def _collected(src: str, what: str, profile: str, units: int) -> int:
    env = dict(os.environ, PYTHONPATH=src, PYTHONHASHSEED="0", OPENBLAS_NUM_THREADS="1", MUJOCO_GL="egl")
    run = subprocess.run(
        [
            "valgrind",
            "--tool=callgrind",
            "--callgrind-out-file=/dev/null",
            sys.executable,
            "-c",
            _CHILD,
            what,
            profile,
            str(units),
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=3600,
    )
    found = re.search(r"Collected : (\d+)", run.stderr)
    if run.returncode != 0 or found is None:
        said = [line for line in run.stderr.splitlines() if line.strip() and not line.startswith("==")]
        raise SystemExit(f"callgrind failed on {what}/{profile}: {said[-1] if said else 'no output'}")
    return int(found.group(1))


def per_unit(src: str, what: str, profile: str) -> float:
    """Millions of instructions per simulated second (physics rows) or per frame (capture)."""
    return (_collected(src, what, profile, 3) - _collected(src, what, profile, 1)) / 2 / 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base")
    ap.add_argument("--profiles", nargs="+", default=["ideal", "ideal-contact", "dvrk", "harsh"])
    ap.add_argument("--rows", nargs="+", default=["physics_hold", "physics_servo"])
    args = ap.parse_args()
    if shutil.which("valgrind") is None:
        raise SystemExit("valgrind is not on the PATH; install it (apt-get install valgrind) to count instructions.")
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src")
    out: dict = {}
    for row in args.rows:
        out[row] = {}
        if args.base:
            out[row]["base"] = per_unit(os.path.join(args.base, "src"), row, "-")
        for p in args.profiles:
            out[row][p] = per_unit(here, row, p)
            if args.base:
                out[row][f"{p}_vs_base"] = out[row][p] / out[row]["base"]
    print(
        json.dumps(
            {
                "benchmark": "sim_instructions",
                "unit": "million instructions per simulated s (physics) or per frame",
                "rows": out,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
