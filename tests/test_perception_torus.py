"""Torus fit: analytic Jacobian, circle sampling, RANSAC + least squares on sampled tori."""

from __future__ import annotations

import numpy as np
import pytest

from autosurg.perception.torus import (
    circles_through,
    orthonormal_pair,
    ransac_torus,
    refine_torus,
    torus_distance,
    torus_jacobian,
)
from autosurg.world.scene import RING_MAJOR_RADIUS, RING_TUBE_RADIUS

R, r = RING_MAJOR_RADIUS, RING_TUBE_RADIUS


def visible_torus(rng, centre, normal, n=400, noise=0.0001, outliers=0.0, view=(0.0, 0.0, 1.0), major=R, tube=r):
    """Points on the half of a torus surface facing ``view`` (the camera side), with noise and uniform outliers."""
    t1, t2 = orthonormal_pair(normal)
    u = rng.uniform(0, 2 * np.pi, 6 * n)
    v = rng.uniform(0, 2 * np.pi, 6 * n)
    radial = np.cos(u)[:, None] * t1 + np.sin(u)[:, None] * t2
    surf_normal = np.cos(v)[:, None] * radial + np.sin(v)[:, None] * normal
    pts = centre + (major + tube * np.cos(v))[:, None] * radial + (tube * np.sin(v))[:, None] * normal
    pts = pts[surf_normal @ np.asarray(view) > 0][:n]
    pts = pts + rng.normal(0.0, noise, pts.shape)
    k = int(outliers * len(pts))
    junk = centre + rng.uniform(-0.012, 0.012, (k, 3))
    return np.vstack([pts, junk])


def random_axis(rng, max_tilt_deg=60.0):
    tilt = np.radians(rng.uniform(0, max_tilt_deg))
    az = rng.uniform(0, 2 * np.pi)
    return np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)])


def angle_deg(a, b):
    return float(np.degrees(np.arccos(np.clip(abs(a @ b), 0.0, 1.0))))


def test_torus_distance_on_surface_and_axis():
    c, n = np.array([0.01, -0.02, 0.003]), random_axis(np.random.default_rng(0))
    pts = visible_torus(np.random.default_rng(1), c, n, noise=0.0)
    assert np.abs(torus_distance(pts, c, n, R, r)).max() < 1e-12
    # the centre lies R - ... away: distance from the centre to the tube is R - r
    assert torus_distance(c[None], c, n, R, r)[0] == pytest.approx(R - r)


def test_jacobian_matches_finite_differences():
    rng = np.random.default_rng(2)
    c, n = np.array([0.001, 0.002, r]), random_axis(rng)
    pts = visible_torus(rng, c, n, n=50, noise=0.0005)
    t1, t2 = orthonormal_pair(n)
    J = torus_jacobian(pts, c, n, t1, t2, R)

    def d(x):
        nn = n + x[3] * t1 + x[4] * t2
        return torus_distance(pts, c + x[:3], nn / np.linalg.norm(nn), R + x[5], r + x[6])

    eps = 1e-7
    num = np.stack([(d(e) - d(-e)) / (2 * eps) for e in np.eye(7) * eps], axis=1)
    np.testing.assert_allclose(J, num, atol=1e-6, rtol=1e-5)


def test_circles_through_three_points_of_a_known_circle():
    rng = np.random.default_rng(3)
    centre, n, rad = np.array([0.1, -0.2, 0.3]), random_axis(rng, 90), 0.007
    t1, t2 = orthonormal_pair(n)
    ang = rng.uniform(0, 2 * np.pi, (20, 3))
    p = centre + rad * (np.cos(ang)[..., None] * t1 + np.sin(ang)[..., None] * t2)
    cs, ns, rs = circles_through(p[:, 0], p[:, 1], p[:, 2])
    np.testing.assert_allclose(cs, np.broadcast_to(centre, cs.shape), atol=1e-9)
    np.testing.assert_allclose(rs, rad, atol=1e-9)
    np.testing.assert_allclose(np.abs(ns @ n), 1.0, atol=1e-9)


@pytest.mark.parametrize("seed", range(8))
def test_ransac_recovers_pose_with_noise_and_outliers(seed):
    rng = np.random.default_rng(seed)
    c = rng.uniform(-0.05, 0.05, 3)
    n = random_axis(rng)
    pts = visible_torus(rng, c, n, n=300, noise=0.0002, outliers=0.3)
    fit = ransac_torus(pts, R, r, rng=np.random.default_rng(100 + seed))
    assert fit is not None
    assert np.linalg.norm(fit.centre - c) < 2e-4
    assert angle_deg(fit.normal, n) < 2.0
    assert fit.normal[2] > 0  # returned in the camera (up) hemisphere
    assert fit.inlier_fraction == pytest.approx(1 / 1.3, abs=0.08)
    assert fit.rms < 2.5e-4 and fit.coverage > 0.9


def test_refining_radii_recovers_them():
    rng = np.random.default_rng(7)
    c, n = np.array([0.0, 0.01, r]), random_axis(rng, 30)
    pts = visible_torus(rng, c, n, n=600, noise=0.0001, outliers=0.1, major=0.0072, tube=0.0014)
    fit = ransac_torus(pts, R, r, rng=np.random.default_rng(1), refine_radii=True)
    assert fit.major_radius == pytest.approx(0.0072, abs=5e-5)
    assert fit.tube_radius == pytest.approx(0.0014, abs=5e-5)
    assert np.linalg.norm(fit.centre - c) < 1e-4


def test_plane_through_visible_points_is_biased_but_torus_fit_is_not():
    """DESIGN.md: a plane fitted to the visible upper half sits about 2r/pi too high."""
    rng = np.random.default_rng(8)
    c, n = np.array([0.0, 0.0, r]), np.array([0.0, 0.0, 1.0])
    pts = visible_torus(rng, c, n, n=3000, noise=0.0)
    assert pts[:, 2].mean() - c[2] == pytest.approx(2 * r / np.pi, rel=0.1)
    fit = ransac_torus(pts, R, r, rng=rng)
    assert abs(fit.centre[2] - c[2]) < 2e-5


def test_refine_converges_from_a_perturbed_start():
    rng = np.random.default_rng(9)
    c, n = np.array([0.02, 0.0, 0.0]), random_axis(rng, 45)
    pts = visible_torus(rng, c, n, n=300, noise=0.0)
    n0 = n + np.array([0.1, -0.05, 0.0])
    c1, n1, _, _ = refine_torus(
        pts, c + np.array([0.0008, -0.0005, 0.0007]), n0 / np.linalg.norm(n0), R, r, iterations=30
    )
    assert np.linalg.norm(c1 - c) < 1e-6 and angle_deg(n1, n) < 1e-3


def test_no_ring_in_a_line_or_too_few_points():
    rng = np.random.default_rng(10)
    assert ransac_torus(np.zeros((2, 3)), R, r, rng=rng) is None
    line = np.outer(np.linspace(0, 0.02, 100), [1.0, 0.0, 0.0]) + rng.normal(0, 1e-5, (100, 3))
    fit = ransac_torus(line, R, r, rng=rng)
    assert fit is None or fit.rms > 0 and fit.coverage < 0.4
