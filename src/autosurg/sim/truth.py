"""Ground-truth queries of :class:`autosurg.sim.world.SimWorld` (a mixin): where rings, pegs,
tools and the camera truly are. For tests, benchmarks, the episode's judge and an oracle
sensor; a supervisor must work from the interfaces' readings instead.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from autosurg.world import ARMS, RING_COLOURS, Pose, Scenario, SensedFacts
from autosurg.world.scene import BOARD_SIZE, PEG_HEIGHT, PEG_RADIUS, RING_MAJOR_RADIUS, RING_TUBE_RADIUS

from .layout import arms_serving, ring_grasp_pose
from .model import PARKING_Y

if TYPE_CHECKING:
    import mujoco

    from .world import _ArmState

#: At-rest thresholds: linear (m/s) and angular (rad/s) speed.
REST_LINEAR, REST_ANGULAR = 0.002, 0.2
#: Slack on the peg-in-hole test beyond the geometric clearance R - r - peg radius (m).
ON_PEG_SLACK = 0.0005


class GroundTruth:
    """The ground-truth half of :class:`autosurg.sim.world.SimWorld` (uses its MuJoCo data)."""

    # The state these queries read; SimWorld.__init__ sets every one of them.
    scenario: Scenario
    model: mujoco.MjModel
    data: mujoco.MjData
    arms_state: dict[str, _ArmState]
    #: The instrument's contact model is made of bodies (else the "ghost").
    bodies: bool
    calibration_arms: tuple[str, ...]
    calibration_arm: str | None
    jaw_contact_angle: float
    _ring_body: dict[str, int]
    _ring_vadr: dict[str, int]
    _tip_site: dict[str, int]
    _qadr: dict[str, np.ndarray]
    _peg_xy: dict[str, np.ndarray]
    _geom_ids: dict[str, int]
    _distance_pairs: dict[tuple[str, str], tuple[tuple[int, int], ...]]

    def occluded_rings(self, t: float | None = None) -> set[str]:
        """Rings an ``occlude`` fault hides from the camera at time ``t`` (SimWorld implements it)."""
        raise NotImplementedError

    def ring_transform(self, ring: str) -> np.ndarray:
        """``T_world_ring``, shape (4, 4); the ring's plane is its xy plane."""
        b = self._ring_body[ring]
        T = np.eye(4)
        T[:3, :3] = self.data.xmat[b].reshape(3, 3)
        T[:3, 3] = self.data.xpos[b]
        return T

    def ring_pose(self, ring: str) -> Pose:
        """Ring centre and orientation in the world frame (normal = rotated z axis)."""
        return Pose.from_matrix(self.ring_transform(ring))

    def ring_velocity(self, ring: str) -> tuple[float, float]:
        """Linear (m/s) and angular (rad/s) speed of the ring."""
        va = self._ring_vadr[ring]
        v = self.data.qvel[va : va + 6]
        return float(np.linalg.norm(v[:3])), float(np.linalg.norm(v[3:]))

    def ring_holders(self, ring: str) -> tuple[str, ...]:
        """Arms whose jaws hold the ring (two during a hand-over)."""
        return tuple(a for a in ARMS if self.arms_state[a].holding == ring)

    def ring_holder(self, ring: str) -> str | None:
        """The arm holding the ring (the first one during a hand-over), or None."""
        h = self.ring_holders(ring)
        return h[0] if h else None

    def ring_peg(self, ring: str) -> str | None:
        """The peg threaded through the ring's hole (centre within R - r - peg radius of
        the peg axis, below the peg top), whether held or not; None otherwise."""
        c = self.data.xpos[self._ring_body[ring]]
        if not -0.001 < c[2] < PEG_HEIGHT:
            return None
        lim = RING_MAJOR_RADIUS - RING_TUBE_RADIUS - PEG_RADIUS + ON_PEG_SLACK
        for peg, xy in self._peg_xy.items():
            if np.hypot(c[0] - xy[0], c[1] - xy[1]) < lim:
                return peg
        return None

    def peg_occupant(self, peg: str) -> str | None:
        """The ring on ``peg``, or None."""
        return next((c for c in RING_COLOURS if self.ring_peg(c) == peg), None)

    def ring_on_board(self, ring: str) -> bool:
        """Lying on the board: not held, not on a peg, centre low over the board."""
        c = self.data.xpos[self._ring_body[ring]]
        over = abs(c[0]) < BOARD_SIZE[0] / 2 and abs(c[1]) < BOARD_SIZE[1] / 2
        return over and 0.0 < c[2] < 0.006 and not self.ring_holders(ring) and self.ring_peg(ring) is None

    def ring_in_play(self, ring: str) -> bool:
        """Not parked out of view (hidden rings are parked until a fault places them)."""
        return float(self.data.xpos[self._ring_body[ring]][1]) < PARKING_Y - 0.1

    def ring_in_view(self, ring: str) -> bool:
        """In play and not occluded by a fault."""
        return self.ring_in_play(ring) and ring not in self.occluded_rings()

    def ring_at_rest(self, ring: str) -> bool:
        """Speeds below (REST_LINEAR m/s, REST_ANGULAR rad/s)."""
        v, w = self.ring_velocity(ring)
        return v < REST_LINEAR and w < REST_ANGULAR

    def all_at_rest(self) -> bool:
        """Every ring that nobody holds is at rest."""
        return all(self.ring_at_rest(c) for c in RING_COLOURS if not self.ring_holders(c))

    def tool_tip(self, arm: str) -> np.ndarray:
        """Ground truth ``T_world_tip``, shape (4, 4): where the tool tip really is (MuJoCo's
        site frame; with an error model, not where the arm's readings put it)."""
        T = np.eye(4)
        T[:3, :3] = self.data.site_xmat[self._tip_site[arm]].reshape(3, 3)
        T[:3, 3] = self.data.site_xpos[self._tip_site[arm]]
        return T

    def instrument_peg_distance(self, arm: str, peg: str, distmax: float = 0.01) -> float:
        """Smallest distance (m) between ``arm``'s instrument as modelled, its colliding
        geoms (the lowest part of the shaft, the wrist sphere and, when the contact model is
        ``bodies``, the two jaw boxes: :mod:`autosurg.sim.instrument`), and the peg's
        cylinder; negative when they interpenetrate, ``distmax`` when farther apart than
        that. Measured on the model's geoms with MuJoCo's distance queries. With the
        ``ghost`` contact model the instrument passes through pegs and this says by how
        much; its jaws (opening to 60 deg) are no model of real jaws and are left out."""
        import mujoco

        key = (arm, peg)
        pairs = self._distance_pairs.get(key)
        if pairs is None:  # the geom ids once per arm and peg: the monitor asks 16 times a cycle
            g_peg = self._geom_id(f"peg_{peg}")
            names = ("shaft", "wrist", "jaw_a", "jaw_b") if self.bodies else ("shaft", "wrist")
            pairs = self._distance_pairs[key] = tuple((self._geom_id(f"{arm}_{n}"), g_peg) for n in names)
        best = distmax
        m, d = self.model, self.data
        for g_arm, g_peg in pairs:
            best = min(best, mujoco.mj_geomDistance(m, d, g_arm, g_peg, distmax, None))
        return float(best)

    def _geom_id(self, name: str) -> int:
        ids = self._geom_ids
        if name not in ids:
            import mujoco

            ids[name] = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, name)
            if ids[name] < 0:
                raise ValueError(f"Expected a geom named {name!r} in the simulator's model.")
        return ids[name]

    def camera_transform(self) -> np.ndarray:
        """Ground truth ``T_world_camera``, shape (4, 4), OpenCV optical frame (x right, y
        down, z forward), read from the MuJoCo model's endoscope camera."""
        cam = self.model.camera("endoscope").id
        T = np.eye(4)
        T[:3, :3] = self.data.cam_xmat[cam].reshape(3, 3)
        T[:3, 3] = self.data.cam_xpos[cam]
        T[:3, 1:3] *= -1.0  # MuJoCo camera (y up, looks along -z) -> OpenCV
        return T

    def calibration_sphere_centres(self, arm: str | None = None) -> dict[str, np.ndarray]:
        """Ground truth: world-frame centres (3,) of the spheres of ``arm``'s calibration
        target (default: the first arm with one), from MuJoCo's geom poses (empty when that
        arm has no target)."""
        arm = self.calibration_arm if arm is None else arm
        if arm is None or arm not in self.calibration_arms:
            return {}
        from .model import CALIBRATION_TARGET_SPHERES

        return {
            c: self.data.geom_xpos[self.model.geom(f"{arm}_calib_{c}").id].copy() for c in CALIBRATION_TARGET_SPHERES
        }

    def true_joints(self, arm: str) -> np.ndarray:
        """Ground truth: the physical joint positions, shape (6,)."""
        return self.data.qpos[self._qadr[arm]].copy()

    def ring_reachable(self, arm: str, ring: str) -> bool:
        """The ring is on ``arm``'s side (or near the centre line) and one of its grasp poses
        (8 around the core circle, tool along -normal) is within the joint limits."""
        if not self.ring_in_play(ring):
            return False
        T = self.ring_transform(ring)
        if arm not in arms_serving(self.scenario, float(T[0, 3])):
            return False
        kin = self.arms_state[arm].kin
        return any(kin.reachable(ring_grasp_pose(T[:3, 3], 2 * np.pi * k / 8, T[:3, 2])) for k in range(8))

    def ground_truth_facts(self) -> SensedFacts:
        """The true state as the planner's facts (not validated: mid-hand-over a ring is in
        two hands). Rings parked out of play are left out; pegs are reachable by the arms
        serving their side; distances are tool tip to ring centre in integer mm."""
        rr: set[tuple[str, str]] = set()
        rp: set[tuple[str, str]] = set()
        cg: set[str] = set()
        on: list[tuple[str, str]] = []
        ih: list[tuple[str, str]] = []
        dist: list[tuple[str, str, int]] = []
        for c in RING_COLOURS:
            if not self.ring_in_play(c):
                continue
            for a in ARMS:
                if self.ring_reachable(a, c):
                    rr.add((a, c))
                tip = self.tool_tip(a)[:3, 3]
                dist.append((a, c, int(round(1000 * np.linalg.norm(tip - self.ring_transform(c)[:3, 3])))))
            peg = self.ring_peg(c)
            if peg is not None:
                on.append((c, peg))
            for a in self.ring_holders(c):
                ih.append((a, c))
        for peg, xy in self._peg_xy.items():
            for a in arms_serving(self.scenario, float(xy[0])):
                rp.add((a, peg))
        for a, st in self.arms_state.items():
            if st.jaw_goal <= self.jaw_contact_angle:
                cg.add(a)
        return SensedFacts(frozenset(rr), frozenset(rp), tuple(on), tuple(ih), frozenset(cg), tuple(dist))


__all__ = ["GroundTruth", "ON_PEG_SLACK", "REST_ANGULAR", "REST_LINEAR"]
