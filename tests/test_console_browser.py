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
from html.parser import HTMLParser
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
        "frames_received_by_page": st_end["framesReceived"],
        "frames_skipped_by_page": st_end["framesSkipped"],
        "three": st["three"],
        "seq_gaps": st_end["gaps"],
        "wall_s": round(r.wall_s, 1),
        "sim_s": round(world.time, 2),
    }
    _save("live", doc)
    assert st["three"] == "ok" and st_end["frames"] > 3 and st_end["gaps"] == 0
    # no message lost (no seq gap), and every frame the page got was drawn or counted as skipped
    assert st_end["frames"] + st_end["framesSkipped"] == st_end["framesReceived"]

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
            # frames are drawn at the next animation frame (the latest; at 200x the others are skipped)
            page.wait_for_function(
                "consoleStats.frames >= 1 && consoleStats.frames + consoleStats.framesSkipped === consoleStats.framesReceived",
                timeout=WAIT_MS,
            )
            st = _stats(page)
            assert st["plansShown"][:2] == [1, 2] and st["failuresShown"] >= 1
            recorded = len((out / "frames.jsonl").read_text().splitlines())
            assert st["framesReceived"] == recorded and st["frames"] + st["framesSkipped"] == recorded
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


class _ControlsTable(HTMLParser):
    """The rows (cell texts) of the report's "Console controls" table."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[list[str]] = []
        self._in = False
        self._cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        if tag == "tr" and self._in:
            self.rows.append([])
        elif tag == "td" and self._in:
            self._cell = []

    def handle_endtag(self, tag):
        if tag == "td" and self._cell is not None:
            self.rows[-1].append("".join(self._cell).strip())
            self._cell = None
        elif tag == "table":
            self._in = False

    def handle_data(self, data):
        if data.strip() == "Console controls":
            self._in = True
        elif self._cell is not None:
            self._cell.append(data)


def _until(cond, what: str, limit_s: float = WAIT_MS / 1000) -> None:
    """Poll ``cond()`` (a hang guard, not a timing assertion)."""
    t_end = time.time() + limit_s
    while not cond():
        assert time.time() < t_end, f"gave up waiting for {what}"
        time.sleep(0.02)


def _hold_still(world, what: str) -> None:
    """The arms hold (simulator's ground truth) while the world goes on for 0.3 s of its time."""
    tips0, t0 = _tips(world), world.time
    _until(lambda: world.time > t0 + 0.3, f"the world to go on while {what}")
    drift = float(np.linalg.norm(_tips(world) - tips0, axis=1).max())
    assert drift < 5e-4, f"an arm moved {drift * 1000:.2f} mm while {what}"


def test_console_step_mode_and_injected_faults(tmp_path):
    """Step mode one action per click, arms holding between; occlude, push and place injected
    from the page reach the simulator and the page shows what the supervisor made of them."""
    playwright = pytest.importorskip("playwright.sync_api", reason="playwright is a dev dependency (make setup)")
    from autosurg.console import LiveConsole
    from autosurg.console.session import OCCLUDE_S
    from autosurg.execution.episode import prepare_episode
    from autosurg.execution.fault_summary import fault_fates
    from autosurg.execution.log import read_log

    scenario = tmp_path / "one.yaml"
    scenario.write_text(ONE_RING)
    out = tmp_path / "out"
    handed: queue.Queue = queue.Queue()
    result: dict = {}

    def work() -> None:
        ep = prepare_episode(scenario, out_dir=out, realism="dvrk", seed=1)
        live = LiveConsole(ep, approve_plans=True)
        handed.put((live, live.start()))
        try:
            result["r"] = live.run()
        except BaseException as exc:  # noqa: BLE001 - re-raised in the test's thread
            result["error"] = exc

    th = threading.Thread(target=work, daemon=True)
    th.start()
    live, url = handed.get(timeout=300)
    world, log, control = live.episode.world, live.episode.log, live.control

    def starts() -> list[str]:
        return [r["atom"] for r in log.events("action_start")]

    def holding_for_step(n: int) -> bool:
        """The supervisor holds before an action, ``n`` actions started and ended."""
        return control.waiting_for == "step" and len(starts()) == n and len(log.events("action_end")) == n

    def fired(kind: str) -> list:
        return [f for f in world.faults.log if f.kind == kind and f.fired]

    try:
        with playwright.sync_playwright() as p:
            browser = _browser(p)
            page = browser.new_page(viewport={"width": 1400, "height": 1100})
            page.goto(url)
            page.wait_for_selector("#approve:not([disabled])", timeout=WAIT_MS)  # plan 1 waits
            assert not starts()
            # ---- occlude, then one step: the first move starts with the ring hidden
            page.click("#step")
            page.click("#inject-occlude")  # for OCCLUDE_S of the world's time from now
            page.click("#approve")
            page.wait_for_function(
                "[...document.querySelectorAll('#feed li.failure')].some(e => e.textContent.includes('ring_not_retrieved'))",
                timeout=WAIT_MS,
            )
            fail1 = log.events("failure")[0]
            assert fail1["kind"] == "ring_not_retrieved" and fail1["action"] == "move(psm1,ring,blue)"
            assert starts() == ["move(psm1,ring,blue)"]
            occ = live.episode.supervisor.clock.outer_time(fired("occlude")[0].time)
            assert occ <= fail1["t"] <= occ + OCCLUDE_S, "the failure came while the ring was hidden"
            # the new plan, held for a step (step mode), with the arms still
            page.wait_for_function("consoleStats.plansShown.some(v => v > 1)", timeout=WAIT_MS)
            page.click("#approve-mode")  # off: the remaining plans need no approval
            _until(lambda: holding_for_step(1), "the hold before the new plan's first action")
            # the page shows the hold for a step (the state message may come a moment after
            # the supervisor holds, and the status showed the wait for approval before it)
            page.wait_for_function(
                "document.querySelector('#status[data-state=waiting]')?.textContent.includes('waiting for step')",
                timeout=WAIT_MS,
            )
            _hold_still(world, "waiting for a step")
            # ---- one step: one action (the new plan's move to the ring), then the hold
            page.click("#step")
            _until(lambda: holding_for_step(2), "a step to run one action and hold")
            assert starts() == ["move(psm1,ring,blue)"] * 2
            _hold_still(world, "waiting after a step")
            # ---- push while the arm holds at the ring, then a step: the grasp closes on nothing
            ring0 = world.ring_transform("blue")[:3, 3].copy()
            page.click("#inject-push")
            _until(lambda: fired("push"), "the push to fire")
            assert "pushed" in fired("push")[0].detail, fired("push")[0].detail
            _until(lambda: not world.pusher.busy, "the push to end")
            # by contact: the open jaws around the tube hold the ring back, it moves part of the way
            moved = float(np.linalg.norm(world.ring_transform("blue")[:2, 3] - ring0[:2]))
            assert moved > 0.005, f"the ring moved {moved * 1000:.1f} mm"
            page.click("#step")
            page.wait_for_function(
                "[...document.querySelectorAll('#feed li.failure')].some(e => e.textContent.includes('grasp_failed'))",
                timeout=WAIT_MS,
            )
            _until(lambda: holding_for_step(3), "the hold before the third plan's first action")
            assert starts()[2] == "grasp(psm1,ring,blue)" and log.events("failure")[1]["kind"] == "grasp_failed"
            page.wait_for_function("consoleStats.plansShown.includes(3)", timeout=WAIT_MS)
            assert "plan 3" in page.inner_text("#feed")
            # ---- resume (step mode off), then a ring placed by someone else while the arm moves
            page.click("#resume")
            _until(lambda: len(starts()) > 3, "the third plan to start")
            page.click("#inject-place")
            _until(lambda: fired("place"), "the placement to fire")
            placed = fired("place")[0]
            ring = re.match(r"ring (\w+) put on peg (\w+)", placed.detail)
            assert ring, placed.detail
            colour, peg = ring.groups()
            _until(lambda: world.ring_peg(colour) == peg, f"the {colour} ring to land on the {peg} peg")
            page.wait_for_function(
                f"[...document.querySelectorAll('#feed li')].some(e => e.textContent.includes('the {colour} ring appeared'))",
                timeout=WAIT_MS,
            )
            page.wait_for_function("consoleStats.plansShown.includes(4)", timeout=WAIT_MS)
            assert colour in page.inner_text("#timeline"), "the new plan deals with the placed ring"
            page.click("#abort")
            page.wait_for_selector("#status[data-state=aborted]", timeout=WAIT_MS)
            browser.close()
        th.join(300)
        assert not th.is_alive() and "error" not in result, result.get("error")
    finally:
        if th.is_alive():
            control.request("abort", "the test")
            th.join(300)
        live.close()
    r = result["r"]
    assert not r.success and r.outcome.stop == "aborted"
    records = read_log(out / "episode.jsonl")
    controls = [c for c in records if c["event"] == "control"]
    kinds = [c["action"] + (f":{c['args']['kind']}" if c["action"] == "inject" else "") for c in controls]
    assert kinds == [
        "step",
        "inject:occlude",
        "approve",
        "approve_mode_off",
        "step",
        "inject:push",
        "step",
        "resume",
        "inject:place",
        "abort",
    ]
    assert all("127.0.0.1" in c["who"] for c in controls)
    stamps = [c["at_utc"] for c in controls]
    assert all(re.match(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}", s) for s in stamps) and stamps == sorted(stamps)
    # the report lists every one, with who and when, in order
    table = _ControlsTable()
    table.feed((out / "report.html").read_text())
    rows = [row for row in table.rows if row]  # the header row has no <td>
    assert len(rows) == len(controls)
    for row, c in zip(rows, controls, strict=True):
        assert row[0] == c["at_utc"] and row[2] == c["who"] and row[3].startswith(c["action"])
    # the faults are logged on the supervisor's time base (the world ran on during the holds):
    # the push fired while the supervisor held for a step, at the time its request was applied
    push_rec = next(x for x in records if x["event"] == "fault" and x["kind"] == "push")
    push_req = next(c for c in controls if c.get("args", {}).get("kind") == "push")
    assert push_rec["world_t"] > push_rec["t"] and abs(push_rec["t"] - push_req["t"]) <= 2 * world.control_dt
    # the report pairs each injected fault with what the supervisor made of it
    fates = {f.kind: f for f in fault_fates(r.fault_log, r.outcome.failures, r.outcome.recoveries, records)}
    assert fates["occlude"].outcome == "replanned" and "not been retrieved" in fates["occlude"].noticed
    assert fates["push"].outcome == "replanned" and "did not grasp" in fates["push"].noticed
    assert fates["place"].outcome == "replanned" and f"the {colour} ring appeared" in fates["place"].noticed
    assert (out / "report.html").read_text().count("caused a re-plan") == 3
