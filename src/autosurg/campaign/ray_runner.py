"""Episodes as Ray tasks on an existing cluster (``autosurg campaign --ray ADDRESS``).

The driver connects with ``ray.init(address=ADDRESS)`` and ships the project as the
runtime environment: the ``autosurg`` package directory this process imports is uploaded as
a ``py_modules`` entry, so the cluster runs exactly the driver's code (its nodes need the
dependencies: ``pip install 'autosurg[campaign]'``). Each episode is one task
(``num_cpus=1``, no retries: a crash is a failed episode with its reason); at most
``workers`` tasks are in flight (default: the cluster's CPUs) and results stream back as they
finish (``ray.wait``). A task writes its episode log and report into a temporary directory on
its node and returns their bytes with the record; the driver writes them under
``DIR/episodes/<i>/``, so the cluster needs no shared file system. A task that overruns its
wall-clock budget is cancelled (``force=True``).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from autosurg.world import InputError

from .pool import crash_reason

#: Files of an episode directory a Ray task sends back.
EPISODE_FILES = ("episode.jsonl", "report.html")


def _remote_episode(plan: Any, report: bool | str) -> tuple[dict, dict[str, bytes]]:
    """Run ``plan`` on a cluster node in a temporary directory: (record, {file: bytes})."""
    import os
    import tempfile

    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    from autosurg.campaign.episodes import run_plan

    with tempfile.TemporaryDirectory(prefix="autosurg-episode-") as tmp:
        rec = run_plan(plan, tmp, report=report)
        files = {n: (Path(tmp) / n).read_bytes() for n in EPISODE_FILES if (Path(tmp) / n).is_file()}
    return rec, files


def connect(address: str) -> dict:
    """``ray.init`` on ``address`` with the project as runtime environment; returns the
    cluster's resources.

    Raises
    ------
    InputError
        when Ray is not installed or no cluster answers at ``address``.
    """
    try:
        import ray
    except ModuleNotFoundError:
        raise InputError("--ray needs Ray: pip install 'autosurg[campaign]'.") from None
    import autosurg

    pkg = str(Path(autosurg.__file__).resolve().parent)
    env = {
        "py_modules": [pkg],
        "excludes": ["__pycache__", "*.pyc", "*.npz"],
        "env_vars": {"MUJOCO_GL": "egl", "PYOPENGL_PLATFORM": "egl"},
    }
    if ray.is_initialized():
        ray.shutdown()
    try:
        ray.init(
            address=address, runtime_env=env, log_to_driver=False, logging_level=logging.ERROR, include_dashboard=False
        )
    except (ConnectionError, RuntimeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"--ray {address}: no Ray cluster could be reached ({first[:200]}).") from None
    return dict(ray.cluster_resources())


def stream(
    plans: Iterable, address: str, workers: int | None, failed: Any, report: bool | str = "failed", on_files: Any = None
) -> Iterator[tuple[Any, dict]]:
    """Run ``plans`` as Ray tasks and yield (plan, record) as each finishes (module
    docstring); ``on_files(plan, {name: bytes})`` receives each episode's files."""
    import ray

    resources = dict(ray.cluster_resources()) if ray.is_initialized() else connect(address)
    limit = max(1, int(workers or resources.get("CPU", 1)))
    task = ray.remote(num_cpus=1, max_retries=0)(_remote_episode)
    source = iter(plans)
    exhausted = False
    running: dict[Any, tuple[Any, float]] = {}
    try:
        while not exhausted or running:
            while not exhausted and len(running) < limit:
                plan = next(source, None)
                if plan is None:
                    exhausted = True
                    break
                running[task.remote(plan, report)] = (plan, time.perf_counter())
            ready, _ = ray.wait(list(running), num_returns=1, timeout=0.5)
            for ref in ready:
                plan, t0 = running.pop(ref)
                try:
                    rec, files = ray.get(ref)
                except Exception as exc:  # noqa: BLE001 - a crashed task is a failed episode
                    cause = getattr(exc, "cause", None) or exc
                    yield plan, failed(plan, crash_reason(cause), time.perf_counter() - t0)
                    continue
                if on_files is not None:
                    on_files(plan, files)
                yield plan, rec
            now = time.perf_counter()
            for ref, (plan, t0) in list(running.items()):
                if now - t0 > plan.wall_budget_s:
                    ray.cancel(ref, force=True)
                    del running[ref]
                    yield (
                        plan,
                        failed(
                            plan,
                            f"the episode overran its wall-clock budget of {plan.wall_budget_s:g} s and was cancelled",
                            now - t0,
                        ),
                    )
    finally:
        for ref in running:
            ray.cancel(ref, force=True)
        ray.shutdown()


__all__ = ["EPISODE_FILES", "connect", "stream"]
