"""The image peg finder's point-to-segment distance against the geometry written out here
(projection onto each segment, clipped to its ends), degenerate segments included."""

from __future__ import annotations

import numpy as np

from autosurg.perception.peg_image import _segment_distance


def test_segment_distance_is_the_distance_to_the_nearest_point_of_each_segment() -> None:
    rng = np.random.default_rng(2)
    p = rng.normal(0.0, 0.05, (500, 2))
    q = p + rng.normal(0.0, 0.01, (500, 2))
    q[:50] = p[:50]  # zero-length segments: the distance to the point
    a = rng.normal(0.0, 0.05, 2)
    want = []
    for pi, qi in zip(p, q, strict=True):
        d = qi - pi
        L2 = float(d @ d)
        t = 0.0 if L2 == 0.0 else min(max(float((a - pi) @ d) / L2, 0.0), 1.0)
        want.append(np.linalg.norm(pi + t * d - a))
    np.testing.assert_allclose(_segment_distance(a, p, q), want, rtol=0, atol=1e-15)
    # the ends: a point beyond q is at its distance from q
    far = q[60] + 10.0 * (q[60] - p[60])
    assert abs(_segment_distance(far, p[60:61], q[60:61])[0] - np.linalg.norm(far - q[60])) < 1e-15
