"""The sim node alone, its 10 ms tick taken apart, and the readings as a listener gets them.

    PYTHONPATH=src python benchmarks/ros_node_probe.py SECONDS [--queued] [--no-camera] [--normal]

A roscore on 127.0.0.1, `SimNode` of scenario a (dvrk profile, calibration targets, camera
every 0.1 s in its own process) in this process at SCHED_FIFO 10 (``--normal``: not), and a
listener process at SCHED_FIFO 9 on /PSM1's readings and the camera images (so that the
images are sent). Per tick: physics step, publishing per arm, camera hand-over, how late the
sleep returned and how long of it the thread waited for a CPU (``/proc/thread-self/schedstat``:
a late wake-up with the run-queue wait as long is the host's, without it the interpreter
lock's); per reading at the listener: gaps and transport (arrival minus stamp). ``--queued``
publishes through rospy's writer threads instead of the physics thread's own writes
(``SimNode(sync_readings=False)``). Prints one JSON object (ms); the first 3 s are left out.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
import types
from collections.abc import Callable
from typing import Any

import numpy as np

from autosurg.ros.master import LocalMaster

LISTENER = r"""
import json, os, sys, time
if "--fifo" in sys.argv:
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(9))
from autosurg.ros import ros1_transport
tr = ros1_transport("probe_listener")
arr = {"cp": [], "js": [], "delay": []}
def on_cp(m):
    t = time.time()
    arr["cp"].append(t)
    arr["delay"].append(t - m.header.stamp.to_sec())
tr.subscribe("/PSM1/measured_cp", "geometry_msgs/PoseStamped", on_cp)
tr.subscribe("/PSM1/measured_js", "sensor_msgs/JointState", lambda m: arr["js"].append(time.time()))
for t in ("/camera/color/image_raw", "/camera/aligned_depth_to_color/image_raw"):
    tr.subscribe(t, "sensor_msgs/Image", lambda m: None, queue_size=2)
sys.stdin.readline()
print(json.dumps(arr), flush=True)
"""


def _pct(x: list[float] | np.ndarray) -> dict | None:
    a = np.asarray(x, float) * 1000.0
    if a.size == 0:
        return None
    return {
        "n": int(a.size),
        "median": round(float(np.median(a)), 3),
        "p99": round(float(np.percentile(a, 99)), 3),
        "max": round(float(a.max()), 2),
        "over_30": int((a > 30).sum()),
    }


def _schedstat() -> tuple[float, float]:
    with open("/proc/thread-self/schedstat") as f:
        run, wait = f.read().split()[:2]
    return int(run) / 1e9, int(wait) / 1e9


def main() -> int:
    secs = float(sys.argv[1])
    flags = set(sys.argv[2:])
    from autosurg.execution import parse_faults
    from autosurg.ros import ros1_transport
    from autosurg.ros import sim_node as sim_node_module
    from autosurg.ros.sim_node import SimNode
    from autosurg.sim import SimWorld
    from autosurg.world import load_scenario

    with LocalMaster() as m:
        os.environ.update(m.env)
        listener = subprocess.Popen(
            [sys.executable, "-c", LISTENER, *(() if "--normal" in flags else ("--fifo",))],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        if "--normal" not in flags:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
        sc = load_scenario("a")
        world = SimWorld(
            sc, faults=list(parse_faults("default", sc.name)), seed=0, realism="dvrk", calibration_target="both"
        )
        node = SimNode(
            world,
            ros1_transport("autosurg_sim", anonymous=False),
            camera_period=0.0 if "--no-camera" in flags else 0.1,
            sync_readings="--queued" not in flags,
        )
        rec: dict[str, list] = {"tick": [], "step": [], "publish_arm": [], "camera": [], "late": [], "stalls": []}

        def timed(fn: Callable[..., Any], key: str) -> Callable[..., Any]:
            def call(*a: Any, **k: Any) -> Any:
                t = time.perf_counter()
                out = fn(*a, **k)
                rec[key].append(time.perf_counter() - t)
                return out

            return call

        step = world.step

        def tick_step(*a: Any, **k: Any) -> Any:
            rec["tick"].append(time.perf_counter())
            return timed(step, "step")(*a, **k)

        world.step = tick_step
        node._publish_arm = timed(node._publish_arm, "publish_arm")
        node._camera_tick = timed(node._camera_tick, "camera")

        def sleep(d: float) -> None:
            r0, w0 = _schedstat()
            t = time.perf_counter()
            time.sleep(d)
            late = time.perf_counter() - t - d
            rec["late"].append(late)
            if late > 0.003:
                r1, w1 = _schedstat()
                rec["stalls"].append(
                    {"late_ms": round(late * 1000, 2), "waited_for_cpu_ms": round((w1 - w0) * 1000, 2)}
                )

        # the node's loop sleeps through its module's `time`: the same module with this sleep
        shim = types.SimpleNamespace(**{k: getattr(time, k) for k in dir(time) if not k.startswith("__")})
        shim.sleep = sleep
        sim_node_module.time = shim
        try:
            th = threading.Thread(target=node.run, args=(secs,))
            th.start()
            th.join()
        finally:
            sim_node_module.time = time
        assert listener.stdin is not None and listener.stdout is not None
        listener.stdin.write("\n")
        listener.stdin.flush()
        arr = json.loads(listener.stdout.readline())
        listener.wait(30)
    skip = 300  # the first 3 s: connections, the camera process starting
    out: dict = {
        "args": sys.argv[1:],
        "load_average": [round(x, 2) for x in os.getloadavg()],
        "ticks": node.ticks,
        "late_ticks": node.overruns,
        "camera_frames": node.frames,
        "tick_period_ms": _pct(np.diff(rec["tick"])[skip:]),
        "step_ms": _pct(rec["step"][skip:]),
        "publish_arm_ms": _pct(rec["publish_arm"][2 * skip :]),
        "camera_handover_ms": _pct(rec["camera"][skip:]),
        "sleep_late_ms": _pct(rec["late"][skip:]),
        "late_wakeups_over_3ms": rec["stalls"],
        "node_longest_gap_ms": round(node.max_gap * 1000, 1),
    }
    for k in ("cp", "js"):
        a = np.asarray(arr[k])
        a = a[a > a[0] + 3.0] if a.size else a
        out[f"listener_gap_{k}_ms"] = _pct(np.diff(a))
    out["listener_transport_cp_ms"] = _pct(arr["delay"][skip:])
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
