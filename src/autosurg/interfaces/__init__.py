"""The hardware boundary: what the supervisor needs from an arm and from a depth camera.

These are structural protocols: the MuJoCo simulator implements them today, a ROS/CRTK
bridge to a real dVRK can implement them later, and the supervisor never knows which.
Frames: tool-tip poses are in the ``world`` frame (board centre, z up); ``T_world_camera``
maps camera coordinates to world coordinates. Units are SI.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from autosurg.world import Pose


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of an image of ``width`` x ``height`` pixels (focal lengths and
    principal point in pixels)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def matrix(self) -> np.ndarray:
        """The 3x3 camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class RGBDFrame:
    """One camera frame.

    Attributes
    ----------
    rgb : array, shape (H, W, 3), uint8
    depth : array, shape (H, W), float32, metres along the optical axis; 0 where no return
    timestamp : float, seconds (simulated or wall time, as the camera defines)
    """

    rgb: np.ndarray
    depth: np.ndarray
    timestamp: float


@runtime_checkable
class Arm(Protocol):
    """A patient-side manipulator seen from its tool tip."""

    name: str

    def measured_pose(self) -> Pose:
        """Tool-tip pose in the world frame."""
        ...

    def servo_pose(self, pose: Pose) -> None:
        """Command a tool-tip pose in the world frame (followed from the next control step).

        Raises
        ------
        autosurg.world.InputError
            when the pose is outside the arm's workspace or joint limits.
        """
        ...

    def jaw_angle(self) -> float:
        """Measured jaw opening angle (rad)."""
        ...

    def open_jaw(self) -> None:
        """Open the jaw (releases whatever it holds)."""
        ...

    def close_jaw(self) -> None:
        """Close the jaw (grasps a ring within the grasp tolerance)."""
        ...


@runtime_checkable
class JointArm(Arm, Protocol):
    """An :class:`Arm` that also reads and commands its joints (CRTK ``measured_js`` and
    ``servo_jp``): what a kinematic calibration and its correction need.

    Joints ``q`` (6,): outer yaw, outer pitch (rad), insertion (m), instrument roll, wrist
    pitch, wrist yaw (rad), in the arm's own (encoder) frame.
    """

    def measured_joints(self) -> np.ndarray:
        """Joint readings, shape (6,)."""
        ...

    def servo_joints(self, q: np.ndarray) -> None:
        """Command joints, shape (6,) (followed from the next control step; clipped to the
        joint limits)."""
        ...


@runtime_checkable
class Clock(Protocol):
    """The control loop's clock: ``time`` (s), the control period ``dt`` (s), and ``step()``
    to let one control cycle pass (on a simulator it advances the physics; on a robot it
    waits for the next cycle)."""

    dt: float

    @property
    def time(self) -> float: ...

    def step(self) -> None: ...


@runtime_checkable
class DepthCamera(Protocol):
    """An RGB-D camera with known intrinsics and extrinsics."""

    intrinsics: CameraIntrinsics
    T_world_camera: np.ndarray  # (4, 4)

    def capture(self) -> RGBDFrame | None:
        """The next frame, or None when a frame is dropped."""
        ...

    def point_cloud(self, frame: RGBDFrame) -> tuple[np.ndarray, np.ndarray]:
        """Points of a frame in the world frame.

        Returns
        -------
        points : array, shape (N, 3), metres, world frame (pixels without depth are left out)
        colours : array, shape (N, 3), float in [0, 1], RGB of each point
        """
        ...


# the D435 specification needs CameraIntrinsics: imported after it is defined
from .d435 import D435, D435Spec, look_at  # noqa: E402

__all__ = ["Arm", "CameraIntrinsics", "Clock", "D435", "D435Spec", "DepthCamera", "JointArm", "RGBDFrame", "look_at"]
