"""End-to-end episodes in simulation, perception from the simulated camera.

Each episode runs once per module (fixtures) and is judged by the simulator's ground truth;
safety is measured over every run. ``c`` (both modes) and ``complete`` run in
test_execution_paper_set.py; ``autosurg bench run`` times them all.
"""

from __future__ import annotations

import base64
import json
from html.parser import HTMLParser

import numpy as np
import pytest

from autosurg.execution import SupervisorConfig, parse_faults, read_log, run_episode

FAULT_SCENARIO = """\
name: faults2
description: two rings on PSM1's half beside their pegs
arms: {psm1: left, psm2: right}
rings:
  red: {base: [-0.045, 0.012]}
  blue: {base: [-0.045, -0.02]}
planning: {mode: sequential, optimize: false}
"""
#: push while approached, dropped frames, an occluded ring, a ring put on a grey peg by someone
#: else: every remaining fault kind of the simulator in one run. Whether red is approached
#: while in view (the goal follows the push online) or while the occlusion and the dropped
#: frames hide it (the ring is not retrieved) depends on which shortest plan takes it first.
FAULTS = "push@approach:ring=red,distance=0.012;drop_frames@0.3:duration=0.8;occlude@0.2:ring=red,duration=1.2;place@0.2:ring=blue,peg=grey2"


@pytest.fixture(scope="module")
def ep_a(tmp_path_factory):
    out = tmp_path_factory.mktemp("run_a")
    return run_episode("a", faults=parse_faults("default", "a"), seed=0, out_dir=out)


@pytest.fixture(scope="module")
def ep_transfer(tmp_path_factory):
    return run_episode("a-transfer", faults=parse_faults("default", "a-transfer"), seed=0, report=False)


@pytest.fixture(scope="module")
def ep_b():
    return run_episode("b", faults=(), seed=0, report=False)


@pytest.fixture(scope="module")
def ep_faults(tmp_path_factory):
    path = tmp_path_factory.mktemp("sc") / "faults2.yaml"
    path.write_text(FAULT_SCENARIO)
    return run_episode(str(path), faults=parse_faults(FAULTS, "faults2"), seed=0, report=False)


def check_success_and_safety(res) -> None:
    """Ground truth with camera perception, and safety measured over the run."""
    assert res.success, res.reason
    assert res.records[0]["sensor"] == "camera" and res.outcome.frames > 20
    for colour, ring in res.final_rings.items():
        assert ring["peg"] == colour and not ring["held_by"]
    assert res.outcome.success
    s = res.safety
    assert s["min_tip_distance_mm"] >= 5.0
    assert s["joint_limit_violations"] == 0
    assert s["peg_contacts"] == []
    # the arms could follow every command (the timed motions stay within the joints' speed
    # limits); holding the measured pose when a failure or a scene change ends a plan may
    # take a cycle
    replans = len(res.outcome.failures) + sum(1 for r in res.records if r.get("event") == "scene_change")
    assert s["rate_limited_cycles"] <= 2 * replans
    assert s["max_tracking_error_mm"] < 3.0  # within the pegs' 4 mm obstacle margin
    assert not [f for f in res.outcome.failures if f["kind"] == "motion_refused"]


# One test function per episode: with pytest-xdist each worker builds its own module
# fixtures, so an episode shared by several tests would run once per worker.
#: The paper's Fig. 5 (DESIGN.md's reading, grasp and release included): the optimised plan
#: takes the closest ring, red, first; the yellow ring falls during move(psm1,center); the
#: re-plan hands yellow over.
FIG5_BEFORE_THE_FALL = [
    "move(psm1,ring,red)",
    "grasp(psm1,ring,red)",
    "extract(psm1,ring,red)",
    "move(psm1,peg,red)",
    "release(psm1)",
    "move(psm1,ring,yellow)",
    "grasp(psm1,ring,yellow)",
    "move(psm1,center)",
]
FIG5_AFTER_THE_FALL = [
    "move(psm1,ring,yellow)",
    "grasp(psm1,ring,yellow)",
    "move(psm1,center)",
    "grasp(psm2,ring,yellow)",
    "release(psm1)",
    "move(psm2,peg,yellow)",
    "release(psm2)",
]


