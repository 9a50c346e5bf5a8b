"""The vision pipeline on analytic clouds made here and on ray-cast frames (analytic renderer).

Analytic clouds: a board plane, pegs as cylinders (camera-facing side and top cap), rings as
the camera-facing half of a torus, with depth noise, outliers and Lambertian shading of the
nominal colours of ``autosurg.world.COLOUR_RGB``. Ground truth is what the cloud is made of.
"""

from __future__ import annotations

import numpy as np
import pytest

from autosurg.perception import Vision, classify_colours, rgb_to_hsv
from autosurg.perception.colour import ColourThresholds, class_name
from autosurg.perception.synthetic import Ring, SyntheticCamera, SyntheticScene
from autosurg.perception.torus import orthonormal_pair
from autosurg.world import COLOUR_RGB, RING_COLOURS, load_scenario
from autosurg.world.scene import DEFAULT_PEGS, PEG_HEIGHT, PEG_RADIUS
from autosurg.world.scene import RING_MAJOR_RADIUS as R
from autosurg.world.scene import RING_TUBE_RADIUS as r

EYE = np.array([0.0, -0.08, 0.19])
BOARD_RGB = np.array([0.78, 0.74, 0.68])
SPACING = 0.0004  # ~ pixel footprint at 0.2 m


def shade(rgb, normals, points):
    view = EYE - points
    view /= np.linalg.norm(view, axis=1, keepdims=True)
    return np.clip(np.asarray(rgb) * (0.3 + 0.7 * np.abs(np.einsum("ij,ij->i", normals, view)))[:, None], 0, 1)


def facing(points, normals):
    return np.einsum("ij,ij->i", normals, EYE - points) > 0


def board_cloud(rng, holes=()):
    xs, ys = np.meshgrid(np.arange(-0.1, 0.1, SPACING), np.arange(-0.07, 0.07, SPACING))
    p = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], axis=1)
    for x, y, rad in holes:  # what objects hide from the camera (roughly: their footprint)
        p = p[np.hypot(p[:, 0] - x, p[:, 1] - y) > rad]
    n = np.tile([0.0, 0.0, 1.0], (len(p), 1))
    return p, shade(BOARD_RGB, n, p)


def peg_cloud(rng, x, y, rgb):
    m = int(2 * np.pi * PEG_RADIUS * PEG_HEIGHT / SPACING**2)
    a, z = rng.uniform(0, 2 * np.pi, m), rng.uniform(0, PEG_HEIGHT, m)
    n = np.stack([np.cos(a), np.sin(a), np.zeros(m)], axis=1)
    side = np.stack([x + PEG_RADIUS * np.cos(a), y + PEG_RADIUS * np.sin(a), z], axis=1)
    keep = facing(side, n)
    k = int(np.pi * PEG_RADIUS**2 / SPACING**2)
    rr, aa = PEG_RADIUS * np.sqrt(rng.uniform(0, 1, k)), rng.uniform(0, 2 * np.pi, k)
    cap = np.stack([x + rr * np.cos(aa), y + rr * np.sin(aa), np.full(k, PEG_HEIGHT)], axis=1)
    p = np.vstack([side[keep], cap])
    nn = np.vstack([n[keep], np.tile([0.0, 0.0, 1.0], (k, 1))])
    return p, shade(rgb, nn, p)


def ring_cloud(rng, centre, normal, rgb):
    m = int(4 * np.pi**2 * R * r / SPACING**2)
    t1, t2 = orthonormal_pair(normal)
    u, v = rng.uniform(0, 2 * np.pi, m), rng.uniform(0, 2 * np.pi, m)
    radial = np.cos(u)[:, None] * t1 + np.sin(u)[:, None] * t2
    n = np.cos(v)[:, None] * radial + np.sin(v)[:, None] * normal
    p = centre + (R + r * np.cos(v))[:, None] * radial + (r * np.sin(v))[:, None] * normal
    keep = facing(p, n) & (p[:, 2] > 0)
    return p[keep], shade(rgb, n[keep], p[keep])


