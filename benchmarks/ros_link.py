"""Scenario a over ROS 1 end to end, and its link timing: a roscore on 127.0.0.1 (free port),
`autosurg sim-node a` and `autosurg run a --ros`, as separate processes.

    PYTHONPATH=src python benchmarks/ros_link.py [--kill-after-first-action] [--stale-cycles N]
        [--node-args "..."] [--run-args "..."] [--out DIR] [--no-host-probe]

Prints the run's summary line and its ``link_timing`` (control-loop and command periods,
reading->command latency, reading transport, the stale-data stop) as JSON. With
``--kill-after-first-action`` the node is killed (SIGKILL) 0.5 s after the first action
starts: the run must stop on stale readings, exit 1, with its report.

Beside the link runs ``benchmarks/host_wakeup.py`` (a SCHED_FIFO thread that only sleeps 10 ms
and records how late it wakes): ``host_wakeup`` in the output is the host's own floor under
every figure, and a stale stop lists the host's late wake-ups inside the gap the watchdog saw.
The load averages (1, 5, 15 min) before and after the run are printed with it.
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
    ap.add_argument("--no-host-probe", action="store_true", help="leave out benchmarks/host_wakeup.py")
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    load_before = os.getloadavg()
    probe = None
    if not a.no_host_probe:  # the host's own wake-up lateness, measured beside the link
        probe = subprocess.Popen(
            [sys.executable, str(Path(__file__).with_name("host_wakeup.py")), "3600", "--until-eof"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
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
    host = json.loads(probe.communicate("", timeout=30)[0]) if probe is not None else None
    doc = json.loads(stdout) if stdout.strip() else {}
    print(f"exit {run.returncode}: {doc.get('reason', stderr[-500:])}")
    print("node:", node_out.strip().splitlines()[-1] if node_out.strip() else "(killed)")
    timing = doc.get("link_timing", {})
    stop = timing.get("stale_stop")
    if t_kill is not None and stop:
        stop["kill_to_stop_ms"] = round((stop["stop_wall_s"] - t_kill) * 1000, 2)
    if host is not None:
        events = host.pop("late_events")
        if stop and stop.get("last_reading_wall_s"):
            # a wake-up of the host's own real-time thread that came late in the gap the
            # watchdog saw (last reading .. stop): the host stalled real-time threads then too
            t0, t1 = stop["last_reading_wall_s"], stop["stop_wall_s"]
            stop["host_late_wakeups_in_gap_ms"] = [o for t, o in events if t0 <= t <= t1 + 0.005]
    print(
        json.dumps(
            {
                "task_time_s": doc.get("task_time_s"),
                "plans": doc.get("plans"),
                "failures": doc.get("failures"),
                "link_timing": timing,
                "host_wakeup": host,
                "load_average_before_after": [round(x, 2) for x in (*load_before, *os.getloadavg())],
            },
            indent=1,
        )
    )
    return run.returncode


if __name__ == "__main__":
    sys.exit(main())
