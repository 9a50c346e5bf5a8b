"""Fuzzed sensor data never raises: empty, NaN, huge or wrongly shaped clouds get a refusal
status from perception; camera frames of the wrong shape or type are refused by the camera
sensor (the frame says nothing, like a dropped one); contradictory sightings (two rings in one
place, a ring inside a peg or off the board, a held ring seen far from its jaws, rings
jumping between frames) leave situation awareness with facts the planner accepts."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from autosurg.awareness import ArmReading, RingSighting, Situation
from autosurg.perception import STATUS_OK, Vision
from autosurg.perception.cloud import MAX_POINTS
from autosurg.reasoning.plan import STATUSES
from autosurg.world import RING_COLOURS, InconsistentFactsError
from autosurg.world.scene import DEFAULT_PEGS

FUZZ = settings(
    max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture]
)

_floats = st.floats(allow_nan=True, allow_infinity=True, width=32)
_clouds = st.one_of(
    hnp.arrays(np.float64, hnp.array_shapes(min_dims=1, max_dims=3, min_side=0, max_side=40), elements=_floats),
    hnp.arrays(
        np.float32, st.tuples(st.integers(0, 300), st.just(3)), elements=st.floats(-0.25, 0.25, width=32) | _floats
    ),
    st.lists(st.lists(_floats, max_size=4), max_size=10),
    st.just(None),
    st.just("cloud"),
    st.just(np.zeros((5, 3), dtype=object)),
    st.just(np.zeros((4, 3), dtype=bool)),
)


@FUZZ
@given(_clouds, _clouds)
def test_fuzzed_clouds_get_a_status_and_no_ring(points, colours):
    res = Vision().process(points, colours)
    if res.status != STATUS_OK:
        assert res.message and res.retrieved() == []
    assert isinstance(res.status, str)


@pytest.mark.parametrize("n", [MAX_POINTS + 1, 3 * MAX_POINTS])
def test_huge_clouds_are_refused(n):
    big = np.zeros((n, 3), dtype=np.float32)
    res = Vision().process(big, big)
    assert res.status != STATUS_OK and res.retrieved() == []


class _Camera:
    """A DepthCamera stand-in whose frames are whatever the test hands it."""

    def __init__(self, frame):
        self.intrinsics = SimpleNamespace(
            width=64,
            height=48,
            fx=50.0,
            fy=50.0,
            cx=32.0,
            cy=24.0,
            matrix=lambda: np.array([[50.0, 0, 32], [0, 50.0, 24], [0, 0, 1]]),
        )
        self.T_world_camera = np.eye(4)
        self.T_world_camera[2, 3] = 0.2
        self.frame = frame

    def capture(self):
        return self.frame


_frames = st.builds(
    lambda rgb, depth: SimpleNamespace(rgb=rgb, depth=depth),
    st.one_of(
        hnp.arrays(np.uint8, st.sampled_from([(48, 64, 3), (48, 64), (47, 64, 3), (48, 64, 4), (0, 0, 3), (3,)])),
        hnp.arrays(np.float64, st.sampled_from([(48, 64, 3), (10, 10, 3)]), elements=_floats),
        st.just(None),
        st.just("rgb"),
    ),
    st.one_of(
        hnp.arrays(
            np.float32, st.sampled_from([(48, 64), (48, 63), (24, 32), (48, 64, 1), (0,), ()]), elements=_floats
        ),
        st.just(None),
        st.just([[0.2] * 64] * 48),
    ),
)


@settings(FUZZ, max_examples=200)
@given(_frames)
def test_fuzzed_camera_frames_are_refused_not_raised(frame):
    from autosurg.execution.sensing import CameraSensor

    sensor = CameraSensor(_Camera(frame), Vision())
    out = sensor.sense(1.0)
    # a frame without a usable board says nothing about the rings
    assert out is None and sensor.last_status


_xyz = st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-0.05, 0.1))
_peg_xyz = st.sampled_from(sorted(DEFAULT_PEGS)).map(lambda p: (DEFAULT_PEGS[p][0], DEFAULT_PEGS[p][1], 0.01))
_normal = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(lambda v: np.linalg.norm(v) > 1e-3)
_sighting = st.one_of(st.none(), st.tuples(st.one_of(_xyz, _peg_xyz), _normal))
_frame = st.dictionaries(st.sampled_from(RING_COLOURS), _sighting, min_size=1, max_size=4)


_PLANNER: list = []


def _planner():
    """One planner for every example (multi-shot: it is built to plan again and again)."""
    from autosurg.reasoning import TaskPlanner

    if not _PLANNER:
        _PLANNER.append(TaskPlanner(timeout=10))
    return _PLANNER[0]


@settings(FUZZ, max_examples=200)
@given(st.lists(_frame, min_size=1, max_size=6), st.sampled_from(RING_COLOURS), st.booleans(), _xyz)
def test_contradictory_sightings_leave_plannable_facts(frames, held, grasp, tip):
    sa = Situation(dict(DEFAULT_PEGS), {"psm1": "left", "psm2": "right"}, expected_pegs=DEFAULT_PEGS)
    T = np.eye(4)
    T[:3, 3] = tip
    sa.update_arm(ArmReading("psm1", T, 0.0, grasp), 0.0)
    sa.update_arm(ArmReading("psm2", np.eye(4), 0.5, False), 0.0)
    for k, frame in enumerate(frames):
        sightings = {}
        for c in RING_COLOURS:
            s = frame.get(c)
            n = None if s is None else np.asarray(s[1], float) / np.linalg.norm(s[1])
            sightings[c] = None if s is None else RingSighting(c, np.asarray(s[0], float), n, np.zeros((0, 3)), 0.1 * k)
        sa.update_rings(sightings, 0.1 * k)
        if k == 0 and grasp and sightings.get(held) is not None:
            sa.mark_grasp("psm1", held)
    try:
        facts = sa.facts()
    except InconsistentFactsError as exc:
        # facts that cannot all hold: the supervisor senses again, then ends the episode with this sentence
        assert str(exc).endswith(".") and "\n" not in str(exc)
        return
    # one place per ring and at most one ring per hand and per peg, whatever was seen
    atoms = facts.to_atoms()
    on = [a for a in atoms if a.startswith("on(")]
    assert len({a.split(",")[1] for a in on}) == len(on)
    assert len({a.split(",")[3] for a in on}) == len(on)
    in_hand = [a for a in atoms if a.startswith("in_hand(")]
    assert len({a.split(",")[0] for a in in_hand}) == len(in_hand)
    result = _planner().plan(facts, "sequential")
    assert result.status in STATUSES, result.status
