"""Each injected fault's fate, from the fault log and the supervisor's own records."""

from __future__ import annotations

from autosurg.execution.fault_summary import fault_fates

LOG = [
    {"time": 2.0, "kind": "push", "detail": "ring red not pushed: it is not lying on the board", "fired": False},
    {"time": 3.0, "kind": "push", "detail": "ring red pushed 20 mm", "fired": True},
    {"time": 9.0, "kind": "slip", "detail": "ring yellow slipped from psm1", "fired": True},
    {"time": 15.0, "kind": "occlude", "detail": "ring blue occluded for 0.5 s", "fired": True},
    {"time": 20.0, "kind": "grasp_miss", "detail": "grasp of green by psm2 missed", "fired": True},
]
FAILURES = [
    {"time": 9.4, "message": "the yellow ring fell from psm1.", "action": "move(psm1,center)", "plan": 1},
    {"time": 20.5, "message": "psm2 closed on nothing.", "action": "grasp(psm2,ring,green)", "plan": 2},
]
RECOVERIES = [{"t": 9.8, "new_plan": 2}]
RECORDS = [{"event": "correction", "t": 3.5, "kind": "online", "arm": "psm1"}]


def test_each_fault_is_paired_with_what_followed_it():
    fates = fault_fates(LOG, FAILURES, RECOVERIES, RECORDS)
    assert [f.outcome for f in fates] == ["not_fired", "absorbed_online", "replanned", "unnoticed", "ended_episode"]
    assert fates[2].plan == 2 and "yellow ring fell" in fates[2].noticed
    assert "not lying on the board" in fates[0].sentence() and "did not fire" in fates[0].sentence()
    assert "re-planned (plan 2)" in fates[2].sentence()
    assert "noticed no failure" in fates[3].sentence()


def test_a_failure_before_a_fault_is_not_blamed_on_it():
    fates = fault_fates(
        [{"time": 10.0, "kind": "slip", "detail": "x", "fired": True}],
        [{"time": 9.0, "message": "earlier", "action": "a"}],
        [{"t": 9.5, "new_plan": 2}],
        [],
    )
    assert fates[0].outcome == "unnoticed"


def test_a_scene_change_after_a_fault_is_its_re_plan():
    # a ring put on a peg by someone else is no failure of an action: SA sees it appear
    log = [{"time": 11.0, "kind": "place", "detail": "ring yellow put on peg grey4 by someone else", "fired": True}]
    records = [
        {"event": "plan", "t": 10.5, "version": 1},
        {"event": "scene_change", "t": 11.27, "kind": "ring_appeared", "message": "the yellow ring appeared"},
        {"event": "plan", "t": 11.71, "version": 2},
    ]
    fates = fault_fates(log, [], [], records)
    assert fates[0].outcome == "replanned" and fates[0].plan == 2 and "yellow ring appeared" in fates[0].noticed
    # without the re-plan (the episode ended first) it ended the episode
    assert fault_fates(log, [], [], records[:2])[0].outcome == "ended_episode"
    # a later failure (an abort) does not take the scene change's place
    abort = [{"time": 12.0, "message": "aborted from the console", "action": "", "plan": 2}]
    assert fault_fates(log, abort, [], records)[0].outcome == "replanned"
