"""Print the README's benchmark tables from the JSON files in benchmarks/results/: every row.

    python benchmarks/summarize.py            # after autosurg bench NAME --json benchmarks/results/NAME.json

Each table has one line per row of its file, with the row's target and whether this run met it
where the benchmark sets one.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).parent / "results"

#: target key -> (measured key, comparison, unit) of a row
TARGETS = {
    "target_s": ("median_s", "<=", "s"),
    "target_realtime_factor": ("realtime_factor", ">=", "× real time"),
    "target_mm": ("calibration_error_mm", "<=", "mm"),
}


def ms(value: float | None) -> str:
    return "" if value is None else f"{value * 1e3:.1f}"


def times(ref: float | None, ratio: float | None, timed_out: bool = False) -> str:
    """``ref`` ms with ``ratio`` (its time / ours) after it; ``+``: a lower bound (budget hit)."""
    if ref is None:
        return "not compared"
    return f"{ms(ref)} ({ratio:.1f}×{'+' if timed_out else ''})" if ratio is not None else ms(ref)


def seconds(value: float) -> str:
    """A duration in the unit that reads best: µs, ms or s."""
    if value < 1e-3:
        return f"{value * 1e6:.1f} µs"
    return f"{value * 1e3:.1f} ms" if value < 1 else f"{value:.2f} s"


def target(row: dict[str, Any]) -> tuple[str, str]:
    """(the row's target, "met"/"NOT met"), or empty strings when it has none."""
    for key, (measured, sign, unit) in TARGETS.items():
        if key in row and measured in row:
            met = row[measured] <= row[key] if sign == "<=" else row[measured] >= row[key]
            shown = seconds(row[key]) if unit == "s" else f"{row[key]:g} {unit}"
            return f"{'≤' if sign == '<=' else '≥'} {shown}", "met" if met else "NOT met"
    return "", ""


def planning(doc: dict) -> list[str]:
    out = [
        "| row | horizon | ours (ms) | baseline (ms, ×) | incmode (ms, ×) | Fast Downward search (ms, ×) | "
        "Fast Downward total (ms, ×) | paper (ms) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in doc["rows"]:
        if r["name"].startswith("replan/"):
            continue
        base = times(r["baseline_median_s"], r["speedup_vs_baseline"], r.get("baseline_timed_out", False))
        inc = times(r.get("incmode_median_s"), r.get("speedup_vs_incmode"), r.get("incmode_timed_out", False))
        fd_out = r.get("fast_downward_timed_out", False)
        search = (
            "out of its budget"
            if fd_out and r.get("fast_downward_search_s") is None
            else times(r.get("fast_downward_search_s"), r.get("speedup_vs_fast_downward_search"), fd_out)
        )
        total = times(r.get("fast_downward_total_s"), r.get("speedup_vs_fast_downward_total"), fd_out)
        out.append(
            f"| {r['name']} | {r['horizon']} | {ms(r['median_s'])} | {base} | {inc} | {search} | {total} | "
            f"{ms(r.get('paper_s'))} |"
        )
    costs = [f"{r['name']} {r['cost']} (incmode {r['incmode_cost']})" for r in doc["rows"] if "incmode_cost" in r]
    if costs:
        out += ["", "Inversions of the optimum, ours (clingo's incremental mode): " + "; ".join(costs) + "."]
    out += ["", "| re-plan after one changed fact | horizon | median (ms) |", "|---|---|---|"]
    out += [
        f"| {r['name']} ({r['change']}) | {r['horizon']} | {ms(r['median_s'])} |"
        for r in doc["rows"]
        if r["name"].startswith("replan/")
    ]
    return out


def motion(doc: dict) -> list[str]:
    out = ["| row | ours | target | movement_primitives (same run) | figures |", "|---|---|---|---|---|"]
    for r in doc["rows"]:
        goal, met = target(r)
        ref, figures = "", []
        if "movement_primitives_median_s" in r:
            ref = f"{seconds(r['movement_primitives_median_s'])} ({r['speedup_vs_movement_primitives']:.1f}× ours)"
        if r["name"] == "learn_120_demos":
            figures = [
                f"reproduction error {r['reproduction_error_mm']:.2f} mm",
                f"batch fit {r['batch_fit_error_mm']:.2f} mm",
                f"demo deviation {r['demo_deviation_mm']:.1f} mm",
            ]
        elif r["name"] == "rollout_1khz_pose":
            figures = [
                f"ours with Gaussian bases {ms(r.get('gaussian_basis_median_s'))} ms",
                f"its RK4 {ms(r.get('movement_primitives_rk4_median_s'))} ms",
                f"its path within {r.get('movement_primitives_path_deviation_mm', float('nan')):.2f} mm of ours",
                f"peg clearance {r['min_peg_clearance_mm']:.1f} mm (through a peg)",
            ]
        elif r["name"] == "rollout_1khz_pose_8obstacles":
            figures = [
                f"peg clearance ours {r['min_peg_clearance_mm']:.1f} mm (free path "
                f"{r['free_min_peg_clearance_mm']:.1f} mm)",
                f"its {r.get('movement_primitives_min_peg_clearance_mm', float('nan')):.1f} mm (free path "
                f"{r.get('movement_primitives_free_min_peg_clearance_mm', float('nan')):.1f} mm)",
                f"goal error ours {r['goal_error_mm']:.2f} mm, its "
                f"{r.get('movement_primitives_goal_error_mm', float('nan')):.2f} mm",
            ]
        elif r["name"] == "online_step":
            figures = [f"plain NumPy path {r['numpy_step_median_s'] * 1e6:.0f} µs"]
        out.append(f"| {r['name']} | {seconds(r['median_s'])} | {goal} {met} | {ref} | {'; '.join(figures)} |")
    return out


def generic(doc: dict) -> list[str]:
    out = ["| row | median | runs | target | figures |", "|---|---|---|---|---|"]
    for r in doc["rows"]:
        goal, met = target(r)
        extra = ", ".join(
            f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
            for k, v in r.items()
            if k not in ("name", "median_s", "runs") and not k.startswith("target") and not isinstance(v, (dict, list))
        )
        out.append(f"| {r['name']} | {seconds(r['median_s'])} | {r['runs']} | {goal} {met} | {extra} |")
    return out


def _v(value: Any, fmt: str = "{:.3g}") -> str:
    return "" if value is None else fmt.format(value)


def realism(doc: dict) -> list[str]:
    """``bench realism``: one line per profile row, its targets, and the sweep's levels."""
    out = [
        "| row | success (95 % interval) | first grasp | re-plans / episode | task s / ring | centre error mm "
        "median (p95) | normal error deg median (p95) | detection: fully visible | partly visible | mostly hidden "
        "| unsafe events | crashed or hung |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    targets = []
    for r in doc["rows"]:
        if "levels" in r:
            continue
        lo, hi = r["success_rate_ci95"]
        out.append(
            f"| {r['name']} | {r['successes']}/{r['episodes']} = {_v(r['success_rate'], '{:.0%}')} "
            f"({lo:.0%}-{hi:.0%}) | {_v(r['first_grasp_success_rate'], '{:.0%}')} of {r['first_grasp_rings']} | "
            f"{_v(r['replans_per_episode'], '{:.2f}')} | {_v(r['task_time_per_ring_s'], '{:.1f}')} | "
            f"{_v(r['centre_error_mm'], '{:.2f}')} ({_v(r['centre_error_p95_mm'], '{:.2f}')}) | "
            f"{_v(r['normal_error_deg'], '{:.2f}')} ({_v(r['normal_error_p95_deg'], '{:.2f}')}) | "
            f"{_v(r['detection_rate'], '{:.1%}')} of {r['detection_trials']} | "
            f"{_v(r.get('detection_rate_partial'), '{:.1%}')} of {r.get('detection_trials_partial', '')} | "
            f"{_v(r.get('detection_rate_hidden'), '{:.1%}')} of {r.get('detection_trials_hidden', '')} | "
            f"{r['unsafe_events']} "
            f"{r['unsafe_by_kind'] or ''} | {r['errors']} |"
        )
        for t in r["targets"]:
            note = f" ({t['note']})" if t.get("note") else ""
            targets.append(
                f"| {r['name']} | {t['target']} | {_v(t['measured'], '{:.4g}')} | "
                f"{'met' if t['met'] else '**not met**'}{note} |"
            )
    out += ["", "| row | target (issue 12) | measured | |", "|---|---|---|---|"] + targets
    for r in doc["rows"]:
        if "levels" not in r:
            continue
        out += [
            "",
            f"| {r['name']} ({r['profile']}), tip error mm | success (95 % interval) | first grasp | "
            "re-plans / episode | unsafe events |",
            "|---|---|---|---|---|",
        ]
        for lv in r["levels"]:
            lo, hi = lv["success_rate_ci95"]
            out.append(
                f"| {lv['tip_error_mm']:g} | {lv['successes']}/{lv['episodes']} ({lo:.0%}-{hi:.0%}) | "
                f"{_v(lv['first_grasp_success_rate'], '{:.0%}')} of {lv['first_grasp_rings']} | "
                f"{_v(lv['replans_per_episode'], '{:.2f}')} | {lv['unsafe_events']} |"
            )
    return out


FORMATS = {"planning": planning, "motion": motion, "realism": realism}


def main() -> None:
    for path in sorted(RESULTS.glob("*.json")):
        doc = json.loads(path.read_text())
        m = doc["machine"]
        print(f"### `autosurg bench {doc['benchmark']}`\n")
        print(f"{m['cpu']}, {m['cores']} cores, Python {m['python']}.\n")
        print("\n".join(FORMATS.get(doc["benchmark"], generic)(doc)))
        print()


if __name__ == "__main__":
    main()
