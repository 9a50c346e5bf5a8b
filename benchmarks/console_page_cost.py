"""CPU the browser spends on the console page, per camera frame, replaying a recorded episode.

    PYTHONPATH=src python benchmarks/console_page_cost.py DIR [--speed X] [--repeat N]

DIR is a console recording (``autosurg console ... --out DIR``: episode.jsonl, frames.jsonl).
The recording is replayed (:class:`autosurg.console.Replay`) to Debian's headless Chromium
(through Playwright) with the page of the ``autosurg`` on PYTHONPATH, and the CPU time
(user + system, from psutil) of every Chromium process (renderer, GPU process with the
software WebGL, browser) is summed over the replay: CPU seconds, not wall time, so other jobs
on the host change it little. Printed per frame shown, with the frames and messages the page
counted; ``stream_cpu_ms_per_frame`` subtracts what the open page costs while nothing comes
(measured for 5 s before the replay). Comparing two versions of the page: replay the same episode (the same frames) to each.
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


def _browser_cpu(tag: str) -> float:
    import psutil

    total = 0.0
    for p in psutil.process_iter(["cmdline"]):
        try:
            if any(tag in a for a in (p.info["cmdline"] or [])):
                t = p.cpu_times()
                total += t.user + t.system
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            continue
    return total


def replay_cost(directory: Path, speed: float) -> dict:
    from playwright.sync_api import sync_playwright

    from autosurg.console import Replay

    rep = Replay(directory, speed=speed)
    url = rep.start()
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
            idle_rate = (_browser_cpu(profile) - i0) / (time.perf_counter() - w0)
            c0, w0 = _browser_cpu(profile), time.perf_counter()
            rep.run()
            page.wait_for_selector("#status[data-state=ended]", timeout=300_000)
            page.wait_for_timeout(500)
            cpu, wall = _browser_cpu(profile) - c0, time.perf_counter() - w0
            st = page.evaluate(
                "({frames: consoleStats.frames, messages: consoleStats.messages, three: consoleStats.three})"
            )
            ctx.close()
    finally:
        rep.close()
    return {
        "browser_cpu_s": round(cpu, 3),
        "frames": st["frames"],
        "messages": st["messages"],
        "three": st["three"],
        "cpu_ms_per_frame": round(1000 * cpu / max(1, st["frames"]), 2),
        "idle_cpu_share": round(idle_rate, 4),
        "replay_wall_s": round(wall, 2),
        # what the messages cost above the page sitting open for as long
        "stream_cpu_ms_per_frame": round(1000 * (cpu - idle_rate * wall) / max(1, st["frames"]), 2),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("directory", type=Path)
    ap.add_argument("--speed", type=float, default=1.0)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    rows = [replay_cost(a.directory, a.speed) for _ in range(a.repeat)]
    for r in rows:
        print(json.dumps(r), flush=True)
    print(json.dumps({"median_cpu_ms_per_frame": statistics.median(r["cpu_ms_per_frame"] for r in rows)}))


if __name__ == "__main__":
    main()
