"""The calibration's model and data: the correction model of an arm, the views, the prior
that fixes the gauge, and the results (:mod:`.arm_calibration` solves).

The correction model (:func:`corrected_tip`): the arm's true tool tip is the nominal chain
at corrected joints about a moved remote centre,

    T_world_tip = Trans(rcm) T_world_rcm FK(q + dq - h * direction)

with constant joint offsets ``dq`` (6,), a remote-centre offset ``rcm`` (3,) (world frame)
and, on the joints with cables' play (:data:`PLAY_JOINTS`), the play's half-width ``h``
against the joint's last motion.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from autosurg.world import InputError
from autosurg.world.errors import AutosurgError

#: Joints whose cables have play (outer yaw, outer pitch, insertion): the joint lags its
#: motor by the play's half-width ``h`` against its last motion, ``q_true = q_reading + dq -
#: h * direction`` (a play operator; Seita et al. ICRA 2018 and Hwang et al. RA-L 2020 find
#: this hysteresis in the dVRK's cables).
PLAY_JOINTS = (0, 1, 2)
#: Standard deviation of a measured sphere-centre coordinate (m, camera frame, per axis):
#: the weight of a centre residual. Measured in the simulator against ground truth (3 mm
#: spheres 0.13-0.19 m from the D435, 3-4 spheres per view): 0.05-0.07 mm per axis with
#: profile ``dvrk`` (depth noise 2x Intel's formula), 0.10-0.15 mm with ``harsh`` (3x).
CENTRE_SD = 1.0e-4
#: Standard deviation of the board plane's height at a point of the view (m): a plane fitted
#: to thousands of points whose depth noise is 0.2-0.5 mm is placed to ~0.01 mm; 0.05 mm
#: leaves room for a bias of the depth pipeline.
PLANE_SD = 5.0e-5
#: Half-extent of the board patch whose three points carry the plane (m).
PLANE_PATCH = 0.04
#: Solver budget (function evaluations of least_squares).
MAX_NFEV = 200
#: A view is an outlier when one of its centres is this many CENTRE_SD off the robust fit
#: (soft-L1 loss, linear up to ROBUST_SCALE CENTRE_SD), which the final plain fit then leaves out.
OUTLIER_SIGMAS, ROBUST_SCALE = 6.0, 3.0
JOINT_LABELS = ("outer_yaw", "outer_pitch", "insertion", "roll", "wrist_pitch", "wrist_yaw")


class CalibrationRejected(AutosurgError):
    """A calibration whose views the model cannot explain, or that fixes the tip too loosely.

    ``result`` is the rejected :class:`JointCalibration` (for the log), when one was solved.
    """

    def __init__(self, message: str, result: JointCalibration | None = None) -> None:
        super().__init__(message)
        self.result = result


@dataclass(frozen=True)
class ArmModel:
    """An arm's nominal kinematics as the robot believes it.

    Attributes
    ----------
    name : arm name
    T_world_rcm : array (4, 4), nominal remote-centre frame in the world
    forward : callable, joints (6,) -> ``T_rcm_tip`` (4, 4): the nominal forward kinematics
    """

    name: str
    T_world_rcm: np.ndarray
    forward: Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class ArmView:
    """One view of an arm's target.

    Attributes
    ----------
    arm : arm name
    joints : array (6,), the arm's joint readings at the frame (averaged over the settled window)
    centres : colour -> sphere centre (3,), camera frame (OpenCV optical), m; at least 3
    directions : array (6,) or None: per joint the sign of its last motion before the view
        (+1, -1; 0 unknown): where a cable's play left the joint (see :data:`PLAY_JOINTS`)
    """

    arm: str
    joints: np.ndarray
    centres: Mapping[str, np.ndarray]
    directions: np.ndarray | None = None


@dataclass(frozen=True)
class BoardPlane:
    """The board's top plane seen by the camera: ``normal . x + offset = 0`` in the camera
    frame (``normal`` unit, pointing towards the camera); in the world it is z = 0."""

    normal: np.ndarray
    offset: float


@dataclass(frozen=True)
class OffsetPrior:
    """Zero-mean prior on the offsets (the gauge, see the module docstring): standard
    deviations per joint (rad; m for the insertion) and per remote-centre axis (m), and on
    the half-widths of the cables' play (``play``: estimate them; 0.25 deg and 0.25 mm,
    twice the larger simulated play).

    Our choice, the same for every set-up: 2 deg on the revolute joints, 3 mm on the
    insertion, 5 mm on the remote centre; several times a calibrated dVRK's errors (the AMBF
    challenge: up to a few degrees on joints 1-2, millimetres on the insertion), so the prior
    decides only what the views leave open. ``estimate`` says which joint offsets are
    unknowns (a joint left out keeps offset zero)."""

    joint_sd: tuple[float, ...] = (
        np.radians(2.0),
        np.radians(2.0),
        0.003,
        np.radians(2.0),
        np.radians(2.0),
        np.radians(2.0),
    )
    rcm_sd: float = 0.005
    estimate: tuple[bool, ...] = (True,) * 6
    play_sd: tuple[float, ...] = (np.radians(0.25), np.radians(0.25), 0.00025)
    play: bool = True

    def __post_init__(self) -> None:
        if (
            len(self.joint_sd) != 6
            or len(self.estimate) != 6
            or not all(s > 0 for s in self.joint_sd)
            or self.rcm_sd <= 0
            or len(self.play_sd) != len(PLAY_JOINTS)
            or not all(s > 0 for s in self.play_sd)
        ):
            raise InputError(
                f"Expected 6 positive joint prior sizes, 6 estimate flags, a positive RCM size and "
                f"{len(PLAY_JOINTS)} positive play sizes, got {self.joint_sd}, {self.estimate}, {self.rcm_sd}, "
                f"{self.play_sd}."
            )


@dataclass(frozen=True)
class ArmCalibration:
    """One arm's estimated correction and how well the views determine it.

    Attributes
    ----------
    arm : name
    joint_offsets : (6,) ``q_true = q_reading + joint_offsets`` (rad; m for the insertion)
    rcm_offset : (3,) world frame, m
    T_world_rcm : (4, 4) the corrected remote-centre frame (nominal moved by ``rcm_offset``)
    joint_offsets_sd, rcm_offset_sd : (6,), (3,) standard deviations from the covariance
    views, spheres : views and sphere centres used; ``dropped`` indices of outlier views
    rms : RMS of the centre residuals per coordinate (m); ``max_residual`` the largest (m, 3D)
    tip_sd, tip_sd_vertical : expected tip accuracy at the check joints, (median, max) of the
        3D and of the vertical (world z) standard deviation, m, as the camera sees the tip
    half_play, half_play_sd : (6,) the cables' play half-widths (zero on joints without play
        or when not estimated) and their standard deviations
    """

    arm: str
    joint_offsets: np.ndarray
    rcm_offset: np.ndarray
    T_world_rcm: np.ndarray
    joint_offsets_sd: np.ndarray
    rcm_offset_sd: np.ndarray
    views: int
    spheres: int
    rms: float
    max_residual: float
    tip_sd: tuple[float, float] = (0.0, 0.0)
    tip_sd_vertical: tuple[float, float] = (0.0, 0.0)
    dropped: tuple[int, ...] = ()
    half_play: np.ndarray = field(default_factory=lambda: np.zeros(6))
    half_play_sd: np.ndarray = field(default_factory=lambda: np.zeros(6))


@dataclass(frozen=True)
class JointCalibration:
    """The solution of :func:`solve_joint_calibration`.

    Attributes
    ----------
    T_world_camera : (4, 4) the camera in the calibrated world frame
    arms : arm -> :class:`ArmCalibration`
    rms : RMS of every centre residual per coordinate (m)
    plane_used : the board plane fixed the gauge's height and tilt
    camera_sd : (6,) standard deviations of the camera's rotation vector (rad) and position (m)
    nfev : function evaluations; ``cost`` the final least-squares cost
    """

    T_world_camera: np.ndarray
    arms: dict[str, ArmCalibration]
    rms: float
    plane_used: bool
    camera_sd: np.ndarray
    nfev: int
    cost: float
    covariance: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 0)))


def corrected_tip(model: ArmModel, joint_offsets: np.ndarray, rcm_offset: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``T_world_tip`` (4, 4) of the correction model at joint readings ``q`` (6,)."""
    T = model.T_world_rcm @ model.forward(np.asarray(q, float) + joint_offsets)
    T = T.copy()
    T[:3, 3] += rcm_offset
    return T


__all__ = [
    "ArmCalibration",
    "ArmModel",
    "ArmView",
    "BoardPlane",
    "CENTRE_SD",
    "CalibrationRejected",
    "JOINT_LABELS",
    "JointCalibration",
    "MAX_NFEV",
    "OffsetPrior",
    "OUTLIER_SIGMAS",
    "PLANE_PATCH",
    "PLANE_SD",
    "PLAY_JOINTS",
    "ROBUST_SCALE",
    "corrected_tip",
]
