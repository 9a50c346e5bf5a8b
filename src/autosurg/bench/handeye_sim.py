"""Hand-eye calibration in the MuJoCo simulator: PSM1 carries the sphere target through
well-spread poses, the endoscope camera sees it, :func:`calibrate_from_views` solves.

This driver is the only place that imports both :mod:`autosurg.sim` and
:mod:`autosurg.perception` for the calibration (perception never imports sim): it moves the
arm with :meth:`SimArm.servo_pose`, waits for it to settle with ``world.step``, captures a
frame from :class:`SimCamera` and pairs it with the arm's measured tool pose
(``measured_pose()``, the nominal kinematic chain on the joint readings, averaged over the
settling window). With an error model (``SimWorld(..., realism=...)``) those readings carry
the episode's hidden kinematic errors and the frames its camera errors, so the estimate is
the camera pose *in the robot's believed frame*, as a real calibration gets it. The true
camera pose is used only afterwards, to score the result.

For an episode: :func:`calibrate_in_place` calibrates in the episode's own world (built with
``calibration_target=True``), assigns the estimate to the camera's ``T_world_camera``,
takes the target off the tool and sends the arm back home.

Poses (:func:`calibration_poses`): tool tips in a box over the carrying arm's half of the
board (10-55 mm from the centre line in x, +-30 mm in y: mostly inside the camera's view),
25-55 mm above it, the tool pointing down tilted 10-35 deg about a random horizontal
axis and rolled freely; candidates the arm cannot reach (IK within joint limits) are
discarded, and the requested number is chosen from the rest by greedy farthest-point
sampling in a combined metric (20 mm of position ~ 20 deg of rotation), so the set is spread
in both, as a hand-eye solve needs. Near the edges of the view a sphere can leave the image
or hide behind the shaft: :func:`collect_views` checks each view with perception's own
target detection (no ground truth) and goes on to spare poses, in farthest-point order,
until it has the requested number of views with at least three spheres.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from autosurg.interfaces import CameraIntrinsics, RGBDFrame
from autosurg.perception.handeye import (
    HandEyeResult,
    SphereTarget,
    calibrate_from_views,
    camera_points,
    pose_error,
    target_centres,
    target_pose,
)
from autosurg.sim import RealismProfile, SimClock, SimWorld
from autosurg.sim.camera import DepthNoise, SimCamera
from autosurg.sim.model import CALIBRATION_SPHERE_RADIUS, CALIBRATION_TARGET_SPHERES
from autosurg.world import Scenario, load_scenario

#: The simulated target as perception sees it: its layout is the tool-frame layout of the
#: MuJoCo model (so the true ``T_tool_target`` is the identity).
SIM_TARGET = SphereTarget(dict(CALIBRATION_TARGET_SPHERES), CALIBRATION_SPHERE_RADIUS)
#: Board points (world frame) over which the mean displacement error is taken.
BOARD_POINTS = np.stack(np.meshgrid(np.linspace(-0.1, 0.1, 11), np.linspace(-0.07, 0.07, 8), [0.0]), -1).reshape(-1, 3)
#: Readings averaged per view (control steps): the settling window of
#: :func:`autosurg.execution.calibration_motion.settle`.
SETTLE_WINDOW = 8
#: Simulated-time budget (s) to reach and settle at one pose.
SETTLE_BUDGET = 3.0


@dataclass(frozen=True)
class SimCalibration:
    """One calibration run in the simulator and its error against the simulator's camera.

    Attributes
    ----------
    result : the solver's output
    T_world_camera_true : (4, 4) the simulator's camera pose (OpenCV optical frame)
    mean_error_mm : mean displacement of board points mapped through the estimate
    translation_error_mm, rotation_error_deg : camera position and orientation errors
    target_mounting_error_mm : error of the estimated ``T_tool_target`` (truth: identity)
    poses_commanded : poses the arm was sent to; ``result.poses`` of them saw the target
    unsettled : poses where the arm did not settle within the budget (captured anyway)
    sim_time_s, wall_time_s : simulated time spent moving, wall time of the whole run
    solve_s : wall time of :func:`calibrate_from_views` alone
    views : the (measured tool pose, frame) pairs, for re-solving (e.g. with perturbed poses)
    intrinsics : the camera's intrinsics (of the frames in ``views``)
    """

    result: HandEyeResult
    T_world_camera_true: np.ndarray
    mean_error_mm: float
    translation_error_mm: float
    rotation_error_deg: float
    target_mounting_error_mm: float
    poses_commanded: int
    unsettled: int
    sim_time_s: float
    wall_time_s: float
    solve_s: float
    views: list[tuple[np.ndarray, RGBDFrame | None]] = field(repr=False)
    intrinsics: CameraIntrinsics


def calibration_poses(world: SimWorld, count: int, seed: int, candidates: int = 300) -> list[np.ndarray]:
    """``count`` reachable, well-spread tool-tip poses ``T_world_tip`` (4, 4) for the arm
    carrying the target (see the module docstring); seeded by ``seed``
    (:func:`autosurg.execution.calibration_motion.calibration_poses` over this module's region)."""
    from autosurg.execution.arm_correction import psm_kinematics
    from autosurg.execution.calibration_motion import calibration_poses as poses_for

    arm = world.calibration_arm
    if arm is None:
        raise ValueError("The world has no calibration target (build it with calibration_target=True).")
    kin = psm_kinematics({arm: world.layout.T_world_rcm[arm]})[arm]
    return poses_for(
        kin, count, seed, region_x=(0.01, 0.055), region_y=(-0.03, 0.03), region_z=(0.025, 0.055), candidates=candidates
    )


def move_and_settle(world: SimWorld, arm_name: str, T: np.ndarray, budget: float = SETTLE_BUDGET) -> bool:
    """Servo ``arm_name`` to ``T`` (4, 4) and step the world until the measured tip, averaged
    over the last :data:`SETTLE_WINDOW` readings (one per control step), is at the commanded
    pose and still, at most ``budget`` simulated seconds
    (:func:`autosurg.execution.calibration_motion.settle`). True when settled."""
    from autosurg.execution.calibration_motion import settle

    return settle({arm_name: world.arms[arm_name]}, {arm_name: T}, SimClock(world), budget)[arm_name]


def averaged_pose(world: SimWorld, arm_name: str, readings: int = SETTLE_WINDOW) -> np.ndarray:
    """The arm's measured tool pose ``T_world_tip`` (4, 4) averaged over ``readings`` control
    steps (positions averaged, the last orientation): one reading is as noisy as the encoders."""
    arm = world.arms[arm_name]
    poses = []
    for _ in range(readings):
        world.step(control_steps=1)
        poses.append(arm.measured_pose().as_matrix())
    T = poses[-1].copy()
    T[:3, 3] = np.mean([P[:3, 3] for P in poses], axis=0)
    return T


def collect_views(
    world: SimWorld,
    camera: SimCamera,
    poses: list[np.ndarray],
    *,
    wanted: int | None = None,
    kinematic_noise: float = 0.0,
    seed: int = 0,
    frame_retries: int = 20,
) -> tuple[list[tuple[np.ndarray, RGBDFrame | None]], int, int]:
    """Move through ``poses`` and capture a frame at each.

    Stops once ``wanted`` views (default: all poses) show the target with at least three
    spheres, judged by :func:`autosurg.perception.handeye.target_centres` alone.
    ``kinematic_noise`` (m, 1 sigma per axis) perturbs the reported tool positions, as a real
    arm's kinematics err; a dropped frame is retried up to ``frame_retries`` times, 5 ms apart.

    Returns
    -------
    views : pairs (measured ``T_world_tool`` (4, 4), frame or None), every pose visited
    unsettled : poses where the arm did not settle within the budget (captured anyway)
    visited : poses visited
    """
    arm_name = world.calibration_arm
    if arm_name is None:
        raise ValueError("The world has no calibration target (build it with calibration_target=True).")
    wanted = len(poses) if wanted is None else wanted
    rng = np.random.default_rng(seed)
    views: list[tuple[np.ndarray, RGBDFrame | None]] = []
    unsettled, good = 0, 0
    for T in poses:
        if good >= wanted:
            break
        unsettled += not move_and_settle(world, arm_name, T)
        frame = None
        for _ in range(frame_retries):
            frame = camera.capture()
            if frame is not None:
                break
            world.step(control_steps=1)
        measured = averaged_pose(world, arm_name)
        if kinematic_noise > 0:
            measured[:3, 3] += rng.normal(0.0, kinematic_noise, 3)
        views.append((measured, frame))
        if frame is not None:
            pts, cols = camera_points(frame, camera.intrinsics)
            good += target_pose(target_centres(pts, cols, target=SIM_TARGET), SIM_TARGET) is not None
    return views, unsettled, len(views)


def score(result: HandEyeResult, T_true: np.ndarray) -> tuple[float, float, float, float]:
    """(mean board-point error mm, camera translation error mm, rotation error deg, target
    mounting error mm) of ``result`` against the simulator's camera ``T_true``."""
    mean_mm, trans_mm, rot_deg = pose_error(result.T_world_camera, T_true, BOARD_POINTS)
    model = np.array(list(CALIBRATION_TARGET_SPHERES.values()))
    Y = result.T_tool_target
    mount_mm = float(np.mean(np.linalg.norm(model @ Y[:3, :3].T + Y[:3, 3] - model, axis=1)) * 1e3)
    return mean_mm, trans_mm, rot_deg, mount_mm


def run_sim_calibration(
    poses: int = 12,
    seed: int = 0,
    *,
    scenario: Scenario | None = None,
    noise: DepthNoise | None = None,
    kinematic_noise: float = 0.0,
    world: SimWorld | None = None,
    camera: SimCamera | None = None,
    realism: RealismProfile | str | None = None,
) -> SimCalibration:
    """Calibrate ``T_world_camera`` in the simulator and score it (see the module docstring).

    Parameters
    ----------
    poses : views wanted with the target seen (>= 10 for the solver); up to half as many
        again (plus two) spare poses are visited when some views miss the target
    seed : seeds the pose draw and the camera noise
    scenario : the scene (default built-in ``a``: rings and pegs in view, which the target
        detection must not mistake for spheres)
    noise : :class:`autosurg.sim.camera.DepthNoise` forcing the direct camera pipeline
        (``NO_NOISE`` for ideal frames); default the world's error model
    kinematic_noise : metres, error added to the reported tool positions
    world : an existing world with a calibration target (else one is built)
    camera : the world's camera to calibrate (else one is made and closed afterwards)
    realism : error model of the world built here (ignored with ``world``)
    """
    t0 = time.perf_counter()
    if world is None:
        world = SimWorld(scenario or load_scenario("a"), seed=seed, calibration_target=True, realism=realism)
    own = camera is None
    if camera is None:
        camera = world.camera(noise=noise, seed=seed)
    try:
        t_sim = world.time
        # spare poses (half as many again) for views where the target is not seen
        views, unsettled, visited = collect_views(
            world,
            camera,
            calibration_poses(world, poses + poses // 2 + 2, seed),
            wanted=poses,
            kinematic_noise=kinematic_noise,
            seed=seed + 1,
        )
        sim_time = world.time - t_sim
        t1 = time.perf_counter()
        result = calibrate_from_views(views, camera.intrinsics, SIM_TARGET)
        solve_s = time.perf_counter() - t1
    finally:
        if own:
            camera.close()
    T_true = world.camera_transform()
    mean_mm, trans_mm, rot_deg, mount_mm = score(result, T_true)
    return SimCalibration(
        result,
        T_true,
        mean_mm,
        trans_mm,
        rot_deg,
        mount_mm,
        visited,
        unsettled,
        sim_time,
        time.perf_counter() - t0,
        solve_s,
        views,
        camera.intrinsics,
    )


def calibrate_in_place(world: SimWorld, camera: SimCamera, poses: int = 16, seed: int = 0) -> SimCalibration:
    """Hand-eye calibration in ``world`` itself (built with ``calibration_target=True``): the
    estimate becomes ``camera.T_world_camera`` (what perception uses from then on), the target
    comes off the tool and the arm returns to its home pose.

    Returns the :class:`SimCalibration` (its errors are ground truth: for the log, not for a
    supervisor's decisions).
    """
    if world.calibration_arm is None:
        raise ValueError("The world has no calibration target (build it with calibration_target=True).")
    cal = run_sim_calibration(poses, seed, world=world, camera=camera)
    camera.T_world_camera = cal.result.T_world_camera.copy()
    arm = world.calibration_arm
    world.remove_calibration_target(arm)
    move_and_settle(world, arm, world.home_pose(arm))
    return cal


def calibration_summary(cal: SimCalibration, T_nominal: np.ndarray) -> dict:
    """Plain-data summary of a calibration against the truth, with the nominal pose's error."""
    nominal = pose_error(T_nominal, cal.T_world_camera_true, BOARD_POINTS)
    return {
        "poses": int(cal.result.poses),
        "translation_error_mm": round(cal.translation_error_mm, 4),
        "rotation_error_deg": round(cal.rotation_error_deg, 5),
        "board_point_error_mm": round(cal.mean_error_mm, 4),
        "nominal_translation_error_mm": round(float(nominal[1]), 4),
        "nominal_rotation_error_deg": round(float(nominal[2]), 5),
        "nominal_board_point_error_mm": round(float(nominal[0]), 4),
        "sim_time_s": round(cal.sim_time_s, 3),
    }


__all__ = [
    "SIM_TARGET",
    "SimCalibration",
    "averaged_pose",
    "calibrate_in_place",
    "calibration_poses",
    "calibration_summary",
    "collect_views",
    "move_and_settle",
    "run_sim_calibration",
    "score",
]
