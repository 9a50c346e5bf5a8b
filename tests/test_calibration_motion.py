"""The calibration's two-arm moves: lines that would cross move one arm at a time, keeping the
tips apart; lines that keep apart move together."""

from __future__ import annotations

import numpy as np

from autosurg.execution.calibration_motion import SAFE_PASSING, move, move_time
from autosurg.world import Pose


class _Clock:
    dt = 0.005

    def __init__(self) -> None:
        self.time = 0.0
        self.arms: list[_Arm] = []

    def step(self) -> None:
        self.time += self.dt
        for arm in self.arms:
            arm.record(self.time)


class _Arm:
    """An arm that is where it was last commanded (perfect servo)."""

    def __init__(self, p: list[float], clock: _Clock) -> None:
        self.T = np.eye(4)
        self.T[:3, 3] = p
        self.trace: list[tuple[float, np.ndarray]] = []
        clock.arms.append(self)

    def measured_pose(self) -> Pose:
        return Pose.from_matrix(self.T)

    def servo_pose(self, pose: Pose) -> None:
        self.T = pose.as_matrix()

    def record(self, t: float) -> None:
        self.trace.append((t, self.T[:3, 3].copy()))


def _goal(p: list[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _closest(a: _Arm, b: _Arm) -> float:
    return min(float(np.linalg.norm(pa - pb)) for (_, pa), (_, pb) in zip(a.trace, b.trace, strict=True))


def test_crossing_lines_move_one_arm_at_a_time_and_keep_the_tips_apart() -> None:
    clock = _Clock()
    # the two tips swap sides through the same point: together they would meet halfway
    a, b = _Arm([-0.02, 0.0, 0.04], clock), _Arm([0.02, 0.0, 0.04], clock)
    ga, gb = _goal([0.02, 0.03, 0.04]), _goal([-0.02, 0.03, 0.04])
    together = move_time(a.T, ga)
    move({"psm1": a, "psm2": b}, {"psm1": ga, "psm2": gb}, clock)
    assert np.allclose(a.T, ga) and np.allclose(b.T, gb)
    assert _closest(a, b) >= SAFE_PASSING
    assert clock.time > 1.9 * together  # one after the other


def test_lines_that_keep_apart_move_together() -> None:
    clock = _Clock()
    a, b = _Arm([-0.04, 0.0, 0.04], clock), _Arm([0.04, 0.0, 0.04], clock)
    ga, gb = _goal([-0.04, 0.03, 0.04]), _goal([0.04, 0.03, 0.04])
    move({"psm1": a, "psm2": b}, {"psm1": ga, "psm2": gb}, clock)
    assert np.allclose(a.T, ga) and np.allclose(b.T, gb)
    assert clock.time < 1.1 * move_time(_goal([-0.04, 0.0, 0.04]), ga) + 2 * clock.dt


def test_split_by_target_gives_each_point_to_the_nearest_prediction() -> None:
    """Against the distances written out here (argmin of np.linalg.norm), ties to the first arm."""
    from autosurg.execution.calibration import split_by_target

    rng = np.random.default_rng(4)
    for k in (1, 2, 3):
        pred = {f"arm{i}": rng.normal(0.0, 0.03, 3) + [0.0, 0.0, 0.2] for i in range(k)}
        pts = rng.normal(0.0, 0.05, (2000, 3)) + [0.0, 0.0, 0.2]
        if k > 1:  # a point midway between the first two predictions (a tie, or nearly)
            pts = np.vstack([pts, (pred["arm0"] + pred["arm1"]) / 2])
        P = np.array(list(pred.values()))
        nearest = np.argmin(np.linalg.norm(pts[:, None, :] - P[None], axis=2), axis=1)
        got = split_by_target(pts, pred)
        assert sorted(got) == sorted(pred)
        for i, a in enumerate(pred):
            np.testing.assert_array_equal(got[a], np.flatnonzero(nearest == i))
