"""``autosurg bench motion``: learning, 1 kHz pose rollout with 8 peg obstacles, online step.

Rows (DESIGN.md format):

* ``learn_120_demos``: time to learn ``move_ring`` from its 120 synthetic demonstrations
  (seed 0), with ``reproduction_error_mm`` (single-demonstration reproduction),
  ``batch_fit_error_mm`` and ``demo_deviation_mm`` (see :mod:`autosurg.motion.evaluation`);
* ``rollout_1khz_pose_8obstacles``: a 1 s rollout at 1 kHz (1000 steps) of position +
  orientation with the 8 pegs of ``DEFAULT_PEGS`` as static obstacles (numba kernel), and in the
  same process ``movement_primitives``' CartesianDMP (its compiled path: ``rk4-cython`` for
  position, the Cython quaternion step) imitating the same trajectory with 51 weights per
  dimension, run for the same 1000 steps of 1 ms (``movement_primitives_median_s``,
  ``speedup_vs_movement_primitives``). Its obstacle coupling exists only as a Python callback
  for point obstacles, so the reference runs without obstacles (its fastest path: the
  comparison is conservative); ``movement_primitives_8obstacles_median_s`` times it with eight
  of its point-obstacle couplings for information;
* ``online_step``: one ``CartesianDMP.step`` at 1 kHz with a goal that moves every step and
  the 8 peg obstacles, median over a whole motion (``numpy_step_median_s``: the plain path).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from autosurg.bench.common import time_calls
from autosurg.motion import CartesianDMP, ObstacleSet, generate_demonstrations, pegs_as_obstacles
from autosurg.motion.evaluation import reproduction_errors
from autosurg.world import Pose
from autosurg.world.scenario import DEFAULT_PEGS

SEED = 0
TARGETS = {"learn_120_demos": 0.5, "rollout_1khz_pose_8obstacles": 5e-3, "online_step": 20e-6}


def run(repeat: int | None, console: Any) -> list[dict[str, Any]]:
    repeat = repeat or 10
    demos = [d for d in generate_demonstrations(seed=SEED) if d.gesture == "move_ring"]
    rows = [_learn_row(demos, repeat, console)]
    dmp = CartesianDMP().learn(demos)
    rows.append(_rollout_row(dmp, repeat, console))
    rows.append(_step_row(dmp, repeat))
    for row in rows:
        row["target_s"] = TARGETS[row["name"]]
        row["seed"] = SEED
    return rows


def _learn_row(demos, repeat: int, console: Any) -> dict[str, Any]:
    CartesianDMP().learn(demos[:2])  # warm the numba caches and scipy imports
    med, samples, dmp = time_calls(lambda: CartesianDMP().learn(demos), repeat)
    if console is not None:
        console.print("computing reproduction errors over the 120 demonstrations ...")
    err = reproduction_errors(dmp, demos)
    return {"name": "learn_120_demos", "median_s": med, "runs": len(samples), "n_demos": len(demos), **err}


def _start_goal() -> tuple[Pose, Pose]:
    # from above the red peg side to a ring position on the right: crosses the board and its pegs
    start = Pose(np.array([-0.06, 0.02, 0.03]), np.array([0.0, 1.0, 0.0, 0.0]))
    q = np.array([0.2, 0.97, 0.1, 0.0])
    goal = Pose(np.array([0.05, -0.01, 0.0015]), q / np.linalg.norm(q))
    return start, goal


def _rollout_row(dmp: CartesianDMP, repeat: int, console: Any) -> dict[str, Any]:
    start, goal = _start_goal()
    obstacles = ObstacleSet(pegs_as_obstacles(DEFAULT_PEGS))
    run_ours = lambda: dmp.open_loop(start, goal, tau=1.0, dt=1e-3, duration=1.0, obstacles=obstacles)
    med, samples, traj = time_calls(run_ours, max(repeat, 20), warmup=2)
    assert len(traj) == 1001
    row: dict[str, Any] = {"name": "rollout_1khz_pose_8obstacles", "median_s": med, "runs": len(samples), "steps": 1000}
    clear = [np.min(ob.isopotential(traj.position)) for ob in obstacles.obstacles]
    row["min_isopotential"] = float(np.min(clear))
    try:
        ref = _movement_primitives(traj, repeat)
    except ImportError as exc:
        if console is not None:
            console.print(f"movement_primitives not available ({exc}); pip install 'autosurg[bench]'")
        return row
    row.update(ref)
    row["speedup_vs_movement_primitives"] = ref["movement_primitives_median_s"] / med
    return row


def _movement_primitives(traj, repeat: int) -> dict[str, Any]:
    from movement_primitives.dmp import CartesianDMP as MPCartesianDMP
    from movement_primitives.dmp._coupling_terms import CouplingTermObstacleAvoidance3D

    Y = np.hstack([traj.position, traj.quaternion])  # movement_primitives uses (x, y, z, qw, qx, qy, qz)
    mp = MPCartesianDMP(execution_time=1.0, dt=1e-3, n_weights_per_dim=51, int_dt=1e-3)
    mp.imitate(traj.t, Y)
    mp.configure(start_y=Y[0], goal_y=Y[-1])
    run_mp = lambda: mp.open_loop(step_function="rk4-cython", quaternion_step_function="cython")
    med, samples, (T, _) = time_calls(run_mp, repeat)
    out = {"movement_primitives_median_s": med, "movement_primitives_runs": len(samples),
           "movement_primitives_steps": int(len(T) - 1)}

    class _Several:
        """Eight point obstacles at the peg tops (its coupling is a Python callback)."""

        def __init__(self) -> None:
            self.terms = [CouplingTermObstacleAvoidance3D(np.array([x, y, 0.025])) for x, y in DEFAULT_PEGS.values()]

        def coupling(self, y, yd):
            cd, cdd = np.zeros(3), np.zeros(3)
            for term in self.terms:
                a, b = term.coupling(y[:3], yd[:3])
                cd += a
                cdd += b
            return cd, cdd

    several = _Several()
    t0 = time.perf_counter()
    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        mp.open_loop(step_function="rk4-cython", quaternion_step_function="cython", coupling_term=several)
        runs.append(time.perf_counter() - t0)
    out["movement_primitives_8obstacles_median_s"] = float(np.median(runs))
    return out


def _step_row(dmp: CartesianDMP, repeat: int) -> dict[str, Any]:
    start, goal = _start_goal()
    obstacles = ObstacleSet(pegs_as_obstacles(DEFAULT_PEGS))
    goals = [Pose(goal.position + np.array([0.0, 0.01 * k / 1000, 0.0]), goal.quaternion) for k in range(1000)]

    def motion(d: CartesianDMP, n: int = 1000) -> int:
        d.reset(start, goal, tau=1.0, obstacles=obstacles)
        for k in range(n):
            d.step(1e-3, goal=goals[k])
        return n

    med, samples, n = time_calls(lambda: motion(dmp), repeat)
    plain = CartesianDMP(dmp.config, backend="numpy")
    plain.load_arrays(dmp.to_arrays())
    med_np, _, n_np = time_calls(lambda: motion(plain, 100), 3)
    return {"name": "online_step", "median_s": med / n, "runs": len(samples), "steps_per_run": n,
            "numpy_step_median_s": med_np / n_np}
