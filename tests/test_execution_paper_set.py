"""The rest of the paper's scenarios end to end, camera perception, judged by ground truth;
and the per-action timings of parallel mode, checked against the arms' own motion."""

from __future__ import annotations

import numpy as np

from autosurg.execution import parse_faults, read_log, run_episode
from autosurg.execution.executors import JawExecutor
from test_execution_episodes import check_success_and_safety

#: PSM1 extracts the red ring from a grey peg while PSM2 transfers the green ring: in
#: parallel mode the actions of a step last differently (an extraction beside a grasp).
ASYMMETRIC = """\
name: asym
description: PSM1 extracts the red ring from a grey peg while PSM2 transfers the green ring
arms: {psm1: left, psm2: right}
rings:
  red: {peg: grey1}
  green: {base: [0.045, 0.012]}
planning: {mode: parallel, optimize: false}
"""


def tip_speeds(traj: dict, arm: str) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and measured tool-tip speeds (m/s) of one arm from the recorded trajectory."""
    t, p = traj["t"], traj[f"{arm}_measured"]
    return t[1:], np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)


def moving_together(traj: dict, speed: float = 0.005) -> np.ndarray:
    """Times (s) at which both tool tips moved faster than ``speed`` (m/s)."""
    t, v1 = tip_speeds(traj, "psm1")
    _, v2 = tip_speeds(traj, "psm2")
    return t[(v1 > speed) & (v2 > speed)]


def both_arms_moving(traj: dict, speed: float = 0.005) -> float:
    """Seconds during which both tool tips moved faster than ``speed`` (m/s) at once."""
    dt = float(np.median(np.diff(traj["t"])))
    return float(moving_together(traj, speed).size * dt)


def test_c_in_parallel_finishes_sooner_than_sequential():
    par = run_episode("c", mode="parallel", faults=(), seed=0, report=False)
    seq = run_episode("c", mode="sequential", faults=(), seed=0, report=False)
    check_success_and_safety(par)
    check_success_and_safety(seq)
    assert par.outcome.plans[0]["horizon"] < seq.outcome.plans[0]["horizon"]
    # the arms really worked at the same time (their tips moved together); sequential mode
    # does one planned action at a time, so its tips move together only while a released
    # arm returns home in the background (plus the few cycles its tip takes to stop)
    assert both_arms_moving(par.outcome.trajectory) > 2.0
    together = moving_together(seq.outcome.trajectory)
    retreats = [(r.t0, r.t1) for r in seq.outcome.retreats]
    assert together.size and retreats
    assert all(any(t0 <= t <= t1 + 0.05 for t0, t1 in retreats) for t in together)
    assert par.task_time < 0.75 * seq.task_time


def test_parallel_actions_are_stamped_when_they_end(tmp_path):
    path = tmp_path / "asym.yaml"
    path.write_text(ASYMMETRIC)
    # the red ring slips during its extraction, after PSM2's grasp of the same step ended
    res = run_episode(
        str(path),
        faults=parse_faults("slip@grasp:ring=red,delay=0.3", "asym"),
        seed=0,
        oracle=True,
        out_dir=tmp_path / "out",
        report=False,
    )
    assert res.success, res.reason
    o = res.outcome
    assert [f["kind"] for f in o.failures] == ["ring_fallen"] and o.failures[0]["action"] == "extract(psm1,ring,red)"
    ends = {(r["plan"], r["step"], r["atom"]): r for r in read_log(res.log_path) if r["event"] == "action_end"}
    dt = 0.005
    for a in o.actions:
        assert ends[(a.plan, a.step, a.atom)]["t"] == round(a.t1, 4)  # the log says the same
        if a.atom.startswith("grasp("):  # a jaw closes within its budget, whatever the other arm does
            assert a.t1 - a.t0 <= JawExecutor(None, True, "").budget + 2 * dt
    # the step of the failure: PSM2's grasp had ended before the ring slipped: done, not stopped
    failed = next(a for a in o.actions if a.status == "failed")
    same_step = [a for a in o.actions if (a.plan, a.step) == (failed.plan, failed.step) and a is not failed]
    assert [(a.atom, a.status) for a in same_step] == [("grasp(psm2,ring,green)", "done")]
    assert same_step[0].t1 < o.failures[0]["time"] - 0.1
    # steps whose two actions ended apart: stamps are per action, not per step
    steps: dict = {}
    for a in o.actions:
        steps.setdefault((a.plan, a.step), []).append(a.t1)
    assert any(len(t1) == 2 and abs(t1[0] - t1[1]) > 0.2 for t1 in steps.values())
    assert both_arms_moving(o.trajectory) > 1.0


def test_complete_hands_every_ring_over():
    res = run_episode("complete", faults=(), seed=0, report=False)
    check_success_and_safety(res)
    o = res.outcome
    plan = [a["atom"] for a in o.plans[0]["actions"]]
    assert len(plan) == 28  # four transfers of 7 actions each: the shortest plan (DESIGN.md)
    executed = [a.atom for a in o.actions if not a.helper]
    assert not o.failures and executed == plan  # one plan, run as planned
    # whichever shortest plan: each ring crosses at the centre once, in the jaws of the arm
    # that grasped it last, and each hand-over move has its free arm's approach beside it
    handed = []
    for i, atom in enumerate(executed):
        if atom.endswith(",center)"):
            arm = atom[len("move(") : -len(",center)")]
            handed.append(
                next(g.split(",")[2].rstrip(")") for g in reversed(executed[:i]) if g.startswith(f"grasp({arm},"))
            )
    assert sorted(handed) == sorted(res.final_rings)
    helpers = [a for a in o.actions if a.helper]
    assert [h.atom for h in helpers] == [
        f"approach ring at hand-over ({a})" for a in executed if a.endswith(",center)")
    ]
