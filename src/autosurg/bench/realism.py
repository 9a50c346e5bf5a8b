"""``autosurg bench realism``: success of whole episodes under the simulator's error model.

For every profile (``ideal``, ``dvrk``, ``harsh`` by default) it runs the same ``N`` random
scenarios (:func:`autosurg.campaign.random_scenario`, the generator's default spec: 1-4
rings on the base, on grey, wrong or their own pegs, held, hidden; either side; either
planning mode, with or without optimisation), each with a seeded random fault mix
(:func:`random_fault_mix`: the built-ins' default schedules name rings of the paper's
scenarios, so they do not apply to random ones), camera perception, and the profile's hidden
errors. With the sweep, the same scenarios run again on ``dvrk`` with its tip error set to
0, 1, 2, 3, 4 and 5 mm (:func:`autosurg.sim.realism.with_tip_error`).

Seeds: episode ``i`` draws its scenario seed and episode seed from
``numpy.random.SeedSequence([seed, i])`` (:func:`episode_seeds`); the episode seed seeds the
fault mix, the world's hidden errors and readings, the camera noise, the RANSAC and the
demonstrations. Every record carries both, so any episode can be run again alone with
``run_episode(random_scenario(scenario_seed), seed=episode_seed, realism=..., faults=...)``.

Episodes run in ``K`` worker processes started with ``forkserver`` (``spawn`` where that is
missing): MuJoCo and EGL state is never shared across a fork. Each episode has a simulated
time budget (:func:`sim_budget_s`, the supervisor's) and a wall-clock budget (the parent
ends a worker that overruns it and starts another); a crashed or hung episode is recorded as
a failed episode with its reason. The rows are built by :mod:`.realism_metrics`.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import queue
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from autosurg.world import InputError

from .realism_metrics import episode_record, failed_record, profile_row, sweep_row

DEFAULT_PROFILES: tuple[str, ...] = ("ideal", "dvrk", "harsh")
SWEEP_BASE = "dvrk"
SWEEP_LEVELS_MM: tuple[float, ...] = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0)
#: Default wall-clock budget of one episode (s): about 10x a 4-ring episode's wall time on
#: this 2-core host under load.
WALL_BUDGET_S = 400.0
#: Columns of the printed table (the JSON rows have every key).
TABLE_COLUMNS = ["name", "runs", "successes", "success_rate", "success_rate_ci95", "first_grasp_success_rate",
                 "replans_per_episode", "task_time_per_ring_s", "centre_error_mm", "centre_error_p95_mm",
                 "normal_error_deg", "detection_rate", "unsafe_events", "errors", "targets_met", "median_s"]

#: Fault kinds the random mix draws its disturbances from (all of the simulator's but
#: ``place``, which the mix uses to bring hidden rings into play).
DISTURBANCES: tuple[str, ...] = ("slip", "grasp_miss", "push", "drop_frames", "occlude")


def episode_seeds(seed: int, index: int) -> tuple[int, int]:
    """(scenario seed, episode seed) of episode ``index`` of a run with ``seed``, each in
    [0, 2**31) (some of the seeded libraries take a 32-bit signed seed)."""
    a, b = np.random.SeedSequence([int(seed), int(index)]).generate_state(2) >> 1
    return int(a), int(b)


def sim_budget_s(rings: int) -> float:
    """Simulated-time budget (s) of an episode with ``rings`` rings in its file: 40 s and 20 s
    per ring (our choice: about 2.5x the ideal world's time per ring, so a budget ends only an
    episode that is going nowhere)."""
    return 40.0 + 20.0 * rings


def random_fault_mix(seed: int, scenario: Any) -> tuple:
    """A seeded fault schedule for a random scenario (our choice, recorded per episode):

    * every hidden ring is put on a free peg by someone else at a time drawn in [2, 10] s
      (``place``), so the task grows while the robot works;
    * one or two disturbances, kinds drawn uniformly from :data:`DISTURBANCES`: ``slip``
      0.3-1.0 s after a grasp, ``grasp_miss`` at a grasp, ``push`` of 10-25 mm as an arm
      approaches a ring, ``drop_frames`` for 0.3-1.5 s or ``occlude`` of a ring for 0.5-2 s
      at a time drawn in [1, 12] s; each fires at most once and may find nothing to act on
      (the fault log says so).
    """
    from autosurg.sim.faults import Fault

    rng = np.random.default_rng([int(seed), 0xFA17])
    faults = [Fault("place", at_time=round(float(rng.uniform(2, 10)), 3), ring=c)
              for c, r in sorted(scenario.rings.items()) if r.hidden]
    for _ in range(int(rng.integers(1, 3))):
        kind = str(rng.choice(DISTURBANCES))
        at = round(float(rng.uniform(1, 12)), 3)
        if kind == "slip":
            faults.append(Fault("slip", on_event="grasp", delay=round(float(rng.uniform(0.3, 1.0)), 3)))
        elif kind == "grasp_miss":
            faults.append(Fault("grasp_miss", on_event="grasp"))
        elif kind == "push":
            faults.append(Fault("push", on_event="approach", distance=round(float(rng.uniform(0.01, 0.025)), 4)))
        elif kind == "drop_frames":
            faults.append(Fault("drop_frames", at_time=at, duration=round(float(rng.uniform(0.3, 1.5)), 3)))
        else:
            faults.append(Fault("occlude", at_time=at, duration=round(float(rng.uniform(0.5, 2.0)), 3)))
    return tuple(faults)


@dataclass(frozen=True)
class EpisodeTask:
    """One episode to run: ``group`` is the profile name or ``sweep`` (then ``tip_error_mm``)."""

    key: int
    group: str
    index: int
    scenario_seed: int
    episode_seed: int
    profile: str
    tip_error_mm: float | None = None
    wall_budget_s: float = WALL_BUDGET_S


def plan_tasks(seed: int, episodes: int, profiles: tuple[str, ...], sweep: bool,
               wall_budget_s: float = WALL_BUDGET_S) -> list[EpisodeTask]:
    """Every episode of a run, the sweep's after the profiles'."""
    tasks = []
    for p in profiles:
        for i in range(episodes):
            tasks.append(EpisodeTask(len(tasks), p, i, *episode_seeds(seed, i), p, None, wall_budget_s))
    if sweep:
        for level in SWEEP_LEVELS_MM:
            for i in range(episodes):
                tasks.append(EpisodeTask(len(tasks), "sweep", i, *episode_seeds(seed, i), SWEEP_BASE, level, wall_budget_s))
    return tasks


def run_task(task: EpisodeTask) -> dict:
    """Run one episode in this process and return its record (:func:`episode_record`) with
    the task's seeds, scenario and faults."""
    from autosurg.campaign import random_scenario, ring_patterns
    from autosurg.execution import SupervisorConfig, prepare_episode
    from autosurg.execution.faultspec import describe_faults
    from autosurg.sim.realism import load_realism, with_tip_error

    from .realism_metrics import TruthRecordingSensor

    sc = random_scenario(task.scenario_seed)
    faults = random_fault_mix(task.episode_seed, sc)
    profile = load_realism(task.profile)
    if task.tip_error_mm is not None:
        profile = with_tip_error(profile, task.tip_error_mm)
    cfg = SupervisorConfig(time_budget=sim_budget_s(len(sc.rings)))
    # prepare_episode + run is run_episode; the sensor is wrapped in between to compare
    # perception's estimates with the ground truth at each frame
    ep = prepare_episode(sc, faults=faults, seed=task.episode_seed, config=cfg, report=False, realism=profile)
    truth = TruthRecordingSensor(ep.supervisor.sensor, ep.world)
    ep.supervisor.sensor = truth
    result = ep.run()
    return {**_task_fields(task), "scenario": sc.name, "patterns": ring_patterns(sc), "rings": len(sc.rings),
            "mode": result.mode, "optimize": sc.optimize, "realism": profile.name,
            "sim_budget_s": cfg.time_budget, "faults": describe_faults(faults), **episode_record(result, truth)}


