"""Episodes in the simulator's error model: calibration at start, the calibrated camera,
the hand-over under jaw bodies, the safety monitor on the instrument's true geometry."""

from __future__ import annotations

import numpy as np
import pytest

from autosurg.execution.log import EpisodeLog
from autosurg.execution.monitor import GroundTruthMonitor
from autosurg.sim import SimWorld
from autosurg.sim.layout import tool_down_pose
from autosurg.world import Pose, load_scenario


def _tool_peg_contacts(world, arm: str, peg: str) -> int:
    """MuJoCo's own contacts between the arm's instrument geoms and the peg (independent of
    the monitor's distance query)."""
    import mujoco

    m, d = world.model, world.data
    peg_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"peg_{peg}")
    tool = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{arm}_{g}") for g in ("shaft", "wrist", "jaw_a", "jaw_b")}
    return sum(1 for c in d.contact[: d.ncon] if {c.geom1, c.geom2} & tool and peg_id in (c.geom1, c.geom2))


@pytest.mark.parametrize("lateral_mm, touches", [(5.0, True), (7.5, False)])
def test_monitor_counts_the_instruments_real_peg_contacts(lateral_mm, touches):
    # PSM1's tool, 3 mm over the board, sweeps past the grey1 peg with its axis 5 mm from
    # the peg's: the jaws and the axis stay clear (the old stand-in, a 30 mm segment on the
    # tool axis with a 0.7 mm radius, saw no contact), but the 3.5 mm wrist sphere 19 mm up
    # brushes the peg; 7.5 mm off, nothing touches
    world = SimWorld(load_scenario("c"), seed=0, realism="ideal-contact")
    monitor = GroundTruthMonitor(world, EpisodeLog(None))
    x, y = world.scenario.pegs["grey1"]
    start, end = (
        np.array([x - 0.012, y - lateral_mm / 1000, 0.003]),
        np.array([x + 0.012, y - lateral_mm / 1000, 0.003]),
    )
    arm = world.arms["psm1"]
    arm.servo_pose(Pose.from_matrix(tool_down_pose(start, 0.0)))
    world.step(1.5)
    seen = 0
    for s in np.linspace(0.0, 1.0, 300):
        arm.servo_pose(Pose.from_matrix(tool_down_pose((1 - s) * start + s * end, 0.0)))
        world.step(control_steps=1)
        monitor(None)
        seen += _tool_peg_contacts(world, "psm1", "grey1")
    assert (seen > 0) == touches
    assert bool([c for c in monitor.peg_contacts if c[1:] == ("psm1", "grey1")]) == touches
    if touches:
        assert monitor.min_peg_clearance < 1e-4
    else:
        assert monitor.min_peg_clearance > 5e-4


# ---------------------------------------------------------------------- hand-over under jaw bodies
def test_the_handover_under_jaw_bodies_keeps_the_ring_upright():
    # the receiving arm used to park at the hand-over point before the ring arrived: the
    # arriving ring hit its jaws and tilted 45 deg, and the grasp opposite it was out of reach
    from autosurg.execution import prepare_episode
    from autosurg.world import parse_scenario
    from test_execution_speed import HANDOVER_ONE

    ep = prepare_episode(
        parse_scenario(HANDOVER_ONE, source="handover-one"), seed=0, oracle=True, report=False, realism="ideal-contact"
    )
    tilt = []  # ground truth: the ring normal's angle from the vertical while PSM2 alone holds it

    def watch(sup) -> None:
        if ep.world.ring_holders("red") == ("psm2",):
            tilt.append(float(np.degrees(np.arccos(min(1.0, abs(ep.world.ring_transform("red")[2, 2]))))))

    ep.supervisor.observers += (watch,)
    res = ep.run()
    assert res.success, res.reason
    assert res.outcome.failures == []
    # the grasp itself may turn the ring a little in the jaws (about 10 deg); the arrival
    # under the waiting arm adds nothing
    assert tilt and max(tilt) < 20.0, max(tilt)
    target = next(r for r in res.records if r["event"] == "target" and "to the hand-over" in r["atom"])
    assert target["ring_seen"]


