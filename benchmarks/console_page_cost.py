"""CPU the browser spends on the console page, per camera frame, replaying a recorded episode.

    PYTHONPATH=src python benchmarks/console_page_cost.py DIR [--speed X] [--repeat N] [--page STATIC ...]

DIR is a console recording (``autosurg console ... --out DIR``: episode.jsonl, frames.jsonl).
The recording is replayed (:class:`autosurg.console.Replay`) to Debian's headless Chromium
(through Playwright, software WebGL as in the tests), and the CPU time (user + system, from
psutil) of every Chromium process is summed over the replay: CPU seconds, not wall time, so
other jobs on the host change it little. Printed per frame the page received (drawn or skipped), with the frames
and messages the page counted, and split by process (``gpu-process``: the software GL that draws
the 3-D view and composites the page, ``renderer``: the page's JavaScript, layout, raster
and image decoding; ``browser``; the rest). ``stream_cpu_ms_per_frame`` subtracts what the
open page costs while nothing comes (measured for 5 s before the replay).

``--page STATIC`` (repeatable) serves that directory as the page's ``static/`` instead of the
installed one (a copy of ``src/autosurg/console/static`` from another commit, with its
``vendor/``): the pages are replayed the same episode in turn, alternating, ``--repeat``
times each, and the medians are printed side by side with their ratio to the first.
``--frames-only`` replays the frames alone (not the log's records): the cost of a camera
frame itself, without the other messages' share.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

IDLE_S = 5.0
ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--disable-background-networking"]


def _process_kind(cmdline: list[str]) -> str:
    for a in cmdline:
        if a.startswith("--utility-sub-type="):
            return "utility"
        if a.startswith("--type="):
            return a.split("=", 1)[1]
    return "browser"


def _browser_cpu(tag: str) -> dict[str, float]:
    """CPU seconds (user + system) of the Chromium processes whose command line has ``tag``, by kind."""
    import psutil

    total: dict[str, float] = {}
    for p in psutil.process_iter(["cmdline"]):
        try:
            cmd = p.info["cmdline"] or []
            if any(tag in a for a in cmd):
                t = p.cpu_times()
                k = _process_kind(cmd)
                total[k] = total.get(k, 0.0) + t.user + t.system
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            continue
    return total


def _minus(a: dict[str, float], b: dict[str, float]) -> dict[str, float]:
    return {k: a.get(k, 0.0) - b.get(k, 0.0) for k in set(a) | set(b)}


def replay_cost(directory: Path, speed: float, static: Path | None = None, frames_only: bool = False) -> dict:
    from playwright.sync_api import sync_playwright

    import autosurg.console.server as server
    from autosurg.console import Replay

    installed = server.STATIC
    if static is not None:
        server.STATIC = Path(static)  # read when the server starts
    rep = Replay(directory, speed=speed)
    if frames_only:
        rep.items = [(w, m) for w, m in rep.items if m["kind"] == "frame"]
    try:
        url = rep.start()
    finally:
        server.STATIC = installed
    profile = tempfile.mkdtemp(prefix="console-page-cost-")
    try:
        with sync_playwright() as p:
            ctx = p.chromium.launch_persistent_context(
                profile, executable_path="/usr/bin/chromium", args=ARGS, viewport={"width": 1400, "height": 1100}
            )
            page = ctx.new_page()
            page.goto(url)
            page.wait_for_function("consoleStats.connected && consoleStats.three !== 'loading'", timeout=120_000)
            page.wait_for_timeout(1000)  # the page's own start settles
            # the browser's CPU while the page is open and nothing comes (compositor, timers)
            i0, w0 = _browser_cpu(profile), time.perf_counter()
            page.wait_for_timeout(IDLE_S * 1000)
            idle_rate = sum(_minus(_browser_cpu(profile), i0).values()) / (time.perf_counter() - w0)
            c0, w0 = _browser_cpu(profile), time.perf_counter()
            rep.run()
            page.wait_for_selector("#status[data-state=ended]", timeout=300_000)
            page.wait_for_timeout(500)
            by_kind, wall = _minus(_browser_cpu(profile), c0), time.perf_counter() - w0
            st = page.evaluate(
                "({frames: consoleStats.frames, received: consoleStats.framesReceived ?? consoleStats.frames,"
                " skipped: consoleStats.framesSkipped ?? 0, renders: consoleStats.renders ?? null,"
                " messages: consoleStats.messages, three: consoleStats.three})"
            )
            ctx.close()
    finally:
        rep.close()
    cpu = sum(by_kind.values())
    n = max(1, st["received"])  # per frame the page was sent: the same work for every page
    return {
        "page": str(static) if static is not None else "installed",
        "browser_cpu_s": round(cpu, 3),
        "frames": st["frames"],
        "frames_received": st["received"],
        "frames_skipped": st["skipped"],
        "renders_3d": st["renders"],
        "messages": st["messages"],
        "three": st["three"],
        "cpu_ms_per_frame": round(1000 * cpu / n, 2),
        "cpu_ms_per_frame_by_process": {k: round(1000 * v / n, 1) for k, v in sorted(by_kind.items()) if v > 0},
        "idle_cpu_share": round(idle_rate, 4),
        "replay_wall_s": round(wall, 2),
        # what the messages cost above the page sitting open for as long
        "stream_cpu_ms_per_frame": round(1000 * (cpu - idle_rate * wall) / n, 2),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("directory", type=Path)
    ap.add_argument("--speed", type=float, default=1.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--page", type=Path, action="append", help="a page's static/ directory (repeatable)")
    ap.add_argument("--frames-only", action="store_true", help="replay the frames alone, not the log's records")
    a = ap.parse_args()
    pages = a.page or [None]
    rows: dict[str, list[dict]] = {}
    for _ in range(a.repeat):
        for page in pages:  # alternating: the host's load changes alike for each page
            r = replay_cost(a.directory, a.speed, page, a.frames_only)
            rows.setdefault(r["page"], []).append(r)
            print(json.dumps(r), flush=True)
    summary = {}
    for name, rs in rows.items():
        summary[name] = {
            "runs": len(rs),
            "median_cpu_ms_per_frame": statistics.median(r["cpu_ms_per_frame"] for r in rs),
            "median_stream_cpu_ms_per_frame": statistics.median(r["stream_cpu_ms_per_frame"] for r in rs),
            "median_by_process": {
                k: statistics.median(r["cpu_ms_per_frame_by_process"].get(k, 0.0) for r in rs)
                for k in sorted({k for r in rs for k in r["cpu_ms_per_frame_by_process"]})
            },
        }
    first = next(iter(summary.values()))["median_cpu_ms_per_frame"]
    for s in summary.values():
        s["ratio_to_first"] = round(s["median_cpu_ms_per_frame"] / first, 3)
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
