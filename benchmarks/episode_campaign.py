"""Success, safety and simulated task time of many episodes, for comparing two checkouts.

    PYTHONPATH=src python benchmarks/episode_campaign.py OUT.jsonl            # this checkout
    PYTHONPATH=/path/to/other/src python benchmarks/episode_campaign.py OLD.jsonl
    python benchmarks/episode_campaign.py --compare OLD.jsonl OUT.jsonl      # the table

Runs every built-in (``a``, ``a-transfer``, ``b``, ``c`` and ``complete`` in both modes) with
its default faults for seeds 0-4, then ten scenarios of the random generator
(``random_scenario(seed)``, seeds 0-9, episode seed = scenario seed), camera perception, and
writes one JSON line per episode: success, simulated task time, rings moved (grasped, or held
at the start and released), the safety figures and the time by action kind. It uses only
the public API that older checkouts have too, so the same file measures before and after;
where a checkout's safety monitor does not report the tracking error and the rate-limited
cycles yet, it adds them to the monitor (the same definitions as
``autosurg.execution.monitor``). ``--seeds N`` and ``--random N`` run fewer.
"""

from __future__ import annotations

import importlib.util
import json
import statistics
import traceback
from collections.abc import Callable
from typing import Any

from autosurg.world import Scenario

BUILT_INS = (
    ("a", "sequential"),
    ("a-transfer", "sequential"),
    ("b", "sequential"),
    ("c", "sequential"),
    ("c", "parallel"),
    ("complete", "sequential"),
    ("complete", "parallel"),
)
SEEDS = range(5)
RANDOM_SEEDS = range(10)


def _kind(atom: str) -> str:
    return "move_" + atom[5:-1].split(",")[1] if atom.startswith("move(") else atom.split("(")[0]


# Episode results and monitors are typed Any here: this script runs on older checkouts too
# (the comparison is old against new), whose classes differ from this one's.


def _rings_moved(outcome: Any, scenario: Scenario) -> list[str]:
    moved = {
        a.atom[:-1].split(",")[2]
        for a in outcome.actions
        if a.atom.startswith("grasp(") and a.status == "done" and not a.helper
    }
    moved |= {c for c, r in scenario.rings.items() if r.hand is not None}
    return sorted(moved)


def _row(res: Any, scenario: Scenario, label: str) -> dict[str, Any]:
    o = res.outcome
    by: dict[str, float] = {}
    for a in o.actions:
        if not a.helper:
            by[_kind(a.atom)] = by.get(_kind(a.atom), 0.0) + (a.t1 - a.t0)
    moved = _rings_moved(o, scenario)
    return {
        "label": label,
        "scenario": res.scenario,
        "mode": res.mode,
        "seed": res.seed,
        "success": res.success,
        "task_time_s": round(o.task_time, 3),
        "rings_moved": len(moved),
        "per_ring_s": round(o.task_time / max(len(moved), 1), 3),
        "failures": [f["kind"] for f in o.failures],
        "plans": len(o.plans),
        "safety": res.safety,
        "by_kind_s": {k: round(v, 3) for k, v in sorted(by.items())},
        "reason": "" if res.success else res.reason,
        "wall_s": round(res.wall_s, 1),
    }


def _measure_tracking() -> None:
    """Give an older checkout's ground-truth monitor the tracking error and the cycles in
    which an arm was commanded further than its joints move in one cycle."""
    import numpy as np

    from autosurg.execution import episode
    from autosurg.sim.world import JOINT_SPEED

    monitor: Any = episode.GroundTruthMonitor  # an older checkout's class (see above)
    if importlib.util.find_spec("autosurg.execution.monitor") is not None:
        return  # this checkout measures them itself
    call, summary = monitor.__call__, monitor.summary

    def patched_call(self: Any, sup: Any) -> None:
        call(self, sup)
        w = self.world
        for a in ("psm1", "psm2"):
            st = w.arms_state[a]
            if np.any(np.abs(st.q_goal - st.q_set) > JOINT_SPEED * w.control_dt + 1e-12):
                self.rate_limited_cycles = getattr(self, "rate_limited_cycles", 0) + 1
            err = float(np.linalg.norm(st.kin.forward(st.q_goal)[:3, 3] - w.tool_tip(a)[:3, 3]))
            self.max_tracking_error = max(getattr(self, "max_tracking_error", 0.0), err)

    def patched_summary(self: Any) -> dict[str, Any]:
        out = summary(self)
        out["max_tracking_error_mm"] = round(getattr(self, "max_tracking_error", 0.0) * 1000, 2)
        out["rate_limited_cycles"] = getattr(self, "rate_limited_cycles", 0)
        return out

    monitor.__call__, monitor.summary = patched_call, patched_summary


