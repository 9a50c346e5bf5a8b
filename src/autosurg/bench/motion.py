"""``autosurg bench motion``: learning, 1 kHz pose rollouts with and without the pegs, online step.

Rows (DESIGN.md format):

* ``learn_120_demos``: time to learn ``move_ring`` from its 120 synthetic demonstrations
  (seed 0), with ``reproduction_error_mm`` (single-demonstration reproduction),
  ``batch_fit_error_mm`` and ``demo_deviation_mm`` (see :mod:`autosurg.motion.evaluation`);
* ``rollout_1khz_pose``: the learned gesture rolled out for 1 s at 1 kHz (1000 steps),
  position + orientation, no obstacles, from ``START`` to ``GOAL`` (a low move past the red
  and grey1 pegs). In the same process ``movement_primitives``' CartesianDMP does the same
  work: it imitates our rollout with 51 weights per dimension (our N + 1), the same gains
  (α_y = D, β_y = K / D) and the same ``−K(g − x0)s`` term (its ``smooth_scaling``), τ = 1,
  dt = 1 ms, and integrates with semi-implicit Euler as we do (``euler-cython`` for position,
  its Cython quaternion step); ``movement_primitives_path_deviation_mm`` shows it reproduces
  our path. Bases differ: ours are the paper's compactly supported mollifiers, its are
  Gaussians; ``gaussian_basis_median_s`` times our rollout with Gaussian bases for comparison.
  ``movement_primitives_rk4_median_s`` is its default integrator, for information;
* ``rollout_1khz_pose_8obstacles``: the same motion with the 8 pegs of ``DEFAULT_PEGS`` as
  obstacles. The obstacle-free path passes through pegs (``free_min_peg_clearance_mm`` < 0,
  checked) and ours with obstacles does not (``min_peg_clearance_mm`` > 0, checked), so the
  obstacle terms change the path. The obstacle models differ and cannot be made equal: ours
  are superquadric volumes with a static potential (numba kernel), movement_primitives offers
  point obstacles only (the steering-angle coupling of Hoffmann et al. 2009 with its default
  γ and β, a Python callback); it runs with one point at the centre of each peg, on the
  position only;
* ``online_step``: one ``CartesianDMP.step`` at 1 kHz with a goal that moves every step and
  the 8 peg obstacles, median over a whole motion (``numpy_step_median_s``: the plain path).

Peg clearances are geometric: the distance from the tool tip to the nearest peg (a cylinder
of the scene's radius and height standing on the board), negative inside it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from autosurg.bench.common import time_calls
from autosurg.motion import (
    CartesianDMP,
    Demonstration,
    DMPConfig,
    ObstacleSet,
    Trajectory,
    generate_demonstrations,
    pegs_as_obstacles,
)
from autosurg.motion.evaluation import reproduction_errors
from autosurg.world import Pose
from autosurg.world.scene import DEFAULT_PEGS, PEG_HEIGHT, PEG_RADIUS

SEED = 0
TARGETS = {"learn_120_demos": 0.5, "rollout_1khz_pose_8obstacles": 5e-3, "online_step": 20e-6}
# a low move on the board from beside the red peg to past grey1: the straight path crosses both
START = Pose(np.array([-0.08, 0.03, 0.0015]), np.array([0.0, 1.0, 0.0, 0.0]))
GOAL = Pose(np.array([-0.015, 0.05, 0.0015]), np.array([0.2, 0.97, 0.1, 0.0]) / np.linalg.norm([0.2, 0.97, 0.1, 0.0]))
TAU, DT, DURATION = 1.0, 1e-3, 1.0
OURS_INTEGRATOR = "semi-implicit Euler (numba kernel), exact phase"
MP_INTEGRATOR = "semi-implicit Euler (euler-cython position, Cython quaternion step), exact phase"


def peg_clearance(
    points: np.ndarray,
    pegs: dict[str, tuple[float, float]] = DEFAULT_PEGS,
    radius: float = PEG_RADIUS,
    height: float = PEG_HEIGHT,
) -> float:
    """Smallest distance (m) from points (n, 3), world frame, to solid cylinders of ``radius``
    and ``height`` standing on z = 0 at ``pegs``; negative (minus the depth) inside one."""
    best = math.inf
    for x, y in pegs.values():
        radial = np.hypot(points[:, 0] - x, points[:, 1] - y) - radius
        above = points[:, 2] - height
        inside = (radial < 0) & (above < 0) & (points[:, 2] >= 0)
        outside = np.hypot(np.maximum(radial, 0.0), np.maximum(above, 0.0))
        best = min(best, float(np.min(np.where(inside, np.maximum(radial, above), outside))))
    return best


def run(repeat: int | None, console: Any) -> list[dict[str, Any]]:
    repeat = repeat or 10
    demos = [d for d in generate_demonstrations(seed=SEED) if d.gesture == "move_ring"]
    rows = [_learn_row(demos, repeat, console)]
    dmp = CartesianDMP().learn(demos)
    gaussian = CartesianDMP(DMPConfig(basis="gaussian", rotation="upright")).learn(demos)
    rows += _rollout_rows(dmp, gaussian, repeat, console)
    rows.append(_step_row(dmp, repeat))
    for row in rows:
        if row["name"] in TARGETS:
            row["target_s"] = TARGETS[row["name"]]
        row["seed"] = SEED
    return rows


def _learn_row(demos: list[Demonstration], repeat: int, console: Any) -> dict[str, Any]:
    CartesianDMP().learn(demos[:2])  # warm the numba caches and scipy imports
    med, samples, dmp = time_calls(lambda: CartesianDMP().learn(demos), repeat)
    if console is not None:
        console.print("computing reproduction errors over the 120 demonstrations ...")
    err = reproduction_errors(dmp, demos)
    return {"name": "learn_120_demos", "median_s": med, "runs": len(samples), "n_demos": len(demos), **err}


def _rollout_rows(dmp: CartesianDMP, gaussian: CartesianDMP, repeat: int, console: Any) -> list[dict[str, Any]]:
    obstacles = ObstacleSet(pegs_as_obstacles(DEFAULT_PEGS))
    runs = max(repeat, 20)
    med_free, n_free, free = time_calls(lambda: dmp.open_loop(START, GOAL, TAU, DT, DURATION), runs, warmup=2)
    med_obst, n_obst, avoided = time_calls(
        lambda: dmp.open_loop(START, GOAL, TAU, DT, DURATION, obstacles=obstacles), runs, warmup=2
    )
    med_gauss, _, _ = time_calls(lambda: gaussian.open_loop(START, GOAL, TAU, DT, DURATION), runs, warmup=2)
    if len(free) != 1001 or len(avoided) != 1001:
        raise RuntimeError(f"rollouts of {len(free)} and {len(avoided)} samples, expected 1001")
    free_clear, clear = peg_clearance(free.position), peg_clearance(avoided.position)
    # like with like: the obstacle row is only a test of the obstacle terms if they change the path
    if not (free_clear < 0 < clear):
        raise RuntimeError(
            f"the obstacle-free path must pass through a peg and the avoiding one clear them all; "
            f"clearances {free_clear * 1e3:.2f} mm and {clear * 1e3:.2f} mm"
        )
    common = {
        "runs": len(n_free),
        "steps": 1000,
        "tau_s": TAU,
        "dt_s": DT,
        "n_weights_per_dim": dmp.config.n_bases,
        "integrator": OURS_INTEGRATOR,
        "basis": dmp.config.basis,
    }
    rows = [
        {
            "name": "rollout_1khz_pose",
            "median_s": med_free,
            **common,
            "gaussian_basis_median_s": med_gauss,
            "min_peg_clearance_mm": free_clear * 1e3,
        },
        {
            "name": "rollout_1khz_pose_8obstacles",
            "median_s": med_obst,
            **common,
            "runs": len(n_obst),
            "obstacle_model": "8 pegs as superquadric volumes, static potential (numba kernel)",
            "min_peg_clearance_mm": clear * 1e3,
            "free_min_peg_clearance_mm": free_clear * 1e3,
            "min_isopotential": float(min(np.min(ob.isopotential(avoided.position)) for ob in obstacles.obstacles)),
            "goal_error_mm": float(np.linalg.norm(avoided.position[-1] - GOAL.position) * 1e3),
        },
    ]
    try:
        reference = _movement_primitives(free, dmp.config.K, repeat)
    except ImportError as exc:
        if console is not None:
            console.print(f"movement_primitives not available ({exc}); pip install 'autosurg[bench]'")
        return rows
    for row, ref in zip(rows, reference, strict=True):
        row.update(ref)
        row["movement_primitives_integrator"] = MP_INTEGRATOR
        row["movement_primitives_basis"] = "gaussian"
        row["speedup_vs_movement_primitives"] = ref["movement_primitives_median_s"] / row["median_s"]
    rows[1]["note"] = (
        "obstacle models differ: ours superquadric peg volumes; movement_primitives point obstacles "
        "at the peg centres (steering angle, Hoffmann et al. 2009), its only 3-D obstacle coupling"
    )
    return rows


class _PointObstacles:
    """movement_primitives' point-obstacle couplings at the peg centres, summed; on the position
    only (its CartesianDMP hands the same coupling to the quaternion step, with y of shape (4,))."""

    def __init__(self, points: np.ndarray) -> None:
        from movement_primitives.dmp._coupling_terms import CouplingTermObstacleAvoidance3D

        self.terms = [CouplingTermObstacleAvoidance3D(p) for p in points]

    def coupling(self, y: np.ndarray, yd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cd, cdd = np.zeros(3), np.zeros(3)
        if y.shape[0] != 3:
            return cd, cdd
        for term in self.terms:
            _, acc = term.coupling(y, yd)
            cdd += acc
        return cd, cdd


def _movement_primitives(free: Trajectory, K: float, repeat: int) -> list[dict[str, Any]]:
    """The reference's keys for the obstacle-free row and the obstacle row."""
    from movement_primitives.dmp import CartesianDMP as MPCartesianDMP

    if free.quaternion is None:
        raise ValueError("movement_primitives reference: the rollout has no orientation to imitate.")
    Y = np.hstack([free.position, free.quaternion])  # movement_primitives uses (x, y, z, qw, qx, qy, qz)
    D = 2.0 * math.sqrt(K)
    mp = MPCartesianDMP(
        execution_time=TAU, dt=DT, n_weights_per_dim=51, int_dt=DT, smooth_scaling=True, alpha_y=D, beta_y=K / D
    )
    mp.imitate(free.t, Y)
    mp.configure(start_y=Y[0], goal_y=Y[-1])
    euler = {"step_function": "euler-cython", "quaternion_step_function": "cython"}
    med, samples, (T, Ymp) = time_calls(lambda: mp.open_loop(**euler), repeat)
    med_rk4, _, _ = time_calls(lambda: mp.open_loop(step_function="rk4-cython", quaternion_step_function="cython"), 3)
    free_row = {
        "movement_primitives_median_s": med,
        "movement_primitives_runs": len(samples),
        "movement_primitives_steps": int(len(T) - 1),
        "movement_primitives_rk4_median_s": med_rk4,
        "movement_primitives_path_deviation_mm": float(
            np.max(np.linalg.norm(Ymp[:, :3] - free.position, axis=1)) * 1e3
        ),
        "movement_primitives_min_peg_clearance_mm": peg_clearance(Ymp[:, :3]) * 1e3,
    }
    points = np.array([[x, y, PEG_HEIGHT / 2] for x, y in DEFAULT_PEGS.values()])
    couplings = _PointObstacles(points)
    med_obst, samples_obst, (_, Yobst) = time_calls(lambda: mp.open_loop(**euler, coupling_term=couplings), 3, warmup=0)
    obst_row = {
        "movement_primitives_median_s": med_obst,
        "movement_primitives_runs": len(samples_obst),
        "movement_primitives_steps": int(len(T) - 1),
        "movement_primitives_obstacle_model": "8 point obstacles at the peg centres, steering angle "
        f"(gamma {couplings.terms[0].gamma:g}, beta {couplings.terms[0].beta:.4g}), Python callback",
        "movement_primitives_min_peg_clearance_mm": peg_clearance(Yobst[:, :3]) * 1e3,
        "movement_primitives_free_min_peg_clearance_mm": free_row["movement_primitives_min_peg_clearance_mm"],
        "movement_primitives_goal_error_mm": float(np.linalg.norm(Yobst[-1, :3] - GOAL.position) * 1e3),
    }
    return [free_row, obst_row]


def _step_row(dmp: CartesianDMP, repeat: int) -> dict[str, Any]:
    obstacles = ObstacleSet(pegs_as_obstacles(DEFAULT_PEGS))
    goals = [Pose(GOAL.position + np.array([0.0, 0.01 * k / 1000, 0.0]), GOAL.quaternion) for k in range(1000)]

    def motion(d: CartesianDMP, n: int = 1000) -> int:
        d.reset(START, GOAL, tau=TAU, obstacles=obstacles)
        for k in range(n):
            d.step(DT, goal=goals[k])
        return n

    med, samples, n = time_calls(lambda: motion(dmp), repeat)
    plain = CartesianDMP(dmp.config, backend="numpy")
    plain.load_arrays(dmp.to_arrays())
    med_np, _, n_np = time_calls(lambda: motion(plain, 100), 3)
    return {
        "name": "online_step",
        "median_s": med / n,
        "runs": len(samples),
        "steps_per_run": n,
        "numpy_step_median_s": med_np / n_np,
    }
