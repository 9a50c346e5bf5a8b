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
import signal
import subprocess
import sys
import time
from pathlib import Path


def _children(pid: int) -> set[int]:
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        try:
            kids = Path(f"/proc/{p}/task/{p}/children").read_text().split()
        except OSError:
            continue
        out |= set(map(int, kids))
        todo += list(map(int, kids))
    return out


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


def _lines(path: Path) -> list[bytes]:
    if not path.is_file():
        return []
    data = path.read_bytes()
    return data[: data.rfind(b"\n") + 1].split(b"\n")[:-1]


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
        before = _lines(results)
        proc = subprocess.Popen(
            cmd + (["--resume"] if k else []), env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        wait = rng.uniform(5.0, 90.0)
        t0, kids = time.time(), set()
        while time.time() - t0 < wait and proc.poll() is None:
            kids |= _children(proc.pid)
            time.sleep(0.1)
        kids |= _children(proc.pid)
        finished = proc.poll() is not None
        if not finished:
            proc.send_signal(signal.SIGKILL)
        proc.wait()
        t1 = time.time()
        while time.time() - t1 < 10 and any(_alive(p) for p in kids):
            time.sleep(0.2)
        orphans = [p for p in kids if _alive(p)]
        after = _lines(results)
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
    final = [json.loads(line)["index"] for line in _lines(results)]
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
