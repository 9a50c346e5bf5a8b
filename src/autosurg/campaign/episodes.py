"""Episodes of a campaign: derived from the master seed, written down, run, replayed.

:func:`plan_episode` derives everything episode ``i`` needs from the spec and ``i`` alone:
its seeds (:func:`.faultmix.episode_seeds`), its scenario (drawn by the generator from the
scenario seed, or ``files[i % len(files)]``), its realism profile, planning mode and
optimisation (drawn from ``numpy.random.default_rng([seed, i, 0xCA4E])``), its fault schedule
(the spec's mix drawn from the episode seed, the scenario's default schedule, none, or the
spec's list), and its budgets. The :class:`EpisodePlan` is written to
``DIR/episodes/<i>/episode.yaml`` before the episode runs, scenario text included, so
``autosurg run --replay DIR/episodes/<i>`` runs the same episode without the spec.

:func:`run_plan` runs a plan and returns its record (:func:`.metrics.episode_record` plus
the plan's fields and a ``trace_sha256`` of what happened: the actions with their times and
outcomes, the fault log and the final ring positions, so a replay can be compared with the
recorded run in one value).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from autosurg.world import InputError
from autosurg.world.yaml_errors import invalid_yaml

from .faultmix import FaultMix, episode_seeds, sim_budget_s
from .spec import CampaignSpec

PLAN_FILE = "episode.yaml"
_PLAN_FIELDS = (
    "campaign",
    "index",
    "scenario_seed",
    "episode_seed",
    "scenario_name",
    "scenario_source",
    "scenario_yaml",
    "profile",
    "tip_error_mm",
    "mode",
    "optimize",
    "faults",
    "sensor",
    "calibrate",
    "time_budget_s",
    "wall_budget_s",
)


@dataclass(frozen=True)
class EpisodePlan:
    """Everything one episode needs (module docstring); ``faults`` are fault mappings
    (:func:`autosurg.execution.faultspec.describe_faults`), ``calibrate`` None means the
    profile decides, ``tip_error_mm`` (None) overrides the profile's static tip error."""

    campaign: str
    index: int
    scenario_seed: int
    episode_seed: int
    scenario_name: str
    scenario_source: str
    scenario_yaml: str
    profile: str
    mode: str
    optimize: bool
    faults: list = field(default_factory=list)
    sensor: str = "camera"
    calibrate: bool | None = None
    time_budget_s: float = 60.0
    wall_budget_s: float = 600.0
    tip_error_mm: float | None = None

    @property
    def key(self) -> int:
        return self.index

    def scenario(self) -> Any:
        """The scenario (:class:`autosurg.world.Scenario`) parsed from the plan's own text."""
        from autosurg.world import parse_scenario

        return parse_scenario(
            self.scenario_yaml, source=f"episode {self.index}'s scenario", default_name=self.scenario_name
        )

    def fault_schedule(self) -> tuple:
        from autosurg.sim.faults import Fault

        return tuple(Fault.from_dict(dict(d)) for d in self.faults)

    def to_yaml(self) -> str:
        return yaml.safe_dump(asdict(self), sort_keys=False, width=120)

    @classmethod
    def from_yaml(cls, text: str, source: str) -> EpisodePlan:
        """A plan from its ``episode.yaml`` text.

        Raises
        ------
        InputError
            one sentence naming ``source`` and the field that is wrong.
        """
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise InputError(invalid_yaml(source, exc, text)) from None
        if not isinstance(data, dict):
            raise InputError(f"{source}: expected a mapping of episode fields.")
        missing = [k for k in _PLAN_FIELDS if k not in data]
        if missing:
            raise InputError(
                f"{source}: field {missing[0]!r} is missing (not an episode written by autosurg campaign)."
            )
        unknown = sorted(set(map(str, data)) - set(_PLAN_FIELDS))
        if unknown:
            raise InputError(f"{source}: field {unknown[0]!r} is unknown.")
        try:
            plan = cls(**data)
            if (
                not isinstance(plan.index, int)
                or not isinstance(plan.episode_seed, int)
                or not isinstance(plan.faults, list)
            ):
                raise TypeError("index, episode_seed and faults")
            plan.scenario()
            plan.fault_schedule()
            from autosurg.sim.realism import load_realism

            load_realism(plan.profile)
        except InputError as exc:
            raise InputError(f"{source}: {exc}") from None
        except (TypeError, ValueError) as exc:
            raise InputError(f"{source}: a field has the wrong type ({exc}).") from None
        return plan


def _scenario_text(ref: str) -> tuple[str, str, str]:
    """(name, source, YAML text) of a built-in name or a path."""
    from autosurg.world.scenario import builtin_names

    if ref in builtin_names():
        return ref, f"built-in {ref}", (resources.files("autosurg.world") / "scenarios" / f"{ref}.yaml").read_text()
    path = Path(ref)
    return path.stem, str(path), path.read_text()