def test_a_reproduces_the_paper_fig5_from_the_episode_log(ep_a):
    check_success_and_safety(ep_a)
    check_log(ep_a)
    check_report(ep_a)
    recs = read_log(ep_a.log_path)
    assert recs[0]["optimize"] is True  # the built-in a optimises, as the paper's run did
    starts = [r for r in recs if r["event"] == "action_start"]
    ends = [r for r in recs if r["event"] == "action_end" and not r["helper"]]
    by_plan = {v: [r["atom"] for r in starts if r["plan"] == v] for v in (1, 2, 3)}
    assert by_plan == {1: FIG5_BEFORE_THE_FALL, 2: FIG5_AFTER_THE_FALL, 3: []}
    # every action ended as executed, except the hand-over move during which the ring fell
    assert [(r["atom"], r["status"]) for r in ends if r["plan"] == 1] == [
        (a, "done") for a in FIG5_BEFORE_THE_FALL[:-1]
    ] + [("move(psm1,center)", "failed")]
    assert all(r["status"] == "done" for r in ends if r["plan"] == 2)
    # the ring fell during move(psm1,center): the slip fired after it started, SA saw it
    # before it ended, and the supervisor re-planned from the new facts
    centre = next(r for r in starts if r["plan"] == 1 and r["atom"] == "move(psm1,center)")
    slip = next(r for r in recs if r["event"] == "fault" and r["fired"])
    failure = next(r for r in recs if r["event"] == "failure")
    recovery = next(r for r in recs if r["event"] == "recovery")
    assert slip["kind"] == "slip" and "yellow" in slip["detail"]
    assert (failure["kind"], failure["action"], failure["plan"]) == ("ring_fallen", "move(psm1,center)", 1)
    assert centre["t"] < slip["t"] <= failure["t"] <= recovery["t"] <= starts[len(FIG5_BEFORE_THE_FALL)]["t"]
    assert recovery["new_plan"] == 2
    plans = [r for r in recs if r["event"] == "plan"]
    assert [p["status"] for p in plans] == ["plan", "plan", "plan"] and plans[-1]["actions"] == []
    # each plan says why it was made: the first from the scene, the second after the fall
    # (naming the failure the log recorded), the third because plan 2 ran to its end
    assert plans[0]["reason"].startswith("the first plan")
    assert plans[1]["reason"].startswith(
        f"re-plan after ring_fallen in move(psm1,center): {failure['message'].rstrip('.')}"
    )
    assert plans[2]["reason"].startswith("plan 2 ran to its end")
    assert "on(ring,red,peg,red)" in next(r for r in recs if r["event"] == "sense" and r["t"] >= recovery["t"])["facts"]
    # the slip's fate: paired with the fall the supervisor noticed and the re-plan; a frame
    # was rendered when it fired, and the report lists it
    fate = ep_a.summary()["fault_outcomes"]
    assert [(f["kind"], f["outcome"], f["plan"]) for f in fate] == [("slip", "replanned", 2)]
    assert [(round(t, 3), k) for t, k, _, _ in ep_a.fault_frames] == [(round(slip["t"], 3), "slip")]
    assert ep_a.fault_frames[0][3].ndim == 3
    html_text = ep_a.report_path.read_text()
    assert "caused a re-plan (plan 2)" in html_text and "render at the firing" in html_text
    end = next(r for r in recs if r["event"] == "supervisor_end")
    assert end["success"] is True and end["stop"] == "goal"
    assert recs[-1]["event"] == "result" and recs[-1]["success"] and recs[-1]["ground_truth_success"]


def test_a_explains_each_release_by_the_ring_it_lets_go(ep_a):
    # plan 1 releases psm1 twice (red at step 5, yellow at step 10): each executed release is
    # explained by its own step, i.e. by the ring its arm grasped last (read from the log)
    recs = read_log(ep_a.log_path)
    starts = [r for r in recs if r["event"] == "action_start"]
    plan1 = next(r for r in recs if r["event"] == "plan" and r["version"] == 1)
    assert [a["step"] for a in plan1["actions"] if a["atom"] == "release(psm1)"] == [5, 10]
    releases = [(i, r) for i, r in enumerate(starts) if r["atom"] == "release(psm1)"]
    assert len(releases) == 2
    for i, rel in releases:
        held = next(
            r["atom"].split(",")[2].rstrip(")") for r in reversed(starts[:i]) if r["atom"].startswith("grasp(psm1,")
        )
        assert rel["why"].startswith(f"step {rel['step']}: release(psm1)")
        assert f"in_hand(psm1,ring,{held})" in rel["ends"]
        assert f"in_hand(psm1,ring,{held})" in rel["why"]
        assert not [c for c in ("red", "yellow") if c != held and f"ring,{c}" in rel["why"]]


def test_a_transfer_recovers_a_failed_hand_over(ep_transfer):
    check_success_and_safety(ep_transfer)
    o = ep_transfer.outcome
    assert [f["kind"] for f in o.failures] == ["grasp_failed"]
    assert o.failures[0]["action"] == "grasp(psm1,ring,red)"
    assert "move(psm2,center)" in [a["atom"] for a in o.plans[1]["actions"]]  # the hand-over is tried again
    assert "psm1" in o.recoveries[0]["did"]  # its empty jaw was opened


def test_b_frees_a_coloured_peg_via_a_grey_one_and_leaves_green_alone(ep_b):
    check_success_and_safety(ep_b)
    atoms = [a.atom for a in ep_b.outcome.actions]
    assert any(a.startswith("move(") and ",peg,grey" in a for a in atoms)
    assert not any("green" in a for a in atoms)
    assert ep_b.final_rings["green"]["peg"] == "green"


