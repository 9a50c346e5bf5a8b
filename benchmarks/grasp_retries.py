"""First-grasp success and grasp attempts per ring under an error profile, for comparing two
checkouts (issue 12, adaptive retries).

    PYTHONPATH=src python benchmarks/grasp_retries.py OUT.jsonl [--realism dvrk] [--true-camera]
    PYTHONPATH=/path/to/other/src python benchmarks/grasp_retries.py OLD.jsonl ...
    python benchmarks/grasp_retries.py --compare OLD.jsonl OUT.jsonl

Runs the built-ins ``a``, ``b``, ``c`` and ``complete`` (their modes and default faults) for
seeds 0-2 and writes one JSON line per episode: success, and per grasp action its ring, arm,
whether it was a hand-over grasp (the ring held by the other arm) and its outcome. A *pick*
is the run of board grasps (not hand-over grasps) of one ring by one arm until one holds or
the episode moves on; ``first_grasp_success_rate`` is the share of picks whose first grasp
held, ``attempts_per_pick`` the mean number of grasps per pick. Only the public API that the
checkout before the retries has too (``prepare_episode``, the log records).

``--true-camera`` (DEVELOPMENT ONLY, never the product path): sets the camera pose
perception uses to the simulator's ground truth, to measure the retries apart from the
camera calibration that another change adds to ``dvrk`` episodes.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import traceback
from typing import Any

SCENARIOS = ("a", "b", "c", "complete")


def grasp_attempts(records: list[dict]) -> list[dict]:
    """Grasp actions of an episode log: ring, arm, handover (the previous action of the plan
    was the other arm's move to the centre), status (done / failed / stopped)."""
    out, last_start = [], {}
    prev_atom: dict[int, str] = {}
    for r in records:
        if r["event"] == "action_start":
            atom = r["atom"]
            if atom.startswith("grasp("):
                arm, _, ring = atom[6:-1].split(",")
                handover = prev_atom.get(r["plan"], "").startswith("move(") and prev_atom[r["plan"]].endswith(
                    ",center)"
                )
                last_start[(r["plan"], r["step"], atom)] = {
                    "ring": ring,
                    "arm": arm,
                    "handover": bool(handover),
                    "t": r["t"],
                    "status": None,
                }
                out.append(last_start[(r["plan"], r["step"], atom)])
            prev_atom[r["plan"]] = atom
        elif r["event"] == "action_end" and (r["plan"], r["step"], r["atom"]) in last_start:
            last_start[(r["plan"], r["step"], r["atom"])]["status"] = r["status"]
    return out


def picks(attempts: list[dict]) -> list[list[dict]]:
    """Board grasps grouped into picks: consecutive grasps of one ring by one arm, the group
    closed by a grasp that held."""
    groups: dict[tuple, list[dict]] = {}
    out = []
    for a in attempts:
        if a["handover"]:
            continue
        key = (a["ring"], a["arm"])
        g = groups.get(key)
        if g is None or g[-1]["status"] == "done":
            g = []
            groups[key] = g
            out.append(g)
        g.append(a)
    return out


def run(path: str, realism: str, true_camera: bool) -> None:
    from autosurg.execution.episode import prepare_episode

    with open(path, "w") as fh:
        for sc in SCENARIOS:
            for seed in range(3):
                try:
                    ep = prepare_episode(sc, seed=seed, realism=realism, report=False)
                    if true_camera:  # DEVELOPMENT ONLY: the camera pose perception uses := ground truth
                        ep.sensor.camera.T_world_camera = ep.world.camera_transform().copy()
                    res = ep.run()
                    att = grasp_attempts(res.records)
                    row: dict[str, Any] = {
                        "scenario": sc,
                        "seed": seed,
                        "success": res.success,
                        "reason": "" if res.success else res.reason,
                        "grasps": att,
                        "failures": [f["kind"] for f in res.outcome.failures],
                        "corrections": len([r for r in res.records if r["event"] == "correction"]),
                        "task_time_s": round(res.outcome.task_time, 2),
                        "wall_s": round(res.wall_s, 1),
                    }
                except Exception:  # a crash is a result too
                    row = {
                        "scenario": sc,
                        "seed": seed,
                        "success": False,
                        "reason": traceback.format_exc(limit=3),
                        "grasps": [],
                        "failures": [],
                        "corrections": 0,
                    }
                fh.write(json.dumps(row) + "\n")
                fh.flush()
                print(sc, seed, row["success"], len(row["grasps"]), row["failures"], file=sys.stderr)


def summary(path: str) -> dict:
    with open(path) as fh:
        rows = [json.loads(line) for line in fh if line.strip()]
    ps = [p for r in rows for p in picks(r["grasps"])]
    hand = [a for r in rows for a in r["grasps"] if a["handover"]]
    return {
        "episodes": len(rows),
        "successes": sum(r["success"] for r in rows),
        "picks": len(ps),
        "first_grasp_success_rate": round(sum(p[0]["status"] == "done" for p in ps) / max(len(ps), 1), 3),
        "attempts_per_pick": round(statistics.mean(len(p) for p in ps), 2) if ps else None,
        "picks_never_held": sum(p[-1]["status"] != "done" for p in ps),
        "handover_grasps": len(hand),
        "handover_grasps_held": sum(a["status"] == "done" for a in hand),
        "corrections": sum(r.get("corrections", 0) for r in rows),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("out", nargs="?")
    ap.add_argument("--realism", default="dvrk")
    ap.add_argument("--true-camera", action="store_true", help="DEVELOPMENT ONLY: perception uses the true camera pose")
    ap.add_argument("--compare", nargs=2, metavar=("BEFORE", "AFTER"))
    args = ap.parse_args()
    if args.compare:
        for name, p in zip(("before", "after"), args.compare, strict=True):
            print(name, json.dumps(summary(p)))
        return
    run(args.out, args.realism, args.true_camera)
    print(json.dumps(summary(args.out)))


if __name__ == "__main__":
    main()
