"""Shared vocabulary of autosurg: names, poses, sensed facts, scenarios, errors, and the scene's
physical constants (:mod:`autosurg.world.scene`: board, pegs, rings, default layout, hand-over point).

Notation used across the code base: SI units (m, s, rad); quaternions ``(w, x, y, z)``;
frames ``world`` (board centre, z up), ``camera``, ``psm1_rcm``, ``psm2_rcm``, ``tool``;
``T_a_b`` maps frame-b coordinates to frame a. ASP names are the paper's (see
:mod:`autosurg.world.vocabulary`).
"""

from .errors import AutosurgError, InconsistentFactsError, InputError, ScenarioError
from .facts import SensedFacts
from .pose import Pose
from .rotations import matrix_to_quaternion, quaternion_to_matrix
from .scenario import RingState, Scenario, builtin_names, load_scenario, parse_scenario
from .vocabulary import ARMS, COLOUR_RGB, GREY_PEGS, PEG_NAMES, RING_COLOURS, SIDES, is_grey, other_arm

__all__ = [
    "ARMS",
    "AutosurgError",
    "COLOUR_RGB",
    "GREY_PEGS",
    "InconsistentFactsError",
    "InputError",
    "PEG_NAMES",
    "Pose",
    "RING_COLOURS",
    "RingState",
    "SIDES",
    "Scenario",
    "ScenarioError",
    "SensedFacts",
    "builtin_names",
    "is_grey",
    "load_scenario",
    "matrix_to_quaternion",
    "other_arm",
    "parse_scenario",
    "quaternion_to_matrix",
]
