"""A simulated PSM behind the :class:`autosurg.interfaces.Arm` protocol."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from autosurg.world import Pose

from .world import JAW_CLOSED_ANGLE, JAW_OPEN_ANGLE

if TYPE_CHECKING:
    from .world import SimWorld


class SimArm:
    """One PSM of a :class:`SimWorld` (implements :class:`autosurg.interfaces.Arm`).

    Poses are tool-tip poses in the world frame (tool z = approach direction, tool x = jaw
    hinge). Commands take effect from the next control step of the world; the world's
    ``step`` advances time. :meth:`servo_pose` solves inverse kinematics at once (seeded with
    the current goal, so tracking stays on one branch) and raises
    :class:`autosurg.sim.kinematics.IKError` (an ``InputError``) for a pose out of reach;
    the joints then move towards the solution within the joint speed limits.
    """

    def __init__(self, world: "SimWorld", name: str) -> None:
        self.name = name
        self._world = world
        self._state = world.arms_state[name]

    def measured_pose(self) -> Pose:
        """Tool-tip pose (world frame) of the measured joints."""
        return Pose.from_matrix(self._state.kin.forward(self._world.measured_joints(self.name)))

    def measured_joints(self) -> np.ndarray:
        """Measured joints, shape (6,) (rad, and m for the insertion)."""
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
        """Measured jaw opening (rad): ~0 closed on nothing, ~JAW_CONTACT_ANGLE on a ring."""
        return self._world.jaw_angle(self.name)

    def open_jaw(self) -> None:
        """Open the jaw to JAW_OPEN_ANGLE; a held ring is released at once."""
        self._state.jaw_goal = JAW_OPEN_ANGLE
        self._state.closing = False

    def close_jaw(self) -> None:
        """Close the jaw; it grasps a ring whose core circle is within GRASP_TOLERANCE of the
        tool tip when the closing jaws reach the tube (only if the jaw was open)."""
        self._state.jaw_goal = JAW_CLOSED_ANGLE
        self._state.closing = True

    def holding(self) -> str | None:
        """Ground truth: the ring in this arm's jaws, or None (not part of the protocol)."""
        return self._state.holding


__all__ = ["SimArm"]
