"""The instrument's jaws as bodies, and when they hold a ring (geometry only, no MuJoCo).

Jaws (our choice, an EndoWrist needle-driver-like grasper; the length is the dVRK tool-tip
offset of DESIGN.md): two boxes hinged on the wrist-yaw axis, each from
:data:`JAW_ROOT` to :data:`JAW_LENGTH` along the tool axis, :data:`JAW_WIDTH` along the
hinge (tool x) and :data:`JAW_THICKNESS` in the closing direction (tool y). Closed, their
inner faces meet on the tool axis; each opens by half the jaw angle.

When a closing grasp holds (:func:`pinch_holds`): both jaws touch the same ring, and at each
contact the line from the contact to the tube's axis lies within the friction cone of that
jaw's inner-face normal (angle below ``atan(mu)``, :data:`FRICTION_ANGLE`): only then does
squeezing hold the tube instead of pushing it out of the jaws. What follows from that
(:func:`grasp_tolerances`, for a tube of radius r lying across the jaws, the tool tip at the
tube's centre when exact):

* turn about the approach axis (the tube no longer along the hinge): the contacts move to
  the jaws' side edges and their normals turn with the tube, so ``|yaw| < atan(mu)``
  (31 deg for mu = 0.6) for a ring that cannot turn (held by the other arm); a ring free on
  the board is turned into the closing jaws by the first contact, which then holds up to
  about 45 deg (measured; not at 60 deg);
* tool too high (the tube's centre beyond the jaw ends by h): the jaw ends touch the tube at
  an angle asin(h / r) from their face normal, so ``h < r sin(atan(mu))`` (0.77 mm);
* tool too low: the jaws are stopped by the board when the tube lies on it: ``r`` (1.5 mm);
* sideways (closing direction): the open jaws must come down on both sides of the tube:
  the open jaw's end at ``L sin(a/2)`` from the axis and ``L (1 - cos(a/2))`` above the tip
  must clear the tube's half width there, ``e < L sin(a/2) - sqrt(r^2 - (L (1 - cos(a/2)))^2)``
  (2.1 mm for the 40 deg opening); the first jaw to touch then slides the ring until the
  other does;
* along the hinge and rotations about the tube's axis: no limit from the pinch (the tube
  continues, the section is round).

The decision is the simulator's (:meth:`autosurg.sim.world.SimWorld.step` runs it on MuJoCo's
contacts every control step while a jaw closes); the ring is then held by a weld, because a
frictional pinch of a 1.5 mm tube between two stiff position-servoed jaws is not stable in
MuJoCo's soft contacts (it creeps and squirts out, and a 0.34 g body yields to the stiff
jaws); from then on the jaw set-point stays at the angle where the tube stopped the jaws
(the measured jaw angle), and that arm's jaw-ring contacts with the held ring are off.
"""

from __future__ import annotations

import math

import numpy as np

from autosurg.world.scene import RING_TUBE_RADIUS

from .kinematics import JAW_LENGTH, PSM_DH

#: The instrument's shaft (a capsule along the insertion axis, ending 2 mm before the wrist
#: pitch axis) and its wrist (a sphere on the wrist pitch axis): radii (m). The geoms of
#: :func:`autosurg.sim.model.build_mjcf` take these; the ground truth's tool-peg distances
#: (:meth:`autosurg.sim.truth.GroundTruth.instrument_peg_distance`) measure those geoms.
SHAFT_RADIUS = 0.0042
WRIST_RADIUS = 0.0035
#: Length of the shaft that collides, up from its end (m; the rest stays above the scene),
#: and the gap between the shaft's end and the wrist pitch axis (m).
SHAFT_COLLISION_LENGTH = 0.10
SHAFT_END_GAP = 0.002
#: Jaw box extent along the tool axis starts this far beyond the hinge (m).
JAW_ROOT = 0.001
#: Jaw width along the hinge axis and thickness in the closing direction (m).
JAW_WIDTH = 0.002
JAW_THICKNESS = 0.0008
#: Jaw-ring friction coefficient (the rings' and the jaws' geom friction).
JAW_FRICTION = 0.6
#: Half-angle of the friction cone (rad): a contact normal within it of a jaw's face normal pinches.
FRICTION_ANGLE = math.atan(JAW_FRICTION)
#: Jaw angle of an open jaw (rad): the inner jaw clears a peg in the hole of a ring centred on it.
JAW_OPEN_ANGLE = math.radians(40.0)
JAW_CLOSED_ANGLE = 0.0
#: Jaw angle (rad) at which the inner faces touch a tube of radius r centred at the jaw ends:
#: 2 asin(r / L) (16.9 deg).
JAW_CONTACT_ANGLE = 2.0 * math.asin(RING_TUBE_RADIUS / JAW_LENGTH)
#: The ``ghost`` contact model (the simulator before the error model): jaws open to 60 deg,
#: a closing jaw passing 2 atan(r / L) holds a ring whose core circle is within 2.5 mm of
#: the tool tip, and stops there.
GHOST_OPEN_ANGLE = math.radians(60.0)
GHOST_CONTACT_ANGLE = 2.0 * math.atan(RING_TUBE_RADIUS / JAW_LENGTH)
GHOST_GRASP_TOLERANCE = 0.0025


