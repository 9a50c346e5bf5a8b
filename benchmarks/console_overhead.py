"""What the live console adds to an episode's wall time, and the camera rate a page sees.

    PYTHONPATH=src python benchmarks/console_overhead.py [--repeat N] [--scenario one.yaml] [--json FILE] [--page STATIC ...]

Runs the same episode (one ring, realism dvrk, calibration at start, seed 0) ``--repeat``
times without and with the console, alternating, each in a fresh thread (MuJoCo's EGL
context belongs to the thread that made it). With the console, headless Chromium (Debian's,
through Playwright) has the page open for the whole episode, so the stream, the frame
encoding and the page's rendering all run on the same host. Reports each run's wall time
(``Episode.run`` alone: not the set-up, nor the browser's start), the median ratio with/without, the page's event-to-screen
latency (p95 over every live message) and the camera rate the page saw (frames per wall
second, median interval). The episodes are identical (seeded; the console changes no
decision): the script says whether their simulated task times agree. ``hooks_s`` is the
wall time the console's hooks took in the supervisor's own thread (the control checks every
cycle, the frame observer, the log listener), ``hooks_share`` that over the run's wall time:
the part of the overhead that does not depend on how busy the host's cores are.

``--page STATIC`` (repeatable) serves that directory as the page's ``static/`` (a copy of
``src/autosurg/console/static`` from another commit, with its ``vendor/``): each repeat then
runs the episode without the console and once with each page, so two pages are compared on
the same episodes under the same load; the summary gives each page's medians. The page's
frames received and skipped (received but never drawn: a newer frame came first) are in
each row where the page counts them.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ONE_RING = "rings:\n  blue: {base: [-0.045, -0.02]}\n"
ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"]


def _episode(scenario: Path, out: Path, console: bool, static: Path | None = None) -> dict:
    import autosurg.console.server as server
    from autosurg.execution.episode import prepare_episode

    box: dict = {}
    ready = threading.Event()
    go = threading.Event()

    def work() -> None:
        ep = prepare_episode(str(scenario), out_dir=out, realism="dvrk", seed=0)
        live = None
        if console:
            from autosurg.console import LiveConsole

            live = LiveConsole(ep)
            installed = server.STATIC
            if static is not None:
                server.STATIC = Path(static)  # read when the server starts
            try:
                box["url"] = live.start()
            finally:
                server.STATIC = installed
        ready.set()
        go.wait(120)
        t0 = time.perf_counter()  # the run only: not the set-up, nor the wait for the browser
        r = live.run() if live else ep.run()
        box["run_s"] = time.perf_counter() - t0
        box["result"] = r
        if live:
            box["server"] = (live.server.frames_sent, live.server.frames_dropped)
            box["hooks_s"] = live.hook_s + live.control.cost_s
            live.close()

    th = threading.Thread(target=work)
    th.start()
    ready.wait(300)
    stats = None
    if console:
        from playwright.sync_api import sync_playwright

        with sync_playwright() as p:
            b = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
            page = b.new_page()
            page.goto(box["url"])
            page.wait_for_function("window.consoleStats && consoleStats.connected", timeout=60000)
            go.set()
            th.join()
            stats = page.evaluate("JSON.parse(JSON.stringify(window.consoleStats))")
            b.close()
    else:
        go.set()
        th.join()
    r = box["result"]
    row = {
        "console": console,
        "page": (str(static) if static is not None else "installed") if console else None,
        "wall_s": round(box["run_s"], 2),
        "task_time_s": round(r.outcome.task_time, 3),
        "success": r.success,
    }
    if stats:
        lat = stats["latencies"]
        ft = stats["frameTimes"]
        row |= {
            "event_to_screen_p95_ms": round(float(np.percentile(lat, 95)), 1),
            "events": len(lat),
            "camera_hz": round(1000 / float(np.median(np.diff(ft))), 2) if len(ft) > 2 else None,
            "slowest_events_ms": sorted(
                ((round(v, 1), k) for k, vs in stats["byKind"].items() for v in vs), reverse=True
            )[:4],
            "frames_shown": stats["frames"],
            "frames_received": stats.get("framesReceived"),
            "frames_skipped": stats.get("framesSkipped"),
            "frames_sent_dropped": box["server"],
            "hooks_s": round(box["hooks_s"], 3),
            "hooks_share": round(box["hooks_s"] / box["run_s"], 4),
        }
    return row


def encode_rate(n: int = 40) -> dict:
    """Frames per second one worker thread encodes (annotate, JPEG, 3-D data): the most camera
    updates the console can deliver, apart from how fast the episode makes frames."""
    import time

    from autosurg.console.session import CLOUD_POINTS, encode_frame
    from autosurg.sim import SimWorld
    from autosurg.world import load_scenario

    sc = load_scenario("a")
    world = SimWorld(sc, seed=0)
    cam = world.camera()
    frame = cam.capture()
    rng = np.random.default_rng(0)
    payload = {
        "rgb": frame.rgb,
        "K": cam.intrinsics.matrix(),
        "T": cam.T_world_camera,
        "rings": {"red": (np.array([0.0, 0.0, 0.002]), np.array([0.0, 0.0, 1.0]))},
        "tips": {"psm1": np.zeros(3)},
        "pegs": {"red": (0.0, 0.03)},
        "cloud": rng.random((CLOUD_POINTS, 3)) * 0.1,
        "cloud_rgb": rng.random((CLOUD_POINTS, 3)),
        "t": 0.0,
        "wall": 0.0,
        "label": "bench",
    }
    from autosurg.console.schema import dumps, message

    times, cpu, cpu_dumps = [], [], []
    for _ in range(n):
        t0, c0 = time.perf_counter(), time.thread_time()
        data = encode_frame(payload)
        times.append(time.perf_counter() - t0)
        cpu.append(time.thread_time() - c0)
        c0 = time.thread_time()
        text = dumps(message("frame", data))  # what the server's thread does to each frame
        cpu_dumps.append(time.thread_time() - c0)
    med = statistics.median(times)
    # CPU time of this thread (not wall time): what a frame costs whatever else runs on the host
    return {
        "encode_median_ms": round(med * 1000, 2),
        "encode_max_hz": round(1 / med, 1),
        "encode_cpu_median_ms": round(statistics.median(cpu) * 1000, 3),
        "dumps_cpu_median_ms": round(statistics.median(cpu_dumps) * 1000, 3),
        "frame_message_bytes": len(text),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--scenario", type=Path)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--encode-only", action="store_true", help="only the frame-encoding rate")
    ap.add_argument("--page", type=Path, action="append", help="a page's static/ directory (repeatable)")
    a = ap.parse_args()
    if a.encode_only:
        print(json.dumps(encode_rate()))
        return
    tmp = Path(tempfile.mkdtemp(prefix="console-bench-"))
    scenario = a.scenario
    if scenario is None:
        scenario = tmp / "one.yaml"
        scenario.write_text(ONE_RING)
    pages = a.page or [None]
    rows = []
    for i in range(a.repeat):
        for j, page in enumerate([False, *pages]):
            console = page is not False
            row = _episode(scenario, tmp / f"run{i}-{j}", console, page or None)
            rows.append(row)
            print(json.dumps(row), flush=True)
    off = [r["wall_s"] for r in rows if not r["console"]]
    summary = {
        "runs": a.repeat,
        "median_wall_s_without": statistics.median(off),
        "same_task_times": len({r["task_time_s"] for r in rows}) == 1,
        "pages": {},
        "rows": rows,
    }
    for name in dict.fromkeys(r["page"] for r in rows if r["console"]):
        on = [r for r in rows if r["page"] == name]
        hz = [r["camera_hz"] for r in on if r["camera_hz"] is not None]
        summary["pages"][name] = {
            "median_wall_s_with": statistics.median(r["wall_s"] for r in on),
            "overhead_ratio": round(statistics.median(r["wall_s"] for r in on) / statistics.median(off), 3),
            "event_to_screen_p95_ms": [r["event_to_screen_p95_ms"] for r in on],
            "camera_hz": hz,
            "frames_skipped": [r.get("frames_skipped") for r in on],
        }
    if len(pages) == 1:  # the keys of a run with one page, as before
        only = next(iter(summary["pages"].values()))
        summary["median_wall_s_with"] = only["median_wall_s_with"]
        summary["overhead_ratio"] = only["overhead_ratio"]
    print(json.dumps({k: v for k, v in summary.items() if k != "rows"}))
    if a.json:
        a.json.write_text(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
