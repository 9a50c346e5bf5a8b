"""Fault injection: each kind fires when scheduled, and the same seed gives the same run."""

import numpy as np
import pytest

from autosurg.sim import Fault, SimWorld, ring_grasp_pose
from autosurg.world import InputError, Pose, load_scenario


def _hold_scenario():
    from autosurg.world import parse_scenario

    return parse_scenario(
        "rings:\n  red: {hand: psm1}\n  blue: {base: [0.045, -0.02]}\n  green: hidden\n", default_name="held"
    )


def test_slip_at_time_drops_the_ring():
    world = SimWorld(_hold_scenario(), faults=[Fault("slip", at_time=0.1, ring="red")])
    world.step(0.095)
    assert world.ring_holders("red") == ("psm1",)
    world.step(0.6)
    assert world.ring_holders("red") == ()
    assert world.ring_transform("red")[2, 3] < 0.01  # fell
    assert world.arms["psm1"].jaw_angle() < 0.05  # the jaw closed on nothing
    rec = [r for r in world.faults.log if r.fired]
    assert len(rec) == 1 and rec[0].kind == "slip" and abs(rec[0].time - 0.1) < 0.006


def _try_grasp(world, arm="psm2", ring="blue", angle=0.0):
    T = world.ring_transform(ring)
    G = ring_grasp_pose(T[:3, 3], angle)
    world.arms[arm].servo_pose(Pose.from_matrix(G))
    world.step(1.0)
    world.arms[arm].close_jaw()
    world.step(0.3)


def test_grasp_miss_and_slip_after_grasp():
    world = SimWorld(_hold_scenario(), faults=[Fault("grasp_miss", on_event="grasp", arm="psm2")])
    _try_grasp(world)
    assert world.ring_holders("blue") == ()
    assert any(r.kind == "grasp_miss" and r.fired for r in world.faults.log)
    world = SimWorld(_hold_scenario(), faults=[Fault("slip", on_event="grasp", delay=0.2)])
    _try_grasp(world)
    world.step(0.3)  # the jaw reaches the tube ~0.19 s after closing; the slip 0.2 s later
    assert world.ring_holders("blue") == ()
    assert [r.kind for r in world.faults.log if r.fired] == ["slip"]


def test_push_on_approach_moves_the_ring():
    world = SimWorld(_hold_scenario(), faults=[Fault("push", on_event="approach", ring="blue", distance=0.02)], seed=4)
    before = world.ring_transform("blue")[:3, 3].copy()
    _try_grasp(world)
    after = world.ring_transform("blue")[:3, 3]
    assert abs(np.linalg.norm(after[:2] - before[:2]) - 0.02) < 2e-3
    assert world.ring_holders("blue") == ()  # the ring was no longer under the jaws
    assert world.ring_on_board("blue")


def test_place_puts_a_hidden_ring_on_a_peg():
    world = SimWorld(_hold_scenario(), faults=[Fault("place", at_time=0.05, ring="green", peg="grey3")])
    assert not world.ring_in_play("green")
    world.step(1.0)
    assert world.ring_peg("green") == "grey3" and world.ring_at_rest("green")


def test_frames_dropped_and_ring_occluded():
    world = SimWorld(
        load_scenario("c"),
        faults=[
            Fault("drop_frames", at_time=0.01, duration=0.02),
            Fault("occlude", at_time=0.05, ring="red", duration=0.1),
        ],
    )
    cam = world.camera(backend="raycast")
    world.step(0.015)
    assert cam.capture() is None
    world.step(0.02)
    assert cam.capture() is not None
    u, v = cam.project(world.ring_transform("red")[:3, 3][None])[0].round().astype(int)
    window = (slice(v - 25, v + 26), slice(u - 25, u + 26))  # around the ring, not its peg
    red_before = _red_pixels(cam.render()[0][window])
    world.step(0.03)
    assert world.occluded_rings() == {"red"}
    assert red_before > 300 and _red_pixels(cam.render()[0][window]) == 0
    world.step(0.1)
    assert _red_pixels(cam.render()[0][window]) == red_before


def _red_pixels(rgb):
    r, g, b = (rgb[..., i].astype(int) for i in range(3))
    return int(np.sum((r > 100) & (g < 60) & (b < 60)))


def _run(seed):
    faults = [
        Fault("push", at_time=0.02, distance=0.015, count=2),
        Fault("push", at_time=0.2, distance=0.015, probability=0.5, count=3),
    ]
    world = SimWorld(load_scenario("c"), faults=faults, seed=seed)
    world.step(0.4)
    return [(r.time, r.detail) for r in world.faults.log], {
        c: world.ring_transform(c)[:3, 3].copy() for c in ["red", "green", "blue", "yellow"]
    }


def test_same_seed_same_run():
    log_a, pos_a = _run(11)
    log_b, pos_b = _run(11)
    log_c, _ = _run(12)
    assert log_a == log_b and len(log_a) >= 2
    for c in pos_a:
        np.testing.assert_array_equal(pos_a[c], pos_b[c])
    assert log_a != log_c


def test_bad_faults_are_refused():
    with pytest.raises(InputError, match="unknown"):
        Fault("explode", at_time=1.0)
    with pytest.raises(InputError, match="exactly one"):
        Fault("slip")
    with pytest.raises(InputError, match="cannot fire on event"):
        Fault("push", on_event="grasp")
    with pytest.raises(InputError, match="unknown"):
        Fault.from_dict({"kind": "slip", "at_time": 1, "when": 2})
