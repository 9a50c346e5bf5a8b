"""Where the robot stands: RCMs of PSM1/PSM2, the endoscope camera, and task poses.

Our own choice (not from a source), made so that every built-in scenario is realisable:

* PSM1's RCM is at (-0.09, 0, 0.11) m, PSM2's at (+0.09, 0, 0.11) m, both RCM frames
  aligned with the world frame, so at q = 0 each shaft points straight down and the outer
  yaw tilts it along x, the outer pitch along -y. From there the tool reaches its whole half
  of the board, the peg tops, 10 mm above them, and the hand-over point with the tool
  pointing down (shaft at most ~52 deg from vertical, wrist bends within +-80 deg).
* The camera (a D435 on the endoscope arm) is at (0, -0.07, 0.19) m looking at the board
  centre, ~0.2 m away; OpenCV optical frame (x right, y down, z forward).

Task poses (world frame): a ring lying flat is grasped at a point of its core circle with
the tool pointing down (tool z = -world z) and the jaw hinge (tool x) along the ring's
tangent, so the jaws pinch the tube.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from autosurg.interfaces import D435, CameraIntrinsics, look_at
from autosurg.world import ARMS, Scenario
from autosurg.world.scene import CENTRE_LINE_MARGIN, HANDOVER_POINT, PEG_HEIGHT, RING_MAJOR_RADIUS, RING_TUBE_RADIUS

from .kinematics import IKError, PSMKinematics

#: Tool-tip positions of the arms' "in hand" ring holds and the grasp sample count.
GRASP_ANGLES = 8
#: Clearance of a carried ring above a peg top when placing or extracting (m).
PEG_CLEARANCE = 0.01


def translation(p: ArrayLike) -> np.ndarray:
    """Homogeneous translation, shape (4, 4)."""
    T = np.eye(4)
    T[:3, 3] = p
    return T


def d435_intrinsics() -> CameraIntrinsics:
    """The camera's colour stream, 640x480 at 615 px (:data:`autosurg.interfaces.D435`)."""
    return D435.colour


@dataclass(frozen=True)
class SceneLayout:
    """Fixed placement of the arms and the camera in the world frame.

    Attributes
    ----------
    T_world_rcm : dict arm -> array, shape (4, 4)
    T_world_camera : array, shape (4, 4), OpenCV optical frame
    intrinsics : CameraIntrinsics
    """

    T_world_rcm: dict[str, np.ndarray] = field(
        default_factory=lambda: {"psm1": translation([-0.09, 0.0, 0.11]), "psm2": translation([0.09, 0.0, 0.11])}
    )
    T_world_camera: np.ndarray = field(default_factory=lambda: look_at([0.0, -0.07, 0.19], [0.0, 0.0, 0.0]))
    intrinsics: CameraIntrinsics = field(default_factory=d435_intrinsics)

    def kinematics(self, arm: str) -> PSMKinematics:
        """World-frame kinematics of ``arm``."""
        return PSMKinematics(arm, self.T_world_rcm[arm])


# --------------------------------------------------------------------------- task poses
def ring_grasp_pose(centre: ArrayLike, angle: float, normal: ArrayLike = (0.0, 0.0, 1.0)) -> np.ndarray:
    """Tool-tip transform ``T_world_tip``, shape (4, 4), grasping a ring's tube.

    Parameters
    ----------
    centre : array, shape (3,), ring centre, world frame
    angle : float, rad, where on the core circle (measured in the ring plane from the
        direction of world x projected on it)
    normal : array, shape (3,), ring plane normal; the tool approaches along -normal
    """
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    e1 = np.array([1.0, 0.0, 0.0]) - n[0] * n
    if np.linalg.norm(e1) < 1e-6:
        e1 = np.array([0.0, 1.0, 0.0]) - n[1] * n
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    radial = np.cos(angle) * e1 + np.sin(angle) * e2
    tangent = -np.sin(angle) * e1 + np.cos(angle) * e2
    z = -n
    x = tangent
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = np.asarray(centre, float) + RING_MAJOR_RADIUS * radial
    return T


