"""Situation awareness: symbolic facts, targets and failure checks from what is sensed.

* :mod:`.scenario_facts` — facts a perfect sensor would report for a scenario file;
* :mod:`.situation` — :class:`Situation`: facts from ring sightings (perception output as
  arrays) and arm kinematics, holds, ring-with-tool tracking;
* :mod:`.targets` — grasp, peg, hand-over and extraction target poses;
* :mod:`.failures` — per-action failure checks (the paper's SA Algorithm) and grasp failure;
* :mod:`.geometry` — ring frames, core-circle distances, on-peg test, segment distances.

World frame (board centre, z up), metres; tool-tip transforms ``T_world_tip`` (4, 4) with
z the approach and x the jaw hinge.
"""

from .failures import Failure, check_carry, check_grasp, check_move_peg, check_move_ring, check_placement
from .geometry import JAW_CONTACT_ANGLE, core_circle_distance, grasp_transform, ring_frame, ring_on_peg
from .scenario_facts import arms_reaching, facts_from_scenario
from .situation import ArmReading, RingSighting, Situation
from .targets import extraction_target, grasp_candidates, grasp_target, handover_targets, opposite_grasp, peg_target

__all__ = [
    "ArmReading",
    "Failure",
    "JAW_CONTACT_ANGLE",
    "RingSighting",
    "Situation",
    "arms_reaching",
    "check_carry",
    "check_grasp",
    "check_move_peg",
    "check_move_ring",
    "check_placement",
    "core_circle_distance",
    "extraction_target",
    "facts_from_scenario",
    "grasp_candidates",
    "grasp_target",
    "grasp_transform",
    "handover_targets",
    "opposite_grasp",
    "peg_target",
    "ring_frame",
    "ring_on_peg",
]
