"""The composition root for a robot over ROS: CRTK arms and a RealSense camera on ROS 1
topics (:mod:`autosurg.ros`) handed to the same supervisor, perception, planner and
gestures as :mod:`.episode` hands the simulator's.

What differs from a simulated episode, and why:

* time is the wall clock (:class:`autosurg.ros.WallClock`, 100 Hz), so perception and
  planning take robot time (in the simulator they take none);
* the calibration at start (:mod:`.start_calibration`) runs through the same interfaces;
  the targets come off through the sim node's ``/sim/remove_calibration_target`` (a person
  on a real robot); there is no ground truth to score it; ``T_world_camera`` starts at the
  layout's nominal pose and the arms' registration ``T_world_base`` is identity
  (``measured_cp`` in the board's frame, as the sim node does);
* the arms are enabled and homed through ``state_command``/``operating_state`` first
  (:class:`autosurg.ros.RobotNotReady` otherwise, a runtime failure);
* a :class:`autosurg.ros.Watchdog` thread stops the arms (``hold``) when their readings are
  stale (no reading for 3 cycles); the next control cycle ends the episode with that reason;
* ground truth comes from the sim node's ``/sim/ground_truth`` when it is there; on a real
  robot there is none and the supervisor's verdict stands alone (said so in the reason);
* safety figures are those the readings allow (closest measured tool tips, measured joints
  outside the limits); contacts are not observable over ROS.
"""

from __future__ import annotations

import json
import math
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, ParamSpec, TypeVar

import numpy as np

from autosurg.world import ARMS, InputError, Scenario

from .episode import (
    EpisodeResult,
    finish_episode,
    gesture_library,
    log_episode_start,
    make_supervisor,
    misplaced_ring,
    resolve_run,
    verdict,
)
from .errors import RunFailure
from .log import EpisodeLog
from .supervisor import SupervisorConfig

_P = ParamSpec("_P")
_R = TypeVar("_R")


