"""Time laws and time warps against independent expectations: analytic durations (a
trapezoid, a minimum-jerk path under a speed bound by quadrature), the bounds checked on the
motion simulated in time, and a DMP's path kept when τ changes while it runs."""

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.interpolate import CubicSpline

from autosurg.motion import CartesianDMP, SpeedLimits, line_duration, pegs_as_obstacles, time_law
from autosurg.world import InputError, Pose
from test_motion_dmp import _demo

E = np.array([0.6, -0.48, 0.64])  # a unit direction, not along an axis


def minjerk_speed(u: np.ndarray) -> np.ndarray:
    return 30 * u**2 - 60 * u**3 + 30 * u**4


def test_a_straight_line_from_rest_is_the_trapezoid() -> None:
    # x(u) = L u e, starting at rest (rate0 = 0): accelerate at a to v, then cruise; the end
    # is free (the path still moves there), so T = L/v + v/(2a)
    L, v, a = 0.05, 0.08, 0.5
    u = np.linspace(0, 1, 2001)
    law = time_law(u, L * u[:, None] * E, None, SpeedLimits(tip_speed=v, tip_accel=a, min_duration=1e-3), rate0=0.0)
    assert law.duration == pytest.approx(L / v + v / (2 * a), rel=5e-3)
    assert np.max(law.rate * L) <= v * (1 + 1e-9)


def test_a_speed_bound_alone_gives_the_integral_of_the_speed_demand() -> None:
    # minimum-jerk path, acceleration unbounded: r(u) = min(v / |x'(u)|, 1/T_min), so
    # T = integral of max(|x'(u)| / v, T_min) du (computed here by quadrature)
    L, v, tmin = 0.06, 0.1, 0.05
    u = np.linspace(0, 1, 4001)
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    law = time_law(u, L * s[:, None] * E, None, SpeedLimits(tip_speed=v, tip_accel=1e6, min_duration=tmin))
    expected, _ = quad(lambda w: max(L * minjerk_speed(w) / v, tmin), 0, 1, limit=200)
    assert law.duration == pytest.approx(expected, rel=5e-3)


def _joints_of(x: np.ndarray) -> np.ndarray:
    """A made-up nonlinear 'arm' (angles about a pivot and a distance), (n, 3) -> (n, 3)."""
    d = x - np.array([-0.09, 0.0, 0.11])
    return np.column_stack([np.arctan2(d[:, 0], -d[:, 2]), np.arctan2(d[:, 1], -d[:, 2]), np.linalg.norm(d, axis=1)])


def test_every_bound_holds_when_the_law_is_run_in_time() -> None:
    # a learned gesture's path around pegs, timed by the law, then simulated in time with a
    # small step: the tip speed, acceleration, tool rate and joint speeds found by finite
    # differences in time stay within the limits, and the law is tight (some bound active)
    t, pos, q = _demo()
    dmp = CartesianDMP().learn((t, pos, q))
    dmp.reset(
        Pose(pos[0], q[0]), Pose(pos[-1] + [0.01, 0.01, 0.0], q[-1]), obstacles=pegs_as_obstacles({"p": (0.0, -0.01)})
    )
    tr = dmp.predict(du=0.002)
    joints = _joints_of(tr.position)
    lim = SpeedLimits(
        tip_speed=0.1, tip_accel=1.0, tool_rate=2.0, joint_speed=(1.0, 1.0, 0.08), joint_fraction=0.8, min_duration=0.2
    )
    law = time_law(tr.t, tr.position, tr.quaternion, lim, joints)
    h, uu, ts = 2e-4, [tr.t[0]], [0.0]
    while uu[-1] < tr.t[-1]:
        uu.append(uu[-1] + h * law.rate_at(uu[-1]))
        ts.append(ts[-1] + h)
    uu = np.minimum(np.array(uu), tr.t[-1])
    x, jq = CubicSpline(tr.t, tr.position)(uu), CubicSpline(tr.t, joints)(uu)  # smooth between samples
    vel = np.diff(x, axis=0) / h
    speed = np.linalg.norm(vel, axis=1)
    accel = np.linalg.norm(np.diff(vel, axis=0) / h, axis=1)
    jspeed = np.abs(np.diff(jq, axis=0)) / h
    assert ts[-1] == pytest.approx(law.duration, rel=1e-2)
    assert speed.max() <= lim.tip_speed * 1.01
    assert np.all(jspeed.max(axis=0) <= 0.8 * np.array(lim.joint_speed) * 1.01)
    # the normal and the tangential parts are bounded separately: at most 2 a together
    assert np.percentile(accel, 99.5) <= 2 * lim.tip_accel * 1.05
    used = max(speed.max() / lim.tip_speed, *(jspeed.max(axis=0) / (0.8 * np.array(lim.joint_speed))))
    assert used > 0.95  # as fast as the tightest bound allows somewhere


