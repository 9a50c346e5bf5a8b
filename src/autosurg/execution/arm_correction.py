"""A calibrated arm: any :class:`autosurg.interfaces.Arm` seen through its kinematic correction.

The correction (:class:`ArmCorrection`, estimated by :mod:`.calibration`) says where the
tool truly is for given joint readings: ``T_world_tip = T_world_rcm' FK(q + dq + (p - c))``,
with the arm's constant joint offsets ``dq`` (6,), its corrected remote centre
``T_world_rcm'`` (4, 4), in the calibrated world frame (the frame the calibrated camera
reports rings in), and the cables' play: a joint with play half-width ``h`` sits at ``p``,
which follows the commanded ``c`` only once the slack is taken up
(``p <- clip(p, c - h, c + h)``, a play operator the wrapper runs on its own commands).
:class:`CorrectedArm` wraps the arm so that

* :meth:`CorrectedArm.measured_pose` is the corrected estimate of the true tip (the
  corrected forward kinematics of the joint readings and the modelled play);
* :meth:`CorrectedArm.servo_pose` commands the joints that put the *true* tip at the given
  pose: inverse kinematics of the corrected model (warm-started at the last solution),
  minus the offsets, plus the play's half-width in the direction of the motion (the inverse
  play operator: a joint that must move up is commanded ``h`` beyond, so that its lagging
  end stops where wanted; one that stays put keeps its command), sent with
  ``servo_joints`` (CRTK ``servo_jp``) when the arm has it, else as the nominal pose of
  those joints (the arm's own IK then finds the same joints).

The play model holds while the wrapper sees every command the arm gets and the arm follows
them (commands within the joint speed limits, or a motion that does not reverse before it
ends); during a fast motion :meth:`measured_pose` is off by up to the play.

The kinematics come in as callables (:class:`ArmKinematics`); :func:`psm_kinematics` gives
the dVRK PSM's (:mod:`autosurg.sim.kinematics`, plain NumPy).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from autosurg.perception.arm_calibration import ArmModel
from autosurg.world import InputError, Pose


@dataclass(frozen=True)
class ArmKinematics:
    """An arm's nominal kinematic model, as callables.

    Attributes
    ----------
    name : arm name
    T_world_rcm : (4, 4) nominal remote-centre frame in the world
    forward : joints (6,) -> ``T_rcm_tip`` (4, 4)
    inverse : (``T_rcm_tip`` (4, 4), warm start (6,) or None) -> joints (6,) within
        ``joint_limits``; raises an :class:`autosurg.world.InputError` (e.g. ``IKError``) when
        the pose is out of reach
    joint_limits : (6, 2) lower and upper limits of the joint readings
    reach_error : the InputError subclass raised for a pose out of reach (``IKError`` for
        the PSM)
    joint_speed : (6,) how fast each joint moves (rad/s, m/s), to estimate travel times
    """

    name: str
    T_world_rcm: np.ndarray
    forward: Callable[[np.ndarray], np.ndarray]
    inverse: Callable[[np.ndarray, np.ndarray | None], np.ndarray]
    joint_limits: np.ndarray
    reach_error: type = InputError
    joint_speed: np.ndarray = field(default_factory=lambda: np.array([2.0, 2.0, 0.1, 4.0, 4.0, 4.0]))

    def model(self) -> ArmModel:
        """The forward model for :mod:`autosurg.perception.arm_calibration`."""
        return ArmModel(self.name, self.T_world_rcm, self.forward)

    def nominal_tip(self, q: np.ndarray) -> np.ndarray:
        """``T_world_tip`` (4, 4) the nominal model gives joints ``q`` (6,)."""
        return self.T_world_rcm @ self.forward(q)

    def reachable(self, T_world_tip: np.ndarray) -> bool:
        """The nominal inverse kinematics reaches ``T_world_tip`` (4, 4)."""
        try:
            self.inverse(np.linalg.inv(self.T_world_rcm) @ T_world_tip, None)
        except InputError:
            return False
        return True


def psm_kinematics(T_world_rcm: Mapping[str, np.ndarray]) -> dict[str, ArmKinematics]:
    """The dVRK PSM's modified-DH kinematics (:mod:`autosurg.sim.kinematics`) for arms whose
    nominal remote centres are ``T_world_rcm`` (arm -> (4, 4)), with the simulated PSM's
    joint speeds."""
    from autosurg.sim.kinematics import JOINT_LIMITS, IKError, forward_kinematics, inverse_kinematics
    from autosurg.sim.world import JOINT_SPEED

    return {
        a: ArmKinematics(
            a,
            np.asarray(T, float).copy(),
            forward_kinematics,
            inverse_kinematics,
            np.array(JOINT_LIMITS),
            IKError,
            np.array(JOINT_SPEED),
        )
        for a, T in T_world_rcm.items()
    }


@dataclass(frozen=True)
class ArmCorrection:
    """An arm's kinematic correction (see the module docstring).

    Attributes
    ----------
    arm : name
    joint_offsets : (6,) ``q_true = q_reading + joint_offsets`` (rad; m for the insertion)
    T_world_rcm : (4, 4) corrected remote-centre frame, calibrated world frame
    half_play : (6,) play half-widths (0: no play modelled)
    direction : (6,) sign of each joint's last motion when the correction takes over (+1, -1;
        0 unknown: the play then starts centred)
    """

    arm: str
    joint_offsets: np.ndarray
    T_world_rcm: np.ndarray
    half_play: np.ndarray = field(default_factory=lambda: np.zeros(6))
    direction: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def tip(self, kin: ArmKinematics, q: np.ndarray) -> np.ndarray:
        """Corrected ``T_world_tip`` (4, 4) at settled joint readings ``q`` (6,), the joints
        having last moved in ``direction``."""
        return self.T_world_rcm @ kin.forward(
            np.asarray(q, float) + self.joint_offsets - self.half_play * np.sign(self.direction)
        )


class CorrectedArm:
    """``arm`` seen through ``correction`` (implements :class:`autosurg.interfaces.JointArm`).

    Parameters
    ----------
    arm : the wrapped arm (an ``Arm``; ``measured_joints`` needed, ``servo_joints`` used
        when present)
    correction : the arm's :class:`ArmCorrection`
    kinematics : the arm's nominal :class:`ArmKinematics`
    """

    def __init__(self, arm: Any, correction: ArmCorrection, kinematics: ArmKinematics) -> None:
        if not callable(getattr(arm, "measured_joints", None)):
            raise InputError(
                f"Arm {getattr(arm, 'name', arm)!r} cannot be corrected: it does not report its joints (measured_joints)."
            )
        self.name = arm.name
        self.arm = arm
        self.correction = correction
        self.kinematics = kinematics
        self._dq = np.asarray(correction.joint_offsets, float)
        self._T_rcm = np.asarray(correction.T_world_rcm, float)
        self._T_rcm_inv = np.linalg.inv(self._T_rcm)
        self._lo, self._hi = kinematics.joint_limits[:, 0], kinematics.joint_limits[:, 1]
        self._q_goal: np.ndarray | None = None  # last IK solution, true joints (warm start)
        self._servo_joints = getattr(arm, "servo_joints", None)
        self._h = np.asarray(correction.half_play, float)
        self._c = np.asarray(arm.measured_joints(), float).copy()  # last command (settled: the readings)
        self._p = self._c - self._h * np.sign(np.asarray(correction.direction, float))  # where the play left each joint

    # ------------------------------------------------------------------ readings
    def measured_joints(self) -> np.ndarray:
        """The arm's joint readings, shape (6,) (uncorrected: the encoders' frame)."""
        return self.arm.measured_joints()

    def measured_pose(self) -> Pose:
        """Corrected estimate of the true tool tip (calibrated world frame)."""
        q = self.arm.measured_joints() + self._dq + (self._p - self._c)
        return Pose.from_matrix(self._T_rcm @ self.kinematics.forward(q))

    # ------------------------------------------------------------------ commands
    def command_for(self, T_world_tip: np.ndarray) -> np.ndarray:
        """Joint command (6,), encoder frame, that puts the true tip at ``T_world_tip`` (4, 4)
        by the corrected model (updates the warm start).

        Raises
        ------
        InputError (IKError from the kinematics)
            when the corrected model cannot reach the pose within the joint limits.
        """
        T = np.asarray(T_world_tip, float)
        seed = self._q_goal if self._q_goal is not None else self.arm.measured_joints() + self._dq + (self._p - self._c)
        try:
            q_true = self.kinematics.inverse(self._T_rcm_inv @ T, seed)
        except InputError as exc:
            raise type(exc)(
                f"{self.name} (calibrated): pose at {np.round(T[:3, 3] * 1000, 1).tolist()} mm (world) is out of "
                f"reach: {str(exc).split(' is out of reach: ', 1)[-1]}"
            ) from None
        p = q_true - self._dq  # where each joint's end must be
        q = np.where(p > self._p + 1e-12, p + self._h, np.where(p < self._p - 1e-12, p - self._h, self._c))
        # a joint whose end is within its limits but whose play's take-up would push the reading
        # past one stops at the limit: the tip then lands within that joint's play of the pose,
        # as an arm without the compensation would (seen on a path point 0.0002 rad past a limit,
        # refused on every retry)
        inside = (p >= self._lo - 1e-9) & (p <= self._hi + 1e-9)
        q = np.where(inside, np.clip(q, self._lo, self._hi), q)
        if np.any(q < self._lo - 1e-9) or np.any(q > self._hi + 1e-9):
            j = int(np.argmax(np.maximum(self._lo - q, q - self._hi)))
            raise self.kinematics.reach_error(
                f"{self.name} (calibrated): pose at {np.round(T[:3, 3] * 1000, 1).tolist()} mm (world) is out of reach: "
                f"joint {j + 1} would need a reading of {q[j]:.4f}, outside [{self._lo[j]:.4f}, {self._hi[j]:.4f}] once its "
                f"calibrated offset is taken off."
            )
        self._q_goal = q_true
        self._c, self._p = q, np.clip(self._p, q - self._h, q + self._h)
        return q

    def reachable(self, T_world_tip: np.ndarray) -> bool:
        """Whether :meth:`command_for` can put the true tip at ``T_world_tip`` (4, 4): the
        corrected model's inverse kinematics within the joint limits, and the readings that
        command needs (the calibrated offsets taken off, the play either way) within them too.
        The nominal model's reach check misses the poses the offsets push out of a limit (a
        grasp chosen reachable was refused by the calibrated arm). No state changes."""
        try:
            q_true = self.kinematics.inverse(self._T_rcm_inv @ np.asarray(T_world_tip, float), None)
        except InputError:
            return False
        q = q_true - self._dq
        return bool(np.all(q - self._h >= self._lo - 1e-9) and np.all(q + self._h <= self._hi + 1e-9))

    def servo_pose(self, pose: Pose) -> None:
        """Command the pose the *true* tip should reach (calibrated world frame)."""
        q = self.command_for(pose.as_matrix())
        if self._servo_joints is not None:
            self._servo_joints(q)
        else:
            self.arm.servo_pose(Pose.from_matrix(self.kinematics.nominal_tip(q)))

    def servo_joints(self, q: np.ndarray) -> None:
        """Command joints (6,), encoder frame, as they are (no correction applies to joints)."""
        self._q_goal = None
        q = np.clip(np.asarray(q, float), self._lo, self._hi)
        self._c, self._p = q, np.clip(self._p, q - self._h, q + self._h)
        if self._servo_joints is None:
            self.arm.servo_pose(Pose.from_matrix(self.kinematics.nominal_tip(np.asarray(q, float))))
        else:
            self._servo_joints(q)

    # ------------------------------------------------------------------ jaw (unchanged)
    def jaw_angle(self) -> float:
        return self.arm.jaw_angle()

    def open_jaw(self) -> None:
        self.arm.open_jaw()

    def close_jaw(self) -> None:
        self.arm.close_jaw()


__all__ = ["ArmCorrection", "ArmKinematics", "CorrectedArm", "psm_kinematics"]
