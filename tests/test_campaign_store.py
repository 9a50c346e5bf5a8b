"""The results file (append-only, fsynced, a partial last line cut, duplicates ignored) and
the summary and report computed from records alone."""

from __future__ import annotations

import json

import pytest

from autosurg.campaign import ResultsStore, summarise, wilson_interval
from autosurg.campaign.report import render
from autosurg.campaign.summary import failure_mode
from autosurg.world import InputError


def test_append_load_partial_line_and_duplicates(tmp_path):
    path = tmp_path / "results.jsonl"
    store = ResultsStore(path)
    assert store.load() == {}
    assert store.append({"index": 0, "success": True}) and store.append({"index": 2, "success": False})
    assert not store.append({"index": 0, "success": False})  # already recorded: nothing written
    assert path.read_text().count("\n") == 2
    # a kill in the middle of a write leaves a partial line; a duplicate line counts once
    with open(path, "a") as f:
        f.write(json.dumps({"index": 2, "success": True}) + "\n")
        f.write('{"index": 5, "succ')
    again = ResultsStore(path)
    recs = again.load()
    assert sorted(recs) == [0, 2] and recs[2]["success"] is False and again.duplicates == 1
    assert again.truncated_bytes == len('{"index": 5, "succ') and path.read_text().endswith("\n")
    assert again.append({"index": 5, "success": True})
    assert sorted(ResultsStore(path).load()) == [0, 2, 5]


def test_a_changed_results_file_is_refused(tmp_path):
    path = tmp_path / "results.jsonl"
    path.write_text('{"index": 0}\nnot json\n{"index": 1}\n')
    with pytest.raises(InputError, match="line 2"):
        ResultsStore(path).load()


def _rec(i, ok, profile="dvrk", faults=(), fired=(), replans=0, reason="", unsafe=0, per_ring=6.0, planning=(0.01,)):
    return {
        "index": i,
        "success": ok,
        "profile": profile,
        "faults": [{"kind": k} for k in faults],
        "fault_log": [{"kind": k, "fired": True, "time": 1.0, "detail": ""} for k in fired],
        "replans": replans,
        "reason": "ok" if ok else f"the supervisor stopped ({reason})",
        "supervisor_reason": reason or "goal",
        "stop": "goal" if ok else "runtime_failure",
        "error": None,
        "unsafe_events": unsafe,
        "unsafe": {"tip_distance": unsafe},
        "safety": {"min_tip_distance_mm": 3.0 if unsafe else 20.0},
        "task_time_per_ring_s": per_ring if ok else None,
        "planning_s": list(planning),
        "wall_s": 10.0,
        "sim_time_s": 20.0,
        "report": None if ok else f"episodes/{i}/report.html",
        "scenario": f"s{i}",
    }


def test_summary_figures_from_records():
    recs = [
        _rec(0, True, faults=["slip"], fired=["slip"], replans=1),
        _rec(1, False, faults=["slip"], fired=[], replans=0, reason="no usable frame for 2.5 s"),
        _rec(
            2,
            False,
            profile="harsh",
            faults=["push"],
            fired=["push"],
            replans=2,
            reason="no usable frame for 7.1 s",
            unsafe=1,
        ),
        _rec(3, True, profile="harsh", faults=["push", "slip"], fired=["push"], replans=1, per_ring=9.0),
        _rec(4, True, planning=(0.02, 0.03)),
    ]
    s = summarise(None, recs)
    assert (s["episodes"], s["succeeded"], s["success_rate"]) == (5, 3, 0.6)
    assert s["success_interval"] == pytest.approx(list(wilson_interval(3, 5)), abs=1e-4)
    assert s["by_profile"]["dvrk"]["success_rate"] == pytest.approx(2 / 3, abs=1e-4)
    # recovery per profile: harsh episodes with a re-plan are 2 and 3; 3 succeeded
    assert (s["by_profile"]["harsh"]["episodes_with_failure"], s["by_profile"]["harsh"]["recovered"]) == (2, 1)
    slip, push = s["by_fault_kind"]["slip"], s["by_fault_kind"]["push"]
    assert (slip["episodes"], slip["succeeded"], slip["fired_in"], slip["recovered"]) == (3, 2, 1, 1)
    assert (push["episodes"], push["succeeded"], push["fired_in"], push["recovery_rate"]) == (2, 1, 2, 0.5)
    assert s["replans_per_episode"] == pytest.approx(0.8) and s["replans_histogram"] == {"1": 2, "0": 2, "2": 1}
    assert s["task_time_per_ring_s"]["median"] == 6.0 and s["task_time_per_ring_s"]["n"] == 3
    assert s["planning_s"]["n"] == 6
    assert s["unsafe_events"] == 1 and s["unsafe_episodes"][0]["index"] == 2
    # both "no usable frame" failures group under one mode, numbers masked
    (mode,) = s["failure_modes"]
    assert mode["reason"] == "no usable frame for # s" and mode["episodes"] == [1, 2]
    assert [f["report"] for f in s["failed_episodes"]] == ["episodes/1/report.html", "episodes/2/report.html"]
    assert s["realtime_factor"] == 2.0


def test_failure_mode_of_a_disagreement_names_the_ground_truth():
    r = {
        "supervisor_reason": "every ring in view is on the peg of its colour",
        "ground_truth_reason": "the red ring is on the blue peg.",
        "reason": "the supervisor reported success (...), but by the simulator's ground truth ...",
        "error": None,
    }
    assert failure_mode(r).startswith("the supervisor reported success but the ground truth disagrees: the red ring")
    assert (
        failure_mode({"supervisor_reason": "psm2 missed the ring (jaw at 0.1 deg) after 3 re-plans", "reason": "x"})
        == "psm2 missed the ring (jaw at # deg) after # re-plans"
    )


def test_report_links_failed_and_unsafe_episodes():
    recs = [_rec(0, True), _rec(1, False, reason="no plan", unsafe=2)]
    page = render(summarise(None, recs))
    assert "href='episodes/1/report.html'" in page and "Wilson 95 % interval" in page
    assert page.count("data:image/png;base64,") == 3  # task time per ring, planning time, re-plans
    assert "no plan" in page and "Berkeley" in page
