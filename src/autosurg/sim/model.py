"""The MuJoCo model of the peg-and-ring scene, built in code from a :class:`Scenario`.

Physical parameters (documented in README "Simulator"; our choice unless stated):

* integration: timestep 1 ms, implicit-fast integrator, elliptic friction cones,
  impratio 10, contacts condim 4 (sliding + torsional friction), solref (0.002, 1) — the
  settings DESIGN.md measured for a ring sliding down a 2 mm peg;
* board: 0.20 x 0.14 x 0.01 m box, top at z = 0, on a table plane at z = -0.01 m;
* pegs: cylinders, radius 2 mm, height 25 mm, static;
* rings: tori of major radius 7 mm and tube radius 1.5 mm as 16 capsules (chords of the
  core circle) on one free body, silicone density 1100 kg/m^3 (about 0.34 g), friction 0.6;
  ring-peg contacts use condim 4 (the pegs' value: a contact takes the larger condim),
  ring-board and ring-ring contacts condim 3, and only every other capsule touches the
  board (half the contacts at the same support) — both for speed;
* PSMs: a chain of bodies whose frames are the modified-DH frames of
  :mod:`autosurg.sim.kinematics` (so MuJoCo joint positions are the DH joint values; with
  hidden joint offsets, the true joint values), position-servoed joints (stiff PD with a
  large rotor inertia, so a ring's weight does not move them), jaws as two boxes hinged on
  the wrist-yaw axis (:mod:`autosurg.sim.instrument`);
* instrument contacts: the lowest 0.10 m of the shaft (capsule, r 4.2 mm), the wrist
  (sphere, r 3.5 mm) and the jaws collide with pegs, rings and the board (not with each
  other or the other arm); collision bits: rings 1 (and 2 for the board), board 2,
  shaft and wrist 4, the pusher 8, jaws 16 (pegs, board); jaw-ring contacts are explicit
  ``<pair>`` elements (one per jaw and ring capsule), which the world switches off while
  that arm holds that ring (the weld holds it; the jaws stay where the tube stopped them)
  and while a ring slips through the jaws;
* grasping: one weld equality per (arm, ring), inactive until the jaws pinch the tube
  (:func:`autosurg.sim.instrument.pinch_holds`), relative pose taken at that moment;
* pusher: a kinematic (mocap) rod of radius 2 mm that touches only rings, parked out of
  view; the ``push`` fault moves it into a ring (not rendered: it stands for a disturbance
  from outside the scene);
* cameras: the endoscope's D435 (:data:`autosurg.interfaces.D435`): ``endoscope`` is the
  colour camera, ``endoscope_depth`` the depth sensor (left imager, 14.6 mm along the
  colour camera's +x), MuJoCo convention (looks along -z, y up) derived from the OpenCV
  ``T_world_camera`` of the layout;
* calibration targets (optional, ``build_mjcf(..., calibration_target="psm1")``, or a tuple
  of arms for one target on each): four
  spheres of radius :data:`CALIBRATION_SPHERE_RADIUS` in the ring colours, rigidly fixed to
  the arm's last link at the offsets :data:`CALIBRATION_TARGET_SPHERES` given in the
  tool-tip frame (z = approach), on thin grey struts from the wrist. They sit 12-26 mm
  behind the tip and 14 mm off the tool axis (clear of the shaft and jaws for wrist bends
  up to ~35 deg), three in one plane and one 14 mm out of it. Visual only (the arm
  class: no contacts with rings, pegs or the board), rendered by the camera (group 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from autosurg.interfaces import D435
from autosurg.world import ARMS, COLOUR_RGB, RING_COLOURS, Scenario, matrix_to_quaternion
from autosurg.world.scene import BOARD_SIZE, PEG_HEIGHT, PEG_RADIUS, RING_MAJOR_RADIUS, RING_TUBE_RADIUS

from .instrument import (
    JAW_FRICTION,
    JAW_ROOT,
    JAW_THICKNESS,
    JAW_WIDTH,
    SHAFT_COLLISION_LENGTH,
    SHAFT_END_GAP,
    SHAFT_RADIUS,
    WRIST_RADIUS,
)
from .kinematics import JAW_LENGTH, JAW_LIMITS, JOINT_LIMITS, PSM_DH, TOOL_ROTATION
from .layout import SceneLayout

#: Capsules per ring.
RING_SEGMENTS = 16
#: Tessellation of the rendered capsules, spheres and cylinders (MuJoCo's ``visual/quality``,
#: its defaults): slices around the axis (the 1.5 mm ring tube's facets stay within 9 um of
#: the true surface), stacks along it. Software rendering (Mesa's llvmpipe) is bound by
#: vertex processing here: 8 stacks make a camera frame about 23 % cheaper (two passes,
#: 44 -> 34 ms of CPU) and move the surface by at most 29 um on the capsules' end caps, but
#: in ``autosurg bench realism --episodes 10 --profiles dvrk --seed 5`` the rings seen in
#: part were detected in 86 of 120 trials against 101 of 123 with 16, and first grasps
#: succeeded 16 of 18 times against 17: not shown harmless, so the default stays.
RENDER_SLICES = 28
RENDER_STACKS = 16
#: Where hidden rings wait, off the board and out of the camera's view (world frame, m).
PARKING_Y = 0.35
#: Geom group the camera does not render (occluded rings are moved there).
HIDDEN_GROUP = 5
#: Table top height (m).
TABLE_Z = -0.01
#: Calibration target: sphere colour -> centre in the tool-tip frame (m; z = approach, x =
#: jaw hinge). Three spheres at 12 mm behind the tip, 120 deg apart at 14 mm from the tool
#: axis, the yellow one 26 mm behind the tip: non-coplanar, all pairwise distances distinct
#: enough (>= 15 mm) that no sphere can stand in for another.
CALIBRATION_TARGET_SPHERES: dict[str, tuple[float, float, float]] = {
    "red": (0.014, 0.0, -0.012),
    "green": (-0.007, 0.012124, -0.012),
    "blue": (-0.007, -0.012124, -0.012),
    "yellow": (0.0, 0.014, -0.026),
}
#: Radius of the calibration spheres (m).
CALIBRATION_SPHERE_RADIUS = 0.003
#: Radius (m) of the drawn clevis between the wrist axes (visual only: the wrist sphere and the
#: jaws are the bodies that collide).
CLEVIS_RADIUS = 0.0022
#: Collision bits: rings, board, instruments (shaft, wrist), pusher, jaws (jaw-ring contacts
#: are explicit pairs instead, so that they can be switched off per arm and ring).
BIT_RING, BIT_BOARD, BIT_TOOL, BIT_PUSHER, BIT_JAW = 1, 2, 4, 8, 16
#: ``pair_margin`` of a jaw-ring pair that is switched off (m: never within reach).
PAIR_OFF_MARGIN = -1.0
#: Where the pusher waits (world, m): off the board, out of the camera's view.
PUSHER_PARK = (0.0, 0.6, 0.2)
#: Pusher rod radius and half-length (m).
PUSHER_RADIUS, PUSHER_HALF_LENGTH = 0.002, 0.004


@dataclass(frozen=True)
class PhysicsParams:
    """Tunable physical parameters (defaults as in the module docstring)."""

    timestep: float = 0.001
    impratio: float = 10.0
    solref: tuple[float, float] = (0.002, 1.0)
    ring_density: float = 1100.0
    ring_friction: float = 0.6
    #: PD natural frequency of the joint servos (Hz) and rotor inertia (kg m^2, or kg).
    servo_hz: float = 20.0
    armature: float = 0.05
    weld_solref: tuple[float, float] = (0.004, 1.0)


def _f(v: ArrayLike) -> str:
    """Numbers of ``v`` (any shape) as MJCF attribute text, 9 significant digits."""
    return " ".join(f"{float(x):.9g}" for x in np.ravel(v))


def _mdh_fixed(alpha: float, a: float, theta: float, d: float) -> tuple[np.ndarray, np.ndarray]:
    """pos, quat (w,x,y,z) of RotX(alpha) TransX(a) RotZ(theta) TransZ(d)."""
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    T = np.array([[ct, -st, 0, a], [st * ca, ct * ca, -sa, -sa * d], [st * sa, ct * sa, ca, ca * d], [0, 0, 0, 1.0]])
    return T[:3, 3], matrix_to_quaternion(T[:3, :3])


def ring_capsules() -> list[tuple[np.ndarray, np.ndarray]]:
    """End points of the ring's capsules in the ring frame (ring plane z = 0), metres."""
    ang = 2 * np.pi * np.arange(RING_SEGMENTS + 1) / RING_SEGMENTS
    pts = np.column_stack([RING_MAJOR_RADIUS * np.cos(ang), RING_MAJOR_RADIUS * np.sin(ang), np.zeros_like(ang)])
    return [(pts[i], pts[i + 1]) for i in range(RING_SEGMENTS)]


