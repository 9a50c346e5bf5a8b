"""Rows of ``autosurg bench realism``, built from episode records.

The per-episode records and the group figures are the campaign's
(:mod:`autosurg.campaign.metrics`, re-exported here); this module adds issue 12's targets and
the rows :func:`profile_row` and :func:`sweep_row`, computed from records alone, so they can
be recomputed from a results file.
"""

from __future__ import annotations

import statistics

from autosurg.campaign.metrics import (  # noqa: F401 - re-exported: the bench's names
    UNSAFE_TIP_DISTANCE_MM,
    Z95,
    TruthRecordingSensor,
    episode_record,
    failed_record,
    grasp_figures,
    group_figures,
    wilson_interval,
)

#: Issue 12's targets per profile: (key, comparison, value, words).
TARGETS: dict[str, list[tuple[str, str, float, str]]] = {
    "ideal": [("success_rate", "==", 1.0, "success 100 %")],
    "dvrk": [
        ("success_rate", ">=", 0.95, "success >= 95 % over >= 40 random scenarios with faults"),
        ("first_grasp_success_rate", ">=", 0.90, "first-attempt grasp success >= 90 %"),
        ("centre_error_mm", "<=", 1.0, "vision centre error <= 1 mm median"),
        ("detection_rate", ">=", 0.99, "detection >= 99 %"),
        (
            "task_time_per_ring_s",
            "<=",
            8.0,
            "task time <= 8 s per ring (the issue's target is on `complete`; measured here on the random scenarios)",
        ),
    ],
    "harsh": [("success_rate", ">=", 0.80, "success >= 80 %")],
}
#: Episodes the dvrk success target needs.
MIN_EPISODES_DVRK = 40


def _targets(profile: str, row: dict) -> list[dict]:
    out = []
    for key, op, value, words in TARGETS.get(profile, []) + [("unsafe_events", "==", 0, "zero unsafe events")]:
        measured = row.get(key)
        if measured is None:
            met, note = False, "not measured"
        else:
            met = {"==": measured == value, ">=": measured >= value, "<=": measured <= value}[op]
            note = ""
        if profile == "dvrk" and key == "success_rate" and row["episodes"] < MIN_EPISODES_DVRK:
            met, note = False, f"only {row['episodes']} episodes (the target needs >= {MIN_EPISODES_DVRK})"
        out.append(
            {
                "target": words,
                "key": key,
                "op": op,
                "value": value,
                "measured": measured,
                "met": bool(met),
                **({"note": note} if note else {}),
            }
        )
    return out


def profile_row(profile: str, records: list[dict]) -> dict:
    """The row ``realism/<profile>`` with the issue's targets beside the measured values."""
    row = {"name": f"realism/{profile}", "profile": profile, **group_figures(records)}
    row["targets"] = _targets(profile, row)
    row["targets_met"] = all(t["met"] for t in row["targets"])
    return row


def sweep_row(base: str, records_by_level: dict[float, list[dict]]) -> dict:
    """The row ``realism/tip-error-sweep``: per tip-error level (mm) of ``base``, success and
    first-grasp rates with their 95 % intervals."""
    levels, walls = [], []
    for level in sorted(records_by_level):
        recs = records_by_level[level]
        g = group_figures(recs)
        walls += [r["wall_s"] for r in recs]
        levels.append(
            {
                "tip_error_mm": level,
                **{
                    k: g[k]
                    for k in (
                        "episodes",
                        "successes",
                        "success_rate",
                        "success_rate_ci95",
                        "first_grasp_success_rate",
                        "first_grasp_ci95",
                        "first_grasp_rings",
                        "replans_per_episode",
                        "task_time_per_ring_s",
                        "unsafe_events",
                    )
                },
            }
        )
    n = sum(lv["episodes"] for lv in levels)
    return {
        "name": "realism/tip-error-sweep",
        "profile": base,
        "median_s": float(statistics.median(walls)) if walls else float("nan"),
        "runs": n,
        "episodes": n,
        "levels": levels,
    }


__all__ = [
    "MIN_EPISODES_DVRK",
    "TARGETS",
    "TruthRecordingSensor",
    "UNSAFE_TIP_DISTANCE_MM",
    "episode_record",
    "failed_record",
    "grasp_figures",
    "group_figures",
    "profile_row",
    "sweep_row",
    "wilson_interval",
]
