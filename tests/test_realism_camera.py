"""The D435 model: one specification, stereo depth noise against Intel's formula, its spatial
correlation, holes at edges, the minimum range, registration to colour, lighting."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from autosurg.interfaces import D435, look_at
from autosurg.perception import Vision
from autosurg.sim import SimWorld
from autosurg.sim._stereo_kernels import COLOUR_FUNCTIONS, FLAG_FUNCTIONS, NOISE_FUNCTIONS, SPLAT_FUNCTIONS
from autosurg.sim.realism import DVRK, HARSH, RealismProfile
from autosurg.sim.stereo import NoiseBank, Registration, colour_errors, stereo_depth
from autosurg.world import load_scenario
from autosurg.world.scene import PEG_HEIGHT

#: dvrk's camera with no noise and no holes but the physical ones (occlusion band, range)
CLEAN = dataclasses.replace(
    DVRK.camera,
    subpixel=0.0,
    dropout=0.0,
    edge_hole_prob=0.0,
    flying_pixel_prob=0.0,
    thin_hole_prob=0.0,
    rgb_noise=0.0,
    white_balance=0.0,
    brightness=0.0,
    brightness_drift=0.0,
)


@pytest.fixture(scope="module")
def dvrk_world():
    world = SimWorld(load_scenario("c"), realism="dvrk", seed=11)
    world.settle(max_time=0.5)
    return world


def _plane(z: float) -> np.ndarray:
    return np.full((D435.depth.height, D435.depth.width), z, dtype=np.float32)


def _fit_residual(depth: np.ndarray, window=(slice(140, 340), slice(300, 548))) -> np.ndarray:
    """Residual image of a least-squares plane z = a u + b v + c over ``window`` (NaN where no return)."""
    z = depth[window].astype(np.float64)
    v, u = np.mgrid[0 : z.shape[0], 0 : z.shape[1]]
    ok = z > 0
    A = np.column_stack([u[ok], v[ok], np.ones(ok.sum())])
    coef, *_ = np.linalg.lstsq(A, z[ok], rcond=None)
    res = np.full(z.shape, np.nan)
    res[ok] = z[ok] - A @ coef
    return res


def test_one_camera_specification_everywhere(dvrk_world):
    from autosurg.perception import synthetic
    from autosurg.sim import layout

    cam = dvrk_world.camera()
    assert cam.intrinsics == D435.colour and synthetic.D435_640x480 == D435.colour
    assert synthetic.look_at is look_at and layout.look_at is look_at
    m = dvrk_world.model
    fovy = np.degrees(
        2 * np.arctan(np.array([D435.colour.height, D435.depth.height]) / 2 / np.array([D435.colour.fy, D435.depth.fy]))
    )
    np.testing.assert_allclose(m.cam_fovy[[m.camera("endoscope").id, m.camera("endoscope_depth").id]], fovy, atol=1e-5)
    # the depth sensor sits where the specification's extrinsic puts it
    np.testing.assert_allclose(
        cam.T_world_depth_sensor(), dvrk_world.camera_transform() @ D435.T_colour_depth, atol=1e-9
    )
    cam.close()


@pytest.mark.parametrize("z", [0.16, 0.22, 0.30])
def test_depth_rms_follows_intels_formula_times_the_real_unit_factor(z):
    rng = np.random.default_rng(1)
    bank = NoiseBank(_plane(z).shape, rng, DVRK.camera.correlation_px)
    res = np.concatenate(
        [_fit_residual(stereo_depth(_plane(z), D435, DVRK.camera, rng, bank)).ravel() for _ in range(4)]
    )
    rms = np.sqrt(np.nanmean(res**2))
    f, B = 427.0, 0.050  # the depth stream's focal length and the baseline
    expected = DVRK.camera.rms_factor * 0.08 * z**2 / (f * B)
    assert rms == pytest.approx(expected, rel=0.1)


def test_depth_rms_on_the_simulated_board(dvrk_world):
    cam = dvrk_world.camera(seed=3)
    ideal = cam.render_depth_sensor()
    window = (slice(215, 265), slice(390, 460))  # the board, in front of the depth sensor
    assert np.nanmax(np.abs(_fit_residual(ideal, window))) < 1e-4  # a plane there: no peg, no ring
    res = np.concatenate(
        [
            _fit_residual(stereo_depth(ideal, D435, DVRK.camera, cam.rng, cam._depth_bank), window).ravel()
            for _ in range(6)
        ]
    )
    z = float(np.median(ideal[window]))
    expected = DVRK.camera.rms_factor * 0.08 * z**2 / (427.0 * 0.050)
    assert np.sqrt(np.nanmean(res**2)) == pytest.approx(expected, rel=0.15)
    cam.close()


def test_noise_is_correlated_over_the_matching_window():
    rng = np.random.default_rng(2)
    w = DVRK.camera.correlation_px
    bank = NoiseBank(_plane(0.2).shape, rng, w)
    res = _fit_residual(stereo_depth(_plane(0.2), D435, dataclasses.replace(DVRK.camera, dropout=0.0), rng, bank))
    res = np.nan_to_num(res - np.nanmean(res))

    def autocorr(lag):
        return float(np.sum(res[:, lag:] * res[:, :-lag]) / np.sum(res[:, lag:] ** 2))

    # white noise box-filtered over w pixels: correlation 1 - lag / w, none beyond w
    for lag in (1, 2, 3):
        assert autocorr(lag) == pytest.approx(1 - lag / w, abs=0.07)
    assert abs(autocorr(w + 1)) < 0.07
    white = NoiseBank(_plane(0.2).shape, rng, 1)
    res1 = np.nan_to_num(
        _fit_residual(stereo_depth(_plane(0.2), D435, dataclasses.replace(DVRK.camera, correlation_px=1), rng, white))
    )
    assert abs(float(np.sum(res1[:, 1:] * res1[:, :-1]) / np.sum(res1[:, 1:] ** 2))) < 0.05


def test_minimum_range_follows_the_disparity_search():
    rng = np.random.default_rng(3)
    bank = NoiseBank(_plane(0.2).shape, rng, 5)
    for shift in (0.0, DVRK.camera.disparity_shift_px):
        cam = dataclasses.replace(DVRK.camera, disparity_shift_px=shift, dropout=0.0)
        min_z = 427.0 * 0.050 / (126 + shift)  # Intel: MinZ = f B / (shift + max disparity)
        assert np.all(stereo_depth(_plane(min_z * 0.97), D435, cam, rng, bank) == 0)
        assert np.mean(stereo_depth(_plane(min_z * 1.05), D435, cam, rng, bank) > 0) > 0.99
        if shift:
            assert np.all(stereo_depth(_plane(427.0 * 0.050 / shift * 1.05), D435, cam, rng, bank) == 0)


def test_holes_at_peg_edges_and_few_on_the_open_board(dvrk_world):
    cam = dvrk_world.camera(seed=4)
    cam.T_world_camera = dvrk_world.camera_transform()  # project with the true pose (ground truth)
    ideal = cam.render()[1]
    frame = cam.capture()
    jump = np.zeros(ideal.shape, bool)
    jump[:, 1:] |= np.abs(np.diff(ideal, axis=1)) > 0.003
    jump[1:, :] |= np.abs(np.diff(ideal, axis=0)) > 0.003
    v, u = np.mgrid[0 : ideal.shape[0], 0 : ideal.shape[1]]
    near_peg = np.zeros(ideal.shape, bool)
    for x, y in dvrk_world.scenario.pegs.values():
        (u0, v0), (u1, v1) = cam.project(np.array([[x, y, 0.0], [x, y, PEG_HEIGHT]]))
        t = np.clip(((u - u0) * (u1 - u0) + (v - v0) * (v1 - v0)) / ((u1 - u0) ** 2 + (v1 - v0) ** 2), 0, 1)
        near_peg |= np.hypot(u - u0 - t * (u1 - u0), v - v0 - t * (v1 - v0)) < 9
    edges = jump & near_peg
    from scipy.ndimage import binary_dilation

    # the open board: 30 px clear of any depth edge (the right imager's shadows reach ~15 depth px)
    open_board = (ideal > 0) & ~binary_dilation(jump, iterations=30) & (np.abs(ideal - 0.2025) < 0.02)
    assert edges.sum() > 200 and open_board.sum() > 20000
    assert np.mean(frame.depth[edges] == 0) > 0.3
    # there: 0.5 % dropout and the registration's gaps between noisy neighbours
    assert np.mean(frame.depth[open_board] == 0) < 0.05
    cam.close()


def test_registered_depth_of_known_points():
    profile = RealismProfile("clean", "dvrk without noise", DVRK.kinematics, CLEAN, DVRK.calibration, DVRK.contact)
    world = SimWorld(load_scenario("c"), realism=profile, seed=12)
    cam = world.camera()
    T = world.camera_transform()
    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(-0.08, 0.08, 40), rng.uniform(-0.05, 0.05, 40), np.zeros(40)])
    pegs = np.array([[x, y, PEG_HEIGHT] for x, y in world.scenario.pegs.values()])  # peg top centres
    pts = np.vstack([pts[np.min(np.linalg.norm(pts[:, None, :2] - pegs[None, :, :2], axis=2), axis=1) > 0.02], pegs])
    depth = cam.capture().depth
    Tinv = np.linalg.inv(T)
    pc = pts @ Tinv[:3, :3].T + Tinv[:3, 3]
    u = np.round(D435.colour.fx * pc[:, 0] / pc[:, 2] + D435.colour.cx).astype(int)
    v = np.round(D435.colour.fy * pc[:, 1] / pc[:, 2] + D435.colour.cy).astype(int)
    got = depth[v, u]
    assert np.mean(got > 0) > 0.95
    np.testing.assert_allclose(got[got > 0], pc[got > 0, 2], atol=6e-4)  # within a pixel's depth span
    cam.close()


def test_lighting_is_a_per_channel_gain_that_drifts_slowly():
    world = SimWorld(load_scenario("c"), realism="harsh", seed=13)
    cam = world.camera(seed=1)
    ideal = cam.render()[0].astype(float)
    board = (ideal.min(axis=2) > 120) & (ideal.max(axis=2) < 230)
    left, right = board.copy(), board.copy()
    left[:, 320:], right[:, :320] = False, False

    def gains(rgb):
        return np.array([[rgb[m, c].mean() / ideal[m, c].mean() for c in range(3)] for m in (left, right)])

    g0 = gains(cam.capture().rgb.astype(float))
    np.testing.assert_allclose(g0[0], g0[1], rtol=0.01)  # the same gain everywhere in the image
    e = world.errors
    assert np.ptp(g0[0]) > 0.01  # white balance: channels differ
    world.step(HARSH.camera.drift_period_s / 4)
    g1 = gains(cam.capture().rgb.astype(float))
    change = g1[0] / g0[0]
    np.testing.assert_allclose(change, change.mean(), rtol=0.01)  # the drift is a brightness change
    assert 0.0 < abs(change.mean() - 1.0) < 2 * HARSH.camera.brightness_drift / (1 - HARSH.camera.brightness_drift)
    other = SimWorld(load_scenario("c"), realism="harsh", seed=14).errors.white_balance
    assert not np.allclose(other, e.white_balance)
    noise = cam.capture().rgb.astype(float)[board] - ideal[board] * g1[0][None]
    assert np.std(noise) == pytest.approx(HARSH.camera.rgb_noise, rel=0.25)
    cam.close()


def test_same_seed_same_frames():
    frames = []
    for _ in range(2):
        world = SimWorld(load_scenario("a"), realism="dvrk", seed=21)
        cam = world.camera(seed=21)
        world.step(0.05)
        frames.append(cam.capture())
        cam.close()
    np.testing.assert_array_equal(frames[0].depth, frames[1].depth)
    np.testing.assert_array_equal(frames[0].rgb, frames[1].rgb)


def test_numba_and_numpy_kernels_agree(dvrk_world):
    # numba is a dependency (pyproject.toml): its kernels must load, not fall back silently
    assert "numba" in FLAG_FUNCTIONS
    cam = dvrk_world.camera(seed=6)
    ideal = cam.render_depth_sensor()
    out = [
        stereo_depth(ideal, D435, DVRK.camera, np.random.default_rng(9), cam._depth_bank, kernel=k)
        for k in ("numpy", "numba")
    ]
    np.testing.assert_array_equal(out[0], out[1])
    reg = Registration(D435.depth, D435.colour, D435.T_colour_depth)
    np.testing.assert_array_equal(reg(out[0], "numpy"), reg(out[0], "numba"))
    rgb = cam.render()[0]
    noise = NoiseBank(rgb.shape, np.random.default_rng(1)).draw(np.random.default_rng(2))
    np.testing.assert_array_equal(
        colour_errors(rgb, [1.1, 0.9, 1.0], noise, 3.0, "numpy"),
        colour_errors(rgb, [1.1, 0.9, 1.0], noise, 3.0, "numba"),
    )
    assert set(SPLAT_FUNCTIONS) == set(NOISE_FUNCTIONS) == set(COLOUR_FUNCTIONS) == {"numpy", "numba"}
    cam.close()


def test_rings_are_found_in_stereo_frames_with_the_true_camera_pose(dvrk_world):
    cam = dvrk_world.camera(seed=7)
    cam.T_world_camera = dvrk_world.camera_transform()  # isolate the depth model from the calibration
    vision = Vision(seed=7, viewpoint=cam.T_world_camera[:3, 3], expected_pegs=dvrk_world.scenario.pegs)
    vision.process(*cam.point_cloud(cam.capture()))
    res = vision.process(*cam.point_cloud(cam.capture()))
    for c in ("red", "green", "blue", "yellow"):
        assert res.rings[c].retrieved, (c, res.rings[c].reason)
        assert np.linalg.norm(res.rings[c].centre - dvrk_world.ring_transform(c)[:3, 3]) < 1e-3, c
    cam.close()


def test_look_at_refuses_degenerate_input():
    with pytest.raises(ValueError, match="parallel"):
        look_at([0, 0, 1], [0, 0, 0], up=[0, 0, 1])
    with pytest.raises(ValueError, match="different"):
        look_at([0, 0, 1], [0, 0, 1])


def test_depth_sensor_renderers_agree(dvrk_world):
    egl, ray = dvrk_world.camera(backend="egl"), dvrk_world.camera(backend="raycast")
    d1, d2 = egl.render_depth_sensor(), ray.render_depth_sensor()
    assert d1.shape == d2.shape == (D435.depth.height, D435.depth.width)
    both = (d1 > 0) & (d2 > 0)
    assert both.mean() > 0.99
    assert np.mean(np.abs(d1 - d2)[both] < 5e-4) > 0.99  # only silhouette pixels differ
    egl.close()
    ray.close()
