"""The figures of a campaign (``DIR/summary.json``), computed from its episode records alone.

Definitions (ours, stated once):

* success: the episode's verdict (supervisor and simulator ground truth agree); the rate's
  95 % interval is Wilson's (:func:`.metrics.wilson_interval`);
* per profile and per fault kind: ``success_rate`` over the episodes that ran that profile /
  had a fault of that kind scheduled; ``recovery_rate`` over the episodes in which the
  supervisor detected a failure and re-planned (per profile) / in which a fault of that kind
  actually fired (per kind; a scheduled fault may find nothing to act on): the fraction that
  still succeeded;
* re-plans: the supervisor's re-plans after a failure, per episode;
* task time per ring: simulated task time / rings moved, successful episodes (Berkeley's
  autonomous dVRK peg transfer: 94.1 % success, 8.1 s per transfer; a surgical resident:
  93.2 %, 8.6 s, over 120 trials);
* planning time: wall time of every planner call (``planning_s`` of the plan records);
* unsafe events: the ground-truth monitor's (:mod:`.metrics`), listed per episode;
* failure modes: failed episodes grouped by the supervisor's stated reason, with numbers
  replaced by ``#`` (not the digits of names such as ``psm1``) so the same failure at different times or distances groups together
  (crashes and overruns by their own reason).
"""

from __future__ import annotations

import re
import statistics
from typing import Any

import numpy as np

from .metrics import wilson_interval
from .spec import CampaignSpec

#: Berkeley's autonomous peg transfer with hand-over on a dVRK and a surgical resident
#: (Hwang et al.; DESIGN.md): success rate and seconds per transfer.
REFERENCES = {
    "berkeley_autonomous": {"success_rate": 0.941, "time_per_transfer_s": 8.1},
    "surgical_resident": {"success_rate": 0.932, "time_per_transfer_s": 8.6},
}


def _rate(k: int, n: int) -> dict:
    lo, hi = wilson_interval(k, n)
    return {
        "episodes": n,
        "succeeded": k,
        "success_rate": round(k / n, 4) if n else None,
        "success_interval": [round(lo, 4), round(hi, 4)],
    }


def _dist(values: list[float]) -> dict:
    if not values:
        return {"n": 0, "median": None, "p05": None, "p95": None, "mean": None, "values": []}
    v = np.asarray(values, float)
    return {
        "n": int(v.size),
        "median": round(float(np.median(v)), 4),
        "p05": round(float(np.percentile(v, 5)), 4),
        "p95": round(float(np.percentile(v, 95)), 4),
        "mean": round(float(v.mean()), 4),
        "values": [round(float(x), 4) for x in v],
    }


def _recovery(records: list[dict]) -> dict:
    hit = [r for r in records if r.get("replans", 0) > 0]
    k = sum(bool(r["success"]) for r in hit)
    lo, hi = wilson_interval(k, len(hit))
    return {
        "episodes_with_failure": len(hit),
        "recovered": k,
        "recovery_rate": round(k / len(hit), 4) if hit else None,
        "recovery_interval": [round(lo, 4), round(hi, 4)],
    }


def failure_mode(record: dict) -> str:
    """The failure mode of a failed episode: its stated reason with numbers as ``#``."""
    reason = record.get("error") or record.get("supervisor_reason") or record.get("reason") or "no reason given"
    if record.get("supervisor_reason") and "reported success" in str(record.get("reason", "")):
        reason = "the supervisor reported success but the ground truth disagrees: " + str(
            record.get("ground_truth_reason", "")
        )
    # numbers, not the digits of names (psm1, grey2)
    return re.sub(r"(?<![A-Za-z_\d])-?\d+(\.\d+)?", "#", str(reason)).strip()


def _link(r: dict) -> str | None:
    return r.get("report")


