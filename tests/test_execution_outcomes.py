"""How episodes end when they do not succeed, end to end through ``run_episode`` (or the CLI)
with the simulator, the planner, the gestures and the supervisor: re-plans exhausted, no plan,
the episode's time budget, motion refused by the arm's kinematics, runtime failures (no usable
frame, inconsistent sensing), and the supervisor disagreeing with the ground truth.

Sensing is the simulator's ground truth (``oracle``) where the point is the supervisor's
logic, to keep each test to seconds.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from typer.testing import CliRunner

from autosurg.cli import app
from autosurg.execution import SupervisorConfig, parse_faults, prepare_episode, read_log, run_episode
from autosurg.interfaces import RGBDFrame
from autosurg.sim import SceneLayout
from autosurg.sim.layout import translation
from test_execution_cli import ONE_RING

DT = 0.005  # the simulator's control cycle


@pytest.fixture()
def one_ring(tmp_path):
    path = tmp_path / "one.yaml"
    path.write_text(ONE_RING)
    return str(path)


def events(res, kind: str) -> list[dict]:
    return [r for r in read_log(res.log_path) if r["event"] == kind]


def check_written(res) -> None:
    """The log and the report exist and say how the episode ended."""
    assert res.log_path.is_file() and res.report_path.is_file()
    recs = read_log(res.log_path)
    assert recs[-1]["event"] == "result" and recs[-1]["success"] is False
    end = next(r for r in recs if r["event"] == "supervisor_end")
    assert end["stop"] == res.outcome.stop and end["reason"] == res.outcome.reason
    assert res.outcome.reason in res.report_path.read_text()
    assert all(a.status != "running" for a in res.outcome.actions)  # every action closed


# ---------------------------------------------------------------------- the supervisor gives up
def test_replans_exhausted_when_every_grasp_misses(one_ring, tmp_path):
    res = run_episode(
        one_ring,
        faults=parse_faults("grasp_miss@grasp:ring=blue,count=50", "one"),
        seed=0,
        oracle=True,
        out_dir=tmp_path / "out",
        config=SupervisorConfig(max_replans=1),
    )
    o = res.outcome
    assert not res.success and o.stop == "replans_exhausted" and "after 1 re-plan;" in o.reason
    assert [f["kind"] for f in o.failures] == ["grasp_failed"] * 2 and len(o.recoveries) == 1
    assert len([r for r in res.fault_log if r["fired"]]) == 2  # the simulator missed exactly those grasps
    assert [p["status"] for p in o.plans] == ["plan", "plan"]
    check_written(res)


def test_an_action_that_cannot_start_is_logged_started_and_failed(one_ring, tmp_path):
    # the situation keeps move(psm1,peg,blue) from starting (as when the ring left the jaws
    # between the grasp and the move: SA no longer has it in hand); its start and end are
    # both logged, at the same time, failed, before the failure
    from autosurg.awareness import Failure

    ep = prepare_episode(
        one_ring,
        faults=(),
        seed=0,
        oracle=True,
        out_dir=tmp_path / "out",
        report=False,
        config=SupervisorConfig(max_replans=0),
    )
    make = ep.supervisor._builder.make

    def refuse_the_placing(act):
        if act.kind == "move_peg":
            return Failure("ring_fallen", act.atom, "psm1 holds no ring to place.", ep.supervisor.clock.time)
        return make(act)

    ep.supervisor._builder.make = refuse_the_placing
    res = ep.run()
    assert res.outcome.stop == "replans_exhausted" and [f["kind"] for f in res.outcome.failures] == ["ring_fallen"]
    recs = [r for r in read_log(res.log_path) if r.get("atom") == "move(psm1,peg,blue)" or r["event"] == "failure"]
    assert [(r["event"], r.get("status")) for r in recs] == [
        ("action_start", None),
        ("action_end", "failed"),
        ("failure", None),
    ]
    assert recs[0]["t"] == recs[1]["t"] == recs[2]["t"] and recs[0]["why"].startswith(f"step {recs[0]['step']}: ")
    (rec,) = [a for a in res.outcome.actions if a.atom == "move(psm1,peg,blue)"]
    assert rec.status == "failed" and rec.t0 == rec.t1


def test_no_plan_when_no_arm_reaches_the_rings_peg(tmp_path):
    # PSM2's RCM moved to (0.10, -0.07, 0.10): by its inverse kinematics it reaches its home,
    # the green ring and the hand-over point but none of the placing holds above the green peg
    layout = SceneLayout(
        T_world_rcm={"psm1": translation([-0.09, 0.0, 0.11]), "psm2": translation([0.10, -0.07, 0.10])}
    )
    path = tmp_path / "green.yaml"
    path.write_text("rings:\n  green: {base: [0.045, 0.012]}\n")
    res = run_episode(str(path), faults=(), seed=0, oracle=True, out_dir=tmp_path / "out", layout=layout)
    o = res.outcome
    assert not res.success and o.stop == "no_plan" and "unsatisfiable" in o.reason
    facts = o.plans[0]["facts"]
    assert "reachable(psm2,ring,green)" in facts and not any(",peg,green)" in f for f in facts)
    assert o.actions == [] and res.final_rings["green"]["peg"] is None
    check_written(res)


def test_time_budget_counts_from_the_start_of_the_episode(one_ring, tmp_path):
    # the first grasp misses (at ~1.3 s), the second plan needs ~1.6 s: each plan fits in
    # 2.5 s, the episode does not
    budget = 2.5
    res = run_episode(
        one_ring,
        faults=parse_faults("grasp_miss@grasp:ring=blue", "one"),
        seed=0,
        oracle=True,
        out_dir=tmp_path / "out",
        config=SupervisorConfig(time_budget=budget),
    )
    o = res.outcome
    assert len(o.plans) == 2 and o.stop == "time_budget" and not res.success
    assert budget <= o.task_time <= budget + 2 * DT
    assert o.failures[-1]["kind"] == "time_budget" and budget <= o.failures[-1]["time"] <= budget + 2 * DT
    stopped = [a for a in o.actions if a.status == "stopped"]
    assert len(stopped) == 1 and stopped[0].t1 == pytest.approx(o.failures[-1]["time"], abs=1e-3)
    check_written(res)


def test_time_budget_also_bounds_the_wait_for_a_first_frame(one_ring, tmp_path):
    res = run_episode(
        one_ring,
        faults=parse_faults("drop_frames@0:duration=10", "one"),
        seed=0,
        oracle=True,
        out_dir=tmp_path / "out",
        config=SupervisorConfig(time_budget=1.0),
    )
    assert res.outcome.stop == "time_budget" and res.outcome.task_time <= 1.0 + 2 * DT
    check_written(res)


def test_motion_refused_by_the_arms_kinematics(tmp_path):
    # PSM2's RCM at (0.24, 0, 0.11): it reaches its home and the yellow peg, but not the
    # hand-over grasp at the board centre, which no sensed fact covers
    layout = SceneLayout(T_world_rcm={"psm1": translation([-0.09, 0.0, 0.11]), "psm2": translation([0.24, 0.0, 0.11])})
    path = tmp_path / "yellow.yaml"
    path.write_text("rings:\n  yellow: {base: [-0.045, -0.02]}\n")
    res = run_episode(
        str(path),
        faults=(),
        seed=0,
        oracle=True,
        out_dir=tmp_path / "out",
        layout=layout,
        config=SupervisorConfig(max_replans=0),
    )
    o = res.outcome
    assert o.stop == "replans_exhausted" and not res.success
    (failure,) = o.failures
    assert failure["kind"] == "motion_refused" and failure["action"] == "move(psm1,center)"
    assert "psm2" in failure["message"] and "out of reach" in failure["message"]
    helper = next(a for a in o.actions if a.helper)
    assert helper.arm == "psm2" and helper.status == "failed"
    assert res.safety["joint_limit_violations"] == 0
    check_written(res)


# ---------------------------------------------------------------------- runtime failures
def test_no_usable_frame_is_a_runtime_failure_with_log_and_report(one_ring, tmp_path):
    out = tmp_path / "out"
    r = CliRunner().invoke(
        app,
        ["run", one_ring, "--oracle", "--realism", "ideal", "--out", str(out), "--faults", "drop_frames@0:duration=10"],
    )
    assert r.exit_code == 1, r.output
    assert "no usable frame in 5 s" in r.stderr and "Traceback" not in r.output
    recs = [json.loads(line) for line in (out / "episode.jsonl").read_text().splitlines()]
    failure = next(x for x in recs if x["event"] == "failure")
    assert failure["kind"] == "no_frame" and 5.0 <= failure["time"] <= 5.1
    assert recs[-1]["event"] == "result" and not recs[-1]["success"]
    assert "no usable frame" in (out / "report.html").read_text()


class _CoveredLens:
    """The camera delivers frames, but no pixel has a depth return."""

    def __init__(self, camera):
        self._camera = camera

    def __getattr__(self, name):
        return getattr(self._camera, name)

    def capture(self):
        f = self._camera.capture()
        return None if f is None else RGBDFrame(f.rgb, np.zeros_like(f.depth), f.timestamp)


def test_perception_refusing_every_frame_is_a_runtime_failure(one_ring, tmp_path):
    ep = prepare_episode(one_ring, faults=(), seed=0, out_dir=tmp_path / "out", report=False)  # camera + perception
    ep.sensor.camera = _CoveredLens(ep.sensor.camera)
    res = ep.run()
    assert res.outcome.stop == "runtime_failure" and res.outcome.failures[-1]["kind"] == "no_frame"
    assert ep.sensor.refused > 50 and ep.sensor.frames == ep.sensor.refused
    assert "refused by perception" in res.reason and "empty" in res.reason  # perception's own status


class _SeesBlueOnTheGrey1Peg:
    """A sensor reporting the blue ring where the red one sits (a perception error): two
    rings on one peg."""

    def __init__(self, sensor, peg_xy):
        self._sensor, self._xy = sensor, peg_xy

    def __getattr__(self, name):
        return getattr(self._sensor, name)

    def sense(self, t):
        seen = self._sensor.sense(t)
        if seen and seen.get("blue") is not None:
            s = seen["blue"]
            seen["blue"] = type(s)(
                s.colour, np.array([self._xy[0] + 0.001, self._xy[1], s.centre[2]]), s.normal, s.points, s.time
            )
        return seen


def test_two_rings_on_one_peg_is_a_runtime_failure(tmp_path):
    path = tmp_path / "two.yaml"
    path.write_text("rings:\n  red: {peg: grey1}\n  blue: {base: [-0.045, -0.02]}\n")
    ep = prepare_episode(str(path), faults=(), seed=0, oracle=True, out_dir=tmp_path / "out")
    ep.supervisor.sensor = _SeesBlueOnTheGrey1Peg(ep.sensor, ep.scenario.pegs["grey1"])
    res = ep.run()
    o = res.outcome
    assert o.stop == "runtime_failure" and not res.success
    assert o.failures[-1]["kind"] == "inconsistent_facts" and "peg grey1 holds two rings" in o.reason
    assert o.plans == []  # nothing was planned from facts that cannot hold
    check_written(res)


class _MissesAPeg:
    def __init__(self, sensor, peg):
        self._sensor, self._peg = sensor, peg

    def __getattr__(self, name):
        return getattr(self._sensor, name)

    def pegs(self):
        return {p: xy for p, xy in self._sensor.pegs().items() if p != self._peg}


def test_a_peg_perception_misses_is_reported_not_filled_in(one_ring, tmp_path):
    ep = prepare_episode(one_ring, faults=(), seed=0, oracle=True, out_dir=tmp_path / "out")
    ep.supervisor.sensor = _MissesAPeg(ep.sensor, "blue")
    res = ep.run()
    (obs,) = [r for r in events(res, "observation") if "pegs_not_seen" in r]
    assert obs["pegs_not_seen"] == ["blue"] and "blue" in obs["message"]
    facts = events(res, "sense")[0]["facts"]
    assert not any("peg,blue" in f for f in facts) and "reachable(psm1,ring,blue)" in facts
    assert res.outcome.stop == "no_plan" and "peg blue" in res.outcome.reason  # the planner says why
    assert "blue" not in res.pegs
    check_written(res)


# ---------------------------------------------------------------------- who says it succeeded
def test_exit_0_needs_the_supervisor_and_the_ground_truth_to_agree(one_ring, tmp_path):
    ok = run_episode(one_ring, faults=(), seed=0, oracle=True, report=False)
    assert ok.success and ok.outcome.success and ok.ground_truth_success
    release = next(a for a in ok.outcome.actions if a.atom == "release(psm1)")
    # the budget runs out after the ring was placed, during the final check: the ground truth
    # has the ring on its peg, the supervisor did not confirm it
    budget = release.t1 + 0.05
    assert budget < ok.task_time
    r = CliRunner().invoke(
        app,
        [
            "run",
            one_ring,
            "--oracle",
            "--realism",
            "ideal",
            "--out",
            str(tmp_path / "o"),
            "--time-budget",
            str(budget),
            "--json",
        ],
    )
    assert r.exit_code == 1, r.output
    doc = json.loads(r.stdout)
    assert doc["ground_truth_success"] and not doc["supervisor_success"] and not doc["success"]
    assert doc["stop"] == "time_budget" and doc["final_rings"]["blue"]["peg"] == "blue"
    assert "the supervisor stopped" in r.stderr and "ground truth every ring in play is on the peg" in r.stderr


def test_exit_1_when_the_ground_truth_disagrees_with_the_supervisor(tmp_path):
    # the red ring, in view, is on its peg; the blue one stays hidden from the camera: the
    # supervisor sees nothing to do, the simulator's ground truth says the blue ring is not
    # on its peg (with no ring in view at all the supervisor refuses the goal instead)
    path = tmp_path / "two.yaml"
    path.write_text(ONE_RING.replace("rings:\n", "rings:\n  red: {peg: red}\n", 1))
    r = CliRunner().invoke(
        app,
        [
            "run",
            str(path),
            "--oracle",
            "--realism",
            "ideal",
            "--out",
            str(tmp_path / "o"),
            "--faults",
            "occlude@0:ring=blue,duration=100",
        ],
    )
    assert r.exit_code == 1
    assert "the supervisor reported success" in r.stderr and "blue ring is off the pegs" in r.stderr


# ---------------------------------------------------------------------- bad --out
def _read_only_dir(tmp_path):
    if os.geteuid() == 0:  # root writes through permission bits; sysfs refuses new files to everyone
        return "/sys"
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o500)
    return str(d)


@pytest.mark.parametrize("case", ["file", "under_a_file", "read_only", "under_read_only"])
def test_bad_out_exits_2_with_one_sentence_before_any_work(one_ring, tmp_path, monkeypatch, case):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    out = {
        "file": str(a_file),
        "under_a_file": str(a_file / "sub" / "dir"),
        "read_only": _read_only_dir(tmp_path),
        "under_read_only": os.path.join(_read_only_dir(tmp_path), "autosurg-out"),
    }[case]
    started = []
    monkeypatch.setattr("autosurg.execution.run_episode", lambda *a, **k: started.append(a))
    r = CliRunner().invoke(app, ["run", one_ring, "--oracle", "--realism", "ideal", "--out", out])
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output and isinstance(r.exception, SystemExit)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("autosurg: --out") and out in lines[0]
    assert started == []  # refused before any work


def test_a_ring_on_a_peg_perception_misses_is_grasped_clear_of_where_the_layout_puts_it(tmp_path):
    """The facts do not name the unseen peg, but the motion and the grasp keep clear of where
    the layout puts it: by the simulator's ground truth the instrument never touches it."""
    path = tmp_path / "threaded.yaml"
    path.write_text("rings:\n  red: {peg: grey1}\n")
    ep = prepare_episode(str(path), faults=(), seed=0, oracle=True, out_dir=tmp_path / "out")
    ep.supervisor.sensor = _MissesAPeg(ep.sensor, "grey1")
    res = ep.run()
    (obs,) = [r for r in events(res, "observation") if "pegs_not_seen" in r]
    assert obs["pegs_not_seen"] == ["grey1"]
    assert not any("grey1" in f for f in events(res, "sense")[0]["facts"])
    assert res.safety["peg_contacts"] == [], res.safety["peg_contacts"]
    assert res.success, res.outcome.reason


