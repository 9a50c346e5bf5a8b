"""The joint camera + kinematics calibration on synthetic views with known offsets.

Views are generated from a known truth (camera pose, each arm's joint offsets and remote
centre offset) through the dVRK PSM's forward kinematics, the target's spheres placed in
the tool frame, seen by the true camera with Gaussian centre noise. The expectations are
that truth: the offsets, the camera, and the tip as the camera sees it at grasp-like joints.
Patterns left out: views of a single arm only (covered by the driver's single-arm path),
targets mounted off their nominal place (the solver assumes the mounting known; a mounting
error is one of the implausible cases below).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from autosurg.bench.handeye_sim import SIM_TARGET
from autosurg.execution.arm_correction import psm_kinematics
from autosurg.execution.calibration_motion import calibration_poses, task_check_joints
from autosurg.perception.arm_calibration import (
    ArmView,
    BoardPlane,
    CalibrationRejected,
    OffsetPrior,
    corrected_tip,
    plausibility_problems,
    solve_joint_calibration,
)
from autosurg.sim.layout import SceneLayout
from autosurg.world import InputError

LAYOUT = SceneLayout()
KIN = psm_kinematics(LAYOUT.T_world_rcm)
MODELS = {a: k.model() for a, k in KIN.items()}
DEG = np.radians(1.0)


def _truth(rng, scale=1.0):
    """Offsets of a dVRK-to-harsh size per arm, and a camera off the nominal pose."""
    arms = {}
    for a in KIN:
        dq = rng.normal(0, 1, 6) * np.array([1.5 * DEG, 1.5 * DEG, 0.002, DEG, DEG, DEG]) * scale
        arms[a] = (dq, rng.normal(0, 0.0025, 3) * scale)
    X = LAYOUT.T_world_camera.copy()
    X[:3, :3] = Rotation.from_rotvec(rng.normal(0, 3 * DEG, 3)).as_matrix() @ X[:3, :3]
    X[:3, 3] += rng.normal(0, 0.01, 3)
    return arms, X


@lru_cache(maxsize=1)
def _pose_joints() -> dict[str, np.ndarray]:
    """Per arm, the joints of 12 well-spread calibration poses (the driver's own poses)."""
    out = {}
    for a, kin in KIN.items():
        out[a] = np.array(
            [
                kin.inverse(np.linalg.inv(kin.T_world_rcm) @ T, None)
                for T in calibration_poses(kin, 12, seed=11, candidates=80)
            ]
        )
    return out


def _views(truth, X, rng, n=12, noise=1e-4, layout=None, joints=None, play=None):
    """Per arm ``n`` views at the calibration poses (or all at ``joints[arm]``); with
    ``play`` (arm -> (6,) half-widths) each view's joints lag by the play against a random
    last motion, which the view records."""
    model = SIM_TARGET.model() if layout is None else layout
    Xi = np.linalg.inv(X)
    views = []
    for a in KIN:
        for q in _pose_joints()[a][:n]:
            q = q if joints is None else joints[a]
            dq, rcm = truth[a]
            d = rng.choice([-1.0, 1.0], 6) if play is not None else None
            lag = 0.0 if play is None else -play[a] * d
            Tt = corrected_tip(MODELS[a], dq + lag, rcm, q)
            centres = {}
            for c, p in model.items():
                pw = Tt[:3, :3] @ p + Tt[:3, 3]
                centres[c] = Xi[:3, :3] @ pw + Xi[:3, 3] + rng.normal(0, noise, 3)
            views.append(ArmView(a, q, centres, d))
    return views


def _plane(X):
    """The board plane z = 0 in the camera frame of the true camera ``X``."""
    Xi = np.linalg.inv(X)
    n = Xi[:3, :3] @ np.array([0.0, 0.0, 1.0])
    return BoardPlane(n, float(-(n @ Xi[:3, 3])))


def _start(X, rng, mm=3.0, deg=1.0):
    X0 = X.copy()
    X0[:3, :3] = Rotation.from_rotvec(rng.normal(0, deg * DEG, 3)).as_matrix() @ X0[:3, :3]
    X0[:3, 3] += rng.normal(0, mm * 1e-3, 3)
    return X0


def _tips_in_camera(X, arm, dq, rcm, Q):
    Xi = np.linalg.inv(X)
    return np.array([(Xi @ corrected_tip(MODELS[arm], dq, rcm, q))[:3, 3] for q in Q])


CHECKS = {a: task_check_joints(k) for a, k in KIN.items()}


def test_noise_free_views_give_back_the_truth_exactly():
    rng = np.random.default_rng(1)
    truth, X = _truth(rng)
    cal = solve_joint_calibration(
        _views(truth, X, rng, noise=0.0), MODELS, SIM_TARGET, _start(X, rng), plane=_plane(X), check_joints=CHECKS
    )
    # exact but for the weak prior's pull (sub-micrometre)
    assert cal.rms < 1e-6 and cal.plane_used
    for a, c in cal.arms.items():
        dq, rcm = truth[a]
        # the board plane fixes the height and both tilts: every joint offset and the RCM's
        # height are the truth; the prior picks the horizontal shift shared by both RCMs
        np.testing.assert_allclose(c.joint_offsets, dq, atol=1e-4)
        assert abs(c.rcm_offset[2] - rcm[2]) < 2e-6
        # the tip as the camera sees it does not depend on that shift
        np.testing.assert_allclose(
            _tips_in_camera(cal.T_world_camera, a, c.joint_offsets, c.rcm_offset, CHECKS[a]),
            _tips_in_camera(X, a, dq, rcm, CHECKS[a]),
            atol=2e-6,
        )
    # the shared horizontal shift: what the RCMs moved by together, the camera too
    shift = [cal.arms[a].rcm_offset - truth[a][1] for a in KIN]
    np.testing.assert_allclose(shift[0][:2], shift[1][:2], atol=2e-6)
    np.testing.assert_allclose(cal.T_world_camera[:2, 3] - X[:2, 3], shift[0][:2], atol=2e-6)
    # the shift is the smallest the prior allows: the mean of the true horizontal RCM offsets
    np.testing.assert_allclose(shift[0][:2], -np.mean([truth[a][1][:2] for a in KIN], axis=0), atol=2e-4)


@pytest.mark.parametrize("seed", [2, 3, 4])
def test_noisy_views_recover_the_offsets_within_their_reported_uncertainty(seed):
    rng = np.random.default_rng(seed)
    truth, X = _truth(rng)
    cal = solve_joint_calibration(
        _views(truth, X, rng), MODELS, SIM_TARGET, _start(X, rng), plane=_plane(X), check_joints=CHECKS
    )
    assert 0.7e-4 < cal.rms < 1.3e-4  # the residuals are the 0.1 mm noise put in
    assert not plausibility_problems(cal)
    for a, c in cal.arms.items():
        dq, rcm = truth[a]
        z = np.abs(c.joint_offsets - dq) / c.joint_offsets_sd
        assert np.all(z < 4.0), (a, z)
        assert abs(c.rcm_offset[2] - rcm[2]) < 4 * c.rcm_offset_sd[2]
        err = np.linalg.norm(
            _tips_in_camera(cal.T_world_camera, a, c.joint_offsets, c.rcm_offset, CHECKS[a])
            - _tips_in_camera(X, a, dq, rcm, CHECKS[a]),
            axis=1,
        )
        assert err.max() < 0.25e-3  # grasp-like poses, 25-60 mm below the calibration poses
        assert err.max() < 4 * c.tip_sd[1]
        assert c.tip_sd_vertical[1] < 0.1e-3


def test_the_cables_play_is_recovered_from_views_that_record_the_last_motion():
    rng = np.random.default_rng(10)
    truth, X = _truth(rng)
    play = {
        a: np.array([rng.uniform(0.02, 0.1) * DEG, rng.uniform(0.02, 0.1) * DEG, rng.uniform(2e-5, 1.5e-4), 0, 0, 0])
        for a in KIN
    }
    views = _views(truth, X, rng, noise=0.0, play=play)
    cal = solve_joint_calibration(views, MODELS, SIM_TARGET, _start(X, rng), plane=_plane(X), check_joints=CHECKS)
    for a, c in cal.arms.items():
        np.testing.assert_allclose(c.half_play, play[a], atol=1e-5)
        np.testing.assert_allclose(c.joint_offsets, truth[a][0], atol=3e-4)  # 0.02 deg: the prior's pull
    # the same views without their directions: the play is not estimated, and the offsets
    # absorb what they can of it
    blind = [ArmView(v.arm, v.joints, v.centres) for v in views]
    cal = solve_joint_calibration(blind, MODELS, SIM_TARGET, _start(X, rng), plane=_plane(X))
    assert all(not np.any(c.half_play) for c in cal.arms.values()) and cal.rms > 1e-5


def test_without_the_board_plane_the_tip_as_the_camera_sees_it_is_still_recovered():
    rng = np.random.default_rng(5)
    truth, X = _truth(rng)
    cal = solve_joint_calibration(
        _views(truth, X, rng, noise=0.0), MODELS, SIM_TARGET, _start(X, rng), check_joints=CHECKS
    )
    assert not cal.plane_used
    for a, c in cal.arms.items():
        np.testing.assert_allclose(
            _tips_in_camera(cal.T_world_camera, a, c.joint_offsets, c.rcm_offset, CHECKS[a]),
            _tips_in_camera(X, a, *truth[a], CHECKS[a]),
            atol=2e-6,
        )
        # the outer pitch is fixed by the views alone (its axis is not the gauge's)
        assert abs(c.joint_offsets[1] - truth[a][0][1]) < 1e-4


def test_an_outlier_view_is_dropped_and_the_rest_still_recovers_the_truth():
    rng = np.random.default_rng(6)
    truth, X = _truth(rng)
    views = _views(truth, X, rng)
    bad = views[3]
    views[3] = ArmView(bad.arm, bad.joints, {**bad.centres, "red": bad.centres["red"] + np.array([0.002, 0.0, 0.001])})
    cal = solve_joint_calibration(views, MODELS, SIM_TARGET, _start(X, rng), plane=_plane(X), check_joints=CHECKS)
    assert cal.arms[bad.arm].dropped == (3,) and cal.arms[bad.arm].views == 11
    assert cal.rms < 1.3e-4 and not plausibility_problems(cal)


def test_views_the_model_cannot_explain_are_rejected():
    rng = np.random.default_rng(7)
    truth, X = _truth(rng)
    # a target built wrong: its yellow sphere 2 mm off the layout, so every view is off
    # by a pose-dependent amount that no offset explains
    model = {**SIM_TARGET.model(), "yellow": SIM_TARGET.model()["yellow"] + np.array([0.0, 0.002, 0.0])}
    cal = solve_joint_calibration(
        _views(truth, X, rng, layout=model), MODELS, SIM_TARGET, _start(X, rng), plane=_plane(X), drop_outliers=False
    )
    problems = plausibility_problems(cal)
    assert problems and "off the calibrated model" in problems[0]
    # many outliers: too few views are left to calibrate an arm
    views = _views(truth, X, rng)
    views = [
        ArmView(v.arm, v.joints, {**v.centres, "red": v.centres["red"] + 0.003}) if i % 2 else v
        for i, v in enumerate(views)
    ]
    with pytest.raises(CalibrationRejected, match="disagree with the kinematic model"):
        solve_joint_calibration(views, MODELS, SIM_TARGET, _start(X, rng), plane=_plane(X))


def test_views_from_one_pose_do_not_fix_the_tip_and_are_rejected():
    rng = np.random.default_rng(8)
    truth, X = _truth(rng)
    joints = {a: q[0] for a, q in _pose_joints().items()}
    cal = solve_joint_calibration(
        _views(truth, X, rng, joints=joints), MODELS, SIM_TARGET, _start(X, rng), plane=_plane(X), check_joints=CHECKS
    )
    assert any("fix the tip height only" in p for p in plausibility_problems(cal))


def test_bad_input_is_one_sentence():
    rng = np.random.default_rng(9)
    truth, X = _truth(rng)
    views = _views(truth, X, rng, n=8)
    cases = [
        ([ArmView("psm3", views[0].joints, views[0].centres)] + views, "no kinematic model"),
        ([ArmView("psm1", np.zeros(5), views[0].centres)] + views, r"shape \(6,\)"),
        ([ArmView("psm1", views[0].joints, dict(list(views[0].centres.items())[:2]))] + views, "at least 3"),
        (views[:7] + views[8:], "at least 8"),
        ([], "none"),
    ]
    for bad, match in cases:
        with pytest.raises(InputError, match=match):
            solve_joint_calibration(bad, MODELS, SIM_TARGET, X)
    with pytest.raises(InputError, match=r"\(4, 4\)"):
        solve_joint_calibration(views, MODELS, SIM_TARGET, np.eye(3))
    with pytest.raises(InputError, match="6 positive"):
        OffsetPrior(joint_sd=(1.0,) * 5)


def test_perception_solver_does_not_import_the_simulator():
    import subprocess
    import sys

    code = (
        "import sys, autosurg.perception.arm_calibration; print(any(m.startswith('autosurg.sim') for m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
