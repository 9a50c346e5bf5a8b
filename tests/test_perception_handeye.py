"""Hand-eye calibration: exact data, rendered target views, and refused inputs."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from autosurg.perception.handeye import SphereTarget, calibrate_hand_eye, fit_sphere, kabsch, pose_error
from autosurg.perception.synthetic import DEFAULT_T_WORLD_CAMERA, D435_640x480, random_tool_poses, simulate_hand_eye
from autosurg.world import InputError

Y_TRUE = np.eye(4)
Y_TRUE[:3, :3] = Rotation.from_euler("xyz", [10, -5, 20], degrees=True).as_matrix()
Y_TRUE[:3, 3] = [0.002, -0.001, -0.012]
BOARD = np.stack(np.meshgrid(np.linspace(-0.1, 0.1, 11), np.linspace(-0.07, 0.07, 8), [0.0]), -1).reshape(-1, 3)


def test_kabsch_and_sphere_fit_are_exact_on_exact_data():
    rng = np.random.default_rng(0)
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=1).as_matrix()
    T[:3, 3] = [0.1, -0.2, 0.3]
    src = rng.normal(size=(5, 3))
    np.testing.assert_allclose(kabsch(src, src @ T[:3, :3].T + T[:3, 3]), T, atol=1e-12)
    d = rng.normal(size=(200, 3))
    d[:, 2] = -np.abs(d[:, 2])  # only a half sphere is seen
    pts = np.array([0.01, 0.02, 0.2]) + 0.0025 * d / np.linalg.norm(d, axis=1, keepdims=True)
    centre, rms = fit_sphere(pts, 0.0025)
    np.testing.assert_allclose(centre, [0.01, 0.02, 0.2], atol=1e-9)


def test_exact_poses_give_the_exact_camera():
    rng = np.random.default_rng(2)
    A = random_tool_poses(rng, 10)
    X = DEFAULT_T_WORLD_CAMERA
    B = [np.linalg.inv(X) @ Ai @ Y_TRUE for Ai in A]
    res = calibrate_hand_eye(A, B)
    np.testing.assert_allclose(res.T_world_camera, X, atol=1e-9)
    np.testing.assert_allclose(res.T_tool_target, Y_TRUE, atol=1e-9)


def test_rendered_calibration_reaches_a_millimetre():
    rng = np.random.default_rng(3)
    A, B, C = simulate_hand_eye(DEFAULT_T_WORLD_CAMERA, D435_640x480, Y_TRUE, random_tool_poses(rng, 12), seed=3)
    assert len(A) >= 10
    res = calibrate_hand_eye(A, B, C)
    mean_mm, trans_mm, rot_deg = pose_error(res.T_world_camera, DEFAULT_T_WORLD_CAMERA, BOARD)
    assert mean_mm < 1.0 and rot_deg < 0.3
    assert res.rms < 5e-4


def test_too_few_or_degenerate_poses_are_refused():
    rng = np.random.default_rng(4)
    A = random_tool_poses(rng, 9)
    B = [np.linalg.inv(DEFAULT_T_WORLD_CAMERA) @ Ai @ Y_TRUE for Ai in A]
    with pytest.raises(InputError, match="at least 10 poses"):
        calibrate_hand_eye(A, B)
    pure_translations = [np.eye(4) for _ in range(12)]
    for i, T in enumerate(pure_translations):
        T[:3, 3] = [0.001 * i, 0.0, 0.05]
    with pytest.raises(InputError, match="two different axes"):
        calibrate_hand_eye(pure_translations, pure_translations)
    with pytest.raises(InputError, match="as many"):
        calibrate_hand_eye(A + A[:2], B)


def test_bad_targets_are_refused():
    with pytest.raises(InputError, match="collinear"):
        SphereTarget({"red": (0, 0, 0), "green": (0.01, 0, 0), "blue": (0.02, 0, 0)}, 0.002)
    with pytest.raises(InputError, match="at least 3"):
        SphereTarget({"red": (0, 0, 0), "green": (0.01, 0, 0)}, 0.002)
    with pytest.raises(InputError, match="colours"):
        SphereTarget({"purple": (0, 0, 0), "green": (0.01, 0, 0), "blue": (0, 0.01, 0)}, 0.002)
    with pytest.raises(InputError, match="radius"):
        SphereTarget({"red": (0, 0, 0), "green": (0.01, 0, 0), "blue": (0, 0.01, 0)}, 0.0)