def tool_down_pose(position: ArrayLike, yaw: float = 0.0) -> np.ndarray:
    """Tool pointing down at ``position``, shape (3,), jaw hinge at angle ``yaw`` from world x."""
    T = np.eye(4)
    x = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    z = np.array([0.0, 0.0, -1.0])
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = position
    return T


def arms_serving(scenario: Scenario, x: float) -> tuple[str, ...]:
    """Arms that serve a board point at ``x``: its side's arm, both near the centre line."""
    if abs(x) <= CENTRE_LINE_MARGIN:
        return tuple(ARMS)
    side = "left" if x < 0 else "right"
    return (scenario.arm_for_side(side),)


def _ring_task_poses(centre_xy: tuple[float, float], on_peg: bool) -> list[tuple[str, np.ndarray]]:
    poses = []
    for k in range(GRASP_ANGLES):
        a = 2 * np.pi * k / GRASP_ANGLES
        c = np.array([centre_xy[0], centre_xy[1], RING_TUBE_RADIUS])
        poses.append((f"grasp at {np.degrees(a):.0f} deg", ring_grasp_pose(c, a)))
        if on_peg:
            lifted = c + [0.0, 0.0, PEG_HEIGHT + PEG_CLEARANCE]
            poses.append((f"extraction lift at {np.degrees(a):.0f} deg", ring_grasp_pose(lifted, a)))
    return poses


def _peg_task_poses(peg_xy: tuple[float, float]) -> list[tuple[str, np.ndarray]]:
    c = np.array([peg_xy[0], peg_xy[1], PEG_HEIGHT + PEG_CLEARANCE])
    return [
        (f"placing hold at {360 * k / GRASP_ANGLES:.0f} deg", ring_grasp_pose(c, 2 * np.pi * k / GRASP_ANGLES))
        for k in range(GRASP_ANGLES)
    ]


def handover_poses(arm: str) -> list[tuple[str, np.ndarray]]:
    """Hand-over holds: the ring centred on HANDOVER_POINT, each arm at its own side of it
    (psm1 at -x, psm2 at +x) and, for the receiving grasp, the opposite side too."""
    c = np.asarray(HANDOVER_POINT, float)
    own = np.pi if arm == ARMS[0] else 0.0
    return [
        ("hand-over hold", ring_grasp_pose(c, own)),
        ("hand-over receive", ring_grasp_pose(c, own + np.pi / 2)),
        ("hand-over receive", ring_grasp_pose(c, own - np.pi / 2)),
        ("hand-over point", tool_down_pose(c)),
    ]


def realisability_problems(scenario: Scenario, layout: SceneLayout | None = None) -> list[str]:
    """Reachability problems of a scenario, one sentence each (empty when realisable).

    Checks, by inverse kinematics within the joint limits: every ring's grasp poses (and
    extraction lift when on a peg) and every peg's placing holds by the arm(s) serving its
    side, each arm's home with the tool down, and the hand-over holds by both arms.
    """
    layout = layout or SceneLayout()
    kin = {a: layout.kinematics(a) for a in ARMS}
    problems: list[str] = []

    def check(arm: str, what: str, T: np.ndarray) -> None:
        try:
            kin[arm].inverse(T, any_solution=True)
        except IKError as exc:
            problems.append(f"{what}: {exc}")

    for colour, ring in scenario.rings.items():
        xy = scenario.ring_position(colour)
        if xy is None:
            continue
        for arm in arms_serving(scenario, xy[0]):
            for label, T in _ring_task_poses(xy, ring.peg is not None):
                check(arm, f"ring {colour} ({label}) by {arm}", T)
    for peg, xy in scenario.pegs.items():
        for arm in arms_serving(scenario, xy[0]):
            for label, T in _peg_task_poses(xy):
                check(arm, f"peg {peg} ({label}) by {arm}", T)
    for arm in ARMS:
        check(arm, f"home of {arm}", tool_down_pose(np.asarray(scenario.homes[arm])))
        for label, T in handover_poses(arm):
            check(arm, f"{label} by {arm}", T)
    return problems


__all__ = [
    "GRASP_ANGLES",
    "PEG_CLEARANCE",
    "SceneLayout",
    "arms_serving",
    "d435_intrinsics",
    "handover_poses",
    "look_at",
    "realisability_problems",
    "ring_grasp_pose",
    "tool_down_pose",
    "translation",
]
