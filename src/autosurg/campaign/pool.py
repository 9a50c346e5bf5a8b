"""A local pool of episode worker processes that streams results back as they finish.

Workers are started with ``forkserver`` (``spawn`` where that is missing): MuJoCo and EGL
state is never shared across a fork. Each worker is handed one task at a time on its own
queue, so the parent always knows which task a worker holds: a worker that overruns its
task's wall-clock budget is ended and replaced, one that dies is replaced, and either task
gets a failed record with the reason (never lost, never a hang). Workers run their numeric
libraries single-threaded (:data:`THREAD_VARIABLES`). A worker whose parent
died (a campaign killed with SIGKILL) ends itself within a second, so no orphan keeps
burning a core.

A *task* is any picklable object with an int ``key`` and a float ``wall_budget_s``; ``run``
(task -> record) and ``failed`` ((task, reason, wall_s) -> record) must be module-level
functions (they are pickled by reference).
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import queue
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

Run = Callable[[Any], dict]
Failed = Callable[[Any, str, float], dict]


def _watch_parent(parent_pid: int) -> None:
    """End this process as soon as the campaign process is gone (polls once a second)."""
    while True:
        time.sleep(1.0)
        if os.getppid() != parent_pid and not _alive(parent_pid):
            os._exit(3)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _worker(tasks: Any, results: Any, run: Run, failed: Failed, parent_pid: int) -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()
    while True:
        task = tasks.get()
        if task is None:
            return
        t0 = time.perf_counter()
        try:
            rec = run(task)
        except Exception as exc:  # noqa: BLE001 - a crashed episode is a failed one, with its reason
            rec = failed(task, crash_reason(exc), time.perf_counter() - t0)
        results.put((task.key, rec))


def crash_reason(exc: BaseException) -> str:
    """The one-line reason of a crashed episode: the exception's type and first line."""
    first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"the episode crashed: {type(exc).__name__}: {first}"


#: Thread pools of the numeric libraries, one thread per worker: a worker is one episode on
#: one core (as Ray does for a task with num_cpus=1); more would only oversubscribe the cores.
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")


@contextlib.contextmanager
def _single_threaded() -> Iterator[None]:
    """The environment a worker starts with (the forkserver, or a spawned interpreter, reads
    it when it starts; this process keeps its own)."""
    old = {k: os.environ.get(k) for k in THREAD_VARIABLES}
    os.environ.update({k: "1" for k in THREAD_VARIABLES if old[k] is None})
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)


def _context() -> Any:
    return mp.get_context("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")


@dataclass
class _Slot:
    """One worker process, its own task queue and the task it was handed (key, start)."""

    process: Any
    tasks: Any
    key: int | None = None
    t0: float = 0.0


def stream(tasks: Iterable, workers: int, run: Run, failed: Failed) -> Iterator[tuple[Any, dict]]:
    """Run ``tasks`` in ``workers`` processes and yield (task, record) as each finishes
    (module docstring). ``tasks`` is consumed lazily, one task as a worker becomes free (a
    campaign derives each episode only when it is about to run). Closing the generator early
    ends the workers."""
    ctx = _context()
    results = ctx.Queue()
    source = iter(tasks)
    nxt: list = []  # one task taken from the source and not yet handed out

    def more() -> bool:
        if not nxt:
            try:
                nxt.append(next(source))
            except StopIteration:
                return False
        return True

    by_key: dict[int, Any] = {}
    done: set[int] = set()
    me = os.getpid()

    def new_slot() -> _Slot:
        q = ctx.Queue()
        p = ctx.Process(target=_worker, args=(q, results, run, failed, me), daemon=True)
        with _single_threaded():
            p.start()
        return _Slot(p, q)

    slots = [new_slot() for _ in range(max(1, workers))] if more() else []
    try:
        while slots and (more() or any(s.key is not None for s in slots)):
            for i, slot in enumerate(slots):
                if slot.key is None and more() and not slot.process.is_alive():
                    slots[i] = slot = new_slot()  # died while idle: no task lost
                if slot.key is None and more():
                    task = nxt.pop()
                    by_key[task.key] = task
                    slot.key, slot.t0 = task.key, time.perf_counter()
                    slot.tasks.put(task)
            try:
                key, rec = results.get(timeout=0.5)
            except queue.Empty:
                pass
            else:
                for slot in slots:
                    if slot.key == key:
                        slot.key = None
                if key not in done:
                    done.add(key)
                    yield by_key[key], rec
            now = time.perf_counter()
            for i, slot in enumerate(slots):
                if slot.key is None:
                    continue
                budget = by_key[slot.key].wall_budget_s
                overrun = now - slot.t0 > budget
                if slot.process.is_alive() and not overrun:
                    continue
                if slot.process.is_alive():
                    slot.process.kill()
                slot.process.join(timeout=5)
                key, slot.key = slot.key, None
                if key not in done:
                    why = (
                        f"the episode overran its wall-clock budget of {budget:g} s and was ended"
                        if overrun
                        else f"the worker process died (exit code {slot.process.exitcode})"
                    )
                    done.add(key)
                    yield by_key[key], failed(by_key[key], why, now - slot.t0)
                slots[i] = new_slot()
    finally:
        for slot in slots:
            if slot.process.is_alive() and slot.key is not None:
                slot.process.kill()  # closed early: the task it holds is not wanted any more
            else:
                slot.tasks.put(None)
        for slot in slots:
            slot.process.join(timeout=10)
            if slot.process.is_alive():
                slot.process.kill()


def run_all(
    tasks: list, workers: int, run: Run, failed: Failed, progress: Callable[[dict, int, int], None] | None = None
) -> list[dict]:
    """:func:`stream` collected in the order of ``tasks``; ``progress(record, done, total)``
    is called as each finishes."""
    records: dict[int, dict] = {}
    for task, rec in stream(tasks, min(workers, len(tasks)), run, failed):
        records[task.key] = rec
        if progress:
            progress(rec, len(records), len(tasks))
    return [records[t.key] for t in tasks]


__all__ = ["crash_reason", "run_all", "stream"]
