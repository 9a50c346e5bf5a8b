"""Unit tests of :mod:`autosurg.execution.corrections` (no simulator): the tool offset seen in
a synthetic cloud against the injected one, retries that never repeat a command, grasp points
clear of the pegs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autosurg.awareness import grasp_transform
from autosurg.awareness.situation import HOLD_ANGLE
from autosurg.execution import corrections as C


def shaft_cloud(
    wrist: np.ndarray,
    up: np.ndarray,
    rng: np.random.Generator,
    noise: float = 0.0004,
    viewer: tuple[float, float, float] = (0.0, -0.07, 0.19),
) -> np.ndarray:
    """Points on the half of a shaft cylinder (radius 4.2 mm, 60 mm from the wrist up) facing
    ``viewer``, with Gaussian depth noise along the viewing rays, plus board points."""
    up = up / np.linalg.norm(up)
    e1 = np.cross(up, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(up, e1)
    s = rng.uniform(0.0, 0.06, 4000)
    phi = rng.uniform(-math.pi, math.pi, 4000)
    p = wrist + np.outer(s, up) + C.SHAFT_RADIUS * (np.outer(np.cos(phi), e1) + np.outer(np.sin(phi), e2))
    normal = np.outer(np.cos(phi), e1) + np.outer(np.sin(phi), e2)
    ray = p - viewer
    ray /= np.linalg.norm(ray, axis=1)[:, None]
    p = p[np.sum(normal * ray, axis=1) < 0]  # the side the camera sees
    ray = p - viewer
    ray /= np.linalg.norm(ray, axis=1)[:, None]
    p = p + ray * rng.normal(0.0, noise, len(p))[:, None]
    board = np.column_stack([rng.uniform(-0.05, 0.0, 800), rng.uniform(-0.03, 0.03, 800), rng.normal(0, noise, 800)])
    return np.vstack([p, board])


@pytest.mark.parametrize("seed", range(4))
def test_instrument_offset_recovers_the_injected_offset_perpendicular_to_the_shaft(seed):
    rng = np.random.default_rng(seed)
    up_true = np.array([-0.35, 0.05, 1.0])
    up_true /= np.linalg.norm(up_true)
    wrist_believed = np.array([-0.04, 0.01, 0.021])
    injected = rng.uniform(-0.004, 0.004, 3)
    pts = shaft_cloud(wrist_believed + injected, up_true, rng)
    # the arm believes a direction 0.5 deg off the truth (wrist and outer joint errors)
    tilt = np.cross(up_true, [0.0, 0.0, 1.0])
    up_believed = up_true + math.radians(0.5) * tilt / np.linalg.norm(tilt)
    m = C.instrument_offset(pts, None, wrist_believed, up_believed, {})
    assert m is not None
    expected = injected - (injected @ up_true) * up_true  # the part the shaft shows
    assert np.linalg.norm(m.offset - expected) < 3e-4
    assert abs(float(m.offset @ up_true)) < 3e-4


def test_instrument_offset_ignores_ring_coloured_points_and_needs_the_shaft():
    rng = np.random.default_rng(7)
    wrist = np.array([-0.04, 0.01, 0.021])
    up = np.array([0.0, 0.0, 1.0])
    pts = shaft_cloud(wrist + np.array([0.002, -0.001, 0.0]), up, rng)
    colours = np.full((len(pts), 3), 0.6)
    red = np.column_stack(
        [rng.uniform(-0.046, -0.034, 600), rng.uniform(0.004, 0.016, 600), rng.uniform(0.03, 0.05, 600)]
    )
    m = C.instrument_offset(
        np.vstack([pts, red]), np.vstack([colours, np.tile([0.9, 0.1, 0.1], (600, 1))]), wrist, up, {}
    )
    assert m is not None and np.linalg.norm(m.offset[:2] - [0.002, -0.001]) < 3e-4
    board_only = pts[pts[:, 2] < 0.003]
    assert C.instrument_offset(board_only, None, wrist, up, {}) is None


def _failed(ring: str, choice: C.GraspChoice, centre, normal, jaw: float) -> C.GraspAttempt:
    return C.GraspAttempt(
        ring,
        "psm1",
        choice.angle,
        np.asarray(centre, float),
        np.asarray(normal, float),
        choice.command,
        lowering=choice.lowering,
        jaw=jaw,
        held=False,
    )


@pytest.mark.parametrize("seed", range(6))
def test_retries_never_repeat_a_command_and_keep_clear_of_pegs(seed):
    rng = np.random.default_rng(seed)
    centre = np.array([rng.uniform(-0.06, -0.02), rng.uniform(-0.03, 0.03), 0.0015])
    normal = (
        np.array([0.0, 0.0, 1.0]) if seed % 2 == 0 else np.array([0.1, -0.05, 1.0]) / np.linalg.norm([0.1, -0.05, 1.0])
    )
    # pegs around the ring, one 9 mm from its centre (inside the keep-off of some grasp points)
    ang = rng.uniform(0, 2 * math.pi)
    pegs = {
        "grey1": (centre[0] + 0.009 * math.cos(ang), centre[1] + 0.009 * math.sin(ang)),
        "red": (centre[0] + 0.03, centre[1] - 0.02),
        "green": (centre[0] - 0.025, centre[1] + 0.03),
    }
    offset = rng.uniform(-0.003, 0.003, 3)
    earlier: list[C.GraspAttempt] = []
    # moving ring: each retry sees the ring a little elsewhere (the failed close nudged it)
    for _ in range(5):
        c = centre + np.r_[rng.normal(0, 0.0005, 2), 0.0]
        choice = C.choose_grasp(c, normal, pegs, None, None, offset, earlier, HOLD_ANGLE)
        if choice is None:
            break
        if earlier:
            assert C.clear_of_pegs(choice.target[:3, 3], pegs)
            assert choice.difference >= C.MIN_COMMAND_CHANGE
            for e in earlier:  # independent check: in the ring's frame at each time
                mine = C.in_ring_frame(choice.command[:3, 3], c, normal)
                theirs = C.in_ring_frame(e.command[:3, 3], e.centre, e.normal)
                assert np.linalg.norm(mine - theirs) >= C.MIN_COMMAND_CHANGE
                assert abs(math.remainder(choice.angle - e.angle, 2 * math.pi)) >= C.MIN_ANGLE_CHANGE - 1e-9
        # the command puts the true tip (believed + offset) at the target
        assert np.allclose(choice.command[:3, 3] + offset, choice.target[:3, 3])
        earlier.append(_failed("red", choice, c, normal, jaw=0.01))
    assert len(earlier) >= 4  # 360 / 30 deg leaves room for several retries
    # jaws closed on nothing: each retry lower by a step, bounded
    lows = [e.lowering for e in earlier]
    assert lows[:3] == pytest.approx([0.0, C.VERTICAL_STEP, C.MAX_LOWERING])
    assert max(lows) <= C.MAX_LOWERING + 1e-12


def test_first_grasp_is_the_papers_choice_shifted_by_the_known_offset():
    centre, normal = np.array([-0.04, 0.0, 0.0015]), np.array([0.0, 0.0, 1.0])
    pegs = {"red": (-0.02, 0.0), "grey1": (-0.06, 0.01)}
    from autosurg.awareness import grasp_target

    T, a = grasp_target(centre, normal, pegs)
    off = np.array([0.001, -0.002, 0.0005])
    choice = C.choose_grasp(centre, normal, pegs, None, None, off, [], HOLD_ANGLE)
    assert choice.angle == pytest.approx(a)
    assert np.allclose(choice.command[:3, 3], T[:3, 3] - off)
    assert choice.difference == math.inf


def test_no_retry_when_every_point_was_tried():
    centre, normal = np.array([-0.04, 0.0, 0.0015]), np.array([0.0, 0.0, 1.0])
    earlier = [
        C.GraspAttempt("red", "psm1", a, centre, normal, grasp_transform(centre, normal, a), held=False, jaw=0.3)
        for a in np.arange(0, 2 * math.pi, math.radians(25))
    ]
    assert C.choose_grasp(centre, normal, {}, None, None, np.zeros(3), earlier, HOLD_ANGLE) is None


def test_memory_forgets_attempts_once_a_ring_was_held_and_bounds():
    mem = C.GraspMemory()
    c, n = np.zeros(3), np.array([0.0, 0.0, 1.0])
    for held in (False, False, True, False):
        mem.add(C.GraspAttempt("red", "psm1", 0.0, c, n, np.eye(4), held=held))
    assert len(mem.earlier("red")) == 1 and mem.earlier("blue") == []
    mem.add(C.GraspAttempt("blue", "psm2", 0.0, c, n, np.eye(4), lowering=C.VERTICAL_STEP, held=True))
    assert mem.lowerings == {"psm1": 0.0, "psm2": C.VERTICAL_STEP}
    # the next ring's first grasp starts at the arm's learned lowering
    choice = C.choose_grasp(
        np.array([-0.04, 0, 0.0015]),
        n,
        {},
        None,
        None,
        np.zeros(3),
        [],
        HOLD_ANGLE,
        base_lowering=mem.lowerings["psm2"],
    )
    assert choice.lowering == C.VERTICAL_STEP and choice.target[2, 3] == pytest.approx(0.0015 - C.VERTICAL_STEP)
    assert np.linalg.norm(C.bounded(np.array([0.006, 0.008, 0.0]))) == pytest.approx(C.MAX_OFFSET)
    step = C.rate_limited(np.zeros(3), np.array([0.003, 0.0, 0.0]), 0.0001)
    assert np.allclose(step, [0.0001, 0, 0])


def test_the_other_instruments_shaft_is_left_out():
    # at a hand-over the other shaft runs 11 mm away: left in, it drags the fit by ~1 mm
    rng = np.random.default_rng(3)
    wrist, up = np.array([-0.01, 0.0, 0.02]), np.array([-0.1, 0.0, 1.0])
    other_w, other_up = np.array([0.001, 0.0, 0.02]), np.array([0.1, 0.0, 1.0])
    pts = np.vstack([shaft_cloud(wrist + np.array([0.0, 0.0015, 0.0]), up, rng), shaft_cloud(other_w, other_up, rng)])
    m = C.instrument_offset(pts, None, wrist, up, {}, others=((other_w, other_up),))
    u = up / np.linalg.norm(up)
    expected = np.array([0.0, 0.0015, 0.0])
    assert m is not None and np.linalg.norm(m.offset - (expected - (expected @ u) * u)) < 3e-4


def test_handover_retries_turn_to_new_points_away_from_the_main_arm():
    turns = [C.handover_turn(k) for k in range(8)]
    assert turns[0] == 0.0 and turns[7] is None  # seven points, then none left
    for i, a in enumerate(turns[:7]):
        assert abs(a) <= math.pi / 2 + 1e-12
        for b in turns[:i]:
            assert abs(a - b) >= C.MIN_ANGLE_CHANGE - 1e-12  # and so 3.6 mm apart on the core circle


def test_an_approach_refused_at_a_joint_limit_is_not_retried_identically():
    # the supervisor records the grasp the refused approach headed for as a failed attempt;
    # the next choice for that ring then differs from it (the retry rule)
    from types import SimpleNamespace

    from autosurg.awareness.failures import Failure
    from autosurg.execution.actions import ActionBuilder

    centre, normal = np.array([-0.05, 0.02, 0.0015]), np.array([0.0, 0.0, 1.0])
    first = C.choose_grasp(centre, normal, {}, None, None, np.zeros(3), [], HOLD_ANGLE)
    assert first is not None
    builder = ActionBuilder(SimpleNamespace(grasps=C.GraspMemory()))  # type: ignore[arg-type]
    builder.pending["psm1"] = C.GraspAttempt("red", "psm1", first.angle, centre, normal, first.command)
    builder.after_refused_motion(Failure("motion_refused", "move(psm1,ring,red)", "joint 5 at its limit.", 3.0))
    earlier = builder.sup.grasps.earlier("red")
    assert [a.angle for a in earlier] == [first.angle] and "psm1" not in builder.pending
    again = C.choose_grasp(centre, normal, {}, None, None, np.zeros(3), earlier, HOLD_ANGLE)
    assert again is not None
    assert abs(math.remainder(again.angle - first.angle, 2 * math.pi)) >= C.MIN_ANGLE_CHANGE - 1e-9
    # a refused motion of another kind leaves the attempts alone
    builder.after_refused_motion(Failure("motion_refused", "move(psm1,peg,red)", "joint 5 at its limit.", 4.0))
    assert len(builder.sup.grasps.earlier("red")) == 1
