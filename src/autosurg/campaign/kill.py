"""Kill a running campaign with SIGKILL and watch its workers go: the loop that
``benchmarks/campaign_kill_resume.py`` repeats and ``tests/test_campaign_run.py`` runs once
(issue 13: no result lost or doubled across kills and resumes).

Linux only: a process's descendants are read from ``/proc/<pid>/task/<pid>/children``.
"""

from __future__ import annotations

import signal
import subprocess
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path


def descendants(pid: int) -> set[int]:
    """The process ids below ``pid`` (children, their children, ...) at this moment."""
    out: set[int] = set()
    todo = [pid]
    while todo:
        p = todo.pop()
        try:
            kids = Path(f"/proc/{p}/task/{p}/children").read_text().split()
        except OSError:
            continue
        out |= set(map(int, kids))
        todo += list(map(int, kids))
    return out


def alive(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


def complete_lines(path: Path) -> list[bytes]:
    """The newline-terminated lines of ``path`` (a line a kill cut short is not one; no file:
    none)."""
    if not path.is_file():
        return []
    data = path.read_bytes()
    return data[: data.rfind(b"\n") + 1].split(b"\n")[:-1]


@dataclass
class Kill:
    """What one :func:`kill_campaign` did."""

    #: the campaign ended by itself before the kill (then no signal was sent)
    finished: bool
    #: wall time (s) from the start to the kill (or to the end)
    waited_s: float
    #: every process seen below the campaign while it ran (its workers)
    workers: set[int]
    #: those still alive ``grace`` s after the kill
    orphans: list[int]


def kill_campaign(
    cmd: Sequence[str],
    env: dict[str, str],
    until: Callable[[], bool],
    timeout: float,
    grace: float = 10.0,
    poll: float = 0.1,
) -> Kill:
    """Start ``cmd`` (an ``autosurg campaign`` command line), let it run until ``until()`` is
    true or ``timeout`` s have passed, send it SIGKILL (unless it ended by itself) and wait up
    to ``grace`` s for the worker processes seen below it to end.

    Every wait has its budget (``timeout``, ``grace``); ``poll`` (s) is how often the workers
    and ``until`` are looked at.
    """
    proc = subprocess.Popen(list(cmd), env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0, kids = time.time(), set()
    while time.time() - t0 < timeout and proc.poll() is None and not until():
        kids |= descendants(proc.pid)
        time.sleep(poll)
    kids |= descendants(proc.pid)
    waited = time.time() - t0
    finished = proc.poll() is not None
    if not finished:
        proc.send_signal(signal.SIGKILL)
    proc.wait()
    # the workers notice their campaign is gone and end (no orphan keeps running an episode)
    t1 = time.time()
    while time.time() - t1 < grace and any(alive(p) for p in kids):
        time.sleep(0.2)
    return Kill(finished, waited, kids, [p for p in kids if alive(p)])


__all__ = ["Kill", "alive", "complete_lines", "descendants", "kill_campaign"]
