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


def test_a_grasp_failed_by_a_tip_offset_succeeds_on_a_retry(tmp_path):
    (tmp_path / "p.yaml").write_text(PROFILE)
    # seed 2 draws an offset of 4.1 mm, mostly radial at the first grasp point: outside the
    # 2.1 mm sideways tolerance of the pinch (other seeds press the tool into the board)
    # no calibration at start: it would measure and correct this offset before the first grasp
    # (the retry is what is tested here)
    ep = prepare_episode(
        parse_scenario(SCENARIO), seed=2, realism=str(tmp_path / "p.yaml"), report=False, faults=(), calibrate=False
    )
    sup = ep.supervisor
    see, sightings = sup.see_tool, []

    def seen(arm, since):  # records what the camera saw and where the arm believed it was
        m = see(arm, since)
        if m is not None:
            sightings.append((sup.sa.arms[arm].tip.copy(), m))
        return m

    sup.see_tool = seen
    res = ep.run()
    assert res.success, res.reason
    ends = [r["status"] for r in res.records if r["event"] == "action_end" and r["atom"].startswith("grasp(")]
    assert ends[0] == "failed" and ends[-1] == "done" and ends.count("done") == 1, ends
    retries = [r for r in res.records if r["event"] == "correction" and r["kind"] == "retry"]
    assert len(retries) == len(ends) - 1
    angles = [retries[0]["changed"]["grasp_angle_deg"][0]] + [r["changed"]["grasp_angle_deg"][1] for r in retries]
    assert len(set(angles)) == len(angles)  # another grasp point each time
    for r in retries:
        assert r["changed"]["command_difference_mm"] >= MIN_COMMAND_CHANGE * 1000
    # the measured offset against the injected one (ground truth), the part perpendicular to
    # the shaft (the part the camera observes)
    injected = np.array(ep.world.realism_report()["drawn"]["arms"]["psm1"]["rcm_offset_mm"]) / 1000
    assert np.linalg.norm(injected) > 0.0035
    axis = shaft_axis(ep.world.layout.kinematics("psm1"))
    assert sightings
    for tip, m in sightings:
        _, up = axis(tip)
        expected = injected - (injected @ up) * up
        assert np.linalg.norm(m.offset - expected) < TOLERANCE, (m.offset, expected)
    online = [r for r in res.records if r["event"] == "correction" and r["kind"] == "online"]
    assert len(online) == len(ends)  # every approach was corrected, and logged
