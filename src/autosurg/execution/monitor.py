"""Safety measured from the simulator's ground truth, watching each control cycle from outside
the supervisor (which never reads it): the tool tips' distance, commanded joints outside their
limits, tool-peg contacts while moving, the tracking error and the cycles in which an arm
was commanded faster than its joints can follow; the simulator's fault log is forwarded to
the episode log for the record.

Tool-peg contact is measured on the instrument as the simulator models it (shaft, wrist and
jaws, :mod:`autosurg.sim.instrument`, by
:meth:`autosurg.sim.truth.GroundTruth.instrument_peg_distance`), not on a stand-in: a peg
the 4.2 mm shaft or the 3.5 mm wrist brushes is a contact, as it is in the physics."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from autosurg.world import ARMS

from .log import EpisodeLog

if TYPE_CHECKING:
    from .supervisor import Supervisor

#: The instrument touches a peg when its geoms come closer than this to the peg's surface
#: (m): MuJoCo's soft contacts let touching bodies sit a few micrometres apart or inside
#: each other.
PEG_CONTACT = 1e-4
#: Tool tips closer than this (m) are an unsafe event (issue 12's safety target).
UNSAFE_TIP_DISTANCE = 0.005
#: Distances are measured up to this far (m); the clearance is reported up to it.
CLEARANCE_RANGE = 0.01


_ORIGIN = np.array([0.0, 0.0, 0.0, 1.0])


class GroundTruthMonitor:
    """Measures safety from the simulator's ground truth every control cycle and forwards the
    simulator's fault log to the episode log (for the record; the supervisor never reads it).

    Attributes
    ----------
    min_tip_distance : smallest distance between the two tool tips (m)
    joint_violations : control cycles with a commanded joint set-point outside the limits
    peg_contacts : list of (time, arm, peg) where the instrument touched a peg while moving
        (a new entry when the same contact lasts: one per 0.2 s)
    min_peg_clearance : smallest distance from the moving instrument (shaft, wrist, jaws) to a
        peg surface (m; at most :data:`CLEARANCE_RANGE`, negative when they interpenetrate)
    max_tracking_error : largest distance between the commanded tool tip (where the
        commanded joints put it by the true kinematics, the hidden joint and remote-centre
        offsets included, backlash not) and the true one (m)
    rate_limited_cycles : control cycles (summed over the arms) in which an arm was commanded
        further than its joints' speed limits let the set-points move in one cycle, so the
        arm left the commanded path
    startup_rate_limited_cycles, startup_max_tracking_error : the same two during the
        supervisor's start-up phase (``sup.starting_up``: the calibration's joint moves are
        commanded at once and left to the set-points' rate limits), kept apart; the tool
        tips' distance, the joint limits and the peg contacts count in every phase
    """

    def __init__(self, world: Any, log: EpisodeLog) -> None:
        from autosurg.sim.kinematics import JOINT_LIMITS, forward_kinematics
        from autosurg.sim.world import JOINT_SPEED

        self.world, self.log = world, log
        self.limits = JOINT_LIMITS
        self._lo, self._hi = JOINT_LIMITS[:, 0] - 1e-9, JOINT_LIMITS[:, 1] + 1e-9
        self.speed_step = JOINT_SPEED * world.control_dt
        self.min_tip_distance = math.inf
        self.joint_violations = 0
        self.peg_contacts: list[tuple[float, str, str]] = []
        self.min_peg_clearance = math.inf
        self.max_tracking_error = 0.0
        self.rate_limited_cycles = 0
        self.startup_rate_limited_cycles = 0
        self.startup_max_tracking_error = 0.0
        self._faults_seen = 0
        self._prev_tip = {a: None for a in ARMS}
        self._pegs = list(world.scenario.pegs)
        self._fk = forward_kinematics
        self._offsets = {a: world.errors.arms[a].joint_offsets for a in ARMS}
        self._true_rcm = {}
        for a in ARMS:
            T = world.layout.T_world_rcm[a].copy()
            T[:3, 3] += world.errors.arms[a].rcm_offset
            self._true_rcm[a] = T

    def __call__(self, sup: Supervisor | None) -> None:
        """One control cycle's measurements; ``sup`` the supervisor that runs the cycle
        (None: the world is watched outside an episode, which has no start-up phase)."""
        w = self.world
        tips = {a: w.tool_tip(a) for a in ARMS}
        self.min_tip_distance = min(
            self.min_tip_distance, float(np.linalg.norm(tips[ARMS[0]][:3, 3] - tips[ARMS[1]][:3, 3]))
        )
        for a in ARMS:
            st = w.arms_state[a]
            q = st.q_goal
            if (q < self._lo).any() or (q > self._hi).any():
                self.joint_violations += 1
            # observers run after the cycle's commands: a set-point more than one control
            # step of the speed limits behind the command will be clipped
            starting = sup is not None and sup.starting_up
            if np.any(np.abs(q - st.q_set) > self.speed_step + 1e-12):
                if starting:
                    self.startup_rate_limited_cycles += 1
                else:
                    self.rate_limited_cycles += 1
            # where the commanded joints put the tip by the true kinematics (hidden offsets
            # included): the nominal model would count the arm's kinematic error as lag
            err = float(
                np.linalg.norm(self._true_rcm[a] @ self._fk(q + self._offsets[a]) @ _ORIGIN - tips[a] @ _ORIGIN)
            )
            if starting:
                self.startup_max_tracking_error = max(self.startup_max_tracking_error, err)
            else:
                self.max_tracking_error = max(self.max_tracking_error, err)
            p = tips[a][:3, 3]
            prev = self._prev_tip[a]
            self._prev_tip[a] = p.copy()
            if prev is None or np.linalg.norm(p - prev) < 1e-6:
                continue  # not moving
            for peg in self._pegs:
                d = w.instrument_peg_distance(a, peg, CLEARANCE_RANGE)
                self.min_peg_clearance = min(self.min_peg_clearance, d)
                if d >= PEG_CONTACT:
                    continue
                now = _supervisor_time(sup, w.time)  # the log's time base
                if (
                    not self.peg_contacts
                    or self.peg_contacts[-1][1:] != (a, peg)
                    or now - self.peg_contacts[-1][0] > 0.2
                ):
                    self.peg_contacts.append((round(now, 3), a, peg))
        log = w.faults.log
        while self._faults_seen < len(log):
            r = log[self._faults_seen]
            self._faults_seen += 1
            t = _supervisor_time(sup, r.time)
            extra = {"world_t": r.time} if t != r.time else {}
            self.log.write("fault", t, kind=r.kind, detail=r.detail, fired=r.fired, **extra)

    def summary(self) -> dict:
        return {
            "min_tip_distance_mm": round(self.min_tip_distance * 1000, 2),
            "joint_limit_violations": self.joint_violations,
            "peg_contacts": [list(c) for c in self.peg_contacts],
            "min_peg_clearance_mm": round(self.min_peg_clearance * 1000, 2)
            if math.isfinite(self.min_peg_clearance)
            else None,
            "max_tracking_error_mm": round(self.max_tracking_error * 1000, 2),
            "rate_limited_cycles": self.rate_limited_cycles,
            "startup_max_tracking_error_mm": round(self.startup_max_tracking_error * 1000, 2),
            "startup_rate_limited_cycles": self.startup_rate_limited_cycles,
        }


def _supervisor_time(sup: Any, world_t: float) -> float:
    """The supervisor's time at world time ``world_t``: they differ after a hold from the
    console (:class:`autosurg.execution.control.PausableClock`), which the world goes on through."""
    outer = getattr(getattr(sup, "clock", None), "outer_time", None)
    return round(float(outer(world_t)), 6) if outer is not None else world_t


__all__ = ["CLEARANCE_RANGE", "GroundTruthMonitor", "PEG_CONTACT"]
