"""Figures of episodes and groups of episodes (campaigns, ``autosurg bench realism``).

An *episode record* (:func:`episode_record`) is one JSON-ready mapping per episode; the
group figures (:func:`group_figures`) are computed from records alone, so they can be
recomputed from a results file. Definitions:

* success: the episode's verdict (the supervisor and the simulator's ground truth agree);
  a crashed or hung episode is a failure with its reason (``error``);
* first-grasp success: per ring, the first ``grasp`` action on it (either arm, hand-over
  grasps are later attempts) that ended ``done`` or ``failed``; rings whose first grasp was
  hit by an injected ``grasp_miss`` fault are left out and counted apart (the fault, not the
  system, failed it); a ring held at the start needs no grasp and is not counted;
* re-plans: re-plans after a failure (the supervisor's recoveries);
* task time per ring: simulated task time / rings moved, successful episodes only;
* vision errors: at every processed camera frame, for every ring perception retrieved that is
  in play, the distance between its estimated centre and the true one (mm) and the angle
  between the normals (deg, sign-free: a ring is symmetric under a flip), both in the world
  frame, read from the simulator at the frame's time (:class:`TruthRecordingSensor`);
* detection: frames x rings in view (in play, not occluded by a fault) and held by no arm
  (the jaws cover a held ring), classed by how much of the ring the camera sees at that frame
  (ground truth, :meth:`autosurg.sim.camera.SimCamera.ring_visibility`: a ring partly outside
  the field of view or under an instrument is partly visible), as detection benchmarks class
  objects by occlusion: *fully visible* (at least :data:`FULLY_VISIBLE` of its surface),
  *partly* (at least :data:`PARTLY_VISIBLE`) and *mostly hidden*; detected when perception
  retrieved it. ``detection_rate`` (issue 12's target) is over fully visible rings; the other
  two classes are reported beside it. Without a simulated camera (the oracle sensor) every ring
  in view counts as fully visible. A ring retrieved while not in view is a false detection;
* unsafe events: the ground-truth monitor's tool tips closer than 5 mm (counted once per
  episode: the monitor keeps the minimum), control cycles with a joint set-point outside its
  limits, and tool-peg contacts while moving.
"""

from __future__ import annotations

import math
import statistics
from typing import Any

import numpy as np

from autosurg.execution.monitor import UNSAFE_TIP_DISTANCE

#: Tool tips closer than this are unsafe (issue 12), mm (the monitor's threshold).
UNSAFE_TIP_DISTANCE_MM = UNSAFE_TIP_DISTANCE * 1000
#: Visibility classes of the detection figures: fractions of a ring's camera-facing surface seen
#: (a ring threaded on a peg shows about 0.9 of it to the endoscope, the peg hiding the rest: it
#: counts as fully visible).
FULLY_VISIBLE = 0.8
PARTLY_VISIBLE = 0.5
#: The classes, fully visible first (record keys ``detection_trials_<class>`` etc.).
VISIBILITY_CLASSES = ("full", "partial", "hidden")
#: Two-sided 95 % normal quantile.
Z95 = 1.959963984540054


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``successes / n`` (95 % by default).

    Returns (0, 1) for ``n == 0`` (nothing is known)."""
    if n <= 0:
        return 0.0, 1.0
    if not 0 <= successes <= n:
        raise ValueError(f"Expected 0 <= successes <= n, got {successes} of {n}.")
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


class TruthRecordingSensor:
    """Wraps the supervisor's sensor and records, at every frame perception processed, its
    ring estimates beside the simulator's ground truth at that time (the benchmark's
    measuring hook; the supervisor sees exactly what the wrapped sensor returns).

    Attributes
    ----------
    centre_errors_mm, normal_errors_deg : list of float, one per (frame, ring retrieved in play)
    detection_trials, detections : fully visible rings in view and not held, and those retrieved
    by_visibility : visibility class -> [trials, detections] (module docstring)
    false_detections : rings retrieved while not in view
    """

    def __init__(self, sensor: Any, world: Any) -> None:
        self._sensor, self._world = sensor, world
        self.centre_errors_mm: list[float] = []
        self.normal_errors_deg: list[float] = []
        self.by_visibility: dict[str, list[int]] = {c: [0, 0] for c in VISIBILITY_CLASSES}
        self.false_detections = 0
        camera = getattr(sensor, "camera", None)
        self._visibility = getattr(camera, "ring_visibility", None)

    @property
    def detection_trials(self) -> int:
        return self.by_visibility["full"][0]

    @property
    def detections(self) -> int:
        return self.by_visibility["full"][1]

    def _visibility_class(self, colour: str) -> str:
        v = 1.0 if self._visibility is None else self._visibility(colour)
        return "full" if v >= FULLY_VISIBLE else "partial" if v >= PARTLY_VISIBLE else "hidden"

    def __getattr__(self, name: str) -> Any:
        return getattr(self._sensor, name)

    def sense(self, t: float) -> Any:
        sightings = self._sensor.sense(t)
        if sightings is not None:
            self._compare(sightings)
        return sightings

    def _compare(self, sightings: dict) -> None:
        w = self._world
        for colour, s in sightings.items():
            in_play, in_view = w.ring_in_play(colour), w.ring_in_view(colour)
            if in_view and not w.ring_holders(colour):
                counts = self.by_visibility[self._visibility_class(colour)]
                counts[0] += 1
                counts[1] += s is not None
            if s is None:
                continue
            if not in_view:
                self.false_detections += 1
            if not in_play:
                continue
            T = w.ring_transform(colour)
            self.centre_errors_mm.append(float(np.linalg.norm(np.asarray(s.centre) - T[:3, 3]) * 1000))
            n = np.asarray(s.normal, float)
            cos = abs(float(n @ T[:3, 2])) / max(float(np.linalg.norm(n)), 1e-12)
            self.normal_errors_deg.append(math.degrees(math.acos(min(1.0, cos))))


def _grasp_misses(fault_log: list[dict]) -> list[tuple[float, str, str]]:
    """(time, arm, ring) of every injected grasp_miss that fired."""
    out = []
    for r in fault_log:
        if r["kind"] == "grasp_miss" and r["fired"]:
            words = r["detail"].split()  # "{arm} closed on ring {ring} but missed it"
            out.append((float(r["time"]), words[0], words[4]))
    return out


def grasp_figures(actions: list[dict], fault_log: list[dict]) -> dict:
    """First-grasp outcome per ring and all grasp attempts, from the action records
    (``ActionRecord.to_json``) and the simulator's fault log (module docstring)."""
    misses = _grasp_misses(fault_log)
    first: dict[str, dict] = {}
    attempts = successes = 0
    for a in actions:
        if a["helper"] or not a["atom"].startswith("grasp(") or a["status"] not in ("done", "failed"):
            continue
        arm, _, colour = a["atom"][len("grasp(") : -1].split(",")
        injected = any(
            arm == m_arm and colour == m_ring and a["t0"] - 1e-6 <= t <= a["t1"] + 1e-6 for t, m_arm, m_ring in misses
        )
        if not injected:
            attempts += 1
            successes += a["status"] == "done"
        if colour not in first:
            first[colour] = {"arm": arm, "success": a["status"] == "done", "injected_miss": injected}
    return {"first_grasps": first, "grasp_attempts": attempts, "grasp_successes": successes}


