"""One simulated episode end to end: scene, camera, perception, planner, gestures, supervisor,
ground-truth judgement and safety measurements.

:func:`run_episode` is what ``autosurg run`` and ``autosurg bench run`` call. The supervisor
sees the simulator only through the interfaces; the ground truth (:class:`GroundTruthMonitor`)
watches each control cycle from outside to measure safety and to judge the result.
"""

from __future__ import annotations

import dataclasses
import inspect
import tempfile
import time
from collections.abc import Callable, Sequence
from collections.abc import Set as AbstractSet
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ParamSpec

import numpy as np

from autosurg.world import ARMS, RING_COLOURS, InputError, Scenario, load_scenario

from .faultspec import describe_faults
from .instrument import INSTRUMENT_PEG_CLEARANCE, instrument_clear
from .log import EpisodeLog
from .monitor import GroundTruthMonitor
from .supervisor import Outcome, Supervisor, SupervisorConfig

if TYPE_CHECKING:
    from .sensing import Sensor

_P = ParamSpec("_P")
_LIBRARIES: dict[int, Any] = {}
#: Margin (m) of the obstacle around a peg whose ring is to be grasped, a dynamic potential
#: (it acts only on a motion heading towards the peg, so it does not pull the goal away): the
#: grasp point lies on the ring's core circle, R - peg radius = 5 mm from the peg's surface,
#: outside a 1.5 mm margin (the default 4 mm would take in the goal), and the approach is
#: kept off the peg's top.
TIGHT_PEG_MARGIN = 0.0015


def gesture_library(seed: int = 0, cache_dir: Path | None = None) -> Any:
    """The gesture library learned from the seeded synthetic demonstrations.

    Kept in memory per seed and, with ``cache_dir``, saved as ``gestures_seed<N>.npz`` there
    (reloaded on the next run). Never downloads anything.
    """
    from autosurg.motion import GestureLibrary, generate_demonstrations

    if seed in _LIBRARIES:
        return _LIBRARIES[seed]
    path = None if cache_dir is None else Path(cache_dir) / f"gestures_seed{seed}.npz"
    lib = None
    if path is not None and path.is_file():
        try:
            lib = GestureLibrary.load(path)
        except InputError:
            lib = None
    if lib is None:
        lib = GestureLibrary.from_demonstrations(generate_demonstrations(seed=seed))
        if path is not None:
            lib.save(path)
    _LIBRARIES[seed] = lib
    return lib


def load_gestures(gestures: Any) -> Any:
    """A gesture library from a ``.npz`` path (``autosurg learn``'s output) or a
    :class:`autosurg.motion.GestureLibrary`, checked to have every gesture a run executes.

    Raises
    ------
    InputError
        one sentence: no such file, not a library, damaged, or a gesture missing or unusable.
    """
    from autosurg.motion import GestureLibrary

    if isinstance(gestures, GestureLibrary):
        return gestures.check_complete()
    path = Path(gestures)
    return GestureLibrary.load(path).check_complete(str(path))


def peg_obstacles(
    pegs: dict[str, tuple[float, float]], exclude: AbstractSet[str] = frozenset(), tight: AbstractSet[str] = frozenset()
) -> list:
    """The DMPs' obstacles (:func:`autosurg.motion.pegs_as_obstacles`): one per peg
    ``{name: (x, y)}``, ``exclude`` left out (the target peg of a placement), ``tight`` with
    :data:`TIGHT_PEG_MARGIN` and a dynamic potential (the peg a ring to grasp sits on)."""
    from autosurg.motion import pegs_as_obstacles

    near = {p: xy for p, xy in pegs.items() if p in tight and p not in exclude}
    rest = {p: xy for p, xy in pegs.items() if p not in exclude and p not in near}
    return pegs_as_obstacles(rest) + pegs_as_obstacles(near, margin=TIGHT_PEG_MARGIN, kind="dynamic")