# ---------------------------------------------------------------------- calibration at start
def test_a_dvrk_episode_calibrates_and_perception_uses_the_calibrated_camera(tmp_path):
    from autosurg.execution import parse_faults, prepare_episode
    from autosurg.perception.handeye import pose_error

    ep = prepare_episode(
        "c", mode="parallel", faults=parse_faults("default", "c"), seed=0, out_dir=tmp_path, realism="dvrk"
    )
    used = []  # the camera pose each frame was turned into a cloud with
    sense = ep.supervisor.sensor.sense

    def recording_sense(t):
        used.append(np.array(ep.supervisor.sensor.camera.T_world_camera))
        return sense(t)

    ep.supervisor.sensor.sense = recording_sense
    nominal = ep.world.layout.T_world_camera.copy()
    res = ep.run()
    assert res.success, res.reason
    cal = res.calibration
    assert cal is not None and cal["accepted"]
    assert cal["measured"]["residual_rms_mm"] > 0 and set(cal["measured"]["arms"]) == {"psm1", "psm2"}
    assert cal["changed"]["camera_pose"]["moved_mm"] > 0 and cal["sim_time_s"] > 0
    # perception ran only with the calibrated pose: not the truth, nearer to it than the nominal
    true = ep.world.camera_transform()
    board = np.stack(np.meshgrid(np.linspace(-0.1, 0.1, 5), np.linspace(-0.07, 0.07, 5), [0.0]), -1).reshape(-1, 3)
    calibrated = np.array(cal["changed"]["camera_pose"]["T_world_camera"])
    assert used and all(np.allclose(T, calibrated, atol=1e-6) for T in used)
    assert not np.allclose(calibrated, true, atol=1e-5)
    err_cal, err_nominal = pose_error(calibrated, true, board)[0], pose_error(nominal, true, board)[0]
    assert err_cal < 0.5 * err_nominal, (err_cal, err_nominal)
    # the supervisor commanded the corrected arms
    assert all(type(a._arm).__name__ == "CorrectedArm" for a in ep.supervisor.arms.values())
    assert (
        res.summary()["calibration_s"] == pytest.approx(res.outcome.startup_s, abs=1e-3) and res.outcome.startup_s > 1.0
    )
    html = (tmp_path / "report.html").read_text()
    assert "Calibration at start" in html


def test_a_rejected_calibration_ends_the_run_with_exit_1_a_log_and_a_report(tmp_path, monkeypatch):
    import json

    from typer.testing import CliRunner

    from autosurg.cli import app
    from autosurg.execution.calibration import CalibrationFailed

    def rejected(arms, camera, clock, kinematics, **kwargs):
        for _ in range(20):  # some motion time before the verdict, as a real calibration takes
            clock.step()
        raise CalibrationFailed("calibration rejected: psm1's vertical tip uncertainty 0.40 mm exceeds 0.26 mm.")

    monkeypatch.setattr("autosurg.execution.calibration.calibrate_at_start", rejected)
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["run", "c", "--mode", "parallel", "--out", str(out), "--json"])
    assert r.exit_code == 1, r.output
    doc = json.loads(r.stdout)
    assert not doc["success"] and doc["stop"] == "runtime_failure" and doc["calibration"]["accepted"] is False
    assert "calibration rejected" in r.stderr and "Traceback" not in r.output
    recs = [json.loads(line) for line in (out / "episode.jsonl").read_text().splitlines()]
    cal = next(x for x in recs if x["event"] == "calibration")
    assert not cal["accepted"] and "vertical tip uncertainty" in cal["reason"] and cal["truth"]["nominal_camera"]
    failure = next(x for x in recs if x["event"] == "failure")
    assert failure["kind"] == "calibration"
    assert not any(x["event"] == "plan" for x in recs)  # nothing ran on an uncalibrated robot
    assert recs[-1]["event"] == "result" and not recs[-1]["success"]
    assert "calibration rejected" in (out / "report.html").read_text()


# ---------------------------------------------------------------------- a hold the camera does not see
HELD_AT_START = """\
name: held-at-start
description: PSM2 starts with the yellow ring in its jaws
arms: {psm1: left, psm2: right}
rings:
  yellow: {hand: psm2}
planning: {mode: parallel, optimize: false}
"""


def _judged(res) -> tuple[bool, dict]:
    """The simulator's ground truth of the finished episode (the judge's, not the supervisor's)."""
    return res.ground_truth_success, res.final_rings


