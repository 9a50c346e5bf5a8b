"""PSM kinematics: DESIGN.md check value, finite-difference Jacobian, IK round trips,
refusals, and agreement with MuJoCo's own composition of the same chain."""

import numpy as np
import pytest

from autosurg.sim import kinematics
from autosurg.sim.kinematics import (
    JOINT_LIMITS,
    IKError,
    PSMKinematics,
    fk_frames,
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    pose_error,
    rotation_log,
    within_limits,
)
from autosurg.world import InputError


def test_design_check_value():
    F = fk_frames(np.array([0.0, 0.0, 0.12, 0.0, 0.0, 0.0]))
    np.testing.assert_allclose(F[5][:3, 3], [0.0, 0.0, -0.1135], atol=1e-12)  # 0.12 - 0.0156 + 0.0091
    np.testing.assert_allclose(F[6][:3, 3], [0.0, 0.0, -0.1237], atol=1e-12)  # + jaw length
    np.testing.assert_allclose(F[6][:3, 2], [0.0, 0.0, -1.0], atol=1e-12)  # approach along the shaft


def test_jacobian_matches_finite_differences():
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = rng.uniform(JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1])
        J, eps = jacobian(q), 1e-6
        for i in range(6):
            dq = np.zeros(6)
            dq[i] = eps
            T1, T0 = forward_kinematics(q + dq), forward_kinematics(q - dq)
            np.testing.assert_allclose((T1[:3, 3] - T0[:3, 3]) / (2 * eps), J[:3, i], atol=1e-8)
            np.testing.assert_allclose(rotation_log(T1[:3, :3] @ T0[:3, :3].T) / (2 * eps), J[3:, i], atol=1e-8)


def test_ik_round_trip_random_reachable_poses():
    rng = np.random.default_rng(7)
    for _ in range(40):
        q = rng.uniform(JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1])
        q[2] = rng.uniform(0.06, 0.24)
        T = forward_kinematics(q)
        q_ik = inverse_kinematics(T)
        assert within_limits(q_ik)
        dp, dr = pose_error(T, forward_kinematics(q_ik))
        assert dp < 1e-4 and np.degrees(dr) < 0.1


def test_ik_warm_start_tracks_small_steps():
    q = np.array([0.2, -0.3, 0.1, 0.5, 0.2, -0.3])
    T = forward_kinematics(q)
    T[:3, 3] += [0.001, -0.0005, 0.0008]
    q2 = inverse_kinematics(T, q_seed=q)
    assert np.linalg.norm(q2 - q) < 0.05  # stays on the same branch
    assert pose_error(T, forward_kinematics(q2))[0] < 1e-6


def test_any_solution_reaches_exactly_the_poses_the_full_search_reaches():
    # random tool-tip poses around the workspace, reachable or not: the first converged seed
    # (reachability checks) answers as the search over every seed does, and its joints reach
    # the pose by forward kinematics
    rng = np.random.default_rng(11)
    reached = refused = 0
    for _ in range(30):
        q = rng.uniform(JOINT_LIMITS[:, 0] * 1.3, JOINT_LIMITS[:, 1] * 1.3)  # some beyond the limits
        q[2] = rng.uniform(0.02, 0.30)
        T = forward_kinematics(q)
        try:
            inverse_kinematics(T)
        except IKError:
            with pytest.raises(IKError):
                inverse_kinematics(T, any_solution=True)
            refused += 1
            continue
        q_any = inverse_kinematics(T, any_solution=True)
        assert within_limits(q_any) and pose_error(T, forward_kinematics(q_any))[0] < 1e-5
        reached += 1
    assert reached and refused  # both outcomes drawn


def test_out_of_reach_poses_are_refused():
    far = np.eye(4)
    far[:3, 3] = [0.0, 0.0, -0.40]  # beyond the insertion range
    with pytest.raises(IKError, match="insertion range"):
        inverse_kinematics(far)
    side = np.eye(4)
    side[:3, 3] = [0.0, 0.12, -0.02]  # needs ~80 deg of outer pitch (limit 53)
    with pytest.raises(IKError, match="out of reach"):
        inverse_kinematics(side)
    assert issubclass(IKError, InputError)
    kin = PSMKinematics("psm1", np.eye(4))
    with pytest.raises(IKError, match="psm1"):
        kin.inverse(far)


def test_mujoco_chain_matches_fk():
    mujoco = pytest.importorskip("mujoco")
    from autosurg.sim.layout import SceneLayout
    from autosurg.sim.model import build_mjcf
    from autosurg.world import load_scenario

    layout = SceneLayout()
    m = mujoco.MjModel.from_xml_string(build_mjcf(load_scenario("c"), layout))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1])
        for i in range(6):
            d.joint(f"psm2_j{i + 1}").qpos = q[i]
        mujoco.mj_kinematics(m, d)
        T = layout.T_world_rcm["psm2"] @ forward_kinematics(q)
        np.testing.assert_allclose(d.site("psm2_tip").xpos, T[:3, 3], atol=1e-12)
        np.testing.assert_allclose(d.site("psm2_tip").xmat.reshape(3, 3), T[:3, :3], atol=1e-12)


@pytest.mark.skipif(kinematics._SOLVE is None, reason="numba is not installed: only the NumPy path exists")
def test_compiled_fk_and_ik_agree_with_the_numpy_reference():
    """The compiled kernels (the default path) against the NumPy functions they replace:
    frames to rounding, IK solutions to the solver's tolerance, residuals recomputed here."""
    rng = np.random.default_rng(3)
    lo, hi = JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1]
    for _ in range(200):
        q = rng.uniform(lo + 0.05 * (hi - lo), hi - 0.05 * (hi - lo))
        F = kinematics.fk_frames_numpy(q)
        np.testing.assert_allclose(fk_frames(q), F, rtol=0, atol=1e-14)
        seed = q + rng.normal(0.0, 0.05, 6)
        qa, dpa, dra = kinematics._solve_from(F[6], seed)
        qb, dpb, drb = kinematics._solve_from_numpy(F[6], seed)
        for qx, dpx, drx in ((qa, dpa, dra), (qb, dpb, drb)):
            assert within_limits(qx)
            if dpx < 1e-7 and drx < 1e-6:  # converged: the residual is the answer's, measured here
                dp, dr = pose_error(F[6], kinematics.fk_frames_numpy(qx)[6])
                assert dp < 1e-7 and dr < 1e-6
        converged = [dpx < 1e-7 and drx < 1e-6 for dpx, drx in ((dpa, dra), (dpb, drb))]
        assert converged[0] == converged[1]
        if converged[0]:  # the same solution, to the solver's tolerance
            np.testing.assert_allclose(qa, qb, atol=1e-6)
