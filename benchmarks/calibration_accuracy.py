"""Calibration at start in the simulator, against its ground truth (README "Calibration at start").

Run from a worktree: ``PYTHONPATH=src python benchmarks/calibration_accuracy.py [--seeds N]
[--json FILE]``. Rows (:mod:`autosurg.bench.calibration`; ``--seeds`` seeds each, from 4000):

* ``calibration/ideal``, ``calibration/dvrk``, ``calibration/harsh``: the calibration at start
  as the episode runs it (cables' play modelled);
* ``calibration/<profile>/play-not-modelled``: the same worlds, the solver and the correction
  without the play model (what the play costs when ignored);
* ``calibration/<profile>-no-backlash``: worlds of the profile with the cables' play set to
  zero (what the play costs when modelled: the rest is camera and reading noise).

Prints one JSON object (the rows) and, on stderr, a Markdown table; deterministic for a seed
count (the world, the camera noise and the poses are seeded).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from autosurg.sim.realism import RealismProfile

os.environ.setdefault("MUJOCO_GL", "egl")

COLUMNS = [
    ("sim_time_s", "sim s (median)"),
    ("sim_time_max_s", "sim s (max)"),
    ("median_s", "wall s"),
    ("camera_board_point_error_mm", "camera board-point mm"),
    ("hand_eye_board_point_error_mm", "hand-eye alone mm"),
]
ARM_COLUMNS = [
    ("tip_error_median_mm", "tip median"),
    ("tip_error_p95_mm", "tip p95"),
    ("tip_error_max_mm", "tip max"),
    ("tip_error_vertical_p95_mm", "vertical p95"),
    ("tip_error_vertical_max_mm", "vertical max"),
    ("before_tip_error_median_mm", "before median"),
    ("before_tip_error_vertical_p95_mm", "before vertical p95"),
]


def _no_backlash(name: str) -> RealismProfile:
    from autosurg.sim.realism import PROFILES

    p = PROFILES[name]
    k = dataclasses.replace(p.kinematics, backlash_outer_deg=0.0, backlash_insertion_mm=0.0)
    return dataclasses.replace(p, name=f"{name}-no-backlash", kinematics=k)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--json", type=str, default=None, help="also write the rows to this file")
    ap.add_argument("--quick", action="store_true", help="only the three profiles (no comparison rows)")
    args = ap.parse_args()
    if args.seeds < 1:
        print("--seeds must be a positive number of seeds.", file=sys.stderr)
        return 2
    from autosurg.bench.calibration import calibration_rows
    from autosurg.perception.arm_calibration import OffsetPrior

    rows = calibration_rows(("ideal", "dvrk", "harsh"), args.seeds)
    if not args.quick:
        rows += calibration_rows(
            ("dvrk", "harsh"), args.seeds, prior=OffsetPrior(play=False), suffix="/play-not-modelled"
        )
        rows += calibration_rows(tuple(_no_backlash(p) for p in ("dvrk", "harsh")), args.seeds)
    doc = {"benchmark": "calibration_accuracy", "seeds": args.seeds, "rows": rows}
    text = json.dumps(doc, indent=1)
    print(text)
    if args.json:
        with open(args.json, "w") as fh:
            fh.write(text + "\n")
    head = (
        "| row | "
        + " | ".join(c for _, c in COLUMNS)
        + " | "
        + " | ".join(f"{a} {c}" for a in ("psm1", "psm2") for _, c in ARM_COLUMNS)
        + " |"
    )
    print(head, file=sys.stderr)
    print("|" + "---|" * (1 + len(COLUMNS) + 2 * len(ARM_COLUMNS)), file=sys.stderr)
    for r in rows:
        cells = [f"{r[k]:.3f}" for k, _ in COLUMNS] + [
            f"{r[f'{a}_{k}']:.3f}" for a in ("psm1", "psm2") for k, _ in ARM_COLUMNS
        ]
        print(f"| {r['name']} | " + " | ".join(cells) + " |", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