def run(path: str, seeds: int = len(SEEDS), randoms: int = len(RANDOM_SEEDS)) -> None:
    from autosurg.campaign import random_scenario
    from autosurg.execution import default_faults, run_episode
    from autosurg.world import load_scenario

    _measure_tracking()
    jobs: list[tuple[str, str | None, str | None, int]]
    jobs = [("builtin", sc, mode, seed) for seed in range(seeds) for sc, mode in BUILT_INS]
    jobs += [("random", None, None, seed) for seed in range(randoms)]
    with open(path, "a") as out:
        for label, name, mode, seed in jobs:
            try:
                if name is not None:  # a built-in (label "builtin"); random jobs have no name
                    sc = load_scenario(name)
                    res = run_episode(sc, mode=mode, faults=default_faults(name), seed=seed, report=False)
                else:
                    sc = random_scenario(seed)
                    res = run_episode(sc, seed=seed, report=False)
                line = _row(res, sc, label)
            except Exception:  # noqa: BLE001 - a crash is a result too, recorded with its traceback
                line = {
                    "label": label,
                    "scenario": name,
                    "mode": mode,
                    "seed": seed,
                    "error": traceback.format_exc()[-2000:],
                }
            out.write(json.dumps(line) + "\n")
            out.flush()
            print(json.dumps({k: line.get(k) for k in ("scenario", "mode", "seed", "success", "task_time_s", "error")}))


def _load(path: str) -> list[dict[str, Any]]:
    with open(path) as fh:
        return [json.loads(line) for line in fh if line.strip()]


def compare(old_path: str, new_path: str) -> None:
    """Markdown tables: per built-in and mode, then the random scenarios, old against new."""
    old, new = _load(old_path), _load(new_path)

    Rows = list[dict[str, Any]]

    def group(rows: Rows, key: Callable[[dict[str, Any]], Any]) -> dict[Any, Rows]:
        out: dict[Any, Rows] = {}
        for r in rows:
            out.setdefault(key(r), []).append(r)
        return out

    def safety(rows: Rows) -> str:
        ok = [r for r in rows if "error" not in r]
        s = [r["safety"] for r in ok]
        return (
            f"{min(x['min_tip_distance_mm'] for x in s):.1f} mm, {sum(x['joint_limit_violations'] for x in s)}, "
            f"{sum(len(x['peg_contacts']) for x in s)}, {max(x.get('max_tracking_error_mm', float('nan')) for x in s):.1f} mm, "
            f"{sum(x.get('rate_limited_cycles', 0) for x in s)}"
        )

    def cell(rows: Rows) -> str:
        ok = [r for r in rows if "error" not in r]
        succ = sum(bool(r["success"]) for r in ok)
        t = statistics.median(r["task_time_s"] for r in ok)
        pr = [r["per_ring_s"] for r in ok]
        return f"{succ}/{len(rows)} | {t:.2f} | {statistics.median(pr):.2f} (max {max(pr):.2f})"

    print(
        "| scenario | mode | before: successes | task s (median) | s per ring (median, max) | after: successes | task s "
        "| s per ring | before: closest tips, joint-limit violations, peg contacts, tracking error, rate-limited cycles "
        "| after |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    go = group([r for r in old if r["label"] == "builtin"], lambda r: (r["scenario"], r["mode"]))
    gn = group([r for r in new if r["label"] == "builtin"], lambda r: (r["scenario"], r["mode"]))
    for key in go:
        print(
            f"| {key[0]} | {key[1]} | {cell(go[key])} | {cell(gn.get(key, []))} | {safety(go[key])} | {safety(gn.get(key, []))} |"
        )
    ro = {r["seed"]: r for r in old if r["label"] == "random"}
    rn = {r["seed"]: r for r in new if r["label"] == "random"}
    print()
    print(
        "| random seed | mode | rings moved | before: success, task s | after: success, task s | before / after: closest tips mm, peg contacts |"
    )
    print("|---|---|---|---|---|---|")

    def fmt(r: dict) -> str:
        return "error" if "error" in r or not r else f"{'yes' if r['success'] else 'NO'}, {r['task_time_s']:.2f}"

    def tips(r: dict) -> str:
        if "error" in r or not r:
            return ""
        return f"{r['safety']['min_tip_distance_mm']:.1f}, {len(r['safety']['peg_contacts'])}"

    for seed in sorted(ro):
        a, b = ro[seed], rn.get(seed, {})
        print(
            f"| {seed} | {a.get('mode', '')} | {a.get('rings_moved', '')} | {fmt(a)} | {fmt(b)} | {tips(a)} / {tips(b)} |"
        )


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", help="JSON-lines file to append the episodes to")
    parser.add_argument("--compare", nargs=2, metavar=("BEFORE", "AFTER"), help="print the before/after tables")
    parser.add_argument("--seeds", type=int, default=len(SEEDS), help="seeds 0..N-1 of each built-in (default 5)")
    parser.add_argument("--random", type=int, default=len(RANDOM_SEEDS), help="random scenarios 0..N-1 (default 10)")
    args = parser.parse_args()
    if args.compare:
        compare(*args.compare)
    elif args.out:
        run(args.out, args.seeds, args.random)
    else:
        parser.error("give OUT.jsonl or --compare BEFORE AFTER")
