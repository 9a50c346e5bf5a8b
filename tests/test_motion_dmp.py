"""DMP behaviour against independent expectations (analytic roto-dilatation, goals, quaternions)."""

import math

import numpy as np
import pytest

from autosurg.motion import CartesianDMP, DMPConfig, PositionDMP, QuaternionDMP, StepResult, Trajectory, roto_dilatation
from autosurg.motion.rotodilatation import minimal_rotation, upright_rotation
from autosurg.world import InputError, Pose
from autosurg.world.rotations import quat_conj, quat_log, quat_mul


def _quaternions(tr: Trajectory) -> np.ndarray:
    """The quaternions (n, 4) of a rollout that has an orientation (every one in these tests)."""
    assert tr.quaternion is not None
    return tr.quaternion


def _minjerk(n: int = 301) -> tuple[np.ndarray, np.ndarray]:
    u = np.linspace(0, 1, n)
    return u, 10 * u**3 - 15 * u**4 + 6 * u**5


def _demo(T: float = 1.5, n: int = 301) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A reach with a lift and a sideways bow, starting and ending at rest."""
    u, s = _minjerk(n)
    a, b = np.array([-0.05, 0.01, 0.005]), np.array([0.04, -0.02, 0.002])
    bump = np.sin(np.pi * s) ** 2
    pos = a + s[:, None] * (b - a) + bump[:, None] * np.array([0.0, 0.01, 0.03])
    ang = 0.8 * s
    axis = np.array([0.3, -0.2, 0.93]) / np.linalg.norm([0.3, -0.2, 0.93])
    q = np.column_stack([np.cos(ang / 2), np.sin(ang / 2)[:, None] * axis])
    return u * T, pos, q


@pytest.mark.parametrize("rotation", ["minimal", "upright"])
def test_rotation_matrices_map_directions(rotation: str) -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        a, b = rng.normal(size=3), rng.normal(size=3)
        M = roto_dilatation(a, b, rotation)
        assert np.allclose(M @ a, b)
        R = M / (np.linalg.norm(b) / np.linalg.norm(a))
        assert np.allclose(R.T @ R, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
    # antiparallel and d-dimensional minimal rotation
    for d in (2, 3, 5):
        a = rng.normal(size=d)
        R = minimal_rotation(a, -a)
        assert np.allclose(R @ a, -a) and np.isclose(np.linalg.det(R), 1.0)
    # upright keeps the vertical plane vertical: a lift direction stays with positive z
    R = upright_rotation(np.array([1.0, 0, 0]), np.array([0.0, 1.0, 0]))
    assert np.allclose(R @ [0, 0, 1.0], [0, 0, 1.0])
    assert np.allclose(roto_dilatation(np.ones(3), np.zeros(3)), 0.0)


def test_reproduces_its_demonstration() -> None:
    t, pos, q = _demo()
    dmp = CartesianDMP().learn((t, pos, q))
    tr = dmp.open_loop(Pose(pos[0], q[0]), Pose(pos[-1], q[-1]), tau=t[-1], dt=1e-3, duration=t[-1])
    p = np.stack([np.interp(t, tr.t, tr.position[:, k]) for k in range(3)], 1)
    assert np.max(np.linalg.norm(p - pos, axis=1)) < 2e-4


@pytest.mark.parametrize("rotation", ["minimal", "upright"])
def test_new_goal_gives_the_roto_dilated_demonstration(rotation: str) -> None:
    t, pos, q = _demo()
    dmp = PositionDMP(3, DMPConfig(rotation=rotation)).learn((t, pos))
    x0n, gn = np.array([0.02, 0.03, 0.01]), np.array([-0.05, -0.04, 0.02])
    tau = 2.0 * t[-1]  # also a new duration
    tr = dmp.open_loop(x0n, gn, tau=tau, dt=1e-3, duration=tau)
    # independent expectation: x0' + M' M⁻¹ (demo − x0), at time scaled by tau
    S_old = roto_dilatation(np.ones(3), pos[-1] - pos[0], rotation)
    S_new = roto_dilatation(np.ones(3), gn - x0n, rotation)
    expected = x0n + (pos - pos[0]) @ (S_new @ np.linalg.inv(S_old)).T
    got = np.stack([np.interp(t * tau / t[-1], tr.t, tr.position[:, k]) for k in range(3)], 1)
    scale = float(np.linalg.norm(gn - x0n) / np.linalg.norm(pos[-1] - pos[0]))
    assert np.max(np.linalg.norm(got - expected, axis=1)) < 3e-4 * max(1.0, scale)
    assert np.linalg.norm(tr.position[-1] - gn) < 2e-3


def test_reaches_new_goals_from_new_starts() -> None:
    t, pos, q = _demo()
    dmp = CartesianDMP().learn((t, pos, q))
    rng = np.random.default_rng(3)
    for _ in range(5):
        x0, g = rng.uniform(-0.08, 0.08, 3), rng.uniform(-0.08, 0.08, 3)
        q0 = rng.normal(size=4)
        gq = rng.normal(size=4)
        tr = dmp.open_loop(Pose(x0, q0 / np.linalg.norm(q0)), Pose(g, gq / np.linalg.norm(gq)), tau=1.0)
        assert tr.status == "converged"
        assert np.linalg.norm(tr.position[-1] - g) < 5e-4
        err = np.linalg.norm(quat_log(quat_mul(gq / np.linalg.norm(gq), quat_conj(_quaternions(tr)[-1]))))
        assert err < math.radians(0.5)
        assert np.allclose(np.linalg.norm(_quaternions(tr), axis=1), 1.0, atol=1e-12)


def test_quaternion_dmp_alone_and_synchronised_end() -> None:
    t, pos, q = _demo()
    qd = QuaternionDMP().learn((t, q))
    tr = qd.open_loop(q[0], q[-1], tau=t[-1])
    assert tr.status == "converged" and np.allclose(np.linalg.norm(_quaternions(tr), axis=1), 1)
    # position and orientation follow one phase: both reach 98 % of their motion at the same time
    dmp = CartesianDMP().learn((t, pos, q))
    tr = dmp.open_loop(Pose(pos[0], q[0]), Pose(pos[-1], q[-1]), tau=t[-1], dt=1e-3, duration=2 * t[-1])
    dp = np.linalg.norm(tr.position - pos[-1], axis=1) / np.linalg.norm(pos[-1] - pos[0])
    dq = np.linalg.norm(quat_log(quat_mul(q[-1][None], quat_conj(_quaternions(tr)))), axis=1) / 0.8
    t_p = tr.t[np.nonzero(dp > 0.02)[0][-1]]
    t_q = tr.t[np.nonzero(dq > 0.02)[0][-1]]
    assert abs(t_p - t_q) < 0.1 * t[-1]


def test_moving_goal_is_reached_online() -> None:
    t, pos, q = _demo()
    dmp = CartesianDMP().learn((t, pos, q))
    start, goal = Pose(pos[0], q[0]), Pose(pos[-1], q[-1])
    dmp.reset(start, goal, tau=1.0)
    new_goal = Pose(pos[-1] + np.array([0.02, 0.03, 0.01]), np.array([0.0, 1.0, 0.0, 0.0]))
    r: StepResult | None = None
    for k in range(4000):
        r = dmp.step(1e-3, goal=new_goal if k >= 400 else None)
        if r.done:
            break
    assert r is not None and r.status == "converged"
    assert np.linalg.norm(r.position - new_goal.position) < 5e-4
    assert np.isfinite(r.position).all()


def test_measured_state_and_budget() -> None:
    t, pos, q = _demo()
    dmp = CartesianDMP().learn((t, pos, q))
    dmp.reset(Pose(pos[0], q[0]), Pose(pos[-1], q[-1]), tau=1.0, time_budget=0.05)
    r = dmp.step(1e-3, measured=Pose(pos[0] + 0.001, q[0]))
    assert np.allclose(r.position, pos[0] + 0.001, atol=1e-4)
    for _ in range(100):
        r = dmp.step(1e-3)
    assert r.status == "budget" and r.done


def test_numba_and_numpy_paths_agree() -> None:
    pytest.importorskip("numba")
    from autosurg.motion import ObstacleSet, peg_obstacle

    t, pos, q = _demo()
    obs = [peg_obstacle((0.0, -0.005)), peg_obstacle((0.02, 0.0), kind="dynamic")]
    runs = []
    for backend in ("numpy", "numba"):
        dmp = CartesianDMP(DMPConfig(basis="gaussian"), backend=backend).learn((t, pos, q))
        runs.append(
            dmp.open_loop(Pose(pos[0], q[0]), Pose(pos[-1], q[-1]), tau=1.0, duration=1.0, obstacles=ObstacleSet(obs))
        )
        dmp = CartesianDMP(DMPConfig(rotation="upright"), backend=backend).learn((t, pos, q))
        runs.append(
            dmp.open_loop(Pose(pos[0], q[0]), Pose(pos[-1] + 0.01, q[-1]), tau=1.0, duration=1.0, obstacles=obs)
        )
    assert np.allclose(runs[0].position, runs[2].position, atol=1e-10)
    assert np.allclose(_quaternions(runs[0]), _quaternions(runs[2]), atol=1e-10)
    assert np.allclose(runs[1].position, runs[3].position, atol=1e-10)


def test_batch_learning_of_scaled_copies_equals_single() -> None:
    t, pos, q = _demo()
    # the same shape, translated, dilated and slowed down, normalises to the same demonstration
    # (time scaling changes what a fixed low-pass cut-off does, so filtering is off here)
    other = 0.01 + 1.7 * (pos - pos[0])
    cfg = DMPConfig(lowpass_hz=None)
    one = PositionDMP(3, cfg).learn((t, pos))
    both = PositionDMP(3, cfg).learn([(t, pos), (2 * t, other)])
    assert np.allclose(one.wp, both.wp, atol=1e-6 * np.abs(one.wp).max())


def test_degenerate_input_is_refused_or_handled() -> None:
    t, pos, q = _demo()
    dmp = CartesianDMP()
    with pytest.raises(InputError):
        dmp.learn((t, np.tile(pos[:1], (len(t), 1)), q))  # zero-length
    bad = pos.copy()
    bad[5, 1] = np.nan
    with pytest.raises(InputError):
        dmp.learn((t, bad, q))
    with pytest.raises(InputError):
        dmp.learn((t[:-1], pos, q))  # mismatched shapes
    with pytest.raises(InputError):
        dmp.learn((t, pos, 2 * q))  # non-unit quaternions
    with pytest.raises(InputError):
        dmp.learn((t[:3], pos[:3], q[:3]))  # too short
    with pytest.raises(InputError):
        dmp.reset(Pose(pos[0]), Pose(pos[-1]))  # not learned
    dmp.learn((t, pos, q))
    # g == x0: no shape to scale, the motion stays put and ends, never NaN
    tr = dmp.open_loop(Pose(pos[0], q[0]), Pose(pos[0], q[0]), tau=1.0)
    assert tr.status == "converged" and np.allclose(tr.position, pos[0], atol=1e-12)
    # slightly non-unit quaternions in a demonstration are renormalised
    dmp.learn((t, pos, q * (1 + 1e-4)))
    with pytest.raises(InputError):
        dmp.reset(Pose(pos[0]), Pose(pos[-1]), tau=-1.0)
