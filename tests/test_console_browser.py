"""The live console in real headless Chromium (Debian's /usr/bin/chromium, driven by
Playwright with ``executable_path``: no browser download).

One one-ring episode (realism dvrk) serves every step of :func:`test_live_console`: the
token, approve-each-plan, pause (checked against the simulator's ground truth), a slip
injected from the page and the re-plan it causes, abort, the controls in the log and the
report, then the replay of the recorded episode. :func:`test_cli_console_abort` runs the
command itself and aborts it from the page (exit 1, a report). Latencies and frame rates are
measured, not asserted (the host is shared); with ``AUTOSURG_CONSOLE_STATS=FILE`` they are
written there.
"""

from __future__ import annotations

import json
import os
import queue
import re
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from autosurg.world import ARMS

CHROMIUM = "/usr/bin/chromium"
ONE_RING = "rings:\n  blue: {base: [-0.045, -0.02]}\n"
ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--disable-background-networking"]
WAIT_MS = 240_000  # generous: the host is shared; nothing here is a timing assertion


def _status(url: str) -> int:
    try:
        with urllib.request.urlopen(url, timeout=10) as r:
            return r.status
    except urllib.error.HTTPError as exc:
        return exc.code


def _browser(p):
    assert Path(CHROMIUM).exists(), "Chromium is missing: `make setup` installs Debian's chromium package"
    return p.chromium.launch(executable_path=CHROMIUM, args=ARGS)


def _stats(page) -> dict:
    return page.evaluate("JSON.parse(JSON.stringify(window.consoleStats))")


def _tips(world) -> np.ndarray:
    return np.array([world.tool_tip(a)[:3, 3] for a in ARMS], float)


def _p95(xs: list) -> float | None:
    return round(float(np.percentile(xs, 95)), 1) if xs else None


def _rate_hz(times_ms: list) -> float | None:
    if len(times_ms) < 3:
        return None
    return round(1000.0 / float(np.median(np.diff(times_ms))), 2)


def _save(name: str, doc: dict) -> None:
    path = os.environ.get("AUTOSURG_CONSOLE_STATS")
    if path:
        old = json.loads(Path(path).read_text()) if Path(path).exists() else {}
        Path(path).write_text(json.dumps(old | {name: doc}, indent=1))
    print(name, json.dumps(doc))


