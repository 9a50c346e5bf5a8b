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
``numpy.random.SeedSequence([seed, i])`` (:func:`autosurg.campaign.episode_seeds`, the
campaign's); the episode seed seeds the fault mix, the world's hidden errors and readings,
the camera noise, the RANSAC and the demonstrations. Every record carries both, so any episode can be run again alone with
``run_episode(random_scenario(scenario_seed), seed=episode_seed, realism=..., faults=...)``.

Episodes run in ``K`` worker processes of the campaign's pool (:mod:`autosurg.campaign.pool`).
Each episode has a simulated time budget (:func:`sim_budget_s`, the supervisor's) and a
wall-clock budget (the pool ends a worker that overruns it and starts another); a crashed or
hung episode is recorded as a failed episode with its reason. The per-episode records are
the campaign's (:mod:`autosurg.campaign.metrics`); the rows are built by :mod:`.realism_metrics`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from autosurg.campaign.faultmix import DISTURBANCES, episode_seeds, random_fault_mix, sim_budget_s
from autosurg.world import InputError

from .realism_metrics import failed_record, profile_row, sweep_row

DEFAULT_PROFILES: tuple[str, ...] = ("ideal", "dvrk", "harsh")
SWEEP_BASE = "dvrk"
SWEEP_LEVELS_MM: tuple[float, ...] = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0)
#: Default wall-clock budget of one episode (s): about 10x a 4-ring episode's wall time on
#: this 2-core host under load.
WALL_BUDGET_S = 400.0
#: Columns of the printed table (the JSON rows have every key).
TABLE_COLUMNS = [
    "name",
    "runs",
    "successes",
    "success_rate",
    "success_rate_ci95",
    "first_grasp_success_rate",
    "replans_per_episode",
    "task_time_per_ring_s",
    "centre_error_mm",
    "centre_error_p95_mm",
    "normal_error_deg",
    "detection_rate",
    "detection_rate_partial",
    "unsafe_events",
    "errors",
    "targets_met",
    "median_s",
]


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


def plan_tasks(
    seed: int, episodes: int, profiles: tuple[str, ...], sweep: bool, wall_budget_s: float = WALL_BUDGET_S
) -> list[EpisodeTask]:
    """Every episode of a run, the sweep's after the profiles'."""
    tasks: list[EpisodeTask] = []
    for p in profiles:
        for i in range(episodes):
            tasks.append(EpisodeTask(len(tasks), p, i, *episode_seeds(seed, i), p, None, wall_budget_s))
    if sweep:
        for level in SWEEP_LEVELS_MM:
            for i in range(episodes):
                tasks.append(
                    EpisodeTask(len(tasks), "sweep", i, *episode_seeds(seed, i), SWEEP_BASE, level, wall_budget_s)
                )
    return tasks


def episode_plan(task: EpisodeTask) -> Any:
    """The campaign's :class:`autosurg.campaign.EpisodePlan` of a task: the generator's
    default scenario for the scenario seed, its own mode and optimisation, the default fault
    mix for the episode seed, camera perception, the task's profile and tip error."""
    import yaml

    from autosurg.campaign import EpisodePlan, random_scenario_data
    from autosurg.execution.faultspec import describe_faults
    from autosurg.world import parse_scenario

    data = random_scenario_data(task.scenario_seed)
    text = yaml.safe_dump(data, sort_keys=False)
    sc = parse_scenario(text, source=f"random scenario {task.scenario_seed}", default_name=data["name"])
    return EpisodePlan(
        "bench-realism",
        task.index,
        task.scenario_seed,
        task.episode_seed,
        sc.name,
        f"generator, scenario seed {task.scenario_seed}",
        text,
        task.profile,
        sc.mode,
        sc.optimize,
        describe_faults(random_fault_mix(task.episode_seed, sc)),
        "camera",
        None,
        sim_budget_s(len(sc.rings)),
        task.wall_budget_s,
        task.tip_error_mm,
    )


def run_task(task: EpisodeTask) -> dict:
    """Run one episode in this process (the campaign's :func:`autosurg.campaign.run_plan`,
    no files) and return its record with the task's group and seeds."""
    from autosurg.campaign import run_plan

    return {**run_plan(episode_plan(task), None, report=False), **_task_fields(task)}


def _task_fields(task: EpisodeTask) -> dict:
    return {
        "group": task.group,
        "index": task.index,
        "profile": task.profile,
        "tip_error_mm": task.tip_error_mm,
        "scenario_seed": task.scenario_seed,
        "episode_seed": task.episode_seed,
    }


def _failed(task: EpisodeTask, reason: str, wall_s: float) -> dict:
    return {**_task_fields(task), **failed_record(reason, wall_s)}


def run_tasks(tasks: list[EpisodeTask], workers: int, progress: Any = None) -> list[dict]:
    """Run ``tasks`` in ``workers`` processes (the campaign's pool,
    :func:`autosurg.campaign.pool.run_all`): a worker that overruns its task's wall budget is
    ended and replaced, one that dies is replaced; either task gets a failed record with the
    reason."""
    from autosurg.campaign.pool import run_all

    return run_all(tasks, workers, run_task, _failed, progress)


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


def check_arguments(
    episodes: int, workers: int, profiles: str, json_file: Path | None, plot: Path | None
) -> tuple[str, ...]:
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
    fg = [
        (xi, v["first_grasp_success_rate"])
        for xi, v in zip(x, lv, strict=True)
        if v["first_grasp_success_rate"] is not None
    ]
    if fg:
        ax.plot(*zip(*fg, strict=True), marker="s", linestyle="--", label="first-attempt grasp success")
    ax.set_xlabel("static tool-tip error (mm)")
    ax.set_ylabel("rate")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(
        f"autosurg bench realism: {row['profile']} with its tip error swept ({lv[0]['episodes']} episodes per level)"
    )
    ax.title.set_fontsize(9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)  # below: never over the data
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def benchmark(
    episodes: int,
    workers: int,
    profiles: tuple[str, ...],
    seed: int,
    sweep: bool,
    console: Any,
    wall_budget_s: float = WALL_BUDGET_S,
) -> tuple[list[dict], list[dict]]:
    """Run the benchmark: (rows, per-episode records without their raw samples)."""
    tasks = plan_tasks(seed, episodes, profiles, sweep, wall_budget_s)
    console.print(
        f"bench realism: {len(tasks)} episodes ({episodes} per profile{' and sweep level' if sweep else ''}) "
        f"in {workers} worker process{'es' if workers > 1 else ''}, seed {seed}"
    )

    def progress(rec: dict, done: int, total: int) -> None:
        level = f" tip {rec['tip_error_mm']:g} mm" if rec["tip_error_mm"] is not None else ""
        what = "success" if rec["success"] else f"failed ({rec['stop']})"
        console.print(
            f"[{done}/{total}] {rec['profile']}{level} episode {rec['index']}: {what}, wall {rec['wall_s']:.1f} s"
        )

    records = run_tasks(tasks, workers, progress)
    rows = build_rows(records, profiles)
    return rows, [{k: v for k, v in r.items() if k != "_samples"} for r in records]


def document(rows: list[dict], records: list[dict], seed: int, argv: list[str]) -> dict:
    """The results file: the DESIGN.md document plus seeds, command line and records."""
    from .common import machine

    return {
        "benchmark": "realism",
        "machine": machine(),
        "rows": rows,
        "seed": seed,
        "command": " ".join(argv),
        "episode_seeds": sorted({(r["index"], r["scenario_seed"], r["episode_seed"]) for r in records}),
        "episodes": records,
    }


def run(repeat: int | None, console: Any) -> list[dict]:
    """The :data:`autosurg.bench.BENCHMARKS` entry point: ``repeat`` episodes per profile
    (default 10), 2 workers, seed 0, with the sweep."""
    rows, _ = benchmark(max(1, repeat or 10), 2, DEFAULT_PROFILES, 0, True, console)
    return rows


__all__ = [
    "DEFAULT_PROFILES",
    "DISTURBANCES",
    "EpisodeTask",
    "SWEEP_LEVELS_MM",
    "WALL_BUDGET_S",
    "benchmark",
    "build_rows",
    "check_arguments",
    "document",
    "episode_seeds",
    "plan_tasks",
    "plot_sweep",
    "random_fault_mix",
    "run",
    "run_task",
    "run_tasks",
    "sim_budget_s",
]