def _ring_body(colour: str, pos: np.ndarray, quat: np.ndarray, p: PhysicsParams) -> str:
    rgba = _f([*COLOUR_RGB[colour], 1.0])
    # every other capsule touches the board (contype bit 2): half the ring-board contacts,
    # the same support (the vertex spheres are shared), about twice the speed
    geoms = "\n".join(
        f'      <geom name="ring_{colour}_{i}" class="ring" fromto="{_f(a)} {_f(b)}" rgba="{rgba}"'
        f' contype="{3 if i % 2 == 0 else 1}" conaffinity="{BIT_RING | BIT_TOOL | BIT_PUSHER}"/>'
        for i, (a, b) in enumerate(ring_capsules())
    )
    return (
        f'    <body name="ring_{colour}" pos="{_f(pos)}" quat="{_f(quat)}">\n'
        f'      <freejoint name="ring_{colour}"/>\n{geoms}\n    </body>'
    )


def _calibration_target(arm: str, ind: str) -> list[str]:
    """A body on the tool-tip frame (inside link6) holding the four target spheres and struts."""
    tip = TOOL_ROTATION[:, 2] * JAW_LENGTH
    out = [f'{ind}<body name="{arm}_calib_target" pos="{_f(tip)}" quat="{_f(matrix_to_quaternion(TOOL_ROTATION))}">']
    wrist = np.array([0.0, 0.0, -JAW_LENGTH])  # link6's origin (the wrist-yaw axis) in the tip frame
    for colour, c in CALIBRATION_TARGET_SPHERES.items():
        rgba = _f([*COLOUR_RGB[colour], 1.0])
        out.append(
            f'{ind}  <geom name="{arm}_calib_{colour}" class="arm" type="sphere" size="{CALIBRATION_SPHERE_RADIUS}" pos="{_f(c)}" rgba="{rgba}"/>'
        )
        # strut stops short of the sphere so no strut point lies on the sphere's surface
        centre = np.asarray(c)
        end = centre - (centre - wrist) / np.linalg.norm(centre - wrist) * (CALIBRATION_SPHERE_RADIUS * 0.9)
        out.append(
            f'{ind}  <geom class="arm" type="capsule" fromto="{_f(wrist)} {_f(end)}" size="0.0006" rgba="0.4 0.4 0.42 1"/>'
        )
    out.append(f"{ind}</body>")
    return out


