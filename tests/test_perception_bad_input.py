"""Bad clouds give a clear status, never an exception, and never a stale ring pose."""

from __future__ import annotations

import numpy as np
import pytest

from autosurg.perception import (
    STATUS_BAD_SHAPE,
    STATUS_EMPTY,
    STATUS_NO_BOARD,
    STATUS_NON_FINITE,
    STATUS_OK,
    STATUS_OUT_OF_RANGE,
    STATUS_TOO_LARGE,
    Vision,
    check_cloud,
)
from autosurg.perception.cloud import MAX_POINTS
from autosurg.perception.synthetic import SyntheticCamera, SyntheticScene
from autosurg.world import load_scenario


@pytest.fixture(scope="module")
def good_cloud():
    scene = SyntheticScene.from_scenario(load_scenario("complete"))
    cam = SyntheticCamera(scene, seed=0)
    p, c = cam.point_cloud(cam.capture())
    return p, c, cam.T_world_camera[:3, 3]


def _assert_refused(res, status):
    assert res.status == status
    assert res.message and res.message.endswith(".")
    assert res.retrieved() == []
    assert all(o.centre is None and "refused" in o.reason for o in res.rings.values())


@pytest.mark.parametrize(
    "points, colours, status",
    [
        (np.zeros((0, 3)), np.zeros((0, 3)), STATUS_EMPTY),
        ([], [], STATUS_EMPTY),
        (np.zeros((10, 2)), np.zeros((10, 2)), STATUS_BAD_SHAPE),
        (np.zeros((10, 3)), np.zeros((9, 3)), STATUS_BAD_SHAPE),
        (np.array([["a", "b", "c"]]), np.zeros((1, 3)), STATUS_BAD_SHAPE),
        (np.full((100, 3), np.nan), np.zeros((100, 3)), STATUS_NON_FINITE),
        (np.full((100, 3), np.inf), np.zeros((100, 3)), STATUS_NON_FINITE),
        (np.full((100, 3), 1e6), np.zeros((100, 3)), STATUS_OUT_OF_RANGE),
        (np.zeros((100, 3)), np.full((100, 3), 255.0), STATUS_OUT_OF_RANGE),
    ],
)
def test_bad_clouds_are_refused_with_their_status(points, colours, status):
    assert check_cloud(points, colours).status == status
    _assert_refused(Vision().process(points, colours), status)


def test_absurdly_large_cloud_is_refused():
    big = np.zeros((MAX_POINTS + 1, 3), dtype=np.float32)
    _assert_refused(Vision().process(big, big), STATUS_TOO_LARGE)


def test_a_frame_without_board_is_refused():
    rng = np.random.default_rng(0)
    p = rng.uniform(-0.1, 0.1, (20000, 3))  # a cloud of clutter, no dominant plane
    _assert_refused(Vision().process(p, rng.uniform(0, 1, p.shape)), STATUS_NO_BOARD)


def test_a_few_nan_points_are_dropped_and_counted(good_cloud):
    p, c, eye = good_cloud
    p = p.copy()
    p[::50] = np.nan
    res = Vision(seed=0, viewpoint=eye).process(p, c)
    assert res.status == STATUS_OK and res.dropped_non_finite == len(p[::50])
    assert len(res.retrieved()) == 4


def test_after_a_good_frame_a_bad_one_presents_no_stale_pose(good_cloud):
    p, c, eye = good_cloud
    vision = Vision(seed=0, viewpoint=eye)
    assert len(vision.process(p, c, timestamp=0.0).retrieved()) == 4
    _assert_refused(vision.process(np.zeros((0, 3)), np.zeros((0, 3)), timestamp=1.0), STATUS_EMPTY)
    # the camera now looks away from the board: the known plane is no longer supported
    rng = np.random.default_rng(1)
    away = rng.uniform([-0.1, -0.1, 0.05], [0.1, 0.1, 0.15], (5000, 3))
    res = vision.process(away, rng.uniform(0, 1, away.shape), timestamp=2.0)
    _assert_refused(res, STATUS_NO_BOARD)
    assert res.pegs  # the static scene is kept, only the rings are withheld
    assert len(vision.process(p, c, timestamp=3.0).retrieved()) == 4


def test_a_plane_far_from_the_board_is_not_taken_for_it():
    # a flat surface filling the view 0.4 m above where the board lies (found by fuzzing:
    # it was taken for an empty board); the same surface at the board's height is one
    from autosurg.perception import STATUS_NO_BOARD, STATUS_OK, Vision

    g = np.stack(np.meshgrid(np.linspace(-0.05, 0.05, 60), np.linspace(-0.04, 0.04, 50)), -1).reshape(-1, 2)
    colours = np.full((len(g), 3), 0.9)
    for z, status in ((0.4, STATUS_NO_BOARD), (0.0, STATUS_OK)):
        points = np.column_stack([g, np.full(len(g), z)])
        assert Vision().process(points, colours).status == status