def test_every_remaining_fault_kind_fires_and_is_recovered(ep_faults):
    check_success_and_safety(ep_faults)
    fired = {r["kind"] for r in ep_faults.fault_log if r["fired"]}
    assert fired == {"push", "drop_frames", "occlude", "place"}
    assert ep_faults.outcome.dropped_frames > 0
    kinds = {f["kind"] for f in ep_faults.outcome.failures}
    assert kinds & {"ring_not_retrieved", "ring_moved"}
    # the pushed ring is never grasped blind where it was last seen (the jaw closing on air)
    assert "grasp_failed" not in kinds
    # the ring put on a grey peg had to be extracted
    assert "extract(psm1,ring,blue)" in [a.atom for a in ep_faults.outcome.actions]


def check_log(ep_a) -> None:
    recs = read_log(ep_a.log_path)
    assert recs[0]["event"] == "episode" and recs[0]["seed"] == 0 and recs[0]["faults"]
    kinds = [r["event"] for r in recs]
    for k in ("sense", "plan", "action_start", "action_end", "failure", "recovery", "fault", "result"):
        assert k in kinds
    assert recs[-1]["event"] == "result" and recs[-1]["success"] is True
    ts = [r["t"] for r in recs if r["event"] != "fault"]  # faults carry the time they fired
    assert ts == sorted(ts)
    walls = [r["wall"] for r in recs]
    assert walls == sorted(walls)
    starts = [r for r in recs if r["event"] == "action_start"]
    assert all(r["why"].startswith(f"step {r['step']}: {r['atom']}") for r in starts)  # each with its own reason
    sense = next(r for r in recs if r["event"] == "sense")
    assert "on(ring,red,peg,grey1)" in sense["facts"]


class _Checker(HTMLParser):
    VOID = {"meta", "img", "br", "hr", "input", "link"}

    def __init__(self):
        super().__init__()
        self.stack, self.errors, self.images, self.ids, self.svg = [], [], [], set(), 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "img":
            self.images.append(a.get("src", ""))
        if tag == "svg":
            self.svg += 1
        if tag not in self.VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if tag in self.VOID:
            return
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"unbalanced </{tag}> (open: {self.stack[-3:]})")
        else:
            self.stack.pop()


def check_report(ep_a) -> None:
    import cv2

    text = ep_a.report_path.read_text()
    p = _Checker()
    p.feed(text)
    p.close()
    assert not p.errors and p.stack == []
    assert "verdict" in p.ids and p.svg == 1
    assert "http://" not in text.replace('xmlns="http://www.w3.org/2000/svg"', "") and "https://" not in text
    assert len(p.images) >= 3
    for src in p.images:
        assert src.startswith("data:image/png;base64,")
        img = cv2.imdecode(np.frombuffer(base64.b64decode(src.split(",", 1)[1]), np.uint8), cv2.IMREAD_COLOR)
        assert img is not None and img.shape[0] > 50
    for needle in ("Plan versions", "ring_fallen", "move(psm1,center)", "Camera frames", "Executed trajectories"):
        assert needle in text
    json.dumps(ep_a.summary(), default=str)


def test_a_ring_put_down_by_someone_else_mid_plan_is_noticed_at_the_next_frames():
    # the paper's SA watches while acting: the green ring appears on grey3 while psm1 works on
    # red; the supervisor notices it within two frames, finishes the running action, says
    # why, and re-plans at once instead of when plan 1 would have ended
    from autosurg.execution.scene_watch import CONFIRM_FRAMES
    from autosurg.sim.faults import Fault
    from autosurg.world import parse_scenario

    sc = parse_scenario(
        "name: appear\nrings:\n  red: {peg: grey1}\n  yellow: {base: [0.045, -0.01]}\n  green: hidden\n"
    )
    res = run_episode(
        sc, faults=(Fault("place", at_time=15.0, ring="green", peg="grey3"),), seed=1, realism="dvrk", report=False
    )
    check_success_and_safety(res)
    recs = res.records
    placed = next(r for r in recs if r["event"] == "fault" and r["fired"])
    change = next(r for r in recs if r["event"] == "scene_change")
    plans = [r for r in recs if r["event"] == "plan"]
    period = SupervisorConfig().sense_period
    assert (change["kind"], change["ring"]) == ("ring_appeared", "green")
    assert placed["t"] < change["t"] <= placed["t"] + (CONFIRM_FRAMES + 2) * period + 0.5
    assert change["running"] and all("green" not in a for a in change["running"])
    replan = next(p for p in plans if p["t"] >= change["t"])
    assert replan["reason"].startswith("re-plan while acting: the green ring appeared on the grey3 peg")
    # plan 1 was cut short: some of its actions never started
    started = {r["atom"] for r in recs if r["event"] == "action_start" and r["plan"] == 1}
    assert started < {a["atom"] for a in plans[0]["actions"]}
    assert any("ring,green" in a["atom"] for a in replan["actions"])
    assert res.final_rings["green"]["peg"] == "green"