def test_line_duration_is_set_by_the_tightest_bound() -> None:
    L = 0.03
    x = np.linspace(0, 1, 21)[:, None] * L * E
    speed_bound = SpeedLimits(tip_speed=0.05, tip_accel=100.0, min_duration=0.01)
    T = line_duration(x, None, speed_bound)
    assert pytest.approx(1.875 * L / 0.05, rel=1e-6) == T  # the minimum-jerk law's peak speed
    w = np.linspace(0, 1, 10001)
    assert np.max(L * minjerk_speed(w) / T) == pytest.approx(0.05, rel=1e-4)
    accel_bound = SpeedLimits(tip_speed=10.0, tip_accel=0.2, min_duration=0.01)
    assert line_duration(x, None, accel_bound) == pytest.approx(math.sqrt(10 / math.sqrt(3) * L / 0.2), rel=1e-6)
    joint_bound = SpeedLimits(
        tip_speed=10.0, tip_accel=100.0, joint_speed=(0.02,), joint_fraction=0.5, min_duration=0.01
    )
    assert line_duration(x, None, joint_bound, joints=x[:, :1]) == pytest.approx(1.875 * L * 0.6 / 0.01, rel=1e-6)
    assert line_duration(x[:2] * 0, None, speed_bound) == 0.01  # no motion: the shortest duration


def test_changing_tau_while_running_keeps_the_path() -> None:
    t, pos, q = _demo()
    dmp = CartesianDMP().learn((t, pos, q))
    start, goal = Pose(pos[0], q[0]), Pose(pos[-1] + [0.01, 0.0, 0.005], q[-1])
    obstacles = pegs_as_obstacles({"p": (0.0, -0.01)})
    dmp.reset(start, goal, tau=1.0, obstacles=obstacles)
    path = dmp.predict(du=1e-3)
    state = (dmp.x.copy(), dmp.v.copy(), dmp.q.copy(), dmp.s.copy(), dmp.u)
    assert np.array_equal(state[0], dmp.x) and dmp.u == 0.0  # predicting does not advance the motion
    rng = np.random.default_rng(3)
    seen_u_l: list[float] = []
    seen_x_l: list[np.ndarray] = []
    while dmp.status == "running":
        dmp.set_tau(float(rng.uniform(0.3, 2.5)))  # a new time scaling every cycle
        res = dmp.step(0.005, substeps=5)
        seen_u_l.append(dmp.u)
        seen_x_l.append(res.position)
    seen_u, seen_x = np.array(seen_u_l), np.array(seen_x_l)
    ref = np.column_stack([np.interp(seen_u, path.t, path.position[:, k]) for k in range(3)])
    keep = seen_u <= path.t[-1]
    assert keep.sum() > 100
    assert np.max(np.linalg.norm(seen_x[keep] - ref[keep], axis=1)) < 2e-4
    assert dmp.status == "converged" and np.linalg.norm(dmp.x - goal.position) < dmp.tol_position
    with pytest.raises(InputError, match="tau"):
        dmp.set_tau(0.0)


def test_limits_refuse_bad_values() -> None:
    with pytest.raises(InputError, match="tip_speed"):
        SpeedLimits(tip_speed=-1.0)
    with pytest.raises(InputError, match="joint_fraction"):
        SpeedLimits(joint_fraction=1.5)
    with pytest.raises(InputError, match="joint_speed"):
        SpeedLimits(joint_speed=(1.0, 0.0))