def _task_fields(task: EpisodeTask) -> dict:
    return {"group": task.group, "index": task.index, "profile": task.profile, "tip_error_mm": task.tip_error_mm,
            "scenario_seed": task.scenario_seed, "episode_seed": task.episode_seed}


def _worker(tasks: Any, results: Any) -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    while True:
        task = tasks.get()
        if task is None:
            return
        t0 = time.perf_counter()
        try:
            rec = run_task(task)
        except Exception as exc:  # noqa: BLE001 - a crashed episode is a failed one, with its reason
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
            rec = {**_task_fields(task), **failed_record(f"the episode crashed: {type(exc).__name__}: {first}",
                                                         time.perf_counter() - t0)}
        results.put((task.key, rec))


def _context() -> Any:
    return mp.get_context("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")


@dataclass
class _Slot:
    """One worker process, its own task queue and the task it was handed (key, start)."""

    process: Any
    tasks: Any
    key: int | None = None
    t0: float = 0.0


def run_tasks(tasks: list[EpisodeTask], workers: int, progress: Any = None) -> list[dict]:
    """Run ``tasks`` in ``workers`` processes, one task handed to each at a time; a worker
    that overruns its task's wall budget is ended and replaced, one that dies is replaced;
    either task gets a failed record with the reason."""
    ctx = _context()
    results = ctx.Queue()
    pending = list(tasks)
    by_key = {t.key: t for t in tasks}
    records: dict[int, dict] = {}
    slots: list[_Slot] = []

    def new_slot() -> _Slot:
        q = ctx.Queue()
        p = ctx.Process(target=_worker, args=(q, results), daemon=True)
        p.start()
        return _Slot(p, q)

    def finish(key: int, rec: dict) -> None:
        records[key] = rec
        if progress:
            progress(rec, len(records), len(tasks))

    slots = [new_slot() for _ in range(min(workers, len(tasks)))]
    try:
        while len(records) < len(tasks):
            for i, slot in enumerate(slots):
                if slot.key is None and pending and not slot.process.is_alive():
                    slots[i] = slot = new_slot()  # died while idle: no task lost
                if slot.key is None and pending:
                    task = pending.pop(0)
                    slot.key, slot.t0 = task.key, time.perf_counter()
                    slot.tasks.put(task)
            try:
                key, rec = results.get(timeout=0.5)
            except queue.Empty:
                pass
            else:
                if key not in records:
                    finish(key, rec)
                for slot in slots:
                    if slot.key == key:
                        slot.key = None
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
                if slot.key not in records:
                    why = (f"the episode overran its wall-clock budget of {budget:g} s and was ended" if overrun
                           else f"the worker process died (exit code {slot.process.exitcode})")
                    finish(slot.key, {**_task_fields(by_key[slot.key]), **failed_record(why, now - slot.t0)})
                slots[i] = new_slot() if pending else _Slot(None, None, None)
            slots = [s for s in slots if s.process is not None]
    finally:
        for slot in slots:
            slot.tasks.put(None)
        for slot in slots:
            slot.process.join(timeout=10)
            if slot.process.is_alive():
                slot.process.kill()
    return [records[t.key] for t in tasks]