def _as_run_failure(fn: Callable[_P, _R]) -> Callable[_P, _R]:
    from autosurg.ros import RosError

    def call(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        try:
            return fn(*args, **kwargs)
        except RosError as exc:
            raise RunFailure(exc.kind, exc.message) from None

    return call


class LinkArm:
    """A :class:`autosurg.ros.CrtkArm` as the supervisor needs it: robot-link failures become
    :class:`.errors.RunFailure`, and a goal the arm's nominal kinematics cannot reach raises
    the kinematics' ``IKError`` (an InputError) before anything is sent, as the simulator does."""

    def __init__(self, arm: Any, kinematics: Any) -> None:
        self._arm, self._kin = arm, kinematics
        self.name = arm.name
        self._q: np.ndarray | None = None
        self.measured_pose = _as_run_failure(arm.measured_pose)
        self.jaw_angle = _as_run_failure(arm.jaw_angle)
        self.open_jaw = _as_run_failure(arm.open_jaw)
        self.close_jaw = _as_run_failure(arm.close_jaw)
        self.measured_joints = _as_run_failure(arm.measured_joints)
        self.servo_joints = _as_run_failure(arm.servo_joints)
        self._servo = _as_run_failure(arm.servo_pose)

    def servo_pose(self, pose: Any) -> None:
        # seeded like the simulator's arm, from the configuration the arm is in or goes to,
        # so that the check stays on the arm's branch of the inverse kinematics
        if self._q is None:
            self._q = self.measured_joints()
        try:
            self._q = self._kin.inverse_pose(pose, q_seed=self._q)
        except InputError:
            self._q = self._kin.inverse_pose(pose, q_seed=self.measured_joints())
        self._servo(pose)


class LinkMonitor:
    """Safety from the readings, every control cycle: closest measured tool tips, measured
    joints outside the joint limits."""

    def __init__(self, arms: dict[str, Any]) -> None:
        from autosurg.sim.kinematics import JOINT_LIMITS

        self.arms, self.limits = arms, JOINT_LIMITS
        self.min_tip_distance = math.inf
        self.joint_violations = 0

    def __call__(self, sup: Any) -> None:
        try:
            p = [self.arms[a].measured_pose().position for a in ARMS]
            self.min_tip_distance = min(self.min_tip_distance, float(np.linalg.norm(p[0] - p[1])))
            for a in ARMS:
                q = self.arms[a].measured_joints()
                if np.any(q < self.limits[:, 0] - 1e-3) or np.any(q > self.limits[:, 1] + 1e-3):
                    self.joint_violations += 1
        except RunFailure:
            pass

    def summary(self) -> dict:
        return {
            "min_tip_distance_mm": round(self.min_tip_distance * 1000, 2)
            if math.isfinite(self.min_tip_distance)
            else None,
            "joint_limit_violations": self.joint_violations,
            "peg_contacts": [],
            "min_peg_clearance_mm": None,
            "source": "measured readings over ROS (contacts are not observable)",
        }


def _percentiles(x: list[float] | np.ndarray) -> dict | None:
    x = np.asarray(x, float) * 1000.0
    if x.size == 0:
        return None
    return {
        "n": int(x.size),
        "median_ms": round(float(np.median(x)), 3),
        "p99_ms": round(float(np.percentile(x, 99)), 3),
        "max_ms": round(float(np.max(x)), 3),
    }


def command_intervals(
    command_times: list[float] | np.ndarray, step_times: list[float] | np.ndarray, pauses: list[tuple[float, float]]
) -> tuple[np.ndarray, np.ndarray]:
    """Split one arm's intervals between consecutive ``servo_*`` goals (wall times, s) by
    the control cycles (``step()`` returns, wall times) they span: (periods, dwells).

    A *period* joins goals of two consecutive cycles: the loop streaming, late or not (an
    overrun cycle gives a long period). A *dwell* spans two or more cycle boundaries: the
    supervisor chose to send nothing in between (waiting for the arm to settle, a pause of the
    calibration's approach, the jaw closing), and the arm held its last goal; that is no
    period of a 100 Hz stream, however short. Intervals holding a perception pause are
    neither (the clock stood still). Returns two arrays (s)."""
    ct = np.asarray(command_times, float)
    if ct.size < 2:
        return np.zeros(0), np.zeros(0)
    d = np.diff(ct)
    cycle = np.searchsorted(np.asarray(step_times, float), ct, side="right")  # cycle each goal was sent in
    spans = np.diff(cycle)
    in_pause = np.zeros(len(d), bool)
    for p0, p1 in pauses:
        in_pause |= (ct[:-1] < p1) & (ct[1:] > p0)
    return d[(spans <= 1) & ~in_pause], d[(spans >= 2) & ~in_pause]


def link_timing(clock: Any, arms: dict[str, Any], watchdog: Any, sensor_time: float) -> dict:
    """The link's timing figures: control-loop period (between ``step()`` returns, without and
    with the perception pauses), command period per arm (between goals of consecutive control
    cycles, :func:`command_intervals`; the intervals in which the supervisor sent nothing for
    a cycle or more are counted apart, and ``command_interval_any`` is every interval up to
    0.1 s, the definition of the first measurements), reading->command latency, reading
    transport delay, the watchdog's stop."""
    paused = sum(b - a for a, b in clock.pauses)
    out: dict[str, Any] = {
        "loop_period": _percentiles(clock.periods(exclude_pauses=True)),
        "loop_period_with_pauses": _percentiles(clock.periods(exclude_pauses=False)),
        "overruns": clock.overruns,
        "perception_wall_s": round(sensor_time, 3),
        "paused_for_perception": {"count": len(clock.pauses), "total_s": round(paused, 3)},
    }
    periods: list[float] = []
    dwells: list[float] = []
    latency: list[float] = []
    delay: list[float] = []
    for a in arms.values():
        p, w = command_intervals(a.stats.command_times, clock.step_times, clock.pauses)
        periods.extend(p)
        dwells.extend(w)
        latency.extend(a.stats.command_latency)
        delay.extend(a.stats.reading_delay)
    short_dwells = [w for w in dwells if w <= 0.1]
    out.update(
        command_period=_percentiles(periods),
        command_dwells={"count": len(dwells), "up_to_100ms": len(short_dwells)},
        command_interval_any=_percentiles(sorted(periods + short_dwells)),
        reading_to_command=_percentiles(latency),
        reading_transport=_percentiles(delay),
        watchdog_max_reading_age_ms=round(watchdog.max_gap * 1000, 2),
        watchdog_self_stalls=watchdog.self_stalls,
        watchdog_max_self_stall_ms=round(watchdog.max_self_stall * 1000, 2),
        watchdog_receive_lags=watchdog.receive_lags,
        watchdog_max_receive_lag_ms=round(watchdog.max_receive_lag * 1000, 2),
    )
    lat = watchdog.stop_latency()
    out["stale_stop"] = (
        None
        if watchdog.tripped_at is None
        else {
            "reason": watchdog.reason,
            "stop_after_limit_ms": round(lat * 1000, 2) if lat is not None else None,
            "last_reading_wall_s": watchdog.last_arrival_at,
            "stop_wall_s": watchdog.tripped_at,
            "limit_ms": round(watchdog.limit * 1000, 1),
        }
    )
    return out


def warm_motion_kernels(library: Any, pegs: dict[str, tuple[float, float]], dt: float = 0.01) -> float:
    """Compile (or load from numba's cache) the motion kernels the gestures will call, before
    the control loop starts: reset, predict and step a copy of every gesture without
    obstacles, with the pegs and with a tight (dynamic) peg, as the executors do.

    On a live link this cannot wait for the first gesture: numba's first call in a process
    (its CPU target set up, the cached code loaded or LLVM compiling) holds the interpreter
    lock for tens of milliseconds at a time for a second or more, during which the ROS
    subscriber threads cannot take the readings in (measured with ``py-spy --gil``: runs of
    23-37 ms in numba's set-up inside the first ``predicted_path`` and ``step`` of plan 1).
    Returns the time it took (s)."""
    import copy

    from autosurg.world import Pose

    from .episode import peg_obstacles
    from .executors import PATH_STEP

    t0 = time.perf_counter()
    start = Pose(np.array([-0.04, 0.0, 0.05]), np.array([0.0, 1.0, 0.0, 0.0]))
    goal = Pose(np.array([-0.05, 0.02, 0.02]), np.array([0.0, 1.0, 0.0, 0.0]))
    tight = set(list(pegs)[:1])
    for name in library.names():
        for obstacles in ([], peg_obstacles(pegs), peg_obstacles(pegs, tight=tight)):
            dmp = copy.deepcopy(library[name])
            dmp.reset(start, goal, obstacles=obstacles)
            dmp.predict(du=PATH_STEP)
            for _ in range(3):
                dmp.step(dt, substeps=5)
    return time.perf_counter() - t0


class RemoteTargets:
    """The calibration at start's view of a robot over ROS (:func:`.start_calibration.calibration_startup`):
    the nominal layout, and the targets taken off the tools through the sim node's
    ``/sim/remove_calibration_target`` (on a real robot a person takes them off; the topic
    then has no subscriber and nothing happens)."""

    def __init__(self, transport: Any, layout: Any) -> None:
        self.layout = layout
        self._pub = transport.publisher("/sim/remove_calibration_target", "std_msgs/Empty", latch=True)
        self._tr = transport

    def remove_calibration_target(self) -> None:
        self._pub(self._tr.message("std_msgs/Empty")())


class GroundTruthListener:
    """The sim node's ``/sim/ground_truth`` (JSON), when one is served."""

    def __init__(self, transport: Any) -> None:
        self.last: dict | None = None
        self._event = threading.Event()
        transport.subscribe("/sim/ground_truth", "crtk_msgs/StringStamped", self._on, queue_size=2)

    def _on(self, msg: Any) -> None:
        try:
            self.last = json.loads(msg.string)
            self._event.set()
        except ValueError:
            pass

    def fresh(self, after: float, timeout: float = 2.0) -> dict | None:
        """A ground truth published at or after wall time ``after`` (None: none came)."""
        t_end = time.time() + timeout
        while time.time() < t_end:
            if self.last is not None and self.last.get("wall", 0) >= after:
                return self.last
            time.sleep(0.02)
        return self.last


def run_ros_episode(
    scenario: str | Scenario,
    mode: str | None = None,
    optimize: bool | None = None,
    seed: int = 0,
    out_dir: str | Path | None = None,
    config: SupervisorConfig | None = None,
    report: bool = True,
    camera_topics: dict[str, str] | None = None,
    record: str | Path | None = None,
    stale_cycles: int = 3,
    ready_timeout: float = 10.0,
    calibrate: bool = True,
    on_supervisor: Callable[[Any, Any], None] | None = None,
) -> tuple[EpisodeResult, dict]:
    """Run one episode on whatever robot answers on the ROS master of ``ROS_MASTER_URI``.

    Parameters are those of :func:`.episode.run_episode` where they apply, and
    camera_topics : ``{"color", "depth", "info"}`` topic names (default realsense-ros's)
    record : a bag file to write the run's arm topics and camera_info to
    stale_cycles : readings older than this many 10 ms cycles stop the arms
    ready_timeout : s to wait for the readings, the enable and the homing
    calibrate : calibrate the camera and the arms at start with the target on each tool
        (:mod:`.start_calibration`; the sim node carries the targets unless its profile is
        ideal), as the in-process episode does
    on_supervisor : optional ``f(supervisor, transport)`` called once the supervisor is made,
        before it runs (the live console hooks in there: :mod:`autosurg.console`)

    Returns
    -------
    (EpisodeResult, link timing :func:`link_timing`); robot-link failures (no readings, not
    enabled/homed, stale readings) end the episode unsuccessful with their reason.
    """
    from autosurg.ros import (
        NAMESPACES,
        READING_PERIOD,
        CrtkArm,
        RosDepthCamera,
        RosError,
        WallClock,
        Watchdog,
        ros1_transport,
    )
    from autosurg.sim.layout import SceneLayout

    from .process_sensor import ProcessSensor
    from .start_calibration import calibration_startup

    wall0 = time.perf_counter()
    # the subscriber threads must get the interpreter within a fraction of a cycle while the
    # control thread computes (the default 5 ms switch interval, paid for every message of 8
    # topics a cycle, delayed readings past the 30 ms stale limit)
    sys.setswitchinterval(0.0005)
    sc, mode, optimize, cfg, out = resolve_run(scenario, mode, optimize, config, out_dir)
    if stale_cycles < 1:
        raise InputError(f"stale cycles must be at least 1, got {stale_cycles}.")
    layout = SceneLayout()  # nominal: what the robot believes
    kin = {a: layout.kinematics(a) for a in ARMS}
    tr = ros1_transport("autosurg_supervisor")
    raw = {a: CrtkArm(tr, a, NAMESPACES[a]) for a in ARMS}
    truth = GroundTruthListener(tr)
    recorder = None
    if record is not None:
        from autosurg.ros.record import Recorder

        recorder = Recorder(tr, record, [ns for ns in NAMESPACES.values()], camera_topics)
    log = EpisodeLog(out / "episode.jsonl" if out else None)
    watchdog = Watchdog(
        {raw[a].ns: raw[a].last_arrival for a in ARMS},
        limit=stale_cycles * READING_PERIOD,
        on_trip=tuple(raw[a].hold for a in ARMS),
        pending={raw[a].ns: raw[a].readings_pending for a in ARMS},
    )
    check = _as_run_failure(watchdog.check)
    clock = WallClock(READING_PERIOD, check=check)
    camera = RosDepthCamera(
        tr, layout.T_world_camera, camera_topics, abort=lambda: watchdog.tripped_at is not None, pause=clock.paused
    )
    startup_failure: RosError | None = None
    try:
        for a in ARMS:
            raw[a].wait_for_readings(ready_timeout)
        for a in ARMS:
            raw[a].enable(ready_timeout)
            raw[a].home(ready_timeout)
        camera.wait_for_info(ready_timeout)
    except (RosError, ValueError) as exc:
        startup_failure = exc if isinstance(exc, RosError) else RosError("no_camera", str(exc))
    arms = {a: LinkArm(raw[a], kin[a]) for a in ARMS}
    sensor = None
    if startup_failure is None:
        sensor = ProcessSensor(camera, seed, sc.pegs, clock)
        if not sensor.wait_ready():
            startup_failure = RosError("no_perception", "the perception process did not start within 60 s.")
    library = gesture_library(seed, out)
    warm_s = warm_motion_kernels(library, sc.pegs, READING_PERIOD)
    log_episode_start(
        log,
        clock.time,
        sc,
        cfg,
        seed,
        "camera",
        [],
        library,
        clock.dt,
        None,
        calibrate,
        transport="ros1",
        stale_limit_s=watchdog.limit,
        motion_kernels_warm_s=round(warm_s, 3),
    )
    monitor = LinkMonitor(arms)
    try:
        if startup_failure is not None:
            from .records import Outcome

            outcome = Outcome(False, startup_failure.message.rstrip("."), 0.0)
            outcome.stop = "runtime_failure"
            outcome.failures.append(
                {"kind": startup_failure.kind, "action": "", "message": startup_failure.message, "time": 0.0, "plan": 0}
            )
            log.write(
                "failure", clock.time, plan=0, kind=startup_failure.kind, action="", message=startup_failure.message
            )
        else:
            assert sensor is not None  # made whenever the start-up went well (above)
            sup = make_supervisor(
                arms,
                clock,
                sensor,
                library,
                sc,
                cfg,
                log,
                kin,
                monitor,
                startup=calibration_startup(RemoteTargets(tr, layout), camera, seed, log) if calibrate else None,
            )
            if on_supervisor is not None:
                on_supervisor(sup, tr)
            watchdog.start()  # from the first goal on (nothing is commanded before)
            outcome = sup.run()
        end_wall = time.time()
        timing = link_timing(clock, raw, watchdog, sensor.time_s if sensor is not None else 0.0)
        gt = truth.fresh(end_wall, timeout=1.5 if watchdog.tripped_at is None and startup_failure is None else 0.0)
    finally:
        watchdog.close()
        if sensor is not None:
            sensor.close()
        if recorder is not None:
            recorder.close()
    if gt is not None and gt.get("wall", 0) >= end_wall:
        truth_ok = bool(gt["task_done"])
        wrong = [
            misplaced_ring(c, r["peg"], r["held_by"]) for c, r in gt["rings"].items() if r["peg"] != c or r["held_by"]
        ]
        truth_reason = (
            "every ring in play is on the peg of its colour (simulator ground truth over ROS)."
            if truth_ok
            else "; ".join(wrong) + "."
        )
        ok, reason = verdict(outcome.success, outcome.reason, truth_ok, truth_reason)
        rings, fault_log = gt["rings"], gt["fault_log"]
    else:
        truth_ok, rings, fault_log = False, {}, []
        truth_reason = "no simulator ground truth after the run on this ROS master (a real robot, or the node stopped)."
        ok = outcome.success
        reason = f"the supervisor {'reported success' if ok else 'stopped'} ({outcome.reason}); {truth_reason}"
    result = EpisodeResult(
        sc.name,
        mode,
        seed,
        ok,
        reason,
        outcome,
        monitor.summary(),
        rings,
        [],
        fault_log,
        time.perf_counter() - wall0,
        ground_truth_success=truth_ok,
        ground_truth_reason=truth_reason,
        log_path=log.path,
    )
    return finish_episode(result, log, clock.time, out, report, link_timing=timing), timing


__all__ = ["LinkArm", "LinkMonitor", "command_intervals", "link_timing", "run_ros_episode", "warm_motion_kernels"]
