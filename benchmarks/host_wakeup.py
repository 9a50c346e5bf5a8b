"""How late this host wakes a real-time thread: the floor under every ROS link figure.

    python benchmarks/host_wakeup.py SECONDS [--period S] [--normal] [--json FILE] [--until-eof]

A thread at SCHED_FIFO priority 10 (the sim node's) sleeps ``period`` s (10 ms) again and
again and records how late each sleep returns (wall time of the wake-up, lateness). It does
nothing else: no interpreter lock to share, no work, so every late wake-up is the host's
(the kernel's scheduling, other jobs' kernel work, the hypervisor). A reading stream at
100 Hz whose publisher is woken 20 ms late has a 30 ms gap: the 3-cycle stale limit.
``benchmarks/ros_link.py`` runs it beside the link and puts its figures in the report.
``--normal`` runs it at the normal priority (to see what SCHED_FIFO buys).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time


def probe(seconds: float, period: float = 0.01, realtime: bool = True, stop: threading.Event | None = None) -> dict:
    """Sleep ``period`` s for ``seconds`` s (or until ``stop`` is set); lateness percentiles
    (ms) and every wake-up more than 4 ms late, as (wall time s, lateness ms)."""
    priority = "normal"
    if realtime:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
            priority = "SCHED_FIFO 10"
        except (OSError, AttributeError) as exc:
            priority = f"normal ({exc})"
    late: list[float] = []
    events: list[tuple[float, float]] = []
    t_end = time.perf_counter() + seconds
    while time.perf_counter() < t_end and not (stop is not None and stop.is_set()):
        t0 = time.perf_counter()
        time.sleep(period)
        o = time.perf_counter() - t0 - period
        late.append(o)
        if o > 0.004:
            events.append((time.time(), round(o * 1000, 2)))
    late.sort()
    n = len(late)

    def q(f: float) -> float:
        return round(late[min(n - 1, int(f * n))] * 1000, 3) if n else float("nan")

    return {
        "priority": priority,
        "period_ms": period * 1000,
        "wakeups": n,
        "late_median_ms": q(0.5),
        "late_p99_ms": q(0.99),
        "late_max_ms": round(late[-1] * 1000, 2) if n else None,
        "late_over_20ms": sum(o > 0.02 for o in late),
        "late_events": events,
    }


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("seconds", type=float)
    ap.add_argument("--period", type=float, default=0.01)
    ap.add_argument("--normal", action="store_true")
    ap.add_argument("--json", default=None)
    ap.add_argument("--until-eof", action="store_true", help="stop early when standard input closes")
    a = ap.parse_args()
    stop = threading.Event()
    if a.until_eof:  # the reader blocks in read() without the interpreter lock: no cost to the probe

        def wait_eof() -> None:
            sys.stdin.read()
            stop.set()

        threading.Thread(target=wait_eof, daemon=True).start()
    out = probe(a.seconds, a.period, not a.normal, stop)
    text = json.dumps(out)
    if a.json:
        with open(a.json, "w") as f:
            f.write(text)
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
