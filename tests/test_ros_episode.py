"""Scenario a over real ROS 1 topics: a roscore on 127.0.0.1 (free port), `autosurg sim-node`
and `autosurg run --ros` as separate processes, as a lab would run them.

Timing figures (100 Hz loop, latency, stop after the stale limit) are measured and reported
by the run (``link_timing``), never asserted here: the host is shared.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ros_support import ROOT, require_ros

require_ros(master=True)

from autosurg.ros.master import LocalMaster  # noqa: E402

#: Plan 1 of scenario a as the in-process episode makes it (`autosurg run a`, dvrk, seed 0,
#: episode.jsonl of that run): the ROS run must plan the same from what it senses over ROS.
IN_PROCESS_PLAN_A = [
    "move(psm1,ring,yellow)",
    "grasp(psm1,ring,yellow)",
    "move(psm1,center)",
    "grasp(psm2,ring,yellow)",
    "release(psm1)",
    "move(psm1,ring,red)",
    "move(psm2,peg,yellow)",
    "release(psm2)",
    "grasp(psm1,ring,red)",
    "extract(psm1,ring,red)",
    "move(psm1,peg,red)",
    "release(psm1)",
]


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "autosurg.cli", *args]


@pytest.fixture()
def master():
    with LocalMaster() as m:
        env = dict(m.env, PYTHONPATH=str(ROOT / "src"), MUJOCO_GL="egl", PYOPENGL_PLATFORM="egl")
        yield env


def _node(env: dict, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        _cli("sim-node", "a", "--realtime", *args),
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _records(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.is_file() else []


#: The paper's slip of scenario a, sent through the node's /sim/fault topic once the move to
#: the centre has started (times from now). The default schedule (slip 0.5 s after the grasp)
#: cannot be used over ROS: each camera frame is a stop-and-look that takes robot time (the
#: grasp's verification took 2.7 s of it on the shared test host), so the slip fell before
#: the move, and was recovered as a failed grasp.
PAPER_SLIP = "slip@0.2:ring=yellow,arm=psm1"

#: Connects first (prints "ready"), then publishes the fault SPEC it reads on stdin.
PUBLISH_FAULT = """
import sys, time
from autosurg.ros import message_class, ros1_transport
tr = ros1_transport("fault_injector")
pub = tr.publisher("/sim/fault", "crtk_msgs/StringStamped")
tr.wait_for_subscribers(10.0)
print("ready", flush=True)
msg = message_class("crtk_msgs/StringStamped")()
msg.string = sys.stdin.readline().strip()
pub(msg)
time.sleep(0.5)
"""


#: One node subscribed to its own topic, its callback stuck on the first message: the second
#: waits in the socket (pending), and is no longer pending once the callback returns.
PENDING_PROBE = """
import threading, time
from autosurg.ros import message_class, ros1_transport
tr = ros1_transport("pending_probe")
gate, got = threading.Event(), []
def stuck(msg):
    got.append(msg)
    gate.wait(10.0)
tr.subscribe("/probe/measured_js", "sensor_msgs/JointState", stuck)
pub = tr.publisher("/probe/measured_js", "sensor_msgs/JointState")
tr.wait_for_subscribers(10.0)
def until(ok, t=5.0):
    t_end = time.time() + t
    while not ok() and time.time() < t_end:
        time.sleep(0.005)
    return ok()
