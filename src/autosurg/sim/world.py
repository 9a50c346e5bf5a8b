"""The simulated peg-and-ring world: MuJoCo physics, two PSMs, grasping, ground truth.

:class:`SimWorld` owns the MuJoCo model and data and advances them in control steps
(``control_dt``, 5 ms by default = 5 physics steps). Every control step it

1. draws the step's reading noise, moves each arm's joint set-points towards the inverse
   kinematics solution of the last servo pose (within joint speed limits) and sends them
   through the arm's hidden errors (:mod:`autosurg.sim.readings`) to the joint servos;
2. runs the jaws: a closing pair of jaws that pinches a ring's tube (both jaws touching it
   within the friction cone, :mod:`autosurg.sim.instrument`, :mod:`autosurg.sim.grasp`)
   holds the ring (a weld with the pose of that moment) and squeezes where the contact
   stopped it; opening releases it to gravity;
3. fires the scheduled faults (:mod:`autosurg.sim.faults`), which act through the public
   "disturbances" methods below.

Error model (``realism``, :mod:`autosurg.sim.realism`): the episode's hidden errors are
drawn from the profile and the seed (:func:`autosurg.sim.errors.draw_errors`); the physics
is built where things truly are (RCMs, joint offsets, camera), while :attr:`SimWorld.layout`
and the arms' kinematics stay nominal: what the robot believes. :meth:`realism_report`
describes profile and drawn values for the log (the supervisor must not read them).

Ground-truth queries (for tests, benchmarks and a supervisor's oracle): :meth:`ring_pose`,
:meth:`ring_peg`, :meth:`ring_holders`, :meth:`ring_on_board`, :meth:`ring_at_rest`,
:meth:`tool_tip`, :meth:`true_joints`, :meth:`camera_transform`, :meth:`ground_truth_facts`.
The arms and the camera are reached through :mod:`autosurg.interfaces` (:class:`SimArm`,
:class:`autosurg.sim.camera.SimCamera`), which report what the robot measures.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from autosurg.world import ARMS, RING_COLOURS, Scenario
from autosurg.world.scene import PEG_HEIGHT, RING_MAJOR_RADIUS, RING_TUBE_RADIUS

from .errors import STREAM_READINGS, draw_errors
from .faults import APPROACH_DISTANCE, Fault, FaultInjector
from .grasp import Grasping
from .instrument import (
    GHOST_CONTACT_ANGLE,
    GHOST_OPEN_ANGLE,
    JAW_CLOSED_ANGLE,
    JAW_CONTACT_ANGLE,
    JAW_OPEN_ANGLE,
    grasp_tolerances,
)
from .kinematics import PSMKinematics
from .layout import SceneLayout, tool_down_pose
from .model import HIDDEN_GROUP, PhysicsParams, build_mjcf, calibration_target_arms
from .pusher import Pusher, clear_push_direction
from .readings import ArmReadings
from .realism import RealismProfile, load_realism
from .truth import GroundTruth

if TYPE_CHECKING:
    from .camera import DepthNoise, SimCamera

#: Grasp tolerances that follow from the jaw geometry (:func:`autosurg.sim.instrument.grasp_tolerances`).
GRASP_TOLERANCES = grasp_tolerances()
#: Joint speed limits of the set-points: rad/s for revolute joints, m/s for the insertion.
JOINT_SPEED: np.ndarray = np.array([2.0, 2.0, 0.1, 4.0, 4.0, 4.0])
JOINT_SPEED.flags.writeable = False
JAW_SPEED = 4.0  # rad/s


def core_circle_distance(point: np.ndarray, T_world_ring: np.ndarray) -> float:
    """Distance (m) from ``point``, shape (3,), to a ring's core circle (radius R in the
    ring's xy plane)."""
    p = T_world_ring[:3, :3].T @ (np.asarray(point) - T_world_ring[:3, 3])
    rho = np.hypot(p[0], p[1])
    return float(np.hypot(rho - RING_MAJOR_RADIUS, p[2]))