def build_rows(records: list[dict], profiles: tuple[str, ...]) -> list[dict]:
    """``realism/<profile>`` rows and, when sweep records are present, the sweep row."""
    rows = [profile_row(p, [r for r in records if r["group"] == p]) for p in profiles]
    sweep = [r for r in records if r["group"] == "sweep"]
    if sweep:
        levels: dict[float, list[dict]] = {}
        for r in sweep:
            levels.setdefault(r["tip_error_mm"], []).append(r)
        rows.append(sweep_row(SWEEP_BASE, levels))
    return rows


def check_arguments(episodes: int, workers: int, profiles: str, json_file: Path | None,
                    plot: Path | None) -> tuple[str, ...]:
    """The profile names of a ``--profiles`` list, after checking every argument.

    Raises
    ------
    InputError
        one sentence naming the argument that is wrong.
    """
    from autosurg.sim.realism import PROFILES

    if episodes < 1:
        raise InputError(f"--episodes must be at least 1, got {episodes}.")
    if workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}.")
    names = tuple(p.strip() for p in profiles.split(",") if p.strip())
    if not names:
        raise InputError("--profiles must name at least one profile (ideal, dvrk, harsh).")
    for p in names:
        if p not in PROFILES:
            raise InputError(f"--profiles: unknown profile {p!r}; expected some of {', '.join(PROFILES)}.")
    if len(set(names)) != len(names):
        raise InputError(f"--profiles names a profile twice: {profiles}.")
    for opt, path in (("--json", json_file), ("--plot", plot)):
        if path is not None:
            _check_writable(opt, Path(path))
    if plot is not None and Path(plot).suffix.lower() != ".png":
        raise InputError(f"--plot {plot}: expected a .png file name.")
    return names


