"""Low-level motion: Dynamic Movement Primitives learned from demonstrations.

Notation shared by the whole package (world frame of DESIGN.md: board centre, z up, metres,
seconds; quaternions ``(w, x, y, z)``):

* ``x, v`` position and scaled velocity (``v = τ ẋ``), ``x0`` start, ``g`` goal, ``s`` phase;
* ``q, η`` orientation and scaled angular velocity (``η = τ ω``, world frame), ``q0``, ``g_o``;
* ``K, D = 2√K`` stiffness and damping, ``α`` canonical decay, ``τ`` duration;
* ``f̂`` forcing terms learned in the normalised frame (start 0, goal 1, duration 1);
* obstacles are superquadrics; their coupling ``φ = −∇U`` enters the ``τ v̇`` equation.

Public API: :class:`PositionDMP`, :class:`QuaternionDMP`, :class:`CartesianDMP` (verbs
``learn``, ``open_loop``, ``reset``, ``step``), :class:`DMPConfig`, obstacles
(:class:`Superquadric`, :func:`peg_obstacle`, :func:`pegs_as_obstacles`, :class:`ObstacleSet`),
demonstrations (:class:`Demonstration`, writers/loaders, the JIGSAWS loader, the synthetic
generator), the :class:`GestureLibrary` and time laws that run a path as fast as an arm can
track it (:class:`SpeedLimits`, :func:`time_law`, :func:`line_duration`).
"""

from .bases import BASES, basis_parameters, basis_values, design_matrix, forcing, phase
from .demonstrations import (
    Demonstration,
    load_demonstration,
    load_demonstrations,
    load_jigsaws_kinematics,
    save_demonstration,
)
from .dmp import CartesianDMP, DMPConfig, ObstacleSet, PositionDMP, QuaternionDMP, StepResult, Trajectory
from .library import GESTURES, GestureLibrary, gesture_of_action
from .obstacles import Superquadric, coupling, peg_obstacle, pegs_as_obstacles
from .rotodilatation import minimal_rotation, roto_dilatation, upright_rotation
from .synthetic import DemoGenerator, UserModel, generate_demonstrations
from .timing import SpeedLimits, TimeLaw, line_duration, time_law

__all__ = [
    "BASES",
    "CartesianDMP",
    "DMPConfig",
    "DemoGenerator",
    "Demonstration",
    "GESTURES",
    "GestureLibrary",
    "ObstacleSet",
    "PositionDMP",
    "QuaternionDMP",
    "SpeedLimits",
    "StepResult",
    "Superquadric",
    "TimeLaw",
    "Trajectory",
    "UserModel",
    "basis_parameters",
    "basis_values",
    "coupling",
    "design_matrix",
    "forcing",
    "generate_demonstrations",
    "gesture_of_action",
    "line_duration",
    "load_demonstration",
    "load_demonstrations",
    "load_jigsaws_kinematics",
    "minimal_rotation",
    "peg_obstacle",
    "pegs_as_obstacles",
    "phase",
    "roto_dilatation",
    "save_demonstration",
    "time_law",
    "upright_rotation",
]