def _summary(values: list[float]) -> dict:
    if not values:
        return {"median": None, "p95": None, "n": 0}
    v = np.asarray(values, float)
    return {"median": round(float(np.median(v)), 4), "p95": round(float(np.percentile(v, 95)), 4), "n": int(v.size)}


def episode_record(result: Any, truth: TruthRecordingSensor) -> dict:
    """The JSON-ready figures of one finished episode (an ``EpisodeResult``) and the vision
    samples measured by ``truth`` (the raw samples under ``_samples``, for pooling; they are
    not written to the results file)."""
    from autosurg.execution.profile import rings_moved

    o = result.outcome
    actions = [a.to_json() for a in o.actions]
    moved = rings_moved(o)
    s = result.safety
    tip_breach = s["min_tip_distance_mm"] < UNSAFE_TIP_DISTANCE_MM
    unsafe = {
        "tip_distance": int(tip_breach),
        "joint_limits": int(s["joint_limit_violations"]),
        "peg_contacts": len(s["peg_contacts"]),
    }
    return {
        "success": bool(result.success),
        "reason": result.reason,
        "stop": o.stop,
        "error": None,
        "task_time_s": round(o.task_time, 3),
        "rings_moved": moved,
        "task_time_per_ring_s": round(o.task_time / len(moved), 3) if moved else None,
        "plans": len(o.plans),
        "replans": len(o.recoveries),
        "failures": [f["kind"] for f in o.failures],
        **grasp_figures(actions, result.fault_log),
        "centre_error_mm": _summary(truth.centre_errors_mm),
        "normal_error_deg": _summary(truth.normal_errors_deg),
        "detection_trials": truth.detection_trials,
        "detections": truth.detections,
        "detection_by_visibility": {c: list(v) for c, v in truth.by_visibility.items()},
        "false_detections": truth.false_detections,
        "unsafe": unsafe,
        "unsafe_events": sum(unsafe.values()),
        "safety": s,
        "fault_log": result.fault_log,
        "wall_s": round(result.wall_s, 3),
        "_samples": {"centre_error_mm": truth.centre_errors_mm, "normal_error_deg": truth.normal_errors_deg},
    }