def test_live_console(tmp_path):
    playwright = pytest.importorskip("playwright.sync_api", reason="playwright is a dev dependency (make setup)")
    from autosurg.console import LiveConsole, Replay
    from autosurg.execution.episode import prepare_episode
    from autosurg.execution.log import read_log

    scenario = tmp_path / "one.yaml"
    scenario.write_text(ONE_RING)
    out = tmp_path / "out"
    handed: queue.Queue = queue.Queue()
    result: dict = {}

    def work() -> None:  # MuJoCo's EGL context belongs to the thread that made it: set up here
        ep = prepare_episode(scenario, out_dir=out, realism="dvrk", seed=1)  # calibrates at start
        live = LiveConsole(ep, approve_plans=True)
        handed.put((live, live.start()))
        try:
            result["r"] = live.run()
        except BaseException as exc:  # noqa: BLE001 - re-raised in the test's thread
            result["error"] = exc

    th = threading.Thread(target=work, daemon=True)
    th.start()
    live, url = handed.get(timeout=300)
    world, sup = live.episode.world, live.episode.supervisor
    try:
        # ---- the token: required on every path
        base = url.rsplit("/", 2)[0]
        assert _status(url) == 200
        assert _status(base + "/") == 403 and _status(base + "/wrong-token/") == 403
        assert _status(base + "/static/console.js") == 403 and _status(url + "static/console.js") == 200
        with playwright.sync_playwright() as p:
            browser = _browser(p)
            page = browser.new_page(viewport={"width": 1400, "height": 1100})
            page.goto(url)
            # ---- the plan appears; approve mode holds the arms until the click
            page.wait_for_function("consoleStats.plansShown.includes(1)", timeout=WAIT_MS)
            page.wait_for_selector("#approve:not([disabled])", timeout=WAIT_MS)
            assert page.locator(".act").count() >= 4  # the plan's actions on the timeline
            tips0, t_world0, t_sup0 = _tips(world), world.time, sup.clock.time
            time.sleep(1.5)
            assert world.time > t_world0 + 0.1, "the world goes on while the supervisor waits"
            # read from this thread while MuJoCo steps: within one control cycle
            assert abs(sup.clock.time - t_sup0) <= sup.clock.dt + 1e-9, "the supervisor's time is held"
            assert np.linalg.norm(_tips(world) - tips0, axis=1).max() < 5e-4
            assert not live.episode.log.events("action_start"), "no action starts before the approval"
            page.click("#approve")
            page.wait_for_selector(".act.running", timeout=WAIT_MS)
            # ---- pause: the arms were moving, then hold (simulator's ground truth)
            moving0 = _tips(world)
            page.wait_for_function("true", timeout=1000)
            deadline = time.time() + 120
            while np.linalg.norm(_tips(world) - moving0, axis=1).max() < 3e-3 and time.time() < deadline:
                time.sleep(0.05)
            assert np.linalg.norm(_tips(world) - moving0, axis=1).max() >= 3e-3, "the first action moves an arm"
            page.click("#pause")
            page.wait_for_selector("#status[data-state=paused]", timeout=WAIT_MS)
            time.sleep(0.2)  # the arm reaches its last command (a servo goal one cycle away)
            held, tw = _tips(world), world.time
            time.sleep(1.5)
            assert world.time > tw + 0.2, "the world is stepped while paused"
            drift = float(np.linalg.norm(_tips(world) - held, axis=1).max())
            assert drift < 5e-4, f"an arm moved {drift * 1000:.2f} mm while paused"
            page.click("#resume")
            page.wait_for_selector("#status[data-state=running]", timeout=WAIT_MS)
            page.click("#approve-mode")  # off: the re-plan runs at once
            # ---- slip from the page once the ring is held: failure and new plan shown
            page.wait_for_function(
                "[...document.querySelectorAll('.act.done')].some(e => e.textContent.includes('grasp'))",
                timeout=WAIT_MS,
            )
            page.click("#inject-slip")
            page.wait_for_function(
                "consoleStats.failuresShown > 0 && consoleStats.plansShown.includes(2)", timeout=WAIT_MS
            )
            failures = [r for r in live.episode.log.events("failure")]
            assert failures and "blue" in failures[0]["message"]
            assert any(f["kind"] == "slip" and f["fired"] for f in map(vars, world.faults.log))
            feed = page.inner_text("#feed")
            assert "failure" in feed and "plan 2" in feed
            st = _stats(page)
            page.screenshot(path=str(tmp_path / "console.png"))
            # ---- abort: stop safely, report
            page.click("#abort")
            th.join(300)
            assert not th.is_alive() and "error" not in result, result.get("error")
            page.wait_for_selector("#status[data-state=aborted]", timeout=WAIT_MS)
            st_end = _stats(page)
            browser.close()
    finally:
        live.close()
    r = result["r"]
    assert not r.success and r.outcome.stop == "aborted"
    records = read_log(out / "episode.jsonl")
    controls = [c for c in records if c["event"] == "control"]
    assert [c["action"] for c in controls] == ["approve", "pause", "resume", "approve_mode_off", "inject", "abort"]
    assert all(c["who"] and re.match(r"\d{4}-\d\d-\d\dT", c["at_utc"]) for c in controls)
    report = (out / "report.html").read_text()
    assert "Console controls" in report and "inject" in report and "abort" in report
    lat = st["latencies"]
    by = st["byKind"]
    doc = {
        "event_to_screen_p95_ms": _p95(lat),
        "event_to_screen_median_ms": round(float(np.median(lat)), 1),
        "events_timed": len(lat),
        "failure_ms": by.get("failure"),
        "plan_ms": by.get("plan"),
        "frame_p95_ms": _p95(by.get("frame", [])),
        "camera_hz_median": _rate_hz(st["frameTimes"]),
        "frames_shown": st_end["frames"],
        "frames_sent": live.server.frames_sent,
        "frames_dropped": live.server.frames_dropped,
        "three": st["three"],
        "seq_gaps": st_end["gaps"],
        "wall_s": round(r.wall_s, 1),
        "sim_s": round(world.time, 2),
    }
    _save("live", doc)
    assert st["three"] == "ok" and st_end["frames"] > 3 and st_end["gaps"] == 0

    # ---- the replay of the recorded episode shows the same plans and failure
    rep = Replay(out, speed=200.0)
    rurl = rep.start()
    try:
        with playwright.sync_playwright() as p:
            browser = _browser(p)
            page = browser.new_page()
            page.goto(rurl)
            page.wait_for_function("consoleStats.connected", timeout=WAIT_MS)
            rep.run()
            page.wait_for_selector("#status[data-state=ended]", timeout=WAIT_MS)
            st = _stats(page)
            assert st["plansShown"][:2] == [1, 2] and st["failuresShown"] >= 1 and st["frames"] >= 1
            assert page.locator("#pause").is_disabled()  # no controls in a replay
            browser.close()
    finally:
        rep.close()


