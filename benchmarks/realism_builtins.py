"""The built-in scenarios in the simulator's error model: success, first grasps, re-plans,
task time per ring and safety, per scenario.

    PYTHONPATH=src python benchmarks/realism_builtins.py OUT.jsonl [--realism dvrk] [--seeds 0,1,2]
    python benchmarks/realism_builtins.py --table OUT.jsonl

Runs ``a``, ``a-transfer``, ``b``, ``complete`` (sequential, their default mode) and ``c``
(parallel) with their default faults (``parse_faults("default", name)``), camera perception,
calibration at start, one JSON line per episode, then prints the table. A first grasp is the
first grasp action of an arm on a ring (the hand-over's included); it succeeds when that
action ends ``done`` and the ring is then held. The default faults fail some on purpose
(``a-transfer``: the hand-over grasp misses), counted all the same. Re-plans are the
recoveries after failures.
"""

from __future__ import annotations

import json
import statistics
import sys
import traceback

SCENARIOS = (("a", None), ("a-transfer", None), ("b", None), ("complete", None), ("c", "parallel"))


def first_grasps(records: list[dict]) -> tuple[int, int]:
    """(first grasps that held, first grasps) of an episode log's records."""
    seen, ok = set(), 0
    for r in records:
        if r.get("event") == "action_end" and r["atom"].startswith("grasp(") and not r.get("helper"):
            key = r["atom"]
            if key in seen:
                continue
            seen.add(key)
            ok += r["status"] == "done"
    return ok, len(seen)


def run(out_path: str, realism: str, seeds: list[int]) -> None:
    from autosurg.execution import parse_faults, run_episode

    with open(out_path, "a") as out:
        for seed in seeds:
            for name, mode in SCENARIOS:
                try:
                    r = run_episode(
                        name, mode=mode, faults=parse_faults("default", name), seed=seed, realism=realism, report=False
                    )
                    s = r.summary()
                    g_ok, g_n = first_grasps(r.records)
                    doc = {
                        k: s[k]
                        for k in (
                            "scenario",
                            "mode",
                            "seed",
                            "success",
                            "stop",
                            "task_time_s",
                            "calibration_s",
                            "task_time_per_ring_s",
                            "rings_moved",
                            "safety",
                            "calibration",
                        )
                    }
                    doc |= {
                        "realism": realism,
                        "replans": len(s["recoveries"]),
                        "first_grasps_ok": g_ok,
                        "first_grasps": g_n,
                        "failures": [(f["kind"], f["action"]) for f in s["failures"]],
                        "reason": s["reason"],
                    }
                except Exception:  # one broken episode must not hide the others' figures
                    doc = {
                        "scenario": name,
                        "mode": mode,
                        "seed": seed,
                        "realism": realism,
                        "error": traceback.format_exc(),
                    }
                out.write(json.dumps(doc, default=str) + "\n")
                out.flush()
                print(
                    f"{name} seed {seed}: {'error' if 'error' in doc else ('success' if doc['success'] else 'FAILED')}",
                    file=sys.stderr,
                )


def table(path: str) -> str:
    with open(path) as fh:
        rows = [json.loads(line) for line in fh]
    lines = [
        "| scenario | mode | seeds | success | first grasps held | re-plans (total) | task s per ring: median (max) "
        "| calibration s: median | tool-peg contacts | closest tool-peg clearance mm | closest tips mm | joint-limit violations "
        "| max tracking error mm | rate-limited cycles | failures |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, _ in SCENARIOS:
        rs = [r for r in rows if r["scenario"] == name]
        if not rs:
            continue
        good = [r for r in rs if "error" not in r]
        per_ring = [r["task_time_per_ring_s"] for r in good if r["task_time_per_ring_s"] is not None]
        g_ok, g_n = sum(r["first_grasps_ok"] for r in good), sum(r["first_grasps"] for r in good)
        fails = sorted({f"{k} in {a}" for r in good for k, a in r["failures"]})
        ring_s = f"{statistics.median(per_ring):.2f} ({max(per_ring):.2f})" if per_ring else "-"
        lines.append(
            f"| {name} | {good[0]['mode'] if good else '?'} | {','.join(str(r['seed']) for r in rs)} "
            f"| {sum(r['success'] for r in good)}/{len(rs)} | {g_ok}/{g_n} | {sum(r['replans'] for r in good)} "
            f"| {ring_s} | {statistics.median(r['calibration_s'] for r in good):.2f} "
            f"| {sum(len(r['safety']['peg_contacts']) for r in good)} "
            f"| {min(r['safety']['min_peg_clearance_mm'] for r in good):.2f} "
            f"| {min(r['safety']['min_tip_distance_mm'] for r in good):.1f} "
            f"| {sum(r['safety']['joint_limit_violations'] for r in good)} "
            f"| {max(r['safety']['max_tracking_error_mm'] for r in good):.2f} "
            f"| {sum(r['safety']['rate_limited_cycles'] for r in good)} | {'; '.join(fails) or 'none'} |"
        )
        for r in rs:
            if "error" in r or not r["success"]:
                lines.append(
                    f"|  | seed {r['seed']} | | {'error: ' + r['error'].splitlines()[-1] if 'error' in r else r['reason']} |"
                )
    return "\n".join(lines)


def main(argv: list[str]) -> None:
    if argv[:1] == ["--table"]:
        print(table(argv[1]))
        return
    out = argv[0]
    realism = argv[argv.index("--realism") + 1] if "--realism" in argv else "dvrk"
    seeds = [int(s) for s in argv[argv.index("--seeds") + 1].split(",")] if "--seeds" in argv else [0, 1, 2]
    run(out, realism, seeds)
    print(table(out))


if __name__ == "__main__":
    main(sys.argv[1:])
