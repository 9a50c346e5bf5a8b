"""The rest of the paper's scenarios end to end, camera perception, judged by ground truth."""

from __future__ import annotations

from autosurg.execution import run_episode

from test_execution_episodes import check_success_and_safety


def test_c_in_parallel_finishes_sooner_than_sequential():
    par = run_episode("c", mode="parallel", faults=(), seed=0, report=False)
    seq = run_episode("c", mode="sequential", faults=(), seed=0, report=False)
    check_success_and_safety(par)
    check_success_and_safety(seq)
    assert par.outcome.plans[0]["horizon"] < seq.outcome.plans[0]["horizon"]
    # the two arms' actions overlap in time
    psm1 = [(a.t0, a.t1) for a in par.outcome.actions if a.arm == "psm1" and not a.helper]
    psm2 = [(a.t0, a.t1) for a in par.outcome.actions if a.arm == "psm2" and not a.helper]
    assert any(s1 < e2 and s2 < e1 for s1, e1 in psm1 for s2, e2 in psm2)
    assert par.task_time < 0.75 * seq.task_time


def test_complete_hands_every_ring_over():
    res = run_episode("complete", faults=(), seed=0, report=False)
    check_success_and_safety(res)
    atoms = [a.atom for a in res.outcome.actions]
    assert atoms.count("move(psm1,center)") + atoms.count("move(psm2,center)") == 4
    assert len(res.outcome.plans[0]["actions"]) == 28
