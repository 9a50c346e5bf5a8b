"""``autosurg run``: the --faults SPEC, exit codes, the JSON contract, the files it writes."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from autosurg.cli import app
from autosurg.execution import DEFAULT_FAULTS, parse_faults
from autosurg.sim.faults import Fault
from autosurg.world import InputError

ONE_RING = """\
name: one
description: one ring on PSM1's half beside its peg
arms: {psm1: left, psm2: right}
rings:
  blue: {base: [-0.045, -0.02]}
planning: {mode: sequential, optimize: false}
"""


def test_fault_spec_forms(tmp_path):
    assert parse_faults("none", "a") == ()
    assert parse_faults("default", "a") == DEFAULT_FAULTS["a"] and parse_faults(None, "b") == ()
    got = parse_faults("slip@grasp:ring=yellow,delay=0.5; drop_frames@3:duration=1", "a")
    assert got == (
        Fault("slip", on_event="grasp", ring="yellow", delay=0.5),
        Fault("drop_frames", at_time=3.0, duration=1),
    )
    y = tmp_path / "f.yaml"
    y.write_text("faults:\n  - {kind: push, on_event: approach, ring: red, distance: 0.01}\n")
    assert parse_faults(str(y), "a") == (Fault("push", on_event="approach", ring="red", distance=0.01),)
    j = tmp_path / "f.json"
    j.write_text(json.dumps([{"kind": "occlude", "at_time": 1.0, "ring": "red"}]))
    assert parse_faults(str(j), "a") == (Fault("occlude", at_time=1.0, ring="red"),)
    for bad in ("slip", "slip@grasp:ring", "wobble@1", "slip@grasp:colour=red", "missing.yaml"):
        with pytest.raises(InputError):
            parse_faults(bad, "a")


@pytest.mark.parametrize(
    "args, needle",
    [
        (["run", "a", "--mode", "diagonal"], "--mode"),
        (["run", "a", "--faults", "wobble@1"], "wobble"),
        (["run", "nosuchscenario"], "nosuchscenario"),
        (["run", "c", "--realism", "nope"], "realism profile 'nope' is neither a built-in"),
        (
            ["run", "a", "--faults", "push@approach:distance=2cm"],
            "field 'distance' must be a finite number of metres, got '2cm'",
        ),
        (
            ["run", "a", "--faults", "slip@grasp:delay=abc"],
            "field 'delay' must be a finite number of seconds, got 'abc'",
        ),
        (["run", "a", "--faults", "slip@grasp:count=1.5"], "field 'count' must be a whole number"),
        (["run", "a", "--faults", "slip@grasp:ring=3"], "field 'ring' must be a name"),
        (["run", "a", "--faults", "occlude@nan"], "field 'at_time' must be a finite number"),
    ],
)
def test_bad_input_exits_2_with_one_sentence(args, needle):
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 2
    assert needle in r.output and "Traceback" not in r.output


def test_run_succeeds_with_json_log_and_report(tmp_path):
    sc = tmp_path / "one.yaml"
    sc.write_text(ONE_RING)
    out = tmp_path / "out"
    r = CliRunner().invoke(
        app, ["run", str(sc), "--oracle", "--realism", "ideal", "--out", str(out), "--json", "--seed", "3"]
    )
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["success"] and doc["seed"] == 3 and doc["final_rings"]["blue"]["peg"] == "blue"
    assert (out / "episode.jsonl").is_file() and (out / "report.html").is_file()
    first = json.loads((out / "episode.jsonl").read_text().splitlines()[0])
    assert first["sensor"] == "oracle" and first["seed"] == 3


@pytest.fixture(scope="module")
def learned_library(tmp_path_factory):
    """A gesture library written by the CLI's own pipeline: demos generate, then learn."""
    d = tmp_path_factory.mktemp("gestures")
    assert CliRunner().invoke(app, ["demos", "generate", "--out", str(d / "demos"), "--seed", "4"]).exit_code == 0
    r = CliRunner().invoke(app, ["learn", str(d / "demos"), "--out", str(d / "lib.npz")])
    assert r.exit_code == 0, r.output
    return d / "lib.npz"


def test_run_executes_the_library_learn_wrote(tmp_path, learned_library):
    from autosurg.execution import read_log
    from autosurg.motion import GestureLibrary

    sc = tmp_path / "one.yaml"
    sc.write_text(ONE_RING)
    r = CliRunner().invoke(
        app,
        [
            "run",
            str(sc),
            "--oracle",
            "--realism",
            "ideal",
            "--out",
            str(tmp_path / "o"),
            "--gestures",
            str(learned_library),
            "--json",
        ],
    )
    assert r.exit_code == 0, r.output
    head = read_log(tmp_path / "o" / "episode.jsonl")[0]
    lib = GestureLibrary.load(learned_library)
    assert head["gesture_source"] == str(learned_library)
    assert head["gestures"] == {g: round(lib[g].duration, 3) for g in lib.names()}


def test_a_bad_or_incomplete_gesture_library_is_refused(tmp_path, learned_library):
    from autosurg.motion import GestureLibrary

    partial = GestureLibrary()
    full = GestureLibrary.load(learned_library)
    for g in ("move_ring", "move_peg"):
        partial.add(g, full[g])
    partial.save(tmp_path / "partial.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    for path, needle in [
        (tmp_path / "partial.npz", "has no move_center gesture"),
        (tmp_path / "junk.npz", "cannot be read as a gesture library"),
        (tmp_path / "none.npz", "no such gesture library file"),
    ]:
        r = CliRunner().invoke(app, ["run", "a", "--gestures", str(path)])
        assert r.exit_code == 2 and needle in r.output and "Traceback" not in r.output, r.output
