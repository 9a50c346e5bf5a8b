"""The jaws of a :class:`autosurg.sim.world.SimWorld`: contacts, grasps, holds and releases.

:class:`JawContacts` maps geoms to (arm, jaw) and (ring, capsule), scans ``data.contact``
for contacts between an arm's jaws and ring capsules and applies
:func:`autosurg.sim.instrument.pinch_holds` to them; it also measures whether an arm's jaws
still overlap a ring (:meth:`JawContacts.clear_of`), for jaws whose ring contacts were
suspended after a slip or a missed grasp.

:class:`Grasping` runs the jaws every control step (:meth:`Grasping.control`), for the
``bodies`` contact model (a pinch found in the contacts holds the ring by a weld, the jaw
stays where the tube stopped it, that arm's jaw contacts with the held ring go off) and for
the ``ghost`` one (the instrument of before: a closing jaw passing the contact angle holds a
ring whose core circle is within 2.5 mm of the tip); :meth:`Grasping.attach`,
:meth:`Grasping.release`, :meth:`Grasping.detach` and :meth:`Grasping.suspend` change holds.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from autosurg.world import ARMS, RING_COLOURS

from .instrument import GHOST_CONTACT_ANGLE, GHOST_GRASP_TOLERANCE, contact_angle_to_face, pinch_holds
from .model import PAIR_OFF_MARGIN, RING_SEGMENTS, ring_capsules

if TYPE_CHECKING:
    from .world import SimWorld, _ArmState


class JawContacts:
    """Jaw and ring geoms of a model, and the pinch test on a step's contacts."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        n = model.ngeom
        self.jaw_of = np.full(n, -1, dtype=np.int64)  # 2 * arm index + (0: jaw a, 1: jaw b)
        self.ring_of = np.full(n, -1, dtype=np.int64)  # ring colour index
        self.capsule_of = np.full(n, -1, dtype=np.int64)
        self.jaw_geoms: dict[str, tuple[int, int]] = {}
        self.jaw_bodies: dict[str, tuple[int, int]] = {}
        for i, a in enumerate(ARMS):
            ga, gb = model.geom(f"{a}_jaw_a").id, model.geom(f"{a}_jaw_b").id
            self.jaw_of[ga], self.jaw_of[gb] = 2 * i, 2 * i + 1
            self.jaw_geoms[a] = (ga, gb)
            self.jaw_bodies[a] = (model.body(f"{a}_jaw_a").id, model.body(f"{a}_jaw_b").id)
        self.ring_geoms: dict[str, list[int]] = {}
        for k, c in enumerate(RING_COLOURS):
            ids = [model.geom(f"ring_{c}_{j}").id for j in range(RING_SEGMENTS)]
            self.ring_geoms[c] = ids
            for j, g in enumerate(ids):
                self.ring_of[g], self.capsule_of[g] = k, j
        self.ring_bodies = {c: model.body(f"ring_{c}").id for c in RING_COLOURS}
        # jaw-ring pairs exist only with the "bodies" contact model
        self.pairs = (
            {
                (a, c): np.array(
                    [model.pair(f"{a}_jaw_{s}_{c}_{i}").id for s in ("a", "b") for i in range(RING_SEGMENTS)]
                )
                for a in ARMS
                for c in RING_COLOURS
            }
            if model.npair
            else {}
        )
        self.capsules = np.array(ring_capsules())  # (RING_SEGMENTS, 2, 3) in the ring frame

    def _face_normal(self, data: mujoco.MjData, arm: str, side: int) -> np.ndarray:
        # jaw a's inner face looks along +x of its body frame, jaw b's along -x
        R = data.xmat[self.jaw_bodies[arm][side]].reshape(3, 3)
        return R[:, 0] if side == 0 else -R[:, 0]

    def pinched_ring(self, data: mujoco.MjData, arm: str) -> str | None:
        """The ring whose tube both of ``arm``'s jaws touch within the friction cone, or None."""
        n = data.ncon
        if n == 0:
            return None
        pairs = data.contact.geom[:n]
        arm_i = ARMS.index(arm)
        jaw = self.jaw_of[pairs]
        ring = self.ring_of[pairs]
        # a contact between one of this arm's jaws and a ring capsule, in either order
        hit0 = (jaw[:, 0] // 2 == arm_i) & (jaw[:, 0] >= 0) & (ring[:, 1] >= 0)
        hit1 = (jaw[:, 1] // 2 == arm_i) & (jaw[:, 1] >= 0) & (ring[:, 0] >= 0)
        rows = np.flatnonzero(hit0 | hit1)
        if rows.size == 0:
            return None
        angles: dict[int, tuple[list[float], list[float]]] = {}
        for r in rows:
            jg, rg = (pairs[r, 0], pairs[r, 1]) if hit0[r] else (pairs[r, 1], pairs[r, 0])
            side = int(self.jaw_of[jg] % 2)
            k = int(self.ring_of[rg])
            body = self.ring_bodies[RING_COLOURS[k]]
            R, p = data.xmat[body].reshape(3, 3), data.xpos[body]
            a, b = (R @ self.capsules[self.capsule_of[rg]].T).T + p
            ang = contact_angle_to_face(data.contact.pos[r], a, b, self._face_normal(data, arm, side))
            angles.setdefault(k, ([], []))[side].append(ang)
        for k, (ang_a, ang_b) in angles.items():
            if pinch_holds(ang_a, ang_b):
                return RING_COLOURS[k]
        return None

    def clear_of(self, data: mujoco.MjData, arm: str, ring: str, margin: float = 2e-4) -> bool:
        """True when neither of ``arm``'s jaws is within ``margin`` (m) of ``ring``'s tube."""
        for g in self.jaw_geoms[arm]:
            for rg in self.ring_geoms[ring]:
                if mujoco.mj_geomDistance(self.model, data, g, rg, margin, None) < margin:
                    return False
        return True

    def set_ring_contacts(self, arm: str, ring: str, on: bool) -> None:
        """Switch the contacts between ``arm``'s jaws and ``ring`` on or off (their pairs'
        margin; the jaws keep touching pegs, the board and the other rings). No-op without pairs."""
        if self.pairs:
            self.model.pair_margin[self.pairs[(arm, ring)]] = 0.0 if on else PAIR_OFF_MARGIN


class Grasping:
    """The jaw and grasp logic of a world (see the module docstring)."""

    def __init__(self, world: SimWorld) -> None:
        self.world = world
        self.contacts = JawContacts(world.model)

    def control(self, a: str, st: _ArmState) -> None:
        """One control step of arm ``a``'s jaws (``st``: the world's arm state)."""
        w = self.world
        if not w.bodies:
            self._ghost(a, st)
            return
        if st.suspended is not None and self.contacts.clear_of(w.data, a, st.suspended):
            self.contacts.set_ring_contacts(a, st.suspended, True)
            st.suspended = None
        if st.holding is not None:
            if st.closing:
                return  # holding: the set-point stays where the contact stopped the jaws
            self.release(a, st.holding)  # opening releases the ring
        step = w.jaw_speed * w.control_dt
        st.jaw_set = float(np.clip(st.jaw_goal, st.jaw_set - step, st.jaw_set + step))
        w._set_jaw(a, st.jaw_set)
        if st.closing and st.holding is None and st.suspended is None:
            ring = self.contacts.pinched_ring(w.data, a)
            if ring is None:
                return
            if w.faults.on_grasp(w, a, ring):
                self.attach(a, ring)
                st.jaw_set = w._jaw_physical(a)  # the jaws stay where the tube stopped them
                w._set_jaw(a, st.jaw_set)
            else:
                self.suspend(a, ring)

    def _ghost(self, a: str, st: _ArmState) -> None:
        w = self.world
        goal = max(st.jaw_goal, GHOST_CONTACT_ANGLE) if st.holding is not None else st.jaw_goal
        prev = st.jaw_set
        step = w.jaw_speed * w.control_dt
        st.jaw_set = float(np.clip(goal, prev - step, prev + step))
        if st.holding is not None and st.jaw_goal > GHOST_CONTACT_ANGLE:
            self.release(a, st.holding)
        elif st.closing and st.holding is None and prev > GHOST_CONTACT_ANGLE >= st.jaw_set:
            ring = self._within_ghost_grasp(a)
            if ring is not None and w.faults.on_grasp(w, a, ring):
                self.attach(a, ring)
                st.jaw_set = GHOST_CONTACT_ANGLE
        w._set_jaw(a, st.jaw_set)

    def _within_ghost_grasp(self, arm: str) -> str | None:
        from .world import core_circle_distance

        w = self.world
        tip = w.tool_tip(arm)[:3, 3]
        best, best_d = None, GHOST_GRASP_TOLERANCE
        for c in RING_COLOURS:
            dist = core_circle_distance(tip, w.ring_transform(c))
            if dist <= best_d:
                best, best_d = c, dist
        return best

    def suspend(self, arm: str, ring: str) -> None:
        """``arm``'s jaws pass through ``ring`` until they are clear of it (it slips out)."""
        if not self.world.bodies:
            return  # the ghost instrument touches nothing anyway
        self.world.arms_state[arm].suspended = ring
        self.contacts.set_ring_contacts(arm, ring, False)

    def attach(self, arm: str, ring: str) -> None:
        """Hold ``ring`` in ``arm``'s jaws with their relative pose of now (a weld)."""
        w = self.world
        m, d = w.model, w.data
        b1, b2 = w._link6[arm], w._ring_body[ring]
        R1, R2 = d.xmat[b1].reshape(3, 3), d.xmat[b2].reshape(3, 3)
        rel_quat = np.empty(4)
        mujoco.mju_mat2Quat(rel_quat, (R1.T @ R2).ravel())
        eq = w._weld[(arm, ring)]
        m.eq_data[eq, 0:3] = 0.0  # anchor at body2's origin
        m.eq_data[eq, 3:6] = R1.T @ (d.xpos[b2] - d.xpos[b1])
        m.eq_data[eq, 6:10] = rel_quat
        m.eq_data[eq, 10] = 1.0
        d.eq_active[eq] = 1
        w.arms_state[arm].holding = ring
        # the weld holds the ring: the jaws' own contacts with it would only fight the weld
        # (a 0.34 g body yields to them), so they are off while it is held
        self.contacts.set_ring_contacts(arm, ring, False)

    def detach(self, arm: str, ring: str) -> None:
        """Release the weld; the jaws' contacts with the ring stay off (see :meth:`release`)."""
        self.world.data.eq_active[self.world._weld[(arm, ring)]] = 0
        self.world.arms_state[arm].holding = None

    def release(self, arm: str, ring: str) -> None:
        """The jaws open: the ring is free and touches the jaws again."""
        self.detach(arm, ring)
        self.contacts.set_ring_contacts(arm, ring, True)


__all__ = ["Grasping", "JawContacts"]