def shaft_axis(kinematics: Any) -> Any:
    """Where a simulated PSM believes its shaft is for a believed tool pose: (wrist point (3,),
    unit shaft direction (3,) from the wrist towards the remote centre), world frame, from the
    nominal inverse and forward kinematics (frame 4's origin lies on the shaft's axis at the
    wrist-pitch axis, frame 3's z is the insertion axis)."""
    from autosurg.sim.kinematics import fk_frames

    last: dict[str, Any] = {"q": None}

    def axis(T_world_tip: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q = kinematics.inverse(T_world_tip, q_seed=last["q"])
        last["q"] = q
        F = kinematics.T_world_rcm @ fk_frames(q)
        return F[3][:3, 3].copy(), -F[2][:3, 2].copy()

    return axis


def joint_map(kinematics: Any) -> Any:
    """A :data:`.timing.JointMap` of a simulated PSM: world-frame tool-tip poses (n, 4, 4) ->
    joints (n, 6), each solved by inverse kinematics warm-started from the one before (so
    the samples stay on one branch); raises the kinematics' IKError for a pose out of reach."""

    def joints(T_world_tips: np.ndarray) -> np.ndarray:
        out, q = [], None
        for T in T_world_tips:
            q = kinematics.inverse(T, q_seed=q)
            out.append(q)
        return np.asarray(out)

    return joints


def arm_timing(kinematics: Any, limits: Any = None) -> Any:
    """The :class:`.timing.ArmTiming` of a simulated PSM: the default speed limits of
    :class:`autosurg.motion.SpeedLimits` and the simulator's joint speed limits (the
    set-points' rate limits), checked along each path through the arm's kinematics."""
    from autosurg.motion import SpeedLimits
    from autosurg.sim.world import JOINT_SPEED

    from .timing import ArmTiming

    limits = limits or SpeedLimits(joint_speed=tuple(float(v) for v in JOINT_SPEED))
    return ArmTiming(limits, joint_map(kinematics))


@dataclass
class EpisodeResult:
    """An episode, judged by the supervisor and by the simulator's ground truth.

    ``success`` is True only when both agree that the task is done: the supervisor reported
    success and, by ground truth, every ring in play is on the peg of its colour with nobody
    holding it. ``reason`` says which said what when they disagree.
    """

    scenario: str
    mode: str
    seed: int
    success: bool
    reason: str
    outcome: Outcome
    safety: dict
    final_rings: dict
    faults: list
    fault_log: list
    wall_s: float
    ground_truth_success: bool = False
    ground_truth_reason: str = ""
    log_path: Path | None = None
    report_path: Path | None = None
    records: list = field(default_factory=list)
    pegs: dict = field(default_factory=dict)
    fault_frames: list = field(default_factory=list)

    @property
    def task_time(self) -> float:
        return self.outcome.task_time

    def summary(self) -> dict:
        """The result as one JSON-ready mapping (``autosurg run --json``); ``task_time_s`` is
        simulated time, ``task_time_per_ring_s`` divides it by the rings moved (grasped)."""
        from .fault_summary import fault_fates
        from .profile import rings_moved, time_profile

        o = self.outcome
        moved = rings_moved(o)
        return {
            "scenario": self.scenario,
            "mode": self.mode,
            "seed": self.seed,
            "success": self.success,
            "reason": self.reason,
            "supervisor_success": o.success,
            "supervisor_reason": o.reason,
            "stop": o.stop,
            "ground_truth_success": self.ground_truth_success,
            "ground_truth_reason": self.ground_truth_reason,
            "task_time_s": round(o.task_time, 3),
            "calibration_s": round(o.startup_s, 3),
            "rings_moved": moved,
            "task_time_per_ring_s": round(o.task_time / len(moved), 3) if moved else None,
            "time_profile": time_profile(o),
            "wall_s": round(self.wall_s, 3),
            "plans": len(o.plans),
            "failures": o.failures,
            "recoveries": o.recoveries,
            "actions": len([a for a in o.actions if not a.helper]),
            "frames": o.frames,
            "dropped_frames": o.dropped_frames,
            "safety": self.safety,
            "final_rings": self.final_rings,
            "faults": self.faults,
            "fault_log": self.fault_log,
            "fault_outcomes": [asdict(f) for f in fault_fates(self.fault_log, o.failures, o.recoveries, self.records)],
            "control_cycle_median_ms": round(float(np.median(o.cycle_s)) * 1000, 4) if o.cycle_s else None,
            "calibration": self.calibration_summary(),
            "log": str(self.log_path) if self.log_path else None,
            "report": str(self.report_path) if self.report_path else None,
        }

    @property
    def calibration(self) -> dict | None:
        """The episode log's ``calibration`` record (None: no calibration at start)."""
        return next((r for r in self.records if r.get("event") == "calibration"), None)

    def calibration_summary(self) -> dict | None:
        """The calibration's headline figures for the summary (the full record is in the log)."""
        c = self.calibration
        if c is None:
            return None
        out = {"accepted": c["accepted"]}
        if not c["accepted"]:
            return out | {"reason": c.get("reason", "")}
        m, ch = c["measured"], c["changed"]
        out |= {
            "residual_rms_mm": m["residual_rms_mm"],
            "views": m["views"],
            "sim_time_s": c.get("sim_time_s", m["sim_time_s"]),
            "camera_moved_mm": ch["camera_pose"]["moved_mm"],
            "camera_turned_deg": ch["camera_pose"]["turned_deg"],
        }
        t = c.get("truth", {})
        if "calibrated_camera" in t:
            out["truth_camera_board_point_error_mm"] = {
                "nominal": t["nominal_camera"]["board_point_error_mm"],
                "calibrated": t["calibrated_camera"]["board_point_error_mm"],
            }
        return out


def misplaced_ring(colour: str, peg: str | None, holders: Sequence[str]) -> str:
    """Where a ring that is not done is, as a clause: held, on another peg, or off the pegs."""
    where = f"held by {', '.join(holders)}" if holders else (f"on the {peg} peg" if peg else "off the pegs")
    return f"the {colour} ring is {where}"


def judge(world: Any) -> tuple[bool, str, dict]:
    """Ground truth: every ring in play (not hidden) on the peg of its colour, nobody holding it."""
    rings, wrong = {}, []
    for c in RING_COLOURS:
        if not world.ring_in_play(c):
            continue
        peg, holders = world.ring_peg(c), world.ring_holders(c)
        rings[c] = {
            "peg": peg,
            "held_by": list(holders),
            "centre_mm": [round(float(v) * 1000, 2) for v in world.ring_transform(c)[:3, 3]],
        }
        if peg != c or holders:
            wrong.append(misplaced_ring(c, peg, holders))
    if wrong:
        return False, "; ".join(wrong) + ".", rings
    return True, "every ring in play is on the peg of its colour and released.", rings


def verdict(supervisor_ok: bool, supervisor_reason: str, truth_ok: bool, truth_reason: str) -> tuple[bool, str]:
    """Success only when the supervisor and the ground truth agree; the sentence says which
    said what."""
    said = f"the supervisor {'reported success' if supervisor_ok else 'stopped'} ({supervisor_reason})"
    if supervisor_ok and truth_ok:
        return True, f"{said} and the simulator's ground truth agrees: {truth_reason}"
    if supervisor_ok:
        return False, f"{said}, but by the simulator's ground truth {truth_reason}"
    if truth_ok:
        return False, f"{said}, although by the simulator's ground truth {truth_reason}"
    return False, f"{said}; by the simulator's ground truth {truth_reason}"


def check_out_dir(out: str | Path) -> Path:
    """The output directory, created and checked writable before any work.

    Raises
    ------
    InputError
        one sentence: a file in the way, a path under a file, a directory that cannot be
        created or written.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"output directory {out} is a file, not a directory.")
    parent = out
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if parent.exists() and not parent.is_dir():
        raise InputError(f"output directory {out} cannot be made: {parent} is a file.")
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        raise InputError(
            f"output directory {out} is not writable ({exc.strerror or exc.__class__.__name__})."
        ) from None
    return out


def resolve_run(
    scenario: str | Scenario,
    mode: str | None,
    optimize: bool | None,
    config: SupervisorConfig | None,
    out_dir: str | Path | None,
) -> tuple[Scenario, str, bool, SupervisorConfig, Path | None]:
    """What an episode runs, in the simulator or over ROS: the scenario (loaded from a name or
    path), its planning mode and optimisation unless given, the supervisor's configuration with
    them, and the output directory checked writable (:func:`check_out_dir`; None: no output).

    Raises
    ------
    InputError
        for a bad scenario or output directory (one sentence).
    """
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    mode = mode or sc.mode
    optimize = sc.optimize if optimize is None else bool(optimize)
    cfg = config or SupervisorConfig()
    cfg = SupervisorConfig(**{**cfg.__dict__, "mode": mode, "optimize": optimize})
    out = check_out_dir(out_dir) if out_dir is not None else None
    return sc, mode, optimize, cfg, out


def log_episode_start(
    log: EpisodeLog,
    t: float,
    sc: Scenario,
    cfg: SupervisorConfig,
    seed: int,
    sensor: str,
    faults: list,
    library: Any,
    control_dt: float,
    realism: dict | None,
    calibrate: bool,
    gesture_source: str | None = None,
    **extra: Any,
) -> None:
    """The log's ``episode`` record at simulated/wall time ``t``: what runs (scenario, planning,
    seed, sensor, faults, the gestures' durations (s), the control period (s), the budgets, the
    error model, the calibration at start) and ``extra`` fields of the transport."""
    fields: dict[str, Any] = {
        "scenario": sc.name,
        "description": sc.description,
        "mode": cfg.mode,
        "optimize": cfg.optimize,
        "seed": seed,
        "sensor": sensor,
        "faults": faults,
        "gestures": {g: round(library[g].duration, 3) for g in library.names()},
    }
    if gesture_source is not None:
        fields["gesture_source"] = gesture_source
    fields |= {
        "control_dt": control_dt,
        "time_budget_s": cfg.time_budget,
        "max_replans": cfg.max_replans,
        "realism": realism,
        "calibration_at_start": calibrate,
    }
    log.write("episode", t, **fields, **extra)


def make_supervisor(
    arms: dict[str, Any],
    clock: Any,
    sensor: Any,
    library: Any,
    sc: Scenario,
    cfg: SupervisorConfig,
    log: EpisodeLog,
    kinematics: dict[str, Any],
    monitor: Any,
    timed: bool = True,
    startup: Any = None,
) -> Supervisor:
    """The supervisor of an episode, the same in the simulator and over ROS: the task planner,
    the pegs as the DMPs' obstacles, ``monitor`` watching every control cycle, and from each
    arm's nominal ``kinematics`` its reach, its time laws (``timed``), the instrument's
    clearance at a grasp and its shaft axis; ``startup`` is the calibration at start (or None).

    Once the calibration corrected an arm, the instrument's clearance is judged with the
    calibrated remote centre: the corrected arm reaches a tool pose with the joints the
    calibrated model gives, so its shaft lies where that model puts it, not where the nominal
    one would (1-3 mm apart at the wrist in ``dvrk``: a shaft judged 1.5 mm clear touched the
    peg)."""
    from autosurg.reasoning import TaskPlanner

    kin = kinematics
    clears = {a: instrument_clear(kin[a]) for a in ARMS}

    def clear_of_pegs(a: str) -> Callable[[np.ndarray, dict], bool]:
        return lambda T, pegs: clears[a](T, pegs)

    if startup is not None:
        calibrate = startup

        def startup(arms: dict[str, Any], clock: Any) -> Any:
            corrected = calibrate(arms, clock)
            for a, arm in (corrected or {}).items():
                correction = getattr(arm, "correction", None)
                if correction is not None and a in clears:
                    clears[a] = instrument_clear(dataclasses.replace(kin[a], T_world_rcm=correction.T_world_rcm))
            return corrected

    return Supervisor(
        arms,
        clock,
        sensor,
        TaskPlanner(timeout=cfg.plan_timeout),
        library,
        sc.arm_sides,
        cfg,
        log,
        reach={a: kin[a].reachable for a in ARMS},
        layout_pegs=sc.pegs,
        obstacles=peg_obstacles,
        observers=(monitor,),
        timing={a: arm_timing(kin[a]) for a in ARMS} if timed else None,
        grasp_clear={a: clear_of_pegs(a) for a in ARMS},
        shaft_axes={a: shaft_axis(kin[a]) for a in ARMS},
        startup=startup,
    )


def finish_episode(
    result: EpisodeResult, log: EpisodeLog, t: float, out: Path | None, report: bool, **extra: Any
) -> EpisodeResult:
    """Write the log's ``result`` record at time ``t`` (with ``extra`` fields), close the log,
    keep its records in ``result`` and, with ``out`` and ``report``, write ``out/report.html``."""
    log.write(
        "result",
        t,
        success=result.success,
        reason=result.reason,
        supervisor_success=result.outcome.success,
        stop=result.outcome.stop,
        ground_truth_success=result.ground_truth_success,
        ground_truth_reason=result.ground_truth_reason,
        safety=result.safety,
        final_rings=result.final_rings,
        wall_s=round(result.wall_s, 3),
        **extra,
    )
    log.close()
    result.records = log.records
    if out is not None and report:
        from .report import write_report

        result.report_path = write_report(result, out / "report.html")
    return result


@dataclass
class Episode:
    """A simulated episode set up and ready to run (:func:`prepare_episode`): the world, its
    sensor, the supervisor and the ground-truth monitor. :meth:`run` runs, judges and writes
    it. Tests may wrap ``supervisor.sensor`` before running."""

    scenario: Scenario
    mode: str
    seed: int
    faults: tuple
    world: Any
    sensor: Any
    supervisor: Supervisor
    monitor: GroundTruthMonitor
    log: EpisodeLog
    out: Path | None
    report: bool
    wall0: float
    #: (simulated time, fault kind, what it did, RGB (H, W, 3)) at each firing, for the report
    fault_frames: list = field(default_factory=list)

    def take_fault_frame(self, camera: Any) -> Callable[[Any], None]:
        """The injector's ``on_fire`` hook: a noise-free render at the moment a fault fires
        (the camera's :meth:`render` draws no random numbers, so the episode is unchanged)."""

        def on_fire(record: Any) -> None:
            rgb, _ = camera.render()
            self.fault_frames.append((record.time, record.kind, record.detail, rgb.copy()))

        return on_fire

    def run(self) -> EpisodeResult:
        """Run the supervisor (a runtime failure ends it with a reason), let the scene settle,
        judge by ground truth, close the log and write the report."""
        world, sup = self.world, self.supervisor
        try:
            outcome = sup.run()
            world.settle(max_time=1.0)
            self.monitor(sup)
            truth_ok, truth_reason, rings = judge(world)
        finally:
            self.sensor.close()
        ok, reason = verdict(outcome.success, outcome.reason, truth_ok, truth_reason)
        # one time base, the supervisor's (the world's runs ahead of it after a console's hold)
        outer = getattr(sup.clock, "outer_time", lambda t: t)
        fault_log = [
            {"time": round(float(outer(r.time)), 6), "kind": r.kind, "detail": r.detail, "fired": r.fired}
            | ({"world_time": r.time} if outer(r.time) != r.time else {})
            for r in world.faults.log
        ]
        self.fault_frames = [(round(float(outer(t)), 6), *rest) for t, *rest in self.fault_frames]
        result = EpisodeResult(
            self.scenario.name,
            self.mode,
            self.seed,
            ok,
            reason,
            outcome,
            self.monitor.summary(),
            rings,
            describe_faults(self.faults),
            fault_log,
            time.perf_counter() - self.wall0,
            ground_truth_success=truth_ok,
            ground_truth_reason=truth_reason,
            log_path=self.log.path,
        )
        result.pegs = dict(sup.sa.pegs) if sup.sa is not None else {}
        result.fault_frames = self.fault_frames
        return finish_episode(result, self.log, outer(world.time), self.out, self.report)


def prepare_episode(
    scenario: str | Scenario,
    mode: str | None = None,
    optimize: bool | None = None,
    faults: tuple = (),
    seed: int = 0,
    out_dir: str | Path | None = None,
    oracle: bool = False,
    config: SupervisorConfig | None = None,
    report: bool = True,
    camera_backend: str = "auto",
    layout: Any = None,
    timed: bool = True,
    realism: Any = None,
    calibrate: bool | None = None,
    gestures: Any = None,
) -> Episode:
    """Set up one simulated episode (see :func:`run_episode` for the parameters)."""
    from autosurg.sim import SimClock, SimWorld

    wall0 = time.perf_counter()
    sc, mode, optimize, cfg, out = resolve_run(scenario, mode, optimize, config, out_dir)
    from autosurg.sim.realism import load_realism

    from .start_calibration import calibration_startup, needs_calibration

    profile = load_realism(realism)
    calibrate = needs_calibration(profile) if calibrate is None else bool(calibrate)
    world = SimWorld(
        sc,
        layout=layout,
        faults=list(faults),
        seed=seed,
        realism=profile,
        calibration_target="both" if calibrate else False,
    )
    log = EpisodeLog(out / "episode.jsonl" if out else None)
    camera = world.camera(backend=camera_backend)
    sensor: Sensor
    if oracle:
        from .sensing import OracleSensor

        sensor = OracleSensor(world, camera)
    else:
        from autosurg.perception import Vision

        from .sensing import CameraSensor

        vision = Vision(seed=seed, viewpoint=camera.T_world_camera[:3, 3], expected_pegs=sc.pegs)
        sensor = CameraSensor(camera, vision)
    library = load_gestures(gestures) if gestures is not None else gesture_library(seed, out)
    log_episode_start(
        log,
        world.time,
        sc,
        cfg,
        seed,
        sensor.name,
        describe_faults(tuple(faults)),
        library,
        world.control_dt,
        world.realism_report(),
        calibrate,
        gesture_source=str(gestures)
        if isinstance(gestures, (str, Path))
        else ("given" if gestures is not None else f"learned, seed {seed}"),
    )
    kin = {a: world.layout.kinematics(a) for a in ARMS}
    monitor = GroundTruthMonitor(world, log)
    sup = make_supervisor(
        dict(world.arms),
        SimClock(world),
        sensor,
        library,
        sc,
        cfg,
        log,
        kin,
        monitor,
        timed=timed,
        startup=calibration_startup(world, camera, seed, log) if calibrate else None,
    )
    episode = Episode(sc, mode, seed, tuple(faults), world, sensor, sup, monitor, log, out, report, wall0)
    if out is not None and report:
        world.faults.on_fire = episode.take_fault_frame(camera)
    return episode


def _prepare_then_run(
    prepare: Callable[_P, Episode],
) -> Callable[[Callable[[], EpisodeResult]], Callable[_P, EpisodeResult]]:
    """Make the decorated stub (its name and docstring) a function that takes ``prepare``'s
    parameters, prepares the episode and runs it: the parameters and their defaults are
    written once, in :func:`prepare_episode`."""

    def decorate(stub: Callable[[], EpisodeResult]) -> Callable[_P, EpisodeResult]:
        def run(*args: _P.args, **kwargs: _P.kwargs) -> EpisodeResult:
            return prepare(*args, **kwargs).run()

        run.__name__, run.__qualname__, run.__doc__ = stub.__name__, stub.__qualname__, stub.__doc__
        run.__signature__ = inspect.signature(prepare).replace(return_annotation="EpisodeResult")  # type: ignore[attr-defined]  # help() and IDEs read it
        return run

    return decorate


@_prepare_then_run(prepare_episode)
def run_episode() -> EpisodeResult:
    """Run one episode in simulation and judge it by the supervisor and the ground truth.

    Parameters
    ----------
    scenario : built-in name, YAML path or Scenario
    mode, optimize : planning mode and optimisation (default: the scenario's)
    faults : simulator faults (see :mod:`.faultspec`)
    seed : seeds the faults, the camera noise, the vision RANSAC and the demonstrations
    out_dir : writes ``episode.jsonl`` and ``report.html`` there (and caches the gestures);
        checked writable before any work (InputError otherwise)
    oracle : ground-truth sightings instead of the camera and perception
    config : SupervisorConfig (time budget, re-plans, ...); mode and optimize override it
    layout : sim.SceneLayout (where the arms and the camera stand), default the simulator's
    timed : run the gestures and lines as fast as the arms' speed limits allow (time laws,
        :mod:`.timing`); False runs them at the demonstrations' learned durations
    realism : the simulator's error model: a profile name (``ideal``, ``ideal-contact``,
        ``dvrk``, ``harsh``), a YAML path or a :class:`autosurg.sim.RealismProfile`; None is
        ``ideal`` (logged in the ``episode`` record)
    calibrate : calibrate the camera and the arms at start (:mod:`.start_calibration`: a
        target on each tool, removed afterwards; perception then uses the calibrated camera
        pose and the supervisor commands the corrected arms); None (default) calibrates
        whenever the profile has an error (not ``ideal``/``ideal-contact``). The calibration's
        simulated time counts in the time budget, not in ``task_time_s`` (``calibration_s``)
    gestures : the gesture library to execute: a ``.npz`` path (``autosurg learn``) or a
        GestureLibrary, checked complete (InputError otherwise); None learns one from the
        seeded synthetic demonstrations

    Returns
    -------
    EpisodeResult; a runtime failure (no usable frame, inconsistent sensing, time budget) is
    an unsuccessful result with its reason, and the log and report are written all the same;
    so is a calibration at start that fails or is rejected (failure kind ``calibration``).
    """
    raise NotImplementedError  # the stub's body never runs (see _prepare_then_run)


__all__ = [
    "Episode",
    "EpisodeResult",
    "GroundTruthMonitor",
    "INSTRUMENT_PEG_CLEARANCE",
    "TIGHT_PEG_MARGIN",
    "arm_timing",
    "check_out_dir",
    "finish_episode",
    "gesture_library",
    "instrument_clear",
    "joint_map",
    "judge",
    "log_episode_start",
    "make_supervisor",
    "misplaced_ring",
    "peg_obstacles",
    "prepare_episode",
    "resolve_run",
    "run_episode",
    "shaft_axis",
    "verdict",
]