def contact_jaw_angle(depth: float, r: float = RING_TUBE_RADIUS, length: float = JAW_LENGTH) -> float:
    """Jaw angle (rad) at which both jaws touch a tube of radius ``r`` centred on the tool axis
    at ``depth`` (m) from the hinge: the faces at ``2 asin(r / depth)`` while the face point
    nearest the tube lies on the jaw, else the jaw ends' corners (0 when the tube is out of
    their reach)."""
    if depth <= math.hypot(length, r):  # the face's point nearest the centre lies on the jaw
        return 2.0 * math.asin(min(1.0, r / depth))
    if depth - length >= r:
        return 0.0
    # the end corner (L sin a, L cos a) at distance r from the centre (0, depth)
    c = (length**2 + depth**2 - r**2) / (2 * length * depth)
    return 2.0 * math.acos(min(1.0, c))


def grasp_tolerances(
    r: float = RING_TUBE_RADIUS,
    length: float = JAW_LENGTH,
    open_angle: float = JAW_OPEN_ANGLE,
    friction_angle: float = FRICTION_ANGLE,
) -> dict[str, float]:
    """The grasp tolerances that follow from the jaw geometry (see the module docstring):
    ``yaw_rad``, ``above_m`` (tool too high), ``below_m`` (too low, board), ``lateral_m``."""
    lift = length * (1.0 - math.cos(open_angle / 2))
    half_width = math.sqrt(max(r * r - lift * lift, 0.0))
    return {
        "yaw_rad": friction_angle,
        "above_m": r * math.sin(friction_angle),
        "below_m": r,
        "lateral_m": length * math.sin(open_angle / 2) - half_width,
    }


def contact_angle_to_face(
    contact: np.ndarray, axis_a: np.ndarray, axis_b: np.ndarray, face_normal: np.ndarray
) -> float:
    """Angle (rad) between a jaw's inner-face normal (3,) and the direction from a contact
    point (3,) to the nearest point of the tube's axis segment [axis_a, axis_b] (each (3,))."""
    d = axis_b - axis_a
    t = float(np.clip(np.dot(contact - axis_a, d) / max(float(d @ d), 1e-18), 0.0, 1.0))
    to_axis = axis_a + t * d - contact
    n = float(np.linalg.norm(to_axis))
    if n < 1e-12:
        return 0.0
    return float(math.acos(float(np.clip(np.dot(to_axis / n, face_normal), -1.0, 1.0))))


def pinch_holds(angles_a: list[float], angles_b: list[float], friction_angle: float = FRICTION_ANGLE) -> bool:
    """True when both jaws touch the tube (each list non-empty: one angle of
    :func:`contact_angle_to_face` per contact of that jaw) and each jaw has a contact within
    the friction cone."""
    return bool(angles_a) and bool(angles_b) and min(angles_a) < friction_angle and min(angles_b) < friction_angle


__all__ = [
    "FRICTION_ANGLE",
    "GHOST_CONTACT_ANGLE",
    "GHOST_GRASP_TOLERANCE",
    "GHOST_OPEN_ANGLE",
    "JAW_CLOSED_ANGLE",
    "JAW_CONTACT_ANGLE",
    "JAW_FRICTION",
    "JAW_OPEN_ANGLE",
    "JAW_ROOT",
    "JAW_THICKNESS",
    "JAW_WIDTH",
    "contact_angle_to_face",
    "contact_jaw_angle",
    "grasp_tolerances",
    "pinch_holds",
]


def shaft_and_wrist(frames: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where the colliding shaft and the wrist sphere are for the PSM frames ``frames``
    (7, 4, 4) of :func:`autosurg.sim.kinematics.fk_frames` (any common base frame): the
    shaft capsule's axis from its lower end (3,) to its upper end (3,) (radius
    :data:`SHAFT_RADIUS`) and the wrist sphere's centre (3,) (radius :data:`WRIST_RADIUS`).
    The MuJoCo model (:func:`autosurg.sim.model.build_mjcf`) places its geoms the same way:
    the shaft along the insertion axis (frame 3's z), the wrist on the pitch axis (frame 5)."""
    F3 = frames[2]
    end = PSM_DH[3][3] - SHAFT_END_GAP
    low = F3[:3, :3] @ np.array([0.0, 0.0, end]) + F3[:3, 3]
    high = F3[:3, :3] @ np.array([0.0, 0.0, end - SHAFT_COLLISION_LENGTH]) + F3[:3, 3]
    return low, high, frames[4][:3, 3].copy()