Msg = message_class("sensor_msgs/JointState")
before = tr.pending("/probe/measured_js")
pub(Msg(position=[1.0]))
until(lambda: len(got) == 1)
pub(Msg(position=[2.0]))
during = until(lambda: tr.pending("/probe/measured_js"))
gate.set()
until(lambda: len(got) == 2)
after = until(lambda: not tr.pending("/probe/measured_js"))
print(before, during, after, len(got))
"""


def test_pending_sees_readings_that_wait_unread_in_this_process(master):
    out = subprocess.run([sys.executable, "-c", PENDING_PROBE], env=master, capture_output=True, text=True, timeout=60)
    assert out.stdout.split() == ["False", "True", "True", "2"], out.stderr[-2000:]


def test_no_robot_on_the_master_ends_the_run_with_a_report(master, tmp_path):
    """A start-up failure (nobody publishes the readings) is a failed run with its reason in
    the log and the report, not a traceback."""
    code = (
        "import sys; from autosurg.execution.ros_episode import run_ros_episode; "
        "r, _ = run_ros_episode('a', out_dir=sys.argv[1], ready_timeout=1.0); print(r.success, '|', r.reason)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path)], env=master, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr[-2000:]
    ok, reason = out.stdout.strip().split(" | ", 1)
    assert ok == "False" and "no reading on /PSM1/measured_cp" in reason
    assert "no reading on /PSM1/measured_cp" in (tmp_path / "report.html").read_text()


def test_scenario_a_over_ros_succeeds_with_the_in_process_plan_and_recovers_the_slip(master, tmp_path):
    node = _node(master, "--faults", "none")
    out = tmp_path / "out"
    try:
        bag = tmp_path / "run.bag"
        # 10 cycles, not 3: on the shared 2-core test host (load about 10) Python processes
        # cannot promise 30 ms delivery over two minutes; the 3-cycle rule is the default and
        # is exercised by the kill test below and the watchdog's unit tests
        proc = subprocess.Popen(
            _cli(
                "run",
                "a",
                "--ros",
                "--realtime",
                "--stale-cycles",
                "10",
                "--json",
                "--out",
                str(out),
                "--record",
                str(bag),
            ),
            env=master,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        injector = subprocess.Popen(
            [sys.executable, "-c", PUBLISH_FAULT], env=master, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )
        assert injector.stdout.readline().strip() == "ready"
        t_end = time.time() + 420
        while (
            time.time() < t_end
            and proc.poll() is None
            and not any(
                r["event"] == "action_start" and r["atom"] == "move(psm1,center)"
                for r in _records(out / "episode.jsonl")
            )
        ):
            time.sleep(0.05)
        injector.communicate(PAPER_SLIP + "\n", timeout=30)
        stdout, stderr = proc.communicate(timeout=max(1.0, t_end - time.time()))
        run = subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)
    finally:
        if proc.poll() is None:
            proc.kill()
        node.send_signal(signal.SIGINT)
        node_out, node_err = node.communicate(timeout=30)
    assert run.returncode == 0, run.stderr[-2000:]
    doc = json.loads(run.stdout)
    print("link timing:", json.dumps(doc["link_timing"]))
    assert doc["success"] and doc["ground_truth_success"] and doc["transport"] == "ros1"
    records = _records(tmp_path / "out" / "episode.jsonl")
    plans = [r for r in records if r["event"] == "plan"]
    # the same plan: the same actions in the same order for each arm, over the same horizon
    # (which of two independent steps of different arms comes first follows the sensed
    # distances of the optimisation, which differ by a millimetre between runs)
    got = [a["atom"] for a in plans[0]["actions"]]
    assert len(got) == len(IN_PROCESS_PLAN_A) == plans[0]["horizon"]
    for arm in ("psm1", "psm2"):
        assert [a for a in got if f"({arm}" in a] == [a for a in IN_PROCESS_PLAN_A if f"({arm}" in a], arm
    assert [r for r in records if r["event"] == "calibration"][0]["accepted"]
    # the paper's slip: the yellow ring falls during the move to the centre, and is recovered
    fell = [f for f in doc["failures"] if f["kind"] == "ring_fallen"]
    assert fell and fell[0]["action"] == "move(psm1,center)" and doc["recoveries"]
    assert any(f["kind"] == "slip" and f["fired"] for f in doc["fault_log"])
    # the node's own ground truth agrees (printed on its stdout at the end)
    assert "yellow: on the yellow peg" in node_out and "red: on the red peg" in node_out
    # the bag holds the commands and readings of the run
    import rosbag

    with rosbag.Bag(str(bag)) as b:
        counts = b.get_type_and_topic_info().topics
    assert counts["/PSM1/servo_cp"].message_count > 100 and counts["/PSM2/measured_cp"].message_count > 100
    assert counts["/PSM1/state_command"].message_count >= 2  # enable, home


def test_killing_the_sim_node_stops_the_supervisor_with_a_report(master, tmp_path):
    node = _node(master, "--realism", "ideal")  # isolates the link: no calibration needed
    out = tmp_path / "out"
    run = subprocess.Popen(
        _cli("run", "a", "--ros", "--realtime", "--no-calibrate", "--json", "--out", str(out)),
        env=master,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        t_end = time.time() + 240
        while time.time() < t_end and not any(r["event"] == "action_start" for r in _records(out / "episode.jsonl")):
            assert run.poll() is None, run.stderr.read()[-2000:]
            time.sleep(0.2)
        time.sleep(0.5)  # mid-motion
        t_kill = time.time()
        os.killpg(node.pid, signal.SIGKILL)
        stdout, stderr = run.communicate(timeout=60)
    finally:
        if node.poll() is None:
            os.killpg(node.pid, signal.SIGKILL)
        node.wait(10)
        if run.poll() is None:
            run.kill()
    assert run.returncode == 1, stderr[-2000:]
    doc = json.loads(stdout)
    print("link timing:", json.dumps(doc["link_timing"]))
    assert not doc["success"] and doc["stop"] == "runtime_failure"
    assert doc["failures"][-1]["kind"] == "stale_readings" and "readings stopped" in doc["reason"]
    stop = doc["link_timing"]["stale_stop"]
    # the stop came from the kill: the last reading arrived before it, the hold after it
    assert stop["last_reading_wall_s"] <= t_kill + 0.005 and stop["stop_wall_s"] > t_kill and stop["limit_ms"] == 30.0
    assert (out / "report.html").is_file() and "readings stopped" in (out / "report.html").read_text()