def _check_writable(opt: str, path: Path) -> None:
    """Create the file's directory if needed and open the file for appending (removed again
    if it did not exist): the only check that holds for every user, root included."""
    if path.is_dir():
        raise InputError(f"{opt} {path}: is a directory, expected a file path.")
    existed = path.exists()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "a"):
            pass
    except OSError as exc:
        raise InputError(f"{opt} {path}: cannot be written ({exc.strerror or type(exc).__name__}).") from None
    if not existed:
        path.unlink()


def plot_sweep(row: dict, path: Path) -> None:
    """Success and first-grasp rates against the tip error (matplotlib, Agg), with the
    success rates' 95 % intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lv = row["levels"]
    x = [v["tip_error_mm"] for v in lv]
    ok = [v["success_rate"] for v in lv]
    lo = [v["success_rate"] - v["success_rate_ci95"][0] for v in lv]
    hi = [v["success_rate_ci95"][1] - v["success_rate"] for v in lv]
    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    ax.errorbar(x, ok, yerr=[lo, hi], marker="o", capsize=4, label="episode success (95 % Wilson interval)")
    fg = [(xi, v["first_grasp_success_rate"]) for xi, v in zip(x, lv) if v["first_grasp_success_rate"] is not None]
    if fg:
        ax.plot(*zip(*fg), marker="s", linestyle="--", label="first-attempt grasp success")
    ax.set_xlabel("static tool-tip error (mm)")
    ax.set_ylabel("rate")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(f"autosurg bench realism: {row['profile']} with its tip error swept ({lv[0]['episodes']} episodes per level)")
    ax.title.set_fontsize(9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)  # below: never over the data
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def benchmark(episodes: int, workers: int, profiles: tuple[str, ...], seed: int, sweep: bool, console: Any,
              wall_budget_s: float = WALL_BUDGET_S) -> tuple[list[dict], list[dict]]:
    """Run the benchmark: (rows, per-episode records without their raw samples)."""
    tasks = plan_tasks(seed, episodes, profiles, sweep, wall_budget_s)
    console.print(f"bench realism: {len(tasks)} episodes ({episodes} per profile{' and sweep level' if sweep else ''}) "
                  f"in {workers} worker process{'es' if workers > 1 else ''}, seed {seed}")

    def progress(rec: dict, done: int, total: int) -> None:
        level = f" tip {rec['tip_error_mm']:g} mm" if rec["tip_error_mm"] is not None else ""
        what = "success" if rec["success"] else f"failed ({rec['stop']})"
        console.print(f"[{done}/{total}] {rec['profile']}{level} episode {rec['index']}: {what}, wall {rec['wall_s']:.1f} s")

    records = run_tasks(tasks, workers, progress)
    rows = build_rows(records, profiles)
    return rows, [{k: v for k, v in r.items() if k != "_samples"} for r in records]


def document(rows: list[dict], records: list[dict], seed: int, argv: list[str]) -> dict:
    """The results file: the DESIGN.md document plus seeds, command line and records."""
    from .common import machine

    return {"benchmark": "realism", "machine": machine(), "rows": rows, "seed": seed, "command": " ".join(argv),
            "episode_seeds": sorted({(r["index"], r["scenario_seed"], r["episode_seed"]) for r in records}),
            "episodes": records}


def run(repeat: int | None, console: Any) -> list[dict]:
    """The :data:`autosurg.bench.BENCHMARKS` entry point: ``repeat`` episodes per profile
    (default 10), 2 workers, seed 0, with the sweep."""
    rows, _ = benchmark(max(1, repeat or 10), 2, DEFAULT_PROFILES, 0, True, console)
    return rows


__all__ = ["DEFAULT_PROFILES", "DISTURBANCES", "EpisodeTask", "SWEEP_LEVELS_MM", "WALL_BUDGET_S", "benchmark",
           "build_rows", "check_arguments", "document", "episode_seeds", "plan_tasks", "plot_sweep",
           "random_fault_mix", "run", "run_task", "run_tasks", "sim_budget_s"]
