"""autosurg: autonomous peg-and-ring on a (simulated) da Vinci Research Kit.

Reproduces and extends Ginesi, Meli, Roberti, Sansonetto and Fiorini, "Autonomous task
planning and situation awareness in robotic surgery", IROS 2020: an ASP task planner
(clingo), Dynamic Movement Primitives learned from demonstrations, and a
situation-awareness module fed by RGBD point clouds.
"""

__version__ = "0.1.0"