def _ideal_episode(text: str, source: str, *faults):
    """Run ``text`` (scenario YAML) at ``ideal``, seed 0, with ``faults``, no report."""
    from autosurg.execution import prepare_episode
    from autosurg.world import parse_scenario

    return prepare_episode(
        parse_scenario(text, source=source), seed=0, report=False, realism="ideal", faults=tuple(faults)
    ).run()


def test_a_ring_held_out_of_sight_is_not_taken_for_an_empty_hand():
    # the yellow ring in PSM2's jaws is hidden from the camera for the first second (the
    # parked pose after the calibration at start hides it the same way, out of the view):
    # the supervisor used to plan from the rings it saw (none), find the goal empty and
    # report success while PSM2 still held the ring; its verdict must agree with ground truth
    from autosurg.sim.faults import Fault

    res = _ideal_episode(HELD_AT_START, "held-at-start", Fault("occlude", at_time=0.0, ring="yellow", duration=1.0))
    truth_ok, rings = _judged(res)
    # never a success the ground truth denies
    assert not (res.outcome.success and not truth_ok), res.reason
    assert truth_ok, (res.reason, rings)
    assert rings["yellow"]["peg"] == "yellow" and rings["yellow"]["held_by"] == []
    assert any(r["event"] == "observation" and r.get("arm") == "psm2" for r in res.records)


def test_a_dvrk_episode_with_a_ring_in_hand_at_start_places_it():
    # at dvrk the calibration at start parks the arms out of the camera's view: the ring
    # in PSM2's jaws was never seen, and the episode reported success with it still held
    from autosurg.execution import prepare_episode
    from autosurg.world import parse_scenario

    ep = prepare_episode(parse_scenario(HELD_AT_START, source="held-at-start"), seed=1, report=False, realism="dvrk")
    res = ep.run()
    truth_ok, rings = _judged(res)
    assert not (res.outcome.success and not truth_ok), res.reason
    assert truth_ok and res.success, (res.reason, rings)


RING_ON_BASE = """\
name: one-ring
description: the red ring on PSM1's half of the board
arms: {psm1: left, psm2: right}
rings:
  red: {base: [-0.04, 0.0]}
planning: {mode: parallel, optimize: false}
"""


def test_a_ring_seen_once_and_then_out_of_view_is_not_taken_for_done():
    # the red ring is seen, then hidden from the camera for the rest of the episode (as a
    # ring knocked under a parked instrument was), and the grasp of it misses: the
    # supervisor used to leave it out of its goal ("every ring in view") and report success
    # with it still on the board
    from autosurg.sim.faults import Fault

    res = _ideal_episode(
        RING_ON_BASE,
        "one-ring",
        Fault("occlude", at_time=0.3, ring="red", duration=200.0),
        Fault("grasp_miss", on_event="grasp", count=20),
    )
    truth_ok, rings = _judged(res)
    assert not truth_ok and rings["red"]["peg"] is None  # the ground truth: not done
    assert not res.outcome.success and res.outcome.stop == "unverified_goal", res.outcome.reason
    assert "red ring" in res.outcome.reason


def test_no_ring_in_view_at_all_is_not_taken_for_done():
    # the red ring is hidden from the camera from the start (as a ring under the parked
    # instruments after calibration was): with no ring in view the goal "every ring in view
    # is on its peg" held vacuously and the supervisor reported success
    from autosurg.sim.faults import Fault

    res = _ideal_episode(RING_ON_BASE, "one-ring", Fault("occlude", at_time=0.0, ring="red", duration=200.0))
    assert not res.outcome.success and res.outcome.stop == "unverified_goal", res.outcome.reason
    assert "no ring is in view" in res.outcome.reason
    assert not res.success


def test_a_view_blocked_for_a_moment_at_the_start_is_waited_out():
    # the only ring is occluded for the first 1.5 s (seed 11 episode 18 of the realism bench:
    # an occlusion covered the task's start); the supervisor watches, sees it and does the task
    from autosurg.sim.faults import Fault

    res = _ideal_episode(RING_ON_BASE, "one-ring", Fault("occlude", at_time=0.0, ring="red", duration=1.5))
    assert res.success, res.reason
    truth_ok, rings = _judged(res)
    assert truth_ok and rings["red"]["peg"] == "red"
