"""The base plane's RANSAC: the plane a synthetic cloud was drawn on, found again, the same
every time from the same seed (Open3D's segment_plane was not: campaigns did not replay)."""

from __future__ import annotations

import numpy as np

from autosurg.perception.scene import fit_base_plane, ransac_plane_inliers


def _tilted_board(seed: int, n: int = 12000, outliers: float = 0.3):
    """Points (m) on the plane through (0, 0, 0.01) with the normal tilted 8 deg about x,
    0.3 mm of noise across it, and a share of outliers 2-30 mm above it (rings and pegs)."""
    rng = np.random.default_rng(seed)
    tilt = np.radians(8.0)
    normal = np.array([0.0, -np.sin(tilt), np.cos(tilt)])
    u, v = np.array([1.0, 0.0, 0.0]), np.cross(normal, [1.0, 0.0, 0.0])
    uv = rng.uniform(-0.08, 0.08, (n, 2))
    lift = rng.normal(0.0, 0.0003, n)
    k = int(outliers * n)
    lift[:k] = rng.uniform(0.002, 0.03, k)
    points = np.array([0.0, 0.0, 0.01]) + uv[:, :1] * u + uv[:, 1:] * v + lift[:, None] * normal
    return points, normal, -float(normal @ [0.0, 0.0, 0.01]), np.arange(k, n)


def test_the_drawn_plane_is_found_again():
    points, normal, offset, board = _tilted_board(1)
    plane = fit_base_plane(points, seed=3, threshold=0.001, up=np.array([0.0, 0.0, 1.0]))
    assert plane is not None
    assert np.degrees(np.arccos(min(1.0, plane.normal @ normal))) < 0.2
    assert abs(plane.offset - offset) < 2e-4
    # the inliers are the board's points: every one within 1 mm, none of the raised ones
    idx = ransac_plane_inliers(points, 0.001, 300, np.random.default_rng(3))
    assert set(idx) <= set(board) and len(idx) > 0.95 * len(board)


def test_the_same_seed_gives_the_same_plane_every_time():
    points, *_ = _tilted_board(2)
    first = fit_base_plane(points, seed=5)
    for _ in range(5):
        again = fit_base_plane(points, seed=5)
        assert again is not None and first is not None
        assert again.normal.tobytes() == first.normal.tobytes() and again.offset == first.offset
        assert again.inliers == first.inliers


def test_a_degenerate_cloud_has_no_plane():
    line = np.linspace([0.0, 0.0, 0.0], [0.1, 0.0, 0.0], 500)  # collinear: every triple degenerate
    assert len(ransac_plane_inliers(line, 0.001, 100, np.random.default_rng(0))) == 0
    assert fit_base_plane(line, seed=0) is None


def test_the_board_is_found_where_the_camera_sees_more_table_than_board():
    """A camera aimed off the board's centre sees more of the table 10 mm under it (seen under
    ``harsh``, whose camera mount is off by up to ~9 deg): the board's plane is still the one found."""
    rng = np.random.default_rng(4)
    table = np.c_[rng.uniform(-0.2, 0.2, (8000, 2)), rng.normal(-0.01, 0.0003, 8000)]
    board = np.c_[rng.uniform(-0.05, 0.05, (3000, 2)), rng.normal(0.0, 0.0003, 3000)]
    pegs = np.c_[rng.uniform(-0.05, 0.05, (800, 2)), rng.uniform(0.004, 0.025, 800)]
    points = np.vstack([table, board, pegs])
    plane = fit_base_plane(points, seed=0)
    assert plane is not None
    assert abs(plane.offset) < 3e-4 and plane.normal[2] > 0.999
    # a table alone stays the plane found (nothing parallel above it is large enough)
    alone = fit_base_plane(np.vstack([table, pegs]), seed=0)
    assert alone is not None and abs(alone.offset - 0.01) < 3e-4
