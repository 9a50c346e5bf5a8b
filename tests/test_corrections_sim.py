"""A grasp that fails because of an injected tool-tip offset succeeds on the retry, corrected
by the offset the camera sees (simulator ground truth for the check)."""

from __future__ import annotations

import numpy as np

from autosurg.execution.corrections import MIN_COMMAND_CHANGE
from autosurg.execution.episode import prepare_episode, shaft_axis
from autosurg.world import parse_scenario

SCENARIO = """
name: one-ring
arms: {psm1: left, psm2: right}
rings:
  red: {base: [-0.035, -0.02]}
planning: {mode: sequential}
"""
# a constant 4 mm tip offset (only the remote centre is off: no rotation error), contact
# model of bodies, true camera pose and direct depth (ideal-contact): the test isolates the
# arm's error
PROFILE = """
name: fixed-offset
base: ideal-contact
kinematics: {rcm_offset_mm: 3.0, tip_error_mm: [4.0, 4.2], jaw_noise_deg: 0.5}
"""
#: The offset the camera measures is within this of the injected one's part perpendicular to
#: the shaft (m): the fit's noise at 0.2 m (0.05 mm in the unit tests) plus the jaw's
#: obstruction of the shaft's lowest millimetres.
TOLERANCE = 0.0005


def test_a_grasp_failed_by_a_tip_offset_succeeds_on_the_retry(tmp_path):
    (tmp_path / "p.yaml").write_text(PROFILE)
    ep = prepare_episode(parse_scenario(SCENARIO), seed=2, realism=str(tmp_path / "p.yaml"), report=False, faults=())
    sup = ep.supervisor
    see = sup.see_tool
    # the camera does not see the instrument during the first approach (as when the other
    # arm or the ring hides it): the first grasp goes where the kinematics say
    blind = {"on": True}

    def seen(arm, since):
        return None if blind["on"] else see(arm, since)

    sup.see_tool = seen
    grasp_finish = sup._builder._grasp

    def grasp(act, arm, ring):
        run = grasp_finish(act, arm, ring)
        finish = run.finish

        def after(final):
            out = finish(final)
            blind["on"] = False
            return out

        run.finish = after
        return run

    sup._builder._grasp = grasp
    res = ep.run()
    ends = [r for r in res.records if r["event"] == "action_end" and r["atom"].startswith("grasp(")]
    assert [r["status"] for r in ends[:2]] == ["failed", "done"], ends
    retry = [r for r in res.records if r["event"] == "correction" and r["kind"] == "retry"]
    assert len(retry) == 1
    assert retry[0]["changed"]["command_difference_mm"] >= MIN_COMMAND_CHANGE * 1000
    assert retry[0]["changed"]["grasp_angle_deg"][0] != retry[0]["changed"]["grasp_angle_deg"][1]
    online = [r for r in res.records if r["event"] == "correction" and r["kind"] == "online"]
    assert online, "the retry's approach saw the tool"
    measured = np.array(online[0]["measured"]["offset_mm"]) / 1000
    injected = np.array(ep.world.realism_report()["drawn"]["arms"]["psm1"]["rcm_offset_mm"]) / 1000
    assert np.linalg.norm(injected) > 0.0035
    _, up = shaft_axis(ep.world.layout.kinematics("psm1"))(ep.world.arms["psm1"].measured_pose().as_matrix())
    expected = injected - (injected @ up) * up
    assert np.linalg.norm(measured - expected) < TOLERANCE, (measured, expected)
    assert res.success, res.reason