def failed_record(error: str, wall_s: float) -> dict:
    """The record of an episode that crashed or hung: a failure with its reason."""
    return {
        "success": False,
        "reason": error,
        "stop": "error",
        "error": error,
        "task_time_s": None,
        "rings_moved": [],
        "task_time_per_ring_s": None,
        "plans": 0,
        "replans": 0,
        "failures": [],
        "first_grasps": {},
        "grasp_attempts": 0,
        "grasp_successes": 0,
        "centre_error_mm": _summary([]),
        "normal_error_deg": _summary([]),
        "detection_trials": 0,
        "detections": 0,
        "detection_by_visibility": {c: [0, 0] for c in VISIBILITY_CLASSES},
        "false_detections": 0,
        "unsafe": {},
        "unsafe_events": 0,
        "safety": {},
        "fault_log": [],
        "wall_s": round(wall_s, 3),
        "_samples": {"centre_error_mm": [], "normal_error_deg": []},
    }


def _rate(k: int, n: int) -> float | None:
    return round(k / n, 4) if n else None


def _pooled(records: list[dict], key: str) -> dict:
    return _summary(
        [v for r in records for v in r["_samples"][key]]
        if all("_samples" in r for r in records)
        else [r[key]["median"] for r in records if r[key]["median"] is not None]
    )


def group_figures(records: list[dict]) -> dict:
    """Success, first-grasp, re-plan, time, vision and safety figures of a group of episode
    records (module docstring); raw vision samples are pooled when present, else the
    episodes' medians are (a row recomputed from a results file)."""
    n = len(records)
    ok = sum(r["success"] for r in records)
    lo, hi = wilson_interval(ok, n)
    firsts = [g for r in records for g in r["first_grasps"].values()]
    counted = [g for g in firsts if not g["injected_miss"]]
    first_ok = sum(g["success"] for g in counted)
    per_ring = [r["task_time_per_ring_s"] for r in records if r["success"] and r["task_time_per_ring_s"] is not None]
    trials, hits = sum(r["detection_trials"] for r in records), sum(r["detections"] for r in records)
    # records written before the visibility classes counted every ring in view as fully visible
    by_vis = {
        c: [sum(r.get("detection_by_visibility", {}).get(c, [0, 0])[i] for r in records) for i in (0, 1)]
        for c in VISIBILITY_CLASSES[1:]
    }
    centre, normal = _pooled(records, "centre_error_mm"), _pooled(records, "normal_error_deg")
    walls = [r["wall_s"] for r in records]
    unsafe_by: dict[str, int] = {}
    for r in records:
        for k, v in r["unsafe"].items():
            unsafe_by[k] = unsafe_by.get(k, 0) + v
    stops: dict[str, int] = {}
    for r in records:
        stops[r["stop"]] = stops.get(r["stop"], 0) + 1
    return {
        "median_s": float(statistics.median(walls)) if walls else float("nan"),
        "runs": n,
        "episodes": n,
        "successes": ok,
        "success_rate": _rate(ok, n),
        "success_rate_ci95": [round(lo, 4), round(hi, 4)],
        "first_grasp_success_rate": _rate(first_ok, len(counted)),
        "first_grasp_ci95": [round(v, 4) for v in wilson_interval(first_ok, len(counted))],
        "first_grasp_rings": len(counted),
        "first_grasp_injected_misses": len(firsts) - len(counted),
        "grasp_attempt_success_rate": _rate(
            sum(r["grasp_successes"] for r in records), sum(r["grasp_attempts"] for r in records)
        ),
        "replans_per_episode": round(sum(r["replans"] for r in records) / n, 3) if n else None,
        "task_time_per_ring_s": round(float(statistics.median(per_ring)), 3) if per_ring else None,
        "task_time_per_ring_episodes": len(per_ring),
        "centre_error_mm": centre["median"],
        "centre_error_p95_mm": centre["p95"],
        "normal_error_deg": normal["median"],
        "normal_error_p95_deg": normal["p95"],
        "vision_samples": centre["n"],
        "detection_rate": _rate(hits, trials),
        "detection_trials": trials,
        **{f"detection_rate_{c}": _rate(k, n) for c, (n, k) in by_vis.items()},
        **{f"detection_trials_{c}": n for c, (n, _) in by_vis.items()},
        "false_detections": sum(r["false_detections"] for r in records),
        "unsafe_events": sum(r["unsafe_events"] for r in records),
        "unsafe_by_kind": unsafe_by,
        "min_tip_distance_mm": min((r["safety"]["min_tip_distance_mm"] for r in records if r["safety"]), default=None),
        "errors": sum(r["error"] is not None for r in records),
        "stops": dict(sorted(stops.items())),
    }


__all__ = [
    "FULLY_VISIBLE",
    "PARTLY_VISIBLE",
    "TruthRecordingSensor",
    "VISIBILITY_CLASSES",
    "UNSAFE_TIP_DISTANCE_MM",
    "Z95",
    "episode_record",
    "failed_record",
    "grasp_figures",
    "group_figures",
    "wilson_interval",
]
