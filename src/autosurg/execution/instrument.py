"""The simulated PSM's instrument against the pegs, for choosing grasps: its shaft and wrist
as the simulator models them (:func:`autosurg.sim.instrument.shaft_and_wrist`), placed by the
arm's nominal kinematics at a commanded tool pose.

A grasp of a ring beside or on a peg puts the 4.2 mm shaft and the 3.5 mm wrist 19 mm above
the tip within millimetres of the peg; the motion's obstacles keep only the tool tip off the
pegs. :func:`instrument_clear` lets the supervisor prefer a grasp at which they clear it
(``Supervisor(grasp_clear=...)``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from autosurg.world import InputError

#: Clearance (m) the instrument's shaft and wrist must keep from every peg at a grasp pose for
#: the grasp to be preferred: a calibrated arm's residual tip error (README "Calibration at
#: start": about 1 mm) plus the settling of the last millimetres of an approach.
INSTRUMENT_PEG_CLEARANCE = 0.0015


def instrument_clear(kinematics: Any, clearance: float = INSTRUMENT_PEG_CLEARANCE) -> Any:
    """``clear(T_world_tip (4, 4), pegs {name: (x, y)}) -> bool`` for a simulated PSM: at the
    joints the arm's inverse kinematics gives for that tool pose, its shaft and wrist
    (:func:`autosurg.sim.instrument.shaft_and_wrist`) keep ``clearance`` (m) from every
    peg; False when the pose is out of reach. The tool tip's own clearance is the motion's
    (pegs as obstacles)."""
    from autosurg.awareness.geometry import segment_distance
    from autosurg.sim.instrument import SHAFT_RADIUS, WRIST_RADIUS, shaft_and_wrist
    from autosurg.sim.kinematics import fk_frames
    from autosurg.world.scene import PEG_HEIGHT, PEG_RADIUS

    def clear(T_world_tip: np.ndarray, pegs: dict) -> bool:
        try:
            q = kinematics.inverse(T_world_tip)
        except InputError:
            return False
        R, p = kinematics.T_world_rcm[:3, :3], kinematics.T_world_rcm[:3, 3]
        low, high, wrist = (R @ v + p for v in shaft_and_wrist(fk_frames(q)))
        for x, y in pegs.values():
            bottom, top = np.array([x, y, 0.0]), np.array([x, y, PEG_HEIGHT])
            if (
                segment_distance(low, high, bottom, top) < SHAFT_RADIUS + PEG_RADIUS + clearance
                or segment_distance(wrist, wrist, bottom, top) < WRIST_RADIUS + PEG_RADIUS + clearance
            ):
                return False
        return True

    return clear


__all__ = ["INSTRUMENT_PEG_CLEARANCE", "instrument_clear"]
