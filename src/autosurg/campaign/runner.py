"""Run a campaign into a directory, locally or on Ray, resumably.

``DIR`` holds::

    campaign.json          the normalised spec and its digest (a resume must match it)
    results.jsonl          one fsynced JSON line per finished episode (:mod:`.store`)
    episodes/<i>/episode.yaml   the episode's plan (``autosurg run --replay DIR/episodes/<i>``)
    episodes/<i>/episode.jsonl, report.html   its log and report
    summary.json, report.html   the campaign's figures (:mod:`.summary`, :mod:`.report`)

Every episode's plan is written before it is dispatched; its record is appended when it
finishes. ``--resume`` runs exactly the episodes without a record (those never started and
those running when the campaign was killed).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from autosurg.world import InputError

from .episodes import PLAN_FILE, EpisodePlan, plan_episode, plan_fields, run_plan
from .metrics import failed_record
from .spec import CampaignSpec
from .store import RESULTS_FILE, ResultsStore, clean_json

CAMPAIGN_FILE = "campaign.json"


@dataclass(frozen=True)
class LocalTask:
    """A plan and where its files go (what the local pool hands a worker)."""

    plan: EpisodePlan
    out_dir: str
    report: bool | str = "failed"

    @property
    def key(self) -> int:
        return self.plan.index

    @property
    def wall_budget_s(self) -> float:
        return self.plan.wall_budget_s


def _run_local(task: LocalTask) -> dict:
    return run_plan(task.plan, task.out_dir, report=task.report)


def failed_episode(plan: EpisodePlan, reason: str, wall_s: float) -> dict:
    """The record of an episode that crashed, died or overran its wall budget."""
    return {
        **plan_fields(plan),
        "rings": None,
        "mode": plan.mode,
        "optimize": plan.optimize,
        "realism": plan.profile,
        "faults": plan.faults,
        **failed_record(reason, wall_s),
        "supervisor_reason": reason,
        "ground_truth_reason": "",
        "calibration_s": None,
        "sim_time_s": None,
        "planning_s": [],
        "trace_sha256": None,
    }


def _failed_local(task: LocalTask, reason: str, wall_s: float) -> dict:
    return failed_episode(task.plan, reason, wall_s)


def episode_dir(out: Path, index: int) -> Path:
    return out / "episodes" / str(index)


def prepare_dir(spec: CampaignSpec, out: Path, resume: bool, argv: list[str] | None = None) -> ResultsStore:
    """Check/create ``out`` for ``spec`` and load its results.

    ``--resume`` into a directory with no campaign yet (killed before it wrote
    ``campaign.json``) starts it.

    Raises
    ------
    InputError
        a fresh campaign into a directory that holds one, or ``--resume`` with a different
        spec or with results but no ``campaign.json``.
    """
    from autosurg.execution import check_out_dir

    check_out_dir(out)
    meta = out / CAMPAIGN_FILE
    store = ResultsStore(out / RESULTS_FILE)
    if resume and not meta.is_file() and (out / RESULTS_FILE).exists():
        raise InputError(
            f"--resume: {out} has results but no {CAMPAIGN_FILE}; it was not written by autosurg campaign."
        )
    if resume and meta.is_file():
        try:
            old = json.loads(meta.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError, OSError):
            raise InputError(f"--resume: {meta} cannot be read as JSON.") from None
        if not isinstance(old, dict) or old.get("digest") != spec.digest():
            raise InputError(
                f"--resume: {out} holds a campaign with a different spec "
                f"({old.get('name') if isinstance(old, dict) else '?'}); resume with the same spec."
            )
        store.load()
        return store
    if meta.exists() or (out / RESULTS_FILE).exists():
        raise InputError(f"--out {out} already holds a campaign: add --resume to continue it, or choose another --out.")
    doc = {
        "name": spec.name,
        "digest": spec.digest(),
        "spec": spec.data,
        "command": " ".join(argv or []),
        "created_unix": round(time.time(), 3),
    }
    tmp = meta.with_suffix(".tmp")
    tmp.write_text(json.dumps(doc, indent=2) + "\n")
    os.replace(tmp, meta)
    return store


def write_plan(out: Path, plan: EpisodePlan) -> Path:
    d = episode_dir(out, plan.index)
    d.mkdir(parents=True, exist_ok=True)
    tmp = d / (PLAN_FILE + ".tmp")
    tmp.write_text(plan.to_yaml())
    os.replace(tmp, d / PLAN_FILE)
    return d


def run_campaign(
    spec: CampaignSpec,
    out: str | Path,
    workers: int | None = None,
    ray_address: str | None = None,
    resume: bool = False,
    progress: Callable[[dict, int, int, int], None] | None = None,
    argv: list[str] | None = None,
) -> dict:
    """Run (or resume) ``spec`` into ``out`` and write its summary and report.

    ``workers``: local processes (default: the CPUs) or, with ``ray_address``, tasks in
    flight (default: the cluster's CPUs). ``progress(record, done, total, succeeded)`` is
    called after each episode is recorded.
    Returns the summary (:func:`.summary.summarise`).
    """
    from .report import write_report
    from .summary import summarise

    out = Path(out)
    reports: dict[str, bool | str] = {"failed": "failed", "all": True, "none": False}
    report = reports[spec.reports]
    if workers is not None and workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}.")
    if ray_address is not None:
        from .ray_runner import connect

        connect(ray_address)  # before anything is written: an unreachable cluster is bad input
    store = prepare_dir(spec, out, resume, argv)
    todo = [i for i in range(spec.episodes) if i not in store.records]

    def plans() -> Iterator[EpisodePlan]:
        # derived when a worker is free (drawing a valid random scenario takes up to a second),
        # written before it is dispatched (a replay works even for an episode that crashed)
        for i in todo:
            p = plan_episode(spec, i)
            write_plan(out, p)
            yield p

    ok = sum(bool(r.get("success")) for r in store.records.values())

    def record(plan: EpisodePlan, rec: dict) -> None:
        nonlocal ok
        rec = clean_json({k: v for k, v in rec.items() if k != "_samples"})
        rec["report"] = (
            f"episodes/{plan.index}/report.html" if (episode_dir(out, plan.index) / "report.html").is_file() else None
        )
        if store.append(rec):
            ok += bool(rec["success"])
            if progress:
                progress(rec, len(store.records), spec.episodes, ok)

    if todo and ray_address is None:
        from .pool import stream

        tasks = (LocalTask(p, str(episode_dir(out, p.index)), report) for p in plans())
        for task, rec in stream(tasks, min(workers or os.cpu_count() or 1, len(todo)), _run_local, _failed_local):
            record(task.plan, rec)
    elif todo and ray_address is not None:
        from .ray_runner import stream as ray_stream

        def files(plan: EpisodePlan, data: dict[str, bytes]) -> None:
            d = episode_dir(out, plan.index)
            for name, blob in data.items():
                (d / name).write_bytes(blob)

        for plan, rec in ray_stream(plans(), ray_address, workers, failed_episode, report, files):
            record(plan, rec)
    summary = summarise(spec, [store.records[i] for i in sorted(store.records)])
    (out / "summary.json").write_text(json.dumps(clean_json(summary), indent=2) + "\n")
    write_report(summary, out / "report.html")
    return summary


__all__ = ["CAMPAIGN_FILE", "LocalTask", "episode_dir", "failed_episode", "prepare_dir", "run_campaign", "write_plan"]
