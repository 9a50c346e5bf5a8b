"""The control loop's clock on a robot: wall time, one cycle per ``dt``."""

from __future__ import annotations

import contextlib
import itertools
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager


class WallClock:
    """A :class:`autosurg.interfaces.Clock` in wall time: ``step()`` sleeps until the next
    tick of a fixed ``dt`` grid (100 Hz by default), then runs ``check`` (the watchdog, which
    may raise). A cycle that overran its tick starts the grid again from now (no burst of
    catch-up cycles). ``time`` counts from the clock's creation (s), less the time spent in
    :meth:`paused` blocks.

    :meth:`paused` is the "stop and look" of a supervisor whose perception takes longer than
    a cycle: the control loop sends nothing while it is blocked, so the arms stop at their
    last goal (10 ms ahead of them), and the loop's clock does not advance, so the motion
    resumes where it stopped, as in the simulator, where perception takes no simulated time.
    The robot's own time (physics, a ring slipping) goes on meanwhile.

    Attributes
    ----------
    step_times : wall time (s, ``time.time()``) at which each ``step()`` returned
    pauses : (start, end) wall times (s) of the :meth:`paused` blocks
    overruns : cycles that started after their tick had passed
    """

    def __init__(self, dt: float = 0.01, check: Callable[[], None] | None = None) -> None:
        if not dt > 0:
            raise ValueError(f"Expected a positive control period, got {dt!r}.")
        self.dt, self.check = float(dt), check
        self.t0 = time.time()
        self._next = time.perf_counter() + self.dt
        self._perf0 = time.perf_counter()
        self._paused_s = 0.0
        self._pause_start: float | None = None
        self.step_times: list[float] = []
        self.pauses: list[tuple[float, float]] = []
        self.overruns = 0

    @property
    def time(self) -> float:
        now = time.perf_counter() if self._pause_start is None else self._pause_start
        return now - self._perf0 - self._paused_s

    @contextmanager
    def paused(self) -> Iterator[None]:
        """A block during which the loop's time stands still (nested blocks count once)."""
        if self._pause_start is not None:
            yield
            return
        self._pause_start, w0 = time.perf_counter(), time.time()
        try:
            yield
        finally:
            end = time.perf_counter()
            self._paused_s += end - self._pause_start
            self._next += end - self._pause_start
            self._pause_start = None
            self.pauses.append((w0, time.time()))

    def step(self) -> None:
        now = time.perf_counter()
        if now < self._next:
            time.sleep(self._next - now)
            self._next += self.dt
        else:
            self.overruns += 1
            self._next = now + self.dt
        self.step_times.append(time.time())
        if self.check is not None:
            self.check()

    def periods(self, exclude_pauses: bool = True) -> list[float]:
        """Wall time (s) between consecutive ``step()`` returns; ``exclude_pauses`` leaves out
        the intervals that contain a :meth:`paused` block."""
        t = self.step_times
        out: list[float] = []
        j = 0
        for a, b in itertools.pairwise(t):
            while j < len(self.pauses) and self.pauses[j][1] < a:
                j += 1
            if exclude_pauses and j < len(self.pauses) and self.pauses[j][0] < b:
                continue
            out.append(b - a)
        return out


def raise_priority(realtime: bool, priority: int = 10) -> str:
    """Give this process the scheduling a robot's control loop gets: ``realtime`` True asks
    for SCHED_FIFO ``priority`` (its loops sleep most of each 10 ms tick; the kernel's RT
    throttling keeps 5 % for everyone else in any case), False for nice -10. Children started
    afterwards inherit it: a worker that computes long (perception, rendering) calls
    :func:`normal_priority` first. Returns what was done, or why not (the process then runs
    as it was)."""
    import os

    try:
        if realtime:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            return f"SCHED_FIFO priority {priority}"
        os.nice(-10)
        return "nice -10"
    except (OSError, AttributeError) as exc:
        return f"normal priority ({exc})"


def normal_priority() -> None:
    """Back to SCHED_OTHER (a child of a real-time process, e.g. the node's renderer)."""
    import os

    with contextlib.suppress(OSError, AttributeError):  # not Linux, or not allowed: the priority stays
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


__all__ = ["WallClock", "normal_priority", "raise_priority"]