def analytic_scene(rng, rings, pegs=DEFAULT_PEGS, noise=0.0002, outliers=0.002):
    parts = [board_cloud(rng, [(c[0], c[1], R) for _, c, _ in rings])]
    for name, (x, y) in pegs.items():
        parts.append(peg_cloud(rng, x, y, COLOUR_RGB["grey" if name.startswith("grey") else name]))
    for colour, centre, normal in rings:
        parts.append(
            ring_cloud(
                rng, np.asarray(centre, float), np.asarray(normal, float) / np.linalg.norm(normal), COLOUR_RGB[colour]
            )
        )
    p = np.vstack([q for q, _ in parts])
    c = np.vstack([q for _, q in parts])
    view = EYE - p
    p = p + rng.normal(0.0, noise, (len(p), 1)) * view / np.linalg.norm(view, axis=1, keepdims=True)
    c = np.clip(c + rng.normal(0, 0.02, c.shape), 0, 1)
    k = int(outliers * len(p))
    p = np.vstack([p, rng.uniform([-0.1, -0.07, 0.0], [0.1, 0.07, 0.03], (k, 3))])
    c = np.vstack([c, rng.uniform(0, 1, (k, 3))])
    return p, c


def angle_deg(a, b):
    return float(np.degrees(np.arccos(np.clip(abs(np.dot(a, b)), 0.0, 1.0))))


# ---------------------------------------------------------------------------- colour
@pytest.mark.parametrize("colour", list(COLOUR_RGB))
def test_colour_classes_survive_shading_and_highlights(colour):
    rgb = np.array(COLOUR_RGB[colour])
    shades = np.linspace(0.25, 1.0, 16)[:, None] * rgb  # diffuse shading scales RGB
    highlight = 0.85 * rgb + 0.15  # a mild specular highlight mixes in white
    labels = classify_colours(np.vstack([shades, highlight]), ColourThresholds())
    assert [class_name(int(label)) for label in labels] == [colour] * len(labels)


def test_board_and_dark_pixels_are_not_ring_colours():
    labels = classify_colours(np.array([BOARD_RGB, [0.05, 0.02, 0.02], [1.0, 1.0, 1.0]]), ColourThresholds())
    assert all(class_name(int(label)) not in RING_COLOURS for label in labels)


def test_hsv_matches_colorsys():
    import colorsys

    rgb = np.random.default_rng(0).uniform(0, 1, (50, 3))
    h, s, v = rgb_to_hsv(rgb)
    ref = np.array([colorsys.rgb_to_hsv(*c) for c in rgb])
    np.testing.assert_allclose(h, ref[:, 0] * 360.0, atol=1e-3)
    np.testing.assert_allclose(s, ref[:, 1], atol=1e-5)
    np.testing.assert_allclose(v, ref[:, 2], atol=1e-6)


# ---------------------------------------------------------------------------- analytic clouds
def test_pegs_and_rings_from_an_analytic_cloud():
    rng = np.random.default_rng(1)
    rings = [
        ("red", (0.045, 0.012, r), (0, 0, 1)),  # on the base
        ("green", (0.065 + 0.003, 0.035, r), (0, 0, 1)),  # around its own peg, touching it
        ("blue", (-0.03, -0.045 + 0.002, r), (0, 0, 1)),  # on a grey peg
        (
            "yellow",
            (-0.045, -0.0, R * np.sin(np.radians(25)) + r),
            (np.sin(np.radians(25)), 0, np.cos(np.radians(25))),
        ),  # tilted
    ]
    p, c = analytic_scene(rng, rings)
    res = Vision(seed=3, viewpoint=EYE).process(p, c)
    assert res.ok, res.message
    assert abs(res.plane.normal @ [0, 0, 1]) > 0.9999 and abs(res.plane.offset) < 1e-4
    assert set(res.pegs) == set(DEFAULT_PEGS)
    for name, peg in res.pegs.items():
        assert np.linalg.norm(peg.position[:2] - DEFAULT_PEGS[name]) < 3e-4, name
        assert peg.height == pytest.approx(PEG_HEIGHT, abs=1e-3)
    for colour, centre, normal in rings:
        obs = res.rings[colour]
        assert obs.retrieved, (colour, obs.reason)
        assert np.linalg.norm(obs.centre - centre) < 5e-4, colour
        assert angle_deg(obs.normal, np.asarray(normal) / np.linalg.norm(normal)) < 3.0, colour
        assert obs.normal[2] > 0 and obs.rms < 4e-4 and len(obs.points) == obs.n_points


