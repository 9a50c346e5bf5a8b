"""The calibration at start of a simulated episode: :func:`autosurg.execution.calibration.calibrate_at_start`
wired into the supervisor's start-up phase (:class:`.supervisor.Supervisor`'s ``startup``).

With an error model (a profile that is not :attr:`~autosurg.sim.RealismProfile.is_ideal`)
the world is built with a four-sphere target on each tool (:data:`SIM_TARGET`, the
simulator's :data:`~autosurg.sim.model.CALIBRATION_TARGET_SPHERES`); before the first frame
the supervisor hands its raw arms and its clock to :func:`calibration_startup`'s callable,
which

1. calibrates the camera and both arms through the interfaces (the arms, the camera the
   sensor uses, the supervisor's clock: every cycle checks the time budget and runs the
   safety monitor);
2. takes the targets off (a lifecycle step of the simulator, as a person would on a real
   robot), so the rings and pegs are seen without them;
3. logs one ``calibration`` record: what was measured and changed (residuals, per-arm
   corrections, the camera pose's change from the nominal one, simulated time) and, under
   the key ``truth``, the simulator's ground-truth errors of the result (for the report
   only: the supervisor never reads them);
4. parks the corrected arms at :func:`park_pose` (the episode's home poses from then on):
   the shaft straight down under its remote centre, where it hides the least of the board
   from the depth camera (at the scenario's homes PSM2's shaft casts the stereo pair's
   occlusion band over the pegs near it: with the ``stereo`` pipeline the green peg of
   scenario ``c`` had no depth return at all and perception could not find it);
5. returns the arms wrapped in their corrections (:class:`.arm_correction.CorrectedArm`).

The camera's ``T_world_camera`` is then the calibrated pose, which perception uses from the
first frame on. A calibration that fails or is rejected raises
:class:`~.calibration.CalibrationFailed` (a :class:`~.errors.RunFailure`): the episode ends
unsuccessful with that reason, its log and report written.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from autosurg.perception.handeye import SphereTarget, pose_error
from autosurg.sim.model import CALIBRATION_SPHERE_RADIUS, CALIBRATION_TARGET_SPHERES

from .arm_correction import psm_kinematics
from .calibration import CalibrationFailed
from .calibration_motion import settle

#: The simulated tool's calibration target (four spheres in the tool-tip frame).
SIM_TARGET = SphereTarget(dict(CALIBRATION_TARGET_SPHERES), CALIBRATION_SPHERE_RADIUS)
#: Tip of the parked tool below its remote centre (m): the tip 45 mm above the board, 20 mm
#: over the peg tops (the parked tools stand at x = +-90 mm, outside the pegs' ring). Was
#: 45 mm: a gesture from the park rises up to 26 mm first (the demonstrations' lift), which
#: took the tip to 19-22 mm under the remote centre, where the wrist cannot hold the tool's
#: orientation (poses refused at the outer pitch and wrist limits, the same command refused
#: on every re-plan); 65 mm leaves the rise 39 mm under it.
PARK_DEPTH = 0.065
#: Board points (world, m) at which the camera pose's error is scored for the ``truth`` key:
#: an 11 x 8 grid over the 0.20 x 0.14 m board.
TRUTH_BOARD_POINTS = np.stack(np.meshgrid(np.linspace(-0.1, 0.1, 11), np.linspace(-0.07, 0.07, 8), [0.0]), -1).reshape(
    -1, 3
)


def park_pose(T_world_rcm: np.ndarray, T_world_tip: np.ndarray) -> np.ndarray:
    """The parked tool pose (4, 4): the orientation of ``T_world_tip`` (4, 4), the tip
    :data:`PARK_DEPTH` straight below the remote centre ``T_world_rcm`` (4, 4)."""
    T = np.array(T_world_tip, float)
    T[:3, 3] = T_world_rcm[:3, 3] - np.array([0.0, 0.0, PARK_DEPTH])
    return T


def needs_calibration(profile: Any) -> bool:
    """Whether an episode of ``profile`` (a RealismProfile) calibrates at start: any
    kinematic, reading or camera-mount error."""
    return not profile.is_ideal


def camera_truth(T_est: np.ndarray, T_true: np.ndarray) -> dict[str, float]:
    """Ground-truth error of a camera pose (4, 4) against the true one: mean board-point
    displacement, position (mm) and rotation (deg) errors."""
    board, trans, rot = pose_error(T_est, T_true, TRUTH_BOARD_POINTS)
    return {
        "board_point_error_mm": round(board, 4),
        "position_error_mm": round(trans, 4),
        "rotation_error_deg": round(rot, 5),
    }


def calibration_truth(world: Any, T_nominal: np.ndarray, cal: Any = None) -> dict[str, Any]:
    """The ``truth`` key of the ``calibration`` record: the nominal and (with ``cal``) the
    calibrated camera pose against the simulator's true one, and each arm's estimated joint
    and remote-centre offsets minus the hidden ones."""
    X_true = world.camera_transform()
    out: dict[str, Any] = {
        "note": "simulator ground truth, for the report only (the supervisor never reads it)",
        "nominal_camera": camera_truth(T_nominal, X_true),
    }
    if cal is None:
        return out
    out["calibrated_camera"] = camera_truth(cal.T_world_camera, X_true)
    arms = {}
    for a, c in cal.solution.arms.items():
        e = world.errors.arms[a]
        dq = c.joint_offsets - e.joint_offsets
        arms[a] = {
            "joint_offset_error": [round(float(v * 1e3 if i == 2 else np.degrees(v)), 4) for i, v in enumerate(dq)],
            "joint_offset_error_units": "deg, deg, mm, deg, deg, deg",
            "rcm_offset_error_mm": [round(float(v) * 1e3, 4) for v in c.rcm_offset - e.rcm_offset],
            "hidden_static_tip_error_mm": [round(float(v) * 1e3, 3) for v in e.static_tip_error],
        }
    out["arms"] = arms
    return out


def calibration_startup(
    world: Any, camera: Any, seed: int, log: Any, calibrate: Callable[..., Any] | None = None
) -> Callable[[dict, Any], dict]:
    """The supervisor's ``startup`` for a world built with a target on each arm (module
    docstring). ``world`` needs ``layout.T_world_rcm`` and ``remove_calibration_target()``;
    without ``errors`` (a robot over ROS, :mod:`.ros_episode`) the log's ``truth`` is empty. ``calibrate`` defaults to :func:`calibrate_at_start` (looked up when called,
    so a test may replace it)."""

    def startup(arms: dict[str, Any], clock: Any) -> dict[str, Any]:
        from . import calibration as calibration_module

        run = calibrate or calibration_module.calibrate_at_start
        T_nominal = np.array(camera.T_world_camera, float)
        kinematics = psm_kinematics(world.layout.T_world_rcm)
        t0 = clock.time
        try:
            cal = run(arms, camera, clock, kinematics, target=SIM_TARGET, seed=seed)
        except CalibrationFailed as exc:
            world.remove_calibration_target()
            camera.T_world_camera = T_nominal  # nothing calibrated: the nominal pose, as before
            log.write(
                "calibration",
                clock.time,
                accepted=False,
                reason=exc.message,
                sim_time_s=round(clock.time - t0, 3),
                truth=calibration_truth(world, T_nominal) if hasattr(world, "errors") else {},
            )
            raise
        world.remove_calibration_target()
        corrected = cal.wrap(arms)
        park = {}
        for a, arm in corrected.items():
            T = park_pose(kinematics[a].T_world_rcm, arm.measured_pose().as_matrix())
            if kinematics[a].reachable(T):
                park[a] = T
        parked = settle(corrected, park, clock) if park else {}
        doc = cal.describe()
        doc["changed"]["parked"] = {
            a: {"tip_mm": [round(float(v) * 1e3, 2) for v in park[a][:3, 3]], "settled": bool(ok)}
            for a, ok in parked.items()
        }
        log.write(
            "calibration",
            clock.time,
            accepted=True,
            measured=doc["measured"],
            changed=doc["changed"],
            sim_time_s=round(clock.time - t0, 3),
            # a robot over ROS has no ground truth to score the calibration against
            truth=calibration_truth(world, T_nominal, cal) if hasattr(world, "errors") else {},
        )
        return corrected

    return startup


__all__ = [
    "SIM_TARGET",
    "TRUTH_BOARD_POINTS",
    "calibration_startup",
    "calibration_truth",
    "camera_truth",
    "needs_calibration",
    "park_pose",
]