class _ArmState:
    def __init__(self, name: str, kin: PSMKinematics, q: np.ndarray, readings: ArmReadings, jaw_open: float) -> None:
        self.name = name
        self.kin = kin  # nominal kinematics (what the robot believes)
        self.q_goal = q.copy()  # IK solution of the last servo pose (reading frame)
        self.q_set = q.copy()  # rate-limited set-point (reading frame)
        self.readings = readings
        self.jaw_goal = jaw_open
        self.jaw_set = jaw_open
        self.jaw_noise = 0.0  # this control step's jaw reading noise (rad)
        self.closing = False  # a close command is in progress
        self.holding: str | None = None
        self.suspended: str | None = None  # ring the jaws pass through (after a slip or a miss)
        self.near: set[str] = set()  # rings within approach distance (hysteresis)


class SimWorld(GroundTruth):
    """A MuJoCo peg-and-ring scene built from a scenario.

    Parameters
    ----------
    scenario : Scenario
    layout : SceneLayout, optional (RCMs, camera)
    params : PhysicsParams, optional
    faults : sequence of Fault, optional schedule
    seed : int, seeds the fault injector, the error model's draws and readings, and is the
        default camera noise seed
    control_dt : float, s, a multiple of the physics timestep
    calibration_target : bool, arm name, ``"both"`` or a tuple of arm names; True puts the
        four-sphere calibration target (:data:`autosurg.sim.model.CALIBRATION_TARGET_SPHERES`)
        on PSM1's tool, an arm name on that arm's, ``"both"`` or a tuple one target on each
        arm named (the same layout in each arm's tool frame); False (default) builds the
        scene without one
    realism : RealismProfile, built-in name (``ideal``, ``dvrk``, ``harsh``) or YAML path;
        default ``ideal`` (exact kinematics, the true camera pose)

    Attributes
    ----------
    layout : SceneLayout, the nominal placement (what the robot believes)
    realism : RealismProfile
    errors : EpisodeErrors, the drawn hidden errors (ground truth; not for a supervisor)
    """

    def __init__(
        self,
        scenario: Scenario,
        layout: SceneLayout | None = None,
        params: PhysicsParams | None = None,
        faults: list[Fault] | tuple[Fault, ...] = (),
        seed: int = 0,
        control_dt: float = 0.005,
        calibration_target: bool | str | tuple[str, ...] = False,
        realism: RealismProfile | str | None = None,
    ) -> None:
        self.scenario = scenario
        self.layout = layout or SceneLayout()
        self.params = params or PhysicsParams()
        self.seed = int(seed)
        self.realism = load_realism(realism)
        self.errors = draw_errors(self.realism, self.layout, self.seed)
        self._true_layout = self.errors.true_layout(self.layout)
        #: Arms built with a calibration target, in the arms' order.
        self.calibration_arms: tuple[str, ...] = calibration_target_arms(calibration_target)
        #: The first of them (the single-target form of before), or None.
        self.calibration_arm: str | None = self.calibration_arms[0] if self.calibration_arms else None
        offsets = {a: e.joint_offsets for a, e in self.errors.arms.items()}
        #: The instrument's contact model is made of bodies (else the "ghost" of before).
        self.bodies = self.realism.contact.model == "bodies"
        self.jaw_speed = JAW_SPEED
        #: Jaw angle of an open jaw (rad) and where a jaw closed on a ring at its tips stops.
        self.jaw_open_angle = JAW_OPEN_ANGLE if self.bodies else GHOST_OPEN_ANGLE
        self.jaw_contact_angle = JAW_CONTACT_ANGLE if self.bodies else GHOST_CONTACT_ANGLE
        self.model = mujoco.MjModel.from_xml_string(
            build_mjcf(scenario, self._true_layout, self.params, self.calibration_arms, offsets, self.bodies)
        )
        self.data = mujoco.MjData(self.model)
        self._reading_rng = np.random.default_rng([self.seed, STREAM_READINGS])
        self._grasping = Grasping(self)
        self.pusher = Pusher(self.data, self.model.body("pusher").mocapid[0])
        self.substeps = max(1, int(round(control_dt / self.model.opt.timestep)))
        self.control_dt = self.substeps * self.model.opt.timestep
        self.faults = FaultInjector(faults, seed)
        self._windows: list[tuple[str, float, float, str | None]] = []
        m = self.model
        self._ring_body = {c: m.body(f"ring_{c}").id for c in RING_COLOURS}
        self._ring_qadr = {c: m.jnt_qposadr[m.joint(f"ring_{c}").id] for c in RING_COLOURS}
        self._ring_vadr = {c: m.jnt_dofadr[m.joint(f"ring_{c}").id] for c in RING_COLOURS}
        self._ring_geoms = dict(self._grasping.contacts.ring_geoms)
        self._weld = {(a, c): m.equality(f"grasp_{a}_{c}").id for a in ARMS for c in RING_COLOURS}
        self._qadr = {a: np.array([m.jnt_qposadr[m.joint(f"{a}_j{i + 1}").id] for i in range(6)]) for a in ARMS}
        self._act = {a: np.array([m.actuator(f"{a}_j{i + 1}").id for i in range(6)]) for a in ARMS}
        self._jaw_q = {
            a: (m.jnt_qposadr[m.joint(f"{a}_jaw_a").id], m.jnt_qposadr[m.joint(f"{a}_jaw_b").id]) for a in ARMS
        }
        self._jaw_act = {a: (m.actuator(f"{a}_jaw_a").id, m.actuator(f"{a}_jaw_b").id) for a in ARMS}
        self._link6 = {a: m.body(f"{a}_link6").id for a in ARMS}
        self._tip_site = {a: m.site(f"{a}_tip").id for a in ARMS}
        self._peg_xy = {p: np.array(xy) for p, xy in scenario.pegs.items()}
        self._geom_ids: dict[str, int] = {}  # geom name -> id, filled as GroundTruth asks
        self._distance_pairs: dict = {}  # (arm, peg) -> (instrument geom, peg geom) ids, likewise
        self.arms_state: dict[str, _ArmState] = {}
        self._reset()
        from .arm import SimArm  # local: arm imports this module's constants

        self.arms = {a: SimArm(self, a) for a in ARMS}
        self.faults.tick(self)  # faults due at t = 0 hold from the start, before the first step

    # ------------------------------------------------------------------ setup
    def home_pose(self, arm: str) -> np.ndarray:
        """Home tool-tip transform ``T_world_tip``: the scenario's home, tool down, jaw hinge
        along y (the orientation of a ring held towards the board centre)."""
        yaw = -np.pi / 2 if self.layout.T_world_rcm[arm][0, 3] < 0 else np.pi / 2
        return tool_down_pose(np.asarray(self.scenario.homes[arm], float), yaw)

    def _reset(self) -> None:
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        for a in ARMS:
            kin = self.layout.kinematics(a)
            q = kin.inverse(self.home_pose(a))
            st = _ArmState(a, kin, q, ArmReadings(self.errors.arms[a], q), self.jaw_open_angle)
            self.arms_state[a] = st
            q_true = st.readings.servo_target(q)
            d.qpos[self._qadr[a]] = q_true
            d.ctrl[self._act[a]] = q_true
            self._set_jaw(a, self.jaw_open_angle, qpos=True)
        mujoco.mj_forward(m, d)
        for colour, ring in self.scenario.rings.items():
            if ring.hand is not None:
                # the ring where the jaws truly are: tip on its core circle, tube across the jaws
                T = self.tool_tip(ring.hand)
                x, z = T[:3, 1], -T[:3, 2]
                R = np.column_stack([x, np.cross(z, x), z])
                self._set_ring_pose(colour, T[:3, 3] - RING_MAJOR_RADIUS * T[:3, 1], _matrix_quat(R))
                st = self.arms_state[ring.hand]
                st.closing, st.jaw_goal = True, JAW_CLOSED_ANGLE
                self._set_jaw(ring.hand, self.jaw_contact_angle, qpos=True)
                mujoco.mj_forward(m, d)
                self._grasping.attach(ring.hand, colour)
                st.jaw_set = self.jaw_contact_angle
                self._set_jaw(ring.hand, st.jaw_set)
        mujoco.mj_forward(m, d)

    def _set_jaw(self, arm: str, angle: float, qpos: bool = False) -> None:
        a_id, b_id = self._jaw_act[arm]
        self.data.ctrl[a_id], self.data.ctrl[b_id] = angle / 2, -angle / 2
        if qpos:
            qa, qb = self._jaw_q[arm]
            self.data.qpos[qa], self.data.qpos[qb] = angle / 2, -angle / 2

    # ------------------------------------------------------------------ time
    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return float(self.data.time)

    def step(self, duration: float | None = None, control_steps: int | None = None) -> None:
        """Advance by ``duration`` seconds (rounded to control steps) or ``control_steps``."""
        if (duration is None) == (control_steps is None):
            raise ValueError("Expected exactly one of duration or control_steps.")
        n = control_steps if control_steps is not None else int(round(duration / self.control_dt))
        if n < 0:
            raise ValueError(f"Expected a non-negative duration, got {duration}.")
        for _ in range(n):
            self._control()
            if self.pusher.busy:  # the rod's pose is set every physics step
                for _ in range(self.substeps):
                    self.pusher.step(self.time)
                    mujoco.mj_step(self.model, self.data)
            else:
                mujoco.mj_step(self.model, self.data, nstep=self.substeps)
        if n:
            # poses (sites, geoms, cameras) of the state after the step, not of its start
            mujoco.mj_kinematics(self.model, self.data)

    def settle(self, max_time: float = 2.0, hold_time: float = 0.1) -> bool:
        """Step until every ring on the board or a peg has been at rest for ``hold_time``,
        at most ``max_time`` s. True when it settled."""
        still = 0.0
        t_end = self.time + max_time
        while self.time < t_end:
            self.step(control_steps=1)
            still = still + self.control_dt if self.all_at_rest() else 0.0
            if still >= hold_time:
                return True
        return False

    # ------------------------------------------------------------------ control
    def _control(self) -> None:
        d = self.data
        jaw_sigma = self.errors.jaw_noise
        for a, st in self.arms_state.items():
            st.readings.sample(self._reading_rng)
            if jaw_sigma > 0:
                st.jaw_noise = float(self._reading_rng.standard_normal() * jaw_sigma)
            dq = np.clip(st.q_goal - st.q_set, -JOINT_SPEED * self.control_dt, JOINT_SPEED * self.control_dt)
            st.q_set = st.q_set + dq
            d.ctrl[self._act[a]] = st.readings.servo_target(st.q_set)
            self._grasping.control(a, st)
            self._approach_events(a, st)
        self.faults.tick(self)

    def _approach_events(self, a: str, st: _ArmState) -> None:
        tip = self.data.site_xpos[self._tip_site[a]]
        for c in RING_COLOURS:
            dist = float(np.linalg.norm(tip - self.data.xpos[self._ring_body[c]]))
            if c not in st.near and dist < APPROACH_DISTANCE:
                st.near.add(c)
                self.faults.on_approach(self, a, c)
            elif c in st.near and dist > 2 * APPROACH_DISTANCE:
                st.near.discard(c)

    # ------------------------------------------------------------------ disturbances (the fault injector's API)
    def slip(self, arm: str, ring: str) -> None:
        """``ring`` slips out of ``arm``'s jaws: the hold is released and the jaws pass through
        the tube (their contacts with rings are suspended until they are clear of it), so the
        ring falls and the jaw closes on nothing."""
        if self.arms_state[arm].holding == ring:
            self._grasping.detach(arm, ring)
        self._grasping.suspend(arm, ring)

    def add_sensor_window(self, kind: str, t0: float, t1: float, ring: str | None = None) -> None:
        """From ``t0`` to ``t1`` (s): ``drop_frames`` (the camera delivers nothing) or
        ``occlude`` (``ring`` is invisible to the camera)."""
        if kind not in ("drop_frames", "occlude"):
            raise ValueError(f"Expected a sensor window kind drop_frames or occlude, got {kind!r}.")
        self._windows.append((kind, t0, t1, ring))

    def frame_dropped(self, t: float | None = None) -> bool:
        """True when a ``drop_frames`` fault covers time ``t`` (default: now)."""
        t = self.time if t is None else t
        return any(k == "drop_frames" and t0 <= t < t1 for k, t0, t1, _ in self._windows)

    def occluded_rings(self, t: float | None = None) -> set[str]:
        """Rings an ``occlude`` fault hides from the camera at time ``t`` (default: now)."""
        t = self.time if t is None else t
        return {r for k, t0, t1, r in self._windows if k == "occlude" and t0 <= t < t1 and r}

    def ring_geom_ids(self, ring: str) -> list[int]:
        """MuJoCo geom ids of ``ring``'s capsules (for rendering)."""
        return list(self._ring_geoms[ring])

    def _set_ring_pose(self, ring: str, pos: np.ndarray, quat: np.ndarray | None = None) -> None:
        qa, va = self._ring_qadr[ring], self._ring_vadr[ring]
        self.data.qpos[qa : qa + 3] = pos
        if quat is not None:
            self.data.qpos[qa + 3 : qa + 7] = quat
        self.data.qvel[va : va + 6] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def push_ring(self, ring: str, distance: float, rng: np.random.Generator) -> np.ndarray | str:
        """Shove ``ring``, lying on the board, ``distance`` (m) along the board by contact with
        the pusher rod (:mod:`autosurg.sim.pusher`), in a direction drawn from ``rng`` whose
        path keeps the ring on the board, clear of the pegs and of the other rings (64 tries).

        Returns
        -------
        The planned ring centre (3,), world frame, or a sentence saying why no push started.
        """
        if self.ring_holders(ring):
            return "it is held"
        if not self.ring_on_board(ring):
            return "it is not lying on the board"
        if self.pusher.busy:
            return "another push is under way"
        c = self.data.xpos[self._ring_body[ring]].copy()
        others = [self.data.xpos[self._ring_body[o]][:2].copy() for o in RING_COLOURS if o != ring]
        u = clear_push_direction(c, distance, rng, others, list(self._peg_xy.values()))
        if u is None:
            return "no clear path at that distance"
        self.pusher.start(c, u, distance, self.time)
        return np.array([c[0] + distance * u[0], c[1] + distance * u[1], c[2]])

    def free_pegs(self) -> list[str]:
        """Pegs no ring sits on, in the scenario's order."""
        return [p for p in self._peg_xy if self.peg_occupant(p) is None]

    def drop_ring_above_peg(self, ring: str, peg: str) -> str:
        """Someone else's hand puts ``ring`` just above ``peg``'s top (a move from outside the
        scene, not by contact); it then slides down the peg. Returns "" or why it did not."""
        if peg not in self._peg_xy:
            return f"peg {peg} is not on the board"
        if self.peg_occupant(peg) is not None:
            return f"peg {peg} is occupied"
        for a in self.ring_holders(ring):
            self.slip(a, ring)
        xy = self._peg_xy[peg]
        self._set_ring_pose(
            ring, np.array([xy[0], xy[1], PEG_HEIGHT + RING_TUBE_RADIUS + 0.005]), np.array([1.0, 0, 0, 0])
        )
        return ""

    def remove_calibration_target(self, arm: str | None = None) -> None:
        """Take the calibration target off ``arm``'s tool (default: off every arm that has
        one): its spheres and struts are no longer rendered (a real target comes off after
        the calibration). An arm without a target is left as it is."""
        if arm is not None and arm not in ARMS:
            raise ValueError(f"Expected an arm of {ARMS}, got {arm!r}.")
        for a in self.calibration_arms if arm is None else [a for a in self.calibration_arms if a == arm]:
            body = self.model.body(f"{a}_calib_target").id
            for g in np.flatnonzero(self.model.geom_bodyid == body):
                self.model.geom_group[g] = HIDDEN_GROUP

    # ------------------------------------------------------------------ readings
    def measured_joints(self, arm: str) -> np.ndarray:
        """Joint readings, shape (6,) (rad, m for the insertion): the physical joints seen
        through the hidden offsets, backlash and this control step's noise."""
        st = self.arms_state[arm]
        return st.readings.read(self.data.qpos[self._qadr[arm]], st.q_set)

    def _jaw_physical(self, arm: str) -> float:
        qa, qb = self._jaw_q[arm]
        return float(self.data.qpos[qa] - self.data.qpos[qb])

    def jaw_angle(self, arm: str) -> float:
        """Measured jaw opening (rad): where the jaws are (stopped by a tube they close on),
        plus this control step's reading noise."""
        return self._jaw_physical(arm) + self.arms_state[arm].jaw_noise

    def realism_report(self) -> dict[str, Any]:
        """The error model's profile and the values drawn for this episode, as plain data
        for the episode log and the report (ground truth: never for the supervisor)."""
        return self.errors.report()

    def camera(self, noise: DepthNoise | None = None, seed: int | None = None, backend: str = "auto") -> SimCamera:
        """A :class:`autosurg.sim.camera.SimCamera` on this world (``seed`` defaults to the
        world's; ``noise`` and ``backend``: see the camera)."""
        from .camera import SimCamera

        return SimCamera(self, noise, self.seed if seed is None else seed, backend)


def _matrix_quat(R: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).ravel())
    return q


__all__ = [
    "GRASP_TOLERANCES",
    "JAW_CLOSED_ANGLE",
    "JAW_CONTACT_ANGLE",
    "JAW_OPEN_ANGLE",
    "JOINT_SPEED",
    "SimWorld",
    "core_circle_distance",
]
