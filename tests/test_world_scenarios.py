"""Scenario files: built-ins load, bad files are refused with one sentence naming the field."""

from __future__ import annotations

import pytest

from autosurg.awareness import facts_from_scenario
from autosurg.world import ScenarioError, builtin_names, load_scenario, parse_scenario
from autosurg.world.scene import DEFAULT_PEGS


def test_builtins_are_the_papers():
    assert set(builtin_names()) >= {"a", "a-transfer", "b", "c", "complete"}


def test_scenario_a_gives_the_papers_initial_facts():
    atoms = set(facts_from_scenario(load_scenario("a")).to_atoms())
    paper = {
        "reachable(psm1,ring,red)",
        "reachable(psm1,ring,yellow)",
        "reachable(psm1,peg,red)",
        "reachable(psm1,peg,blue)",
        "reachable(psm2,peg,yellow)",
        "reachable(psm2,peg,green)",
    }
    assert paper <= atoms
    # The paper writes on(ring,red,peg,grey); our grey pegs carry an index.
    assert "on(ring,red,peg,grey1)" in atoms
    assert not any(a.startswith(("reachable(psm2,ring", "in_hand", "closed_gripper")) for a in atoms)


def test_complete_needs_every_ring_handed_over():
    facts = facts_from_scenario(load_scenario("complete"))
    for arm, ring in facts.reachable_rings:
        assert (arm, ring) not in facts.reachable_pegs


def test_ring_in_hand_closes_the_gripper():
    facts = facts_from_scenario(parse_scenario("rings:\n  blue: {hand: psm2}\n"))
    assert facts.in_hand == (("psm2", "blue"),) and facts.closed_grippers == {"psm2"}


@pytest.mark.parametrize(
    "text,needle",
    [
        ("rings: [1, 2]", "field 'rings' must map ring colours"),
        ("rings:\n  purple: {base: [0, 0]}", "field 'rings.purple' is not a ring colour"),
        ("rings:\n  red: {peg: grey9}", "field 'rings.red.peg' names peg 'grey9'"),
        ("rings:\n  red: {base: [0.5, 0]}", "field 'rings.red.base' puts [0.5, 0.0] off the"),
        ("rings:\n  red: {base: [-0.065, 0.03]}", "would rest on the peg"),
        ("rings:\n  red: {hand: psm3}", "field 'rings.red.hand' must be psm1 or psm2"),
        ("rings:\n  red: {peg: grey1}\n  blue: {peg: grey1}", "second ring on peg grey1"),
        ("rings:\n  red: {hand: psm1}\n  blue: {hand: psm1}", "second ring in psm1's hand"),
        ("rings:\n  red: {base: [-0.04, 0.0]}\n  blue: {base: [-0.04, 0.01]}", "overlaps ring red"),
        ("rings: {}\nplanning: {mode: fast}", "field 'planning.mode' must be sequential or parallel"),
        ("rings: {}\nplanning: {optimize: 3}", "field 'planning.optimize' must be true or false"),
        ("rings: {}\narms: {psm1: left, psm2: left}", "different sides"),
        ("rings: {}\npegs: {red: [0, 0], blue: [0.005, 0]}", "closer than 15 mm to peg red"),
        ("rings: {}\ncolour: red", "field 'colour' is not a scenario field"),
        ("pegs: {}", "field 'pegs' must map peg names"),
        (
            "rings: {}\npegs: {grey1: [-0.06, 0.035]}",
            "field 'pegs.grey1' is closer than 15 mm to peg red (a default peg; remove it with 'red: null')",
        ),
        (
            "rings: {red: {base: [0, 0]}}\npegs: {red: null}",
            "field 'rings.red' is a ring whose own peg red is not on the board",
        ),
        ("rings: {green: hidden}\npegs: {green: null}", "own peg green is not on the board"),
        (
            "rings: {}\npegs: {red: null, blue: null, green: null, yellow: null, grey1: null, grey2: null, grey3: null, grey4: null}",
            "field 'pegs' removes every peg",
        ),
        ("rings: {red: {peg: grey1}}\npegs: {grey1: null}", "names peg 'grey1', which is not on the board"),
        ("name: x", "field 'rings' is missing"),
        ("rings: {red: {base: [.nan, 0]}}", "must be finite"),
        ("rings: {red: {base: [0, 0, 0]}}", "must be a list of 2 numbers"),
        ("- a\n- b", "expected a YAML mapping"),
        ("rings: [", "is not valid YAML at line"),
    ],
)
def test_bad_scenarios_name_the_field(text, needle):
    with pytest.raises(ScenarioError) as err:
        parse_scenario(text, source="bad.yaml")
    message = str(err.value)
    assert needle in message and message.startswith("bad.yaml: ") and "\n" not in message


def test_pegs_change_the_default_layout_one_peg_at_a_time():
    # the README's example moves red and grey1; the other six pegs keep their default places
    moved = parse_scenario("pegs: {red: [-0.07, 0.04], grey4: null}\nrings: {blue: {base: [-0.04, 0.0]}}\n")
    assert moved.pegs["red"] == (-0.07, 0.04)
    assert "grey4" not in moved.pegs
    assert {p: moved.pegs[p] for p in DEFAULT_PEGS if p not in ("red", "grey4")} == {
        p: xy for p, xy in DEFAULT_PEGS.items() if p not in ("red", "grey4")
    }


def test_a_yaml_error_at_the_end_of_a_file_names_a_line_of_the_file():
    # PyYAML marks the end of input one line past the last: a 3-line file must not say line 4
    with pytest.raises(ScenarioError) as err:
        parse_scenario("rings:\n  red: {base: [0, 0],\n  blue: x\n", source="bad.yaml")
    assert "at line 3 (" in str(err.value) and "from line 2" in str(err.value)


def test_missing_file_is_named(tmp_path):
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario(tmp_path / "nope.yaml")
    with pytest.raises(ScenarioError, match="is not a file"):
        load_scenario(tmp_path)
    binary = tmp_path / "bin.yaml"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ScenarioError, match="cannot be read"):
        load_scenario(binary)