def _psm_chain(
    arm: str,
    T_world_rcm: np.ndarray,
    p: PhysicsParams,
    calibration_target: bool = False,
    joint_offsets: np.ndarray | None = None,
) -> str:
    """Nested bodies psm?_link1..6 on DH frames, with a tool-tip site, two jaws and
    optionally the calibration target; joint ranges are the limits shifted by the hidden
    ``joint_offsets`` (6,) (the limits hold for the readings)."""
    limits = JOINT_LIMITS + (np.zeros(6) if joint_offsets is None else np.asarray(joint_offsets))[:, None]
    pos, quat = T_world_rcm[:3, 3], matrix_to_quaternion(T_world_rcm[:3, :3])
    out = [f'    <body name="{arm}_rcm" pos="{_f(pos)}" quat="{_f(quat)}">']
    # cannula and instrument body behind the RCM (visual only)
    out.append('      <geom class="arm" type="cylinder" size="0.004 0.03" pos="0 0 0.03" rgba="0.3 0.3 0.32 1"/>')
    depth = 3
    for i, (kind, alpha, a, const, offset) in enumerate(PSM_DH):
        if kind == "R":
            bpos, bquat = _mdh_fixed(alpha, a, offset, const)
            joint = f'<joint name="{arm}_j{i + 1}" type="hinge" axis="0 0 1" range="{_f(limits[i])}" class="servo"/>'
        else:
            bpos, bquat = _mdh_fixed(alpha, a, const, offset)
            joint = f'<joint name="{arm}_j{i + 1}" type="slide" axis="0 0 1" range="{_f(limits[i])}" class="servo"/>'
        ind = " " * (2 * depth)
        out.append(f'{ind}<body name="{arm}_link{i + 1}" pos="{_f(bpos)}" quat="{_f(bquat)}" gravcomp="1">')
        out.append(f'{ind}  <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>')
        out.append(f"{ind}  {joint}")
        if i == 2:
            # shaft along link3's z (the insertion axis), ending 2 mm before the wrist: the
            # lowest SHAFT_COLLISION_LENGTH collides, the part up to 0.45 m behind is visual
            end = PSM_DH[3][3] - SHAFT_END_GAP
            mid = end - SHAFT_COLLISION_LENGTH
            out.append(
                f'{ind}  <geom class="arm" type="capsule" fromto="0 0 -0.45 0 0 {mid:.6f}" size="{SHAFT_RADIUS}" rgba="0.75 0.75 0.78 1"/>'
            )
            out.append(
                f'{ind}  <geom name="{arm}_shaft" class="tool" type="capsule" fromto="0 0 {mid:.6f} 0 0 {end:.6f}" size="{SHAFT_RADIUS}" rgba="0.75 0.75 0.78 1"/>'
            )
        if i == 4:
            out.append(
                f'{ind}  <geom name="{arm}_wrist" class="tool" type="sphere" size="{WRIST_RADIUS}" rgba="0.35 0.35 0.38 1"/>'
            )
            # the clevis from the wrist-pitch to the wrist-yaw axis (link6's origin, a6 along
            # link5's x), drawn only: without it the jaws float 9 mm off the shaft's end
            a6 = PSM_DH[5][2]
            out.append(
                f'{ind}  <geom class="arm" type="capsule" fromto="0 0 0 {a6:.6f} 0 0" size="{CLEVIS_RADIUS}" rgba="0.35 0.35 0.38 1"/>'
            )
        depth += 1
    ind = " " * (2 * depth)
    tip = TOOL_ROTATION[:, 2] * JAW_LENGTH
    out.append(
        f'{ind}<site name="{arm}_tip" pos="{_f(tip)}" quat="{_f(matrix_to_quaternion(TOOL_ROTATION))}" size="0.001"/>'
    )
    # jaws: hinged on z6 (the wrist-yaw axis), each opening by half the jaw angle; in link6's
    # frame the tool axis is +y and the hinge -z: jaw a turns towards -x (tool +y) and lies on
    # that side of its inner face (x = 0 when closed), jaw b mirrors it
    for side, sign in (("a", 1.0), ("b", -1.0)):
        out.append(f'{ind}<body name="{arm}_jaw_{side}" gravcomp="1">')
        out.append(f'{ind}  <inertial pos="0 0 0" mass="0.002" diaginertia="1e-7 1e-7 1e-7"/>')
        lo, hi = (JAW_LIMITS[0] / 2, JAW_LIMITS[1] / 2) if sign > 0 else (-JAW_LIMITS[1] / 2, -JAW_LIMITS[0] / 2)
        out.append(
            f'{ind}  <joint name="{arm}_jaw_{side}" type="hinge" axis="0 0 1" range="{lo:.6f} {hi:.6f}" class="jaw"/>'
        )
        centre = [-sign * JAW_THICKNESS / 2, (JAW_ROOT + JAW_LENGTH) / 2, 0.0]
        size = [JAW_THICKNESS / 2, (JAW_LENGTH - JAW_ROOT) / 2, JAW_WIDTH / 2]
        out.append(
            f'{ind}  <geom name="{arm}_jaw_{side}" class="jaw_geom" type="box" pos="{_f(centre)}" size="{_f(size)}" rgba="0.55 0.55 0.6 1"/>'
        )
        out.append(f"{ind}</body>")
    if calibration_target:
        out.extend(_calibration_target(arm, ind))
    for d in range(depth - 1, 2, -1):
        out.append(" " * (2 * d) + "</body>")
    out.append("    </body>")
    return "\n".join(out)