class _HidesAPegUntilLookedFor(_MissesAPeg):
    """A camera whose first frames miss ``peg`` (an instrument in front of it): it is found
    on a frame sensed after ``seek_missing_pegs``."""

    def __init__(self, sensor, peg):
        super().__init__(sensor, peg)
        self.sought = False
        self.found = False

    def seek_missing_pegs(self):
        self.sought = True

    def sense(self, t):
        out = self._sensor.sense(t)
        if out is not None and self.sought:
            self.found = True
        return out

    def pegs(self):
        return self._sensor.pegs() if self.found else super().pegs()


def test_a_peg_missed_at_the_start_is_looked_for_again_with_the_arms_moved_clear(one_ring, tmp_path):
    ep = prepare_episode(one_ring, faults=(), seed=0, oracle=True, out_dir=tmp_path / "out")
    ep.supervisor.sensor = _HidesAPegUntilLookedFor(ep.sensor, "blue")
    res = ep.run()
    first, again = [r for r in events(res, "observation") if "pegs_not_seen" in r]
    assert first["pegs_not_seen"] == ["blue"]
    assert again["pegs_found"] == ["blue"] and again["pegs_not_seen"] == [] and again["arms_moved"]
    assert any("peg,blue" in f for f in events(res, "sense")[0]["facts"])  # planned with it
    assert res.success and "blue" in res.pegs