def test_same_colour_peg_is_not_taken_for_a_missing_ring():
    rng = np.random.default_rng(2)
    p, c = analytic_scene(rng, [("red", (0.045, 0.012, r), (0, 0, 1))])
    res = Vision(seed=0, viewpoint=EYE).process(p, c)
    assert res.ok and "green" in res.pegs
    for colour in ("green", "blue", "yellow"):
        assert not res.rings[colour].retrieved
        assert res.rings[colour].status == "not retrieved" and res.rings[colour].reason
    assert res.rings["red"].retrieved


def test_same_colour_peg_is_rejected_even_when_not_known_as_a_peg():
    """The torus fit alone tells a peg from a ring: a cylinder's points do not fit a torus."""
    rng = np.random.default_rng(4)
    p, c = analytic_scene(rng, [])
    vision = Vision(seed=0, viewpoint=EYE)
    vision.process(p, c)
    vision.pegs = {}  # forget the pegs: every coloured peg becomes a candidate cluster
    res = vision.process(p, c)
    assert res.retrieved() == []


def test_hidden_ring_is_not_retrieved_and_no_stale_pose_is_shown():
    rng = np.random.default_rng(5)
    vision = Vision(seed=0, viewpoint=EYE)
    p, c = analytic_scene(rng, [("blue", (0.045, -0.02, r), (0, 0, 1))])
    assert vision.process(p, c, timestamp=0.0).rings["blue"].retrieved
    p, c = analytic_scene(rng, [])  # the ring is now hidden
    obs = vision.process(p, c, timestamp=1.0).rings["blue"]
    assert not obs.retrieved and obs.centre is None and obs.timestamp == 1.0


# ---------------------------------------------------------------------------- ray-cast frames
def _frame(scene, seed=0):
    cam = SyntheticCamera(scene, seed=seed)
    p, c = cam.point_cloud(cam.capture())
    return cam, p, c


def test_rendered_scenario_complete_finds_every_ring():
    scenario = load_scenario("complete")
    scene = SyntheticScene.from_scenario(scenario)
    cam, p, c = _frame(scene, 1)
    res = Vision(seed=1, viewpoint=cam.T_world_camera[:3, 3], expected_pegs=scenario.pegs).process(p, c)
    assert set(res.pegs) == set(scenario.pegs)
    for ring in scene.rings:
        obs = res.rings[ring.colour]
        assert obs.retrieved, obs.reason
        assert np.linalg.norm(obs.centre - ring.centre) < 5e-4
        assert angle_deg(obs.normal, ring.normal) < 3.0


def test_rendered_rings_on_pegs_tilted_and_hidden():
    tilt = np.radians(20.0)
    rings = [
        Ring("red", np.array([-0.065 + 0.0025, 0.035, r]), np.array([0.0, 0.0, 1.0])),  # on its own peg
        Ring("yellow", np.array([-0.03, 0.045 - 0.001, r]), np.array([0.0, 0.0, 1.0])),  # on grey1
        Ring("blue", np.array([0.0, 0.0, R * np.sin(tilt) + r]), np.array([0.0, np.sin(tilt), np.cos(tilt)])),
    ]  # green is hidden
    scene = SyntheticScene(dict(DEFAULT_PEGS), rings)
    cam, p, c = _frame(scene, 2)
    res = Vision(seed=2, viewpoint=cam.T_world_camera[:3, 3]).process(p, c)
    for ring in rings:
        obs = res.rings[ring.colour]
        assert obs.retrieved, (ring.colour, obs.reason)
        assert np.linalg.norm(obs.centre - ring.centre) < 5e-4, ring.colour
        assert angle_deg(obs.normal, ring.normal) < 3.0, ring.colour
    assert not res.rings["green"].retrieved
    assert "green" in res.pegs  # the green peg is seen and is not reported as the green ring