def summarise(spec: CampaignSpec | None, records: list[dict]) -> dict:
    """``summary.json`` of ``records`` (module docstring); ``spec`` adds the campaign's name,
    planned episodes and targets."""
    n = len(records)
    ok = sum(bool(r["success"]) for r in records)
    overall = _rate(ok, n)
    profiles: dict[str, list[dict]] = {}
    for r in records:
        profiles.setdefault(str(r.get("profile")), []).append(r)
    by_profile = {
        p: {**_rate(sum(bool(r["success"]) for r in rs), len(rs)), **_recovery(rs)}
        for p, rs in sorted(profiles.items())
    }
    kinds: dict[str, dict[str, dict[int, dict]]] = {}
    for r in records:
        for f in r.get("faults") or r.get("planned_faults") or []:
            kinds.setdefault(f["kind"], {"scheduled": {}, "fired": {}})["scheduled"][r["index"]] = r
        for f in r.get("fault_log") or []:
            if f.get("fired"):
                kinds.setdefault(f["kind"], {"scheduled": {}, "fired": {}})["fired"][r["index"]] = r
    by_kind = {}
    for k, g in sorted(kinds.items()):
        fired, scheduled = list(g["fired"].values()), list(g["scheduled"].values())
        rec = sum(bool(r["success"]) for r in fired)
        lo, hi = wilson_interval(rec, len(fired))
        by_kind[k] = {
            **_rate(sum(bool(r["success"]) for r in scheduled), len(scheduled)),
            "fired_in": len(fired),
            "recovered": rec,
            "recovery_rate": round(rec / len(fired), 4) if fired else None,
            "recovery_interval": [round(lo, 4), round(hi, 4)],
        }
    replans = [int(r.get("replans") or 0) for r in records]
    hist: dict[str, int] = {}
    for v in replans:
        hist[str(v)] = hist.get(str(v), 0) + 1
    per_ring = [
        r["task_time_per_ring_s"] for r in records if r["success"] and r.get("task_time_per_ring_s") is not None
    ]
    planning = [v for r in records for v in (r.get("planning_s") or [])]
    unsafe = [
        {
            "index": r["index"],
            "unsafe_events": r["unsafe_events"],
            "by_kind": r.get("unsafe", {}),
            "min_tip_distance_mm": (r.get("safety") or {}).get("min_tip_distance_mm"),
            "report": _link(r),
        }
        for r in records
        if r.get("unsafe_events")
    ]
    failed = [r for r in records if not r["success"]]
    modes: dict[str, list[dict]] = {}
    for r in failed:
        modes.setdefault(failure_mode(r), []).append(r)
    failure_modes = [
        {
            "reason": m,
            "stops": sorted({str(r.get("stop")) for r in rs}),
            "count": len(rs),
            "episodes": [r["index"] for r in rs],
            "example": rs[0].get("supervisor_reason") or rs[0].get("reason"),
        }
        for m, rs in sorted(modes.items(), key=lambda kv: (-len(kv[1]), kv[0]))
    ]
    walls = [float(r["wall_s"]) for r in records if r.get("wall_s") is not None]
    sims = [float(r["sim_time_s"]) for r in records if r.get("sim_time_s") is not None]
    sim_walls = [float(r["wall_s"]) for r in records if r.get("sim_time_s") is not None]
    out: dict[str, Any] = {
        "campaign": spec.name if spec else None,
        "planned_episodes": spec.episodes if spec else n,
        "complete": spec is None or n == spec.episodes,
        **{
            "episodes": n,
            "succeeded": ok,
            "success_rate": overall["success_rate"],
            "success_interval": overall["success_interval"],
        },
        "by_profile": by_profile,
        "by_fault_kind": by_kind,
        "recovery": _recovery(records),
        "replans_per_episode": round(statistics.mean(replans), 4) if replans else None,
        "replans_histogram": hist,
        "task_time_per_ring_s": _dist(per_ring),
        "planning_s": _dist(planning),
        "unsafe_events": sum(int(r.get("unsafe_events") or 0) for r in records),
        "unsafe_episodes": unsafe,
        "failure_modes": failure_modes,
        "failed_episodes": [
            {
                "index": r["index"],
                "scenario": r.get("scenario"),
                "profile": r.get("profile"),
                "stop": r.get("stop"),
                "reason": r.get("reason"),
                "report": _link(r),
            }
            for r in failed
        ],
        "errors": sum(r.get("error") is not None for r in records),
        "wall_s": {"total": round(sum(walls), 3), "median": round(statistics.median(walls), 3) if walls else None},
        "realtime_factor": round(sum(sims) / sum(sim_walls), 4) if sims and sum(sim_walls) > 0 else None,
        "references": REFERENCES,
    }
    out["targets"] = _targets(spec.targets if spec else {}, out)
    out["targets_met"] = all(t["met"] for t in out["targets"])
    return out


def _targets(targets: dict, s: dict) -> list[dict]:
    rows = []
    if "success_rate" in targets:
        m = s["success_rate"]
        rows.append(
            {
                "key": "success_rate",
                "op": ">=",
                "value": targets["success_rate"],
                "measured": m,
                "met": m is not None and m >= targets["success_rate"],
            }
        )
    if "unsafe_events" in targets:
        rows.append(
            {
                "key": "unsafe_events",
                "op": "<=",
                "value": targets["unsafe_events"],
                "measured": s["unsafe_events"],
                "met": s["unsafe_events"] <= targets["unsafe_events"],
            }
        )
    return rows


__all__ = ["REFERENCES", "failure_mode", "summarise"]
