"""Does a campaign episode replay exactly? Runs one episode of a spec several times, each in a
fresh process (two at a time, side by side), and prints each run's trace digest.

    PYTHONPATH=src python benchmarks/campaign_replay.py [--spec smoke] [--index 2] [--runs 6]

The episode is the spec's ``--index``-th (``plan_episode``), run with ``run_plan`` and no
report; the numeric libraries single-threaded, as the campaign workers run them. Exit 0 when
every run gave the same ``trace_sha256``, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

from autosurg.campaign.pool import THREAD_VARIABLES

_CHILD = """
import json, sys
from autosurg.campaign import load_spec
from autosurg.campaign.episodes import plan_episode, run_plan
spec = load_spec(sys.argv[1])
rec = run_plan(plan_episode(spec, int(sys.argv[2])), sys.argv[3], report=False)
print(json.dumps({"trace_sha256": rec["trace_sha256"], "success": rec["success"], "wall_s": rec["wall_s"]}))
"""


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--spec", default="smoke")
    ap.add_argument("--index", type=int, default=2)
    ap.add_argument("--runs", type=int, default=6)
    args = ap.parse_args()
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"), **{k: "1" for k in THREAD_VARIABLES})
    traces = []
    with tempfile.TemporaryDirectory(prefix="autosurg-replay-") as tmp:
        for start in range(0, args.runs, 2):
            procs = [
                subprocess.Popen(
                    [sys.executable, "-c", _CHILD, args.spec, str(args.index), os.path.join(tmp, str(k))],
                    env=env,
                    stdout=subprocess.PIPE,
                    text=True,
                )
                for k in range(start, min(start + 2, args.runs))
            ]
            for p in procs:
                out, _ = p.communicate(timeout=1800)
                traces.append(json.loads(out.strip().splitlines()[-1]))
    same = len({t["trace_sha256"] for t in traces}) == 1
    print(json.dumps({"spec": args.spec, "index": args.index, "runs": traces, "same_traces": same}, indent=1))
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
