"""Scenario a over ROS 1 end to end, and its link timing: a roscore on 127.0.0.1 (free port),
`autosurg sim-node a` and `autosurg run a --ros`, as separate processes.

    PYTHONPATH=src python benchmarks/ros_link.py [--kill-after-first-action] [--stale-cycles N]
        [--node-args "..."] [--out DIR]

Prints the run's summary line and its ``link_timing`` (control-loop and command periods,
reading->command latency, reading transport, the stale-data stop) as JSON. With
``--kill-after-first-action`` the node is killed (SIGKILL) 0.5 s after the first action
starts: the run must stop on stale readings, exit 1, with its report.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

from autosurg.ros.master import LocalMaster


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--kill-after-first-action", action="store_true")
    ap.add_argument("--stale-cycles", type=int, default=3)
    ap.add_argument("--node-args", default="")
    ap.add_argument("--run-args", default="")
    ap.add_argument("--out", default="out/ros-link")
    a = ap.parse_args()
    out = Path(a.out)
    with LocalMaster() as m:
        env = dict(m.env, MUJOCO_GL="egl", PYOPENGL_PLATFORM="egl")
        cli = [sys.executable, "-m", "autosurg.cli"]
        node = subprocess.Popen(
            cli + ["sim-node", "a", "--realtime", *shlex.split(a.node_args)],
            env=env,
            stdout=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        run = subprocess.Popen(
            cli
            + [
                "run",
                "a",
                "--ros",
                "--realtime",
                "--json",
                "--stale-cycles",
                str(a.stale_cycles),
                "--out",
                str(out),
                *shlex.split(a.run_args),
            ],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        t_kill = None
        if a.kill_after_first_action:
            log = out / "episode.jsonl"
            while run.poll() is None and not (log.is_file() and '"action_start"' in log.read_text()):
                time.sleep(0.1)
            time.sleep(0.5)
            t_kill = time.time()
            os.killpg(node.pid, signal.SIGKILL)
        stdout, stderr = run.communicate()
        if node.poll() is None:
            node.send_signal(signal.SIGINT)
        node_out = node.communicate(timeout=30)[0]
    doc = json.loads(stdout) if stdout.strip() else {}
    print(f"exit {run.returncode}: {doc.get('reason', stderr[-500:])}")
    print("node:", node_out.strip().splitlines()[-1] if node_out.strip() else "(killed)")
    timing = doc.get("link_timing", {})
    if t_kill is not None and timing.get("stale_stop"):
        timing["stale_stop"]["kill_to_stop_ms"] = round((timing["stale_stop"]["stop_wall_s"] - t_kill) * 1000, 2)
    print(
        json.dumps(
            {
                "task_time_s": doc.get("task_time_s"),
                "plans": doc.get("plans"),
                "failures": doc.get("failures"),
                "link_timing": timing,
            },
            indent=1,
        )
    )
    return run.returncode


if __name__ == "__main__":
    sys.exit(main())