def initial_ring_poses(scenario: Scenario, layout: SceneLayout) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Start pose (position, quaternion w,x,y,z) of every ring body, world frame.

    On the base or on a peg: lying flat, centre at tube-radius height (a ring on a peg sits
    around it on the board). In a hand: held at the arm's home, the tool tip on the core
    circle on the side towards the board centre. Hidden: parked off the board, out of view.
    """
    from .layout import ring_grasp_pose  # local: layout -> model stays one-way

    poses = {}
    flat = np.array([1.0, 0.0, 0.0, 0.0])
    for k, colour in enumerate(RING_COLOURS):
        ring = scenario.rings.get(colour)
        if ring is None or ring.hidden:
            poses[colour] = (np.array([-0.09 + 0.06 * k, PARKING_Y, TABLE_Z + RING_TUBE_RADIUS]), flat)
        elif ring.hand is not None:
            home = np.asarray(scenario.homes[ring.hand], float)
            # ring centre beyond the tip, away from the arm's RCM in x, so the grasp angle is
            # pi (psm1 side) or 0: tip = centre + R (cos a, sin a, 0)
            a = np.pi if layout.T_world_rcm[ring.hand][0, 3] < 0 else 0.0
            centre = home - RING_MAJOR_RADIUS * np.array([np.cos(a), np.sin(a), 0.0])
            assert np.allclose(ring_grasp_pose(centre, a)[:3, 3], home)
            poses[colour] = (centre, flat)
        else:
            xy = scenario.ring_position(colour)
            assert xy is not None  # neither hidden nor held: the ring is on the base or on a peg
            poses[colour] = (np.array([xy[0], xy[1], RING_TUBE_RADIUS + 1e-5]), flat)
    return poses


def calibration_target_arms(spec: bool | str | tuple[str, ...] | list[str] | None) -> tuple[str, ...]:
    """The arms that carry a calibration target, from ``spec``: True (PSM1, the single-target
    form of before), an arm name, ``"both"``, a tuple or list of arm names, False or None
    (none). Raises ValueError naming the spec when it names no arm."""
    if spec is None or spec is False:
        return ()
    if spec is True:
        return (ARMS[0],)
    if spec == "both":
        return tuple(ARMS)
    names = (spec,) if isinstance(spec, str) else tuple(spec) if isinstance(spec, (tuple, list)) else None
    if names is None or not all(isinstance(a, str) and a in ARMS for a in names) or len(set(names)) != len(names):
        raise ValueError(
            f"Expected the calibration target as True, 'both', an arm of {ARMS} or a tuple of them, got {spec!r}."
        )
    return tuple(a for a in ARMS if a in names)  # in the arms' order


def build_mjcf(
    scenario: Scenario,
    layout: SceneLayout | None = None,
    params: PhysicsParams | None = None,
    calibration_target: str | tuple[str, ...] | None = None,
    joint_offsets: dict[str, np.ndarray] | None = None,
    instrument_contacts: bool = True,
) -> str:
    """MJCF text of the scene of ``scenario`` (all four rings always exist; rings the
    scenario does not place are parked out of view); ``calibration_target`` names the arm
    (or a tuple of arms, each its own target) that carries a calibration target (None: no
    target). ``layout`` is where things truly
    are (with an error model: :meth:`autosurg.sim.errors.EpisodeErrors.true_layout`) and
    ``joint_offsets`` (arm -> (6,)) the hidden encoder offsets (joint ranges shift by them).
    ``instrument_contacts`` False builds the ``ghost`` instrument: shaft, wrist and jaws
    collide with nothing (no jaw-ring pairs)."""
    targets = calibration_target_arms(calibration_target)
    layout = layout or SceneLayout()
    p = params or PhysicsParams()
    bx, by = BOARD_SIZE[0] / 2, BOARD_SIZE[1] / 2
    omega = 2 * np.pi * p.servo_hz
    kp, kv = p.armature * omega**2, 2 * p.armature * omega
    pegs = "\n".join(
        f'    <geom name="peg_{name}" type="cylinder" contype="{BIT_RING}" conaffinity="{BIT_RING | BIT_TOOL | BIT_JAW}" size="{PEG_RADIUS} {PEG_HEIGHT / 2}" '
        f'pos="{xy[0]:.6f} {xy[1]:.6f} {PEG_HEIGHT / 2}" rgba="{_f([*COLOUR_RGB["grey" if name.startswith("grey") else name], 1])}"/>'
        for name, xy in scenario.pegs.items()
    )
    ring_poses = initial_ring_poses(scenario, layout)
    rings = "\n".join(_ring_body(c, *ring_poses[c], p) for c in RING_COLOURS)
    offsets = joint_offsets or {}
    arms = "\n".join(_psm_chain(a, layout.T_world_rcm[a], p, a in targets, offsets.get(a)) for a in ARMS)
    Tc = layout.T_world_camera.copy()
    Tc[:3, 1:3] *= -1.0  # OpenCV (y down, z forward) -> MuJoCo camera (y up, looks along -z)
    fovy = np.degrees(2 * np.arctan(layout.intrinsics.height / 2 / layout.intrinsics.fy))
    fovy_depth = np.degrees(2 * np.arctan(D435.depth.height / 2 / D435.depth.fy))
    depth_pos = D435.T_colour_depth[:3, 3] * np.array([1.0, -1.0, -1.0])  # OpenCV -> MuJoCo camera axes
    off_w, off_h = max(layout.intrinsics.width, D435.depth.width), max(layout.intrinsics.height, D435.depth.height)
    cam_q = matrix_to_quaternion(Tc[:3, :3])
    jaw_pairs = (
        "\n".join(
            f'    <pair name="{a}_jaw_{side}_{c}_{i}" geom1="{a}_jaw_{side}" geom2="ring_{c}_{i}" condim="3" '
            f'friction="{JAW_FRICTION} {JAW_FRICTION} 0.005 0.0001 0.0001" solref="{_f(p.solref)}"/>'
            for a in ARMS
            for side in ("a", "b")
            for c in RING_COLOURS
            for i in range(RING_SEGMENTS)
        )
        if instrument_contacts
        else ""
    )
    tool_bits = BIT_TOOL if instrument_contacts else 0
    jaw_bits = BIT_JAW if instrument_contacts else 0
    welds = "\n".join(
        f'    <weld name="grasp_{a}_{c}" body1="{a}_link6" body2="ring_{c}" active="false" solref="{_f(p.weld_solref)}"/>'
        for a in ARMS
        for c in RING_COLOURS
    )
    actuators = []
    for a in ARMS:
        shift = np.asarray(offsets.get(a, np.zeros(6)), float)
        for i in range(6):
            actuators.append(
                f'    <position name="{a}_j{i + 1}" joint="{a}_j{i + 1}" kp="{kp:.6g}" ctrlrange="{_f(JOINT_LIMITS[i] + shift[i])}"/>'
            )
        for side in ("a", "b"):
            actuators.append(f'    <position name="{a}_jaw_{side}" joint="{a}_jaw_{side}" kp="0.5" ctrlrange="-1 1"/>')
    return f"""<mujoco model="autosurg_peg_ring_{scenario.name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{p.timestep}" integrator="implicitfast" cone="elliptic" impratio="{p.impratio}" gravity="0 0 -9.81"/>
  <statistic extent="1" center="0 0 0"/>
  <visual>
    <global offwidth="{off_w}" offheight="{off_h}"/>
    <map znear="0.02" zfar="3"/>
    <quality shadowsize="0" offsamples="0" numslices="{RENDER_SLICES}" numstacks="{RENDER_STACKS}"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.45 0.45 0.45" specular="0.05 0.05 0.05"/>
  </visual>
  <default>
    <geom condim="4" solref="{_f(p.solref)}" friction="0.6 0.005 0.0001"/>
    <default class="ring"><geom type="capsule" condim="3" size="{RING_TUBE_RADIUS}" density="{p.ring_density}" friction="{p.ring_friction} 0.005 0.0001"/></default>
    <default class="arm"><geom contype="0" conaffinity="0" group="1" density="0"/></default>
    <default class="tool"><geom contype="{tool_bits}" conaffinity="0" condim="3" group="1" density="0" friction="{JAW_FRICTION} 0.005 0.0001"/></default>
    <default class="jaw_geom"><geom contype="{jaw_bits}" conaffinity="0" condim="3" group="1" density="0" friction="{JAW_FRICTION} 0.005 0.0001"/></default>
    <default class="servo"><joint armature="{p.armature}" damping="{kv:.6g}"/></default>
    <default class="jaw"><joint armature="0.0001" damping="0.014"/></default>
  </default>
  <worldbody>
    <light name="top" pos="0 0 0.6" dir="0 0 -1" diffuse="0.4 0.4 0.4" specular="0 0 0"/>
    <geom name="table" type="plane" contype="2" conaffinity="2" condim="3" pos="0 0 {TABLE_Z}" size="0.6 0.6 0.01" rgba="0.25 0.22 0.2 1"/>
    <geom name="board" type="box" contype="{BIT_BOARD}" conaffinity="{BIT_BOARD | BIT_TOOL | BIT_JAW}" condim="3" size="{bx} {by} 0.005" pos="0 0 -0.005" rgba="0.78 0.76 0.72 1"/>
{pegs}
{rings}
{arms}
    <body name="ecm" pos="{_f(Tc[:3, 3])}" quat="{_f(cam_q)}">
      <geom class="arm" type="cylinder" size="0.005 0.05" pos="0 0 0.052" rgba="0.2 0.2 0.22 1"/>
      <camera name="endoscope" pos="0 0 0" fovy="{fovy:.6f}"/>
      <camera name="endoscope_depth" pos="{_f(depth_pos)}" fovy="{fovy_depth:.6f}"/>
    </body>
    <body name="pusher" mocap="true" pos="{_f(PUSHER_PARK)}">
      <geom name="pusher" type="capsule" size="{PUSHER_RADIUS} {PUSHER_HALF_LENGTH}" contype="{BIT_PUSHER}" conaffinity="0" condim="3" group="4" rgba="0.3 0.3 0.3 1"/>
    </body>
  </worldbody>
  <contact>
{jaw_pairs}
  </contact>
  <equality>
{welds}
  </equality>
  <actuator>
{chr(10).join(actuators)}
  </actuator>
</mujoco>
"""


__all__ = [
    "BIT_BOARD",
    "BIT_JAW",
    "BIT_PUSHER",
    "BIT_RING",
    "BIT_TOOL",
    "PAIR_OFF_MARGIN",
    "CALIBRATION_SPHERE_RADIUS",
    "CALIBRATION_TARGET_SPHERES",
    "calibration_target_arms",
    "HIDDEN_GROUP",
    "PARKING_Y",
    "PUSHER_HALF_LENGTH",
    "PUSHER_PARK",
    "PUSHER_RADIUS",
    "PhysicsParams",
    "RING_SEGMENTS",
    "SHAFT_COLLISION_LENGTH",
    "TABLE_Z",
    "build_mjcf",
    "initial_ring_poses",
    "ring_capsules",
]
