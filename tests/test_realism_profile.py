"""Error-model profiles: built-ins, YAML files and their errors, the drawn values and their report."""

from __future__ import annotations

import json

import numpy as np
import pytest

from autosurg.sim import SimWorld
from autosurg.sim.errors import draw_errors
from autosurg.sim.layout import SceneLayout
from autosurg.sim.realism import DVRK, HARSH, IDEAL, PROFILES, field_table, load_realism
from autosurg.world import InputError, load_scenario


def test_builtins_and_none():
    assert load_realism(None) is IDEAL and load_realism("dvrk") is DVRK and load_realism(HARSH) is HARSH
    assert set(PROFILES) == {"ideal", "ideal-contact", "dvrk", "harsh"}
    assert IDEAL.is_ideal and PROFILES["ideal-contact"].is_ideal and not DVRK.is_ideal
    assert DVRK.kinematics.tip_error_mm == (1.0, 3.0) and HARSH.kinematics.tip_error_mm == (3.0, 5.0)


def test_every_field_has_a_unit_meaning_and_source():
    rows = field_table()
    assert len(rows) > 25
    for row in rows:
        assert row["source"] and row["meaning"], row["field"]
        assert set(PROFILES) <= set(row)


def test_yaml_profile_inherits_from_its_base(tmp_path):
    path = tmp_path / "lab.yaml"
    path.write_text("base: dvrk\nkinematics:\n  tip_error_mm: [0.5, 1.5]\ncamera:\n  rms_factor: 2.5\n")
    p = load_realism(path)
    assert p.name == "lab" and p.kinematics.tip_error_mm == (0.5, 1.5) and p.camera.rms_factor == 2.5
    assert p.camera.model == "stereo" and p.calibration == DVRK.calibration  # the rest from dvrk
    # the same fields as to_dict(): a profile written back reads back equal
    again = tmp_path / "again.yaml"
    import yaml

    again.write_text(yaml.safe_dump(DVRK.to_dict()))
    q = load_realism(again)
    assert (q.kinematics, q.camera, q.calibration, q.contact) == (
        DVRK.kinematics,
        DVRK.camera,
        DVRK.calibration,
        DVRK.contact,
    )


@pytest.mark.parametrize(
    "text, field",
    [
        ("kinematics:\n  tip_eror_mm: [1, 2]\n", "kinematics.tip_eror_mm"),  # unknown field
        ("wobble: 3\n", "'wobble'"),  # unknown section
        ("camera:\n  rms_factor: lots\n", "camera.rms_factor"),  # wrong type
        ("camera:\n  rms_factor: true\n", "camera.rms_factor"),  # a bool is not a number
        ("camera:\n  dropout: 1.5\n", "camera.dropout"),  # out of range
        ("camera:\n  correlation_px: 2.5\n", "camera.correlation_px"),  # not whole
        ("camera:\n  model: sonar\n", "camera.model"),  # not a choice
        ("kinematics:\n  tip_error_mm: [3, 1]\n", "kinematics.tip_error_mm"),  # low > high
        ("kinematics:\n  tip_error_mm: 2\n", "kinematics.tip_error_mm"),  # not a pair
        ("kinematics: [1, 2]\n", "kinematics"),  # section not a mapping
        ("base: perfect\n", "base"),  # no such built-in
        ("- 1\n- 2\n", "mapping"),  # not a mapping at all
        ("camera: {rms_factor: [\n", "valid YAML"),  # broken YAML
    ],
)
def test_bad_yaml_gives_one_sentence_naming_file_and_field(tmp_path, text, field):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_realism(str(path))
    msg = str(info.value)
    assert str(path) in msg and field in msg and "\n" not in msg and msg.endswith(".")


def test_bad_names_and_paths(tmp_path):
    with pytest.raises(InputError, match="neither a built-in"):
        load_realism("perfect")
    with pytest.raises(InputError, match="does not exist"):
        load_realism(str(tmp_path / "missing.yaml"))


def test_unsatisfiable_tip_range_is_refused(tmp_path):
    path = tmp_path / "tight.yaml"
    path.write_text("base: harsh\nkinematics:\n  tip_error_mm: [4.0, 4.1]\n")
    with pytest.raises(InputError, match="backlash"):
        draw_errors(load_realism(path), SceneLayout(), 0)


def test_draws_are_reproducible_and_seeded():
    layout = SceneLayout()
    a, b, c = draw_errors(DVRK, layout, 7), draw_errors(DVRK, layout, 7), draw_errors(DVRK, layout, 8)
    for arm in a.arms:
        np.testing.assert_array_equal(a.arms[arm].joint_offsets, b.arms[arm].joint_offsets)
        np.testing.assert_array_equal(a.arms[arm].rcm_offset, b.arms[arm].rcm_offset)
        assert not np.allclose(a.arms[arm].joint_offsets, c.arms[arm].joint_offsets)
    np.testing.assert_array_equal(a.camera_offset, b.camera_offset)
    np.testing.assert_array_equal(a.white_balance, b.white_balance)
    ideal = draw_errors(IDEAL, layout, 7)
    assert all(not np.any(e.joint_offsets) and not np.any(e.rcm_offset) for e in ideal.arms.values())


def test_realism_report_describes_profile_and_drawn_values():
    world = SimWorld(load_scenario("c"), realism="dvrk", seed=3)
    rep = world.realism_report()
    json.dumps(rep)  # plain data for the episode log
    assert rep["profile"] == "dvrk" and rep["seed"] == 3 and rep["fields"] == DVRK.to_dict()
    drawn = rep["drawn"]
    e = world.errors.arms["psm1"]
    assert drawn["arms"]["psm1"]["joint_offsets"]["outer_yaw_deg"] == pytest.approx(
        np.degrees(e.joint_offsets[0]), abs=1e-4
    )
    lo, hi = DVRK.kinematics.tip_error_mm
    for arm in ("psm1", "psm2"):
        err = drawn["arms"][arm]["static_tip_error_mm"]
        assert lo <= err["min"] <= err["median"] <= err["max"] <= hi
    assert np.linalg.norm(drawn["camera_offset_mm"]) > 0 and drawn["camera_rotation_deg"] > 0
    assert "supervisor never reads them" in rep["note"]