def plan_episode(spec: CampaignSpec, index: int) -> EpisodePlan:
    """Episode ``index`` of ``spec`` (module docstring); the same spec and index give the
    same plan."""
    from autosurg.execution.faultspec import default_faults, describe_faults
    from autosurg.world import parse_scenario

    from .generator import random_scenario_data

    if not 0 <= index < spec.episodes:
        raise InputError(f"episode {index} is not in this campaign (0..{spec.episodes - 1}).")
    s_seed, e_seed = episode_seeds(spec.seed, index)
    if spec.generator is not None:
        data = random_scenario_data(s_seed, spec.generator)
        name, source, text = data["name"], f"generator, scenario seed {s_seed}", yaml.safe_dump(data, sort_keys=False)
    else:
        name, source, text = _scenario_text(spec.files[index % len(spec.files)])
    sc = parse_scenario(text, source=source, default_name=name)
    rng = np.random.default_rng([spec.seed, index, 0xCA4E])
    profile = spec.profiles[int(rng.integers(len(spec.profiles)))]
    mode = sc.mode if spec.modes == ("scenario",) else spec.modes[int(rng.integers(len(spec.modes)))]
    optimize = sc.optimize if spec.optimize == "scenario" else bool(rng.random() < float(spec.optimize))
    if isinstance(spec.faults, FaultMix):
        faults = spec.faults.draw(e_seed, sc)
    elif spec.faults == "default":
        faults = default_faults(name)
    elif spec.faults == "none":
        faults = ()
    elif isinstance(spec.faults, tuple):
        faults = spec.faults
    else:  # load_spec admits only these
        raise InputError(f"{spec.name}: faults must be default, none, a mix or a list of faults, got {spec.faults!r}.")
    budget = sim_budget_s(len(sc.rings)) if spec.time_budget_s == "auto" else float(spec.time_budget_s)
    return EpisodePlan(
        spec.name,
        index,
        s_seed,
        e_seed,
        sc.name,
        source,
        text,
        profile,
        mode,
        optimize,
        describe_faults(tuple(faults)),
        spec.sensor,
        None if spec.calibrate == "auto" else bool(spec.calibrate),
        budget,
        spec.wall_budget_s,
    )


def trace_digest(result: Any) -> str:
    """sha256 of what an episode did: its actions (atom, status, start and end time), the
    fault log, the final rings and the verdict (equal for an exact replay)."""
    o = result.outcome
    doc = {
        "actions": [[a.atom, a.status, round(a.t0, 6), round(a.t1, 6)] for a in o.actions],
        "faults": result.fault_log,
        "rings": result.final_rings,
        "success": bool(result.success),
        "task_time": round(o.task_time, 6),
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


def plan_fields(plan: EpisodePlan) -> dict:
    """The plan's fields a record carries (the scenario text is in ``episode.yaml`` only)."""
    return {
        "index": plan.index,
        "campaign": plan.campaign,
        "scenario_seed": plan.scenario_seed,
        "episode_seed": plan.episode_seed,
        "scenario": plan.scenario_name,
        "profile": plan.profile,
        "tip_error_mm": plan.tip_error_mm,
        "sensor": plan.sensor,
        "planned_faults": plan.faults,
        "time_budget_s": plan.time_budget_s,
    }


def run_plan(plan: EpisodePlan, out_dir: str | Path | None = None, report: bool | str = True) -> dict:
    """Run one planned episode in this process and return its record.

    ``out_dir`` receives ``episode.jsonl`` and ``report.html``: ``report`` True always,
    ``"failed"`` only for an episode that failed or had an unsafe event (a report with its
    snapshots is about 1 MB), False never. The gesture cache the episode leaves there is
    removed (a replay learns the same library again)."""
    from autosurg.execution import SupervisorConfig, prepare_episode
    from autosurg.sim.realism import load_realism, with_tip_error

    from .generator import ring_patterns
    from .metrics import TruthRecordingSensor, episode_record

    sc = plan.scenario()
    faults = plan.fault_schedule()
    profile = load_realism(plan.profile)
    if plan.tip_error_mm is not None:
        profile = with_tip_error(profile, plan.tip_error_mm)
    cfg = SupervisorConfig(time_budget=plan.time_budget_s)
    ep = prepare_episode(
        sc,
        mode=plan.mode,
        optimize=plan.optimize,
        faults=faults,
        seed=plan.episode_seed,
        out_dir=out_dir,
        oracle=plan.sensor == "oracle",
        config=cfg,
        report=report is True,
        realism=profile,
        calibrate=plan.calibrate,
    )
    # the sensor is wrapped to compare perception's estimates with the ground truth per frame
    truth = TruthRecordingSensor(ep.supervisor.sensor, ep.world)
    ep.supervisor.sensor = truth
    result = ep.run()
    rec_figs = episode_record(result, truth)
    if out_dir is not None:
        for f in Path(out_dir).glob("gestures_seed*.npz"):
            f.unlink(missing_ok=True)
        if report == "failed" and (not result.success or rec_figs["unsafe_events"]):
            from autosurg.execution.report import write_report

            result.report_path = write_report(result, Path(out_dir) / "report.html")
    o = result.outcome
    return {
        **plan_fields(plan),
        "patterns": ring_patterns(sc),
        "rings": len(sc.rings),
        "mode": result.mode,
        "optimize": plan.optimize,
        "realism": profile.name,
        "sim_budget_s": cfg.time_budget,
        "faults": plan.faults,
        **rec_figs,
        "supervisor_reason": o.reason,
        "ground_truth_reason": result.ground_truth_reason,
        "calibration_s": round(o.startup_s, 3),
        "sim_time_s": round(o.startup_s + o.task_time, 3),
        "planning_s": [
            p["planning_s"]
            for p in o.plans
            if isinstance(p.get("planning_s"), float) and math.isfinite(p["planning_s"])
        ],
        "trace_sha256": trace_digest(result),
    }


__all__ = ["EpisodePlan", "PLAN_FILE", "plan_episode", "plan_fields", "run_plan", "trace_digest"]
