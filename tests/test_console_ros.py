"""The live console over ROS 1: a roscore on 127.0.0.1 (free port), `autosurg sim-node` and
`autosurg console --ros` as separate processes, the page in Debian's headless Chromium.

The page must show the same stream as in process: the plans, the camera frames, the episode's
end; a fault injected from the page goes to the sim node's ``/sim/fault`` topic and must show
in the node's own fault log (its ground truth). Skipped, with the reason printed, only where
Debian's ROS 1 packages cannot be imported (as the other ROS tests).
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys

import pytest

from ros_support import ROOT, require_ros

require_ros(master=True)

from autosurg.ros.master import LocalMaster  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--disable-background-networking"]
ONE_RING = "rings:\n  blue: {base: [-0.045, -0.02]}\n"
#: no browser of its own, no lingering, the seed of the node's
QUIET = ("--no-open", "--linger", "0", "--seed", "1")
WAIT_MS = 300_000  # a hang guard on the shared host, not a timing assertion


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "autosurg.cli", *args]


def _plans(page) -> list:
    return page.evaluate("consoleStats.plansShown.slice()")


def test_console_over_ros_shows_the_plans_and_the_end_and_injects_into_the_node(tmp_path):
    playwright = pytest.importorskip("playwright.sync_api", reason="playwright is a dev dependency (make setup)")
    scenario = tmp_path / "one.yaml"
    scenario.write_text(ONE_RING)
    out = tmp_path / "out"
    with LocalMaster() as m:
        env = dict(m.env, PYTHONPATH=str(ROOT / "src"), MUJOCO_GL="egl", PYOPENGL_PLATFORM="egl")
        env.pop("DISPLAY", None)
        node = subprocess.Popen(
            _cli("sim-node", str(scenario), "--realtime", "--faults", "none", "--seed", "1", "--json"),
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        proc = subprocess.Popen(
            # --stale-cycles 10 and --realtime as in test_ros_episode.py: on the shared 2-core host
            # Python processes cannot promise 30 ms delivery for minutes
            _cli("console", str(scenario), "--ros", "--realtime", "--stale-cycles", "10", *QUIET, "--out", str(out)),
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            line = proc.stdout.readline()
            match = re.match(r"console: (http://127\.0\.0\.1:\d+/[\w-]+/)$", line.strip())
            assert match, line + (proc.stderr.read() if proc.poll() is not None else "")
            with playwright.sync_playwright() as p:
                browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
                page = browser.new_page(viewport={"width": 1400, "height": 1100})
                page.goto(match.group(1))
                page.wait_for_function(
                    "consoleStats.plansShown.includes(1) || ['ended', 'aborted'].includes(document.querySelector('#status').dataset.state)",
                    timeout=WAIT_MS,
                )
                assert _plans(page), page.inner_text("#feed")  # a start-up failure says why here
                assert page.locator(".act").count() >= 4  # the plan's actions on the timeline
                # an occlusion injected from the page while the arm moves (the in-process test
                # checks what the supervisor makes of it; here: that it reaches the node)
                page.wait_for_selector(".act.running", timeout=WAIT_MS)
                page.click("#inject-occlude")
                page.wait_for_selector("#status[data-state=ended]", timeout=WAIT_MS)
                feed = page.inner_text("#feed")
                stats = page.evaluate("JSON.parse(JSON.stringify(window.consoleStats))")
                browser.close()
            stdout, stderr = proc.communicate(timeout=120)
        finally:
            if proc.poll() is None:
                proc.kill()
            node.send_signal(signal.SIGINT)
            node_out, _ = node.communicate(timeout=60)
    print("console over ROS:", json.dumps({k: stats[k] for k in ("frames", "plansShown", "gaps", "messages")}))
    records = [json.loads(x) for x in (out / "episode.jsonl").read_text().splitlines()]
    assert records[0]["event"] == "episode" and records[0]["transport"] == "ros1"
    assert records[-1]["event"] == "result"
    # the page showed what the log holds: every plan, the frames, the end, no message lost
    assert stats["plansShown"] == [r["version"] for r in records if r["event"] == "plan"]
    assert stats["frames"] >= 1 and stats["gaps"] == 0 and "result:" in feed
    # the injection: logged with who and when, and fired in the node (its ground truth)
    control = [r for r in records if r["event"] == "control"]
    assert [c["action"] for c in control] == ["inject"] and "127.0.0.1" in control[0]["who"]
    assert re.match(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}", control[0]["at_utc"])
    assert "/sim/fault" in control[0]["detail"]
    truth = json.loads(node_out.strip().splitlines()[-1])
    hidden = [f for f in truth["fault_log"] if f["kind"] == "occlude" and f["fired"]]
    assert hidden and "2.000 s" in hidden[0]["detail"], truth["fault_log"]
    assert proc.returncode in (0, 1), stderr[-2000:]
    assert "Console controls" in (out / "report.html").read_text()
