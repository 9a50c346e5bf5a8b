"""A simulated PSM behind the :class:`autosurg.interfaces.Arm` protocol."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from autosurg.world import Pose

from .instrument import JAW_CLOSED_ANGLE

if TYPE_CHECKING:
    from .world import SimWorld


class SimArm:
    """One PSM of a :class:`SimWorld` (implements :class:`autosurg.interfaces.Arm`).

    Poses are tool-tip poses in the world frame (tool z = approach direction, tool x = jaw
    hinge). Commands take effect from the next control step of the world; the world's
    ``step`` advances time. :meth:`servo_pose` solves inverse kinematics of the *nominal*
    model at once (seeded with the current goal, so tracking stays on one branch) and raises
    :class:`autosurg.sim.kinematics.IKError` (an ``InputError``) for a pose out of reach;
    the joints then move towards the solution within the joint speed limits. Like a real
    robot, the arm knows only its readings: with an error model the tool lands off the
    commanded pose by the hidden kinematic error, and :meth:`measured_pose` reports what the
    readings say, not the truth (which is :meth:`SimWorld.tool_tip`).
    """

    def __init__(self, world: SimWorld, name: str) -> None:
        self.name = name
        self._world = world
        self._state = world.arms_state[name]

    def measured_pose(self) -> Pose:
        """Tool-tip pose (world frame) the robot believes: nominal forward kinematics of the
        joint readings."""
        return Pose.from_matrix(self._state.kin.forward(self._world.measured_joints(self.name)))

    def measured_joints(self) -> np.ndarray:
        """Joint readings, shape (6,) (rad, and m for the insertion)."""
        return self._world.measured_joints(self.name)

    def servo_pose(self, pose: Pose) -> None:
        """Command a tool-tip pose in the world frame."""
        self._state.q_goal = self._state.kin.inverse_pose(pose, q_seed=self._state.q_goal)

    def servo_joints(self, q: np.ndarray) -> None:
        """Command joints, shape (6,), clipped to the joint limits."""
        from .kinematics import JOINT_LIMITS

        self._state.q_goal = np.clip(np.asarray(q, float), JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1])

    def goal_pose(self) -> Pose:
        """Tool-tip pose of the last command (where the arm is going)."""
        return Pose.from_matrix(self._state.kin.forward(self._state.q_goal))

    def jaw_angle(self) -> float:
        """Measured jaw opening (rad): ~0 closed on nothing; on a ring, where the jaws stopped
        on the tube (about JAW_CONTACT_ANGLE when it sits at the jaw ends)."""
        return self._world.jaw_angle(self.name)

    def open_jaw(self) -> None:
        """Open the jaw (40 deg; 60 deg with the ghost contact model); a held ring is released
        at once."""
        self._state.jaw_goal = self._world.jaw_open_angle
        self._state.closing = False

    def close_jaw(self) -> None:
        """Close the jaw; it holds a ring when both jaws come to pinch its tube (see
        :mod:`autosurg.sim.instrument` for the condition and the tolerances it implies)."""
        self._state.jaw_goal = JAW_CLOSED_ANGLE
        self._state.closing = True

    def holding(self) -> str | None:
        """Ground truth: the ring in this arm's jaws, or None (not part of the protocol)."""
        return self._state.holding


__all__ = ["SimArm"]
