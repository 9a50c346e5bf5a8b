"""Simulated dVRK peg-and-ring world (MuJoCo) behind :mod:`autosurg.interfaces`.

Notation: world frame (board centre, z up, board top at z = 0), SI units, quaternions
(w, x, y, z). PSM joints ``q`` (6,) follow the modified-DH table of DESIGN.md
(:mod:`.kinematics`, usable without MuJoCo). Tool-tip frame: z = approach, x = jaw hinge.
``T_world_camera`` uses the OpenCV optical frame (x right, y down, z forward).

* :mod:`.kinematics` — FK, Jacobian, IK within joint limits, :class:`IKError`;
* :mod:`.layout` — RCM and camera placement, task poses, scenario realisability;
* :mod:`.model` — the MJCF built from a scenario, physical parameters;
* :mod:`.world` — :class:`SimWorld`: stepping, readings, disturbances (the fault
  injector's API); :mod:`.truth` its ground-truth queries;
* :mod:`.realism` — the error model's profiles (:class:`RealismProfile`, :func:`load_realism`);
  :mod:`.errors` draws an episode's hidden errors, :mod:`.readings` turns them into joint
  readings (offsets, backlash, noise);
* :mod:`.instrument`, :mod:`.grasp` — the jaws as bodies, when a pinch holds, the grasp
  logic; :mod:`.pusher` — pushes by contact;
* :mod:`.arm`, :mod:`.camera` — :class:`SimArm` (``Arm``), :class:`SimCamera` (``DepthCamera``,
  the D435 of :data:`autosurg.interfaces.D435`); :mod:`.stereo` its depth and colour errors;
* :mod:`.faults` — seeded, scheduled fault injection.
"""

import os

# offscreen rendering needs EGL here (osmesa and glfw do not work): MuJoCo reads this at import
os.environ.setdefault("MUJOCO_GL", "egl")

from .arm import SimArm
from .clock import SimClock
from .faults import Fault, FaultInjector
from .kinematics import IKError, PSMKinematics, forward_kinematics, inverse_kinematics, jacobian
from .layout import SceneLayout, realisability_problems, ring_grasp_pose, tool_down_pose
from .model import PhysicsParams, build_mjcf
from .realism import PROFILES, RealismProfile, load_realism
from .world import SimWorld

__all__ = [
    "SimClock",
    "Fault",
    "FaultInjector",
    "IKError",
    "PROFILES",
    "PSMKinematics",
    "PhysicsParams",
    "RealismProfile",
    "SceneLayout",
    "SimArm",
    "SimWorld",
    "build_mjcf",
    "forward_kinematics",
    "inverse_kinematics",
    "jacobian",
    "load_realism",
    "realisability_problems",
    "ring_grasp_pose",
    "tool_down_pose",
]


def __getattr__(name: str) -> type:
    # the camera pulls in the renderer: import it only when asked for
    if name in ("SimCamera", "DepthNoise"):
        from . import camera

        return getattr(camera, name)
    raise AttributeError(name)
