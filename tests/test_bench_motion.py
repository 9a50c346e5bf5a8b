"""``autosurg bench motion`` compares the same work with movement_primitives.

Checked here: the peg clearance the rows report against hand-computed distances; the rollout
rows run both libraries with the same integrator, steps and weights, the reference reproduces
our obstacle-free path, and that path really passes through a peg while ours with obstacles
clears every peg (so the obstacle row measures obstacle terms that change the path); the
point-obstacle coupling acts on the position only.
"""

from __future__ import annotations

import numpy as np
import pytest

from autosurg.bench import motion
from autosurg.bench.motion import GOAL, START, _PointObstacles, peg_clearance
from autosurg.motion import CartesianDMP, DMPConfig, generate_demonstrations
from autosurg.world.scene import PEG_HEIGHT, PEG_RADIUS

PEG = {"only": (0.01, -0.02)}


@pytest.mark.parametrize(
    "point,expected",
    [
        ((0.01 + PEG_RADIUS + 0.001, -0.02, 0.01), 0.001),  # 1 mm beside the side
        ((0.01, -0.02, PEG_HEIGHT + 0.003), 0.003),  # 3 mm above the top
        ((0.01 + PEG_RADIUS + 0.003, -0.02, PEG_HEIGHT + 0.004), 0.005),  # off the rim: 3-4-5
        ((0.01, -0.02, 0.01), -PEG_RADIUS),  # on the axis: a radius deep
        ((0.01 + 0.5 * PEG_RADIUS, -0.02, PEG_HEIGHT - 0.0002), -0.0002),  # just under the top
    ],
)
def test_peg_clearance_is_the_distance_to_the_cylinder(point: tuple[float, float, float], expected: float) -> None:
    assert peg_clearance(np.array([point]), PEG) == pytest.approx(expected, abs=1e-12)


def test_point_obstacles_steer_the_position_only() -> None:
    couplings = _PointObstacles(np.array([[0.0, 0.01, 0.0]]))
    cd, cdd = couplings.coupling(np.zeros(3), np.array([0.0, 0.1, 0.001]))  # heading at the point
    assert np.all(cd == 0) and np.linalg.norm(cdd) > 0
    cd, cdd = couplings.coupling(np.array([1.0, 0.0, 0.0, 0.0]), np.array([0.0, 0.1, 0.001]))  # a quaternion
    assert np.all(cd == 0) and np.all(cdd == 0)


def test_rollout_rows_compare_the_same_motion() -> None:
    demos = [d for d in generate_demonstrations(seed=motion.SEED) if d.gesture == "move_ring"]
    dmp = CartesianDMP().learn(demos)
    gaussian = CartesianDMP(DMPConfig(basis="gaussian", rotation="upright")).learn(demos)
    free, avoiding = motion._rollout_rows(dmp, gaussian, repeat=1, console=None)
    assert (free["name"], avoiding["name"]) == ("rollout_1khz_pose", "rollout_1khz_pose_8obstacles")
    for row in (free, avoiding):
        assert row["steps"] == row["movement_primitives_steps"] == 1000
        assert row["n_weights_per_dim"] == 51 and row["tau_s"] == 1.0 and row["dt_s"] == 1e-3
        assert (
            "semi-implicit Euler" in row["integrator"]
            and "semi-implicit Euler" in row["movement_primitives_integrator"]
        )
        assert row["speedup_vs_movement_primitives"] == row["movement_primitives_median_s"] / row["median_s"]
    # the reference does our motion: its path stays within a millimetre of ours
    assert free["movement_primitives_path_deviation_mm"] < 1.0
    # the free path goes through a peg, the avoiding one clears them all: the obstacles matter
    assert free["min_peg_clearance_mm"] < 0 < avoiding["min_peg_clearance_mm"]
    assert avoiding["free_min_peg_clearance_mm"] == free["min_peg_clearance_mm"]
    assert avoiding["goal_error_mm"] < 1.0
    assert "obstacle models differ" in avoiding["note"]
    # the two rows start and end at the bench's poses
    traj = dmp.open_loop(START, GOAL, tau=1.0, dt=1e-3, duration=1.0)
    assert np.allclose(traj.position[0], START.position) and np.linalg.norm(traj.position[-1] - GOAL.position) < 1e-3
