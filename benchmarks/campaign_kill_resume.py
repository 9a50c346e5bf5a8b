"""Kill a campaign with SIGKILL at seeded random moments, resume it, repeat; check that no
result is lost or counted twice (issue 13: "no result lost across 5 kills and resumes").

    PYTHONPATH=src python benchmarks/campaign_kill_resume.py OUT_DIR [--kills 5] [--episodes 8] [--seed 0]

The campaign: ``--episodes`` one-ring episodes (the ring held at the start, no disturbance),
dvrk profile, oracle sensor, no calibration (the episodes are short so that many kills land
while episodes run; what is measured is the campaign machinery). Each round starts
``autosurg campaign --resume`` (the first without), waits a seeded random time in [5, 90] s
and sends SIGKILL. After every kill it checks: every line recorded before is still there
byte for byte, no index appears twice, and the worker processes are gone within 10 s. At
the end one last ``--resume`` finishes the campaign and it checks every index 0..N-1 has
exactly one line. Prints one JSON object with what happened.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
from pathlib import Path

from autosurg.campaign.kill import complete_lines, kill_campaign


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("out", type=Path)
    ap.add_argument("--kills", type=int, default=5)
    ap.add_argument("--episodes", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    spec = a.out / "spec.yaml"
    spec.write_text(
        json.dumps(
            {
                "name": "kill-resume",
                "episodes": a.episodes,
                "seed": a.seed,
                "scenarios": {"random": {"min_rings": 1, "max_rings": 1, "weights": {"hand": 1.0}}},
                "profiles": ["dvrk"],
                "faults": {"mix": "random", "per_episode": [0, 0]},
                "sensor": "oracle",
                "calibrate": False,
                "reports": "none",
            }
        )
    )
    camp = a.out / "campaign"
    results = camp / "results.jsonl"
    cmd = [sys.executable, "-m", "autosurg.cli", "campaign", str(spec), "--out", str(camp), "--workers", "2"]
    env = {**os.environ, "MUJOCO_GL": "egl", "PYOPENGL_PLATFORM": "egl"}
    rng = random.Random(a.seed)
    rounds, problems = [], []
    for k in range(a.kills):
        before = complete_lines(results)
        wait = rng.uniform(5.0, 90.0)
        kill = kill_campaign(cmd + (["--resume"] if k else []), env, until=lambda: False, timeout=wait)
        finished, orphans = kill.finished, kill.orphans
        after = complete_lines(results)
        idx = [json.loads(line)["index"] for line in after]
        if after[: len(before)] != before:
            problems.append(f"round {k}: a line recorded before the kill changed or vanished")
        if len(set(idx)) != len(idx):
            problems.append(f"round {k}: an episode is recorded twice")
        if orphans:
            problems.append(f"round {k}: worker processes {orphans} outlived the kill")
        rounds.append(
            {
                "round": k,
                "killed_after_s": round(wait, 2),
                "finished_before_kill": finished,
                "recorded_before": len(before),
                "recorded_after": len(after),
                "orphans": len(orphans),
            }
        )
    res = subprocess.run(cmd + ["--resume"], env=env, capture_output=True, text=True)
    final = [json.loads(line)["index"] for line in complete_lines(results)]
    if sorted(final) != list(range(a.episodes)):
        problems.append(
            f"after the last resume the indices are {sorted(final)}, expected 0..{a.episodes - 1} once each"
        )
    summary = json.loads((camp / "summary.json").read_text()) if (camp / "summary.json").is_file() else {}
    print(
        json.dumps(
            {
                "kills": a.kills,
                "episodes": a.episodes,
                "rounds": rounds,
                "final_exit_code": res.returncode,
                "final_records": len(final),
                "summary_episodes": summary.get("episodes"),
                "succeeded": summary.get("succeeded"),
                "problems": problems,
            },
            indent=1,
        )
    )
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
