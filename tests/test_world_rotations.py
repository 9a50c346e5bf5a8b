"""Our quaternion code against SciPy's Rotation, on random rotations and rotations near 180°.

Ours: the (w, x, y, z) boundary, the Hamilton product (world.rotations) and the quaternion
formulas the numba kernels inline (motion._kernels._log_err, _exp_mul).
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from autosurg.motion import _kernels
from autosurg.world import Pose
from autosurg.world.rotations import (
    from_scipy,
    matrix_to_quaternion,
    quat_conj,
    quat_exp,
    quat_log,
    quat_mul,
    quaternion_to_matrix,
    to_scipy,
)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _quaternions(seed: int, n: int = 40) -> np.ndarray:
    """n random unit quaternions (w, x, y, z), then rotations of π and just under and over it."""
    rng = np.random.default_rng(seed)
    q = _unit(rng.normal(size=(n, 4)))
    axes = _unit(rng.normal(size=(12, 3)))
    angles = np.pi + np.array([0.0, -1e-12, 1e-12, -1e-8, 1e-8, -1e-6, 1e-6, -1e-3, 1e-3, 0.0, -1e-9, 1e-9])
    near_pi = np.concatenate([np.cos(angles / 2)[:, None], np.sin(angles / 2)[:, None] * axes], axis=1)
    return np.concatenate([q, near_pi, -near_pi[:3]])


def _angle_between(a: Rotation, b: Rotation) -> np.ndarray:
    return np.asarray((a * b.inv()).magnitude())


def test_order_boundary_matches_scipy_scalar_last() -> None:
    q = np.array([np.cos(0.3), np.sin(0.3), 0.0, 0.0])  # 0.6 rad about x
    assert np.allclose(to_scipy(q).as_rotvec(), [0.6, 0.0, 0.0])
    assert np.allclose(from_scipy(Rotation.from_rotvec([0.0, 0.0, 0.6])), [np.cos(0.3), 0, 0, np.sin(0.3)])


@pytest.mark.parametrize("seed", [0, 1])
def test_matrix_is_the_quaternion_sandwich(seed: int) -> None:
    # R v must equal the vector part of q ⊗ (0, v) ⊗ q̄ computed with our Hamilton product
    q = _quaternions(seed)
    v = np.random.default_rng(seed + 10).normal(size=(q.shape[0], 3))
    R = quaternion_to_matrix(q)
    sandwich = quat_mul(quat_mul(q, np.concatenate([np.zeros((len(v), 1)), v], 1)), quat_conj(q))
    assert np.allclose(np.einsum("nij,nj->ni", R, v), sandwich[:, 1:], atol=1e-12)
    assert np.allclose(sandwich[:, 0], 0.0, atol=1e-12)


@pytest.mark.parametrize("seed", [2, 3])
def test_hamilton_product_composes_like_scipy(seed: int) -> None:
    p, q = _quaternions(seed), _quaternions(seed + 100)
    ours = quat_mul(p, q)
    assert np.allclose(np.linalg.norm(ours, axis=1), 1.0)
    assert np.all(_angle_between(to_scipy(ours), to_scipy(p) * to_scipy(q)) < 1e-9)
    assert np.allclose(quat_mul(q, quat_conj(q)), [1.0, 0.0, 0.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("seed", [4, 5])
def test_matrix_to_quaternion_round_trip_near_180(seed: int) -> None:
    q = _quaternions(seed)
    back = matrix_to_quaternion(quaternion_to_matrix(q))
    assert np.all(back[:, 0] >= 0.0)
    # the same rotation: q or -q (at exactly π, w = 0 and both signs are the same rotation)
    assert np.allclose(np.abs(np.einsum("ij,ij->i", back, q)), 1.0, atol=1e-9)
    assert np.allclose(quaternion_to_matrix(back), Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix(), atol=1e-9)
    T = np.eye(4)
    T[:3, :3] = quaternion_to_matrix(q[0])
    assert np.allclose(Pose.from_matrix(T).as_matrix(), T, atol=1e-12)


def test_matrix_to_quaternion_projects_a_noisy_matrix_onto_the_nearest_rotation() -> None:
    rng = np.random.default_rng(6)
    R = Rotation.random(20, random_state=7).as_matrix()
    noisy = R + rng.normal(0, 1e-4, R.shape)  # e.g. a rotation printed with 4 decimals
    q = matrix_to_quaternion(noisy)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0)
    assert np.all(_angle_between(to_scipy(q), Rotation.from_matrix(R)) < 1e-3)


@pytest.mark.parametrize("seed", [10, 11])
def test_single_matrix_fast_paths_agree_with_scipy(seed: int) -> None:
    """One matrix or quaternion at a time takes our closed forms (no SciPy call): the same
    rotations as SciPy's batched conversion, near 180 degrees and the identity included, and a
    matrix that is not a rotation still goes through the SVD projection."""
    q = np.concatenate([_quaternions(seed), np.eye(4)])
    R_ref = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()
    for qi, Ri in zip(q, R_ref, strict=True):
        np.testing.assert_allclose(quaternion_to_matrix(qi), Ri, atol=1e-15)
        back = matrix_to_quaternion(Ri)
        assert back[0] >= 0.0 and abs(np.linalg.norm(back) - 1.0) < 1e-15
        np.testing.assert_allclose(abs(float(back @ qi)), 1.0, atol=1e-12)
    rng = np.random.default_rng(seed)
    R = Rotation.random(random_state=seed).as_matrix()
    noisy = R + rng.normal(0, 1e-4, (3, 3))
    np.testing.assert_allclose(matrix_to_quaternion(noisy), matrix_to_quaternion(noisy[None])[0], atol=1e-15)
    assert _angle_between(to_scipy(matrix_to_quaternion(noisy)), Rotation.from_matrix(R))[()] < 1e-3
    mirrored = R.copy()
    mirrored[:, 2] *= -1  # det -1: projected like the batched path, not read as a rotation
    np.testing.assert_allclose(matrix_to_quaternion(mirrored), matrix_to_quaternion(mirrored[None])[0], atol=1e-15)


@pytest.mark.parametrize("seed", [8, 9])
def test_log_and_exp_agree_with_scipy(seed: int) -> None:
    q = _quaternions(seed)
    r = quat_log(q)
    assert np.all(np.linalg.norm(r, axis=1) <= np.pi + 1e-12)  # the short way round
    assert np.all(_angle_between(Rotation.from_rotvec(r), to_scipy(q)) < 1e-9)
    assert np.all(_angle_between(to_scipy(quat_exp(r)), to_scipy(q)) < 1e-9)


@pytest.mark.parametrize("seed", [10, 11])
def test_kernel_log_error_against_scipy(seed: int) -> None:
    a, b = _quaternions(seed), _quaternions(seed + 1)
    out = np.empty(3)
    for qa, qb in zip(a, b, strict=True):
        _kernels._log_err(qa, qb, out)  # 2 log(a ⊗ b̄), the kernels' orientation error
        expected = to_scipy(qa) * to_scipy(qb).inv()
        assert np.linalg.norm(out) == pytest.approx(expected.magnitude(), abs=1e-9)
        assert _angle_between(Rotation.from_rotvec(out), expected) < 1e-9
    # and for the pairs that differ by about 180° (a quaternion against the identity)
    for qa in a[-15:]:
        _kernels._log_err(qa, np.array([1.0, 0.0, 0.0, 0.0]), out)
        assert np.linalg.norm(out) == pytest.approx(to_scipy(qa).magnitude(), abs=1e-9)
        assert _angle_between(Rotation.from_rotvec(out), to_scipy(qa)) < 1e-9


@pytest.mark.parametrize("seed", [12, 13])
def test_kernel_exponential_step_against_scipy(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for q in _quaternions(seed):
        rate = rng.normal(0.0, 3.0, 3)  # rad per unit time
        h = 10.0 ** rng.uniform(-4, -0.5)
        if rng.uniform() < 0.1:
            rate = np.zeros(3)
        out = q.copy()
        _kernels._exp_mul(rate, h, out)  # q <- exp(rate h / 2) ⊗ q
        expected = Rotation.from_rotvec(rate * h) * to_scipy(q)
        assert np.linalg.norm(out) == pytest.approx(1.0)
        assert _angle_between(to_scipy(out), expected) < 1e-9
        assert out @ q > 0.0  # a step below π keeps the hemisphere (no sign flip)