def test_cli_console_abort(tmp_path):
    playwright = pytest.importorskip("playwright.sync_api", reason="playwright is a dev dependency (make setup)")
    scenario = tmp_path / "one.yaml"
    scenario.write_text(ONE_RING)
    out = tmp_path / "out"
    env = os.environ | {
        "PYTHONPATH": str(Path(__file__).parents[1] / "src"),
        "MUJOCO_GL": "egl",
        "PYOPENGL_PLATFORM": "egl",
    }
    env.pop("DISPLAY", None)
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "autosurg.cli",
            "console",
            str(scenario),
            "--no-open",
            "--linger",
            "0",
            "--out",
            str(out),
            "--seed",
            "1",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        line = proc.stdout.readline()
        m = re.match(r"console: (http://127\.0\.0\.1:\d+/[\w-]+/)$", line.strip())
        assert m, line + proc.stderr.read() if proc.poll() is not None else line
        url = m.group(1)
        assert _status(url.rsplit("/", 2)[0] + "/") == 403
        with playwright.sync_playwright() as p:
            browser = _browser(p)
            page = browser.new_page()
            page.goto(url)
            page.wait_for_selector("#abort:not([disabled])", timeout=WAIT_MS)
            page.click("#abort")  # during the calibration at start (dvrk)
            page.wait_for_selector("#status[data-state=aborted]", timeout=WAIT_MS)
            browser.close()
        rest, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, err
    assert "aborted from the console" in err
    records = [json.loads(x) for x in (out / "episode.jsonl").read_text().splitlines()]
    abort = [r for r in records if r["event"] == "control"]
    assert len(abort) == 1 and abort[0]["action"] == "abort" and "127.0.0.1" in abort[0]["who"]
    assert records[-1]["event"] == "result" and records[-1]["stop"] == "aborted"
    assert "Console controls" in (out / "report.html").read_text()


def test_cli_console_bad_input(tmp_path):
    from typer.testing import CliRunner

    from autosurg.cli import app

    run = CliRunner().invoke
    res = run(app, ["console", "--replay", str(tmp_path / "nothing")])
    assert res.exit_code == 2 and "no episode.jsonl" in res.output
    res = run(app, ["console"])
    assert res.exit_code == 2 and "missing SCENARIO" in res.output
    res = run(app, ["console", "a", "--replay", str(tmp_path)])
    assert res.exit_code == 2 and "not both" in res.output
    (tmp_path / "episode.jsonl").write_text("not json\n")
    res = run(app, ["console", "--replay", str(tmp_path)])
    assert res.exit_code == 2 and "not an episode log" in res.output
