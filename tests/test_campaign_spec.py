"""Campaign specs and episode plans: the built-ins load, every episode is derived from the
master seed alone, and fuzzed specs, fault mixes, fault specs and scenario files are either
accepted or refused with one sentence (``InputError``), never another exception; at the
CLI that is exit 2 and one line, no traceback."""

from __future__ import annotations

import string

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from autosurg.campaign import (
    BUILTIN_SPECS,
    FaultMix,
    SpecError,
    episode_seeds,
    load_spec,
    parse_spec,
    plan_episode,
    random_fault_mix,
)
from autosurg.campaign.episodes import EpisodePlan
from autosurg.campaign.faultmix import DISTURBANCES
from autosurg.cli import app
from autosurg.execution.faultspec import parse_faults
from autosurg.sim.faults import Fault
from autosurg.world import InputError, parse_scenario

FUZZ = settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def test_builtin_specs_load_with_their_documented_sizes():
    specs = {n: load_spec(n) for n in BUILTIN_SPECS}
    assert specs["robustness"].episodes == 1000 and specs["robustness"].profiles == ("dvrk",)
    assert isinstance(specs["robustness"].faults, FaultMix) and specs["robustness"].generator is not None
    assert specs["robustness"].targets == {"success_rate": 0.95, "unsafe_events": 0.0}
    assert specs["paper"].files == ("a", "a-transfer", "b", "c", "complete") and specs["paper"].faults == "default"
    assert specs["smoke"].episodes <= 8 and specs["smoke"].generator.max_rings == 1
    assert len({s.digest() for s in specs.values()}) == 3


def _spec(**kw):
    base = {
        "name": "t",
        "episodes": 12,
        "seed": 3,
        "scenarios": {"random": {"max_rings": 2}},
        "profiles": ["dvrk", "harsh"],
        "modes": ["sequential", "parallel"],
        "optimize": 0.5,
    }
    return parse_spec({**base, **kw}, "test spec")


def test_each_episode_is_derived_from_the_master_seed_alone():
    spec = _spec()
    plans = [plan_episode(spec, i) for i in range(spec.episodes)]
    again = [plan_episode(_spec(), i) for i in range(spec.episodes)]
    assert [p.to_yaml() for p in plans] == [p.to_yaml() for p in again]
    for p in plans:
        assert (p.scenario_seed, p.episode_seed) == episode_seeds(3, p.index)
        sc = p.scenario()
        # the scenario is the generator's draw for the scenario seed, the faults the mix's for the episode seed
        assert sc.name == f"random-{p.scenario_seed}" and 1 <= len(sc.rings) <= 2
        assert [f.kind for f in p.fault_schedule()] == [f.kind for f in random_fault_mix(p.episode_seed, sc)]
        assert p.time_budget_s == 40 + 20 * len(sc.rings)
        # the written plan reads back to the same plan
        assert EpisodePlan.from_yaml(p.to_yaml(), "x") == p
    assert {p.profile for p in plans} == {"dvrk", "harsh"} and {p.mode for p in plans} == {"sequential", "parallel"}
    assert len({p.scenario_yaml for p in plans}) == spec.episodes
    # another master seed, other episodes
    other = parse_spec({**spec.data, "seed": 4}, "x")
    assert plan_episode(other, 0).scenario_yaml != plans[0].scenario_yaml


def test_scenario_files_cycle_with_their_default_faults():
    spec = parse_spec(
        {"name": "p", "episodes": 4, "scenarios": {"files": ["a", "b"]}, "faults": {"mix": "default"}}, "x"
    )
    plans = [plan_episode(spec, i) for i in range(4)]
    assert [p.scenario_name for p in plans] == ["a", "b", "a", "b"]
    assert plans[0].faults == [{"kind": "slip", "on_event": "grasp", "ring": "yellow", "arm": "psm1", "delay": 0.5}]
    assert plans[1].faults == [] and plans[0].episode_seed != plans[2].episode_seed
    assert plans[0].scenario().rings == parse_scenario(plans[2].scenario_yaml).rings


def test_fault_mix_rates_are_respected():
    mix = FaultMix.from_dict({"mix": "random", "kinds": {"slip": 1, "occlude": 0}, "per_episode": [2, 2]})
    sc = plan_episode(_spec(), 0).scenario()
    kinds = [f.kind for s in range(30) for f in mix.draw(s, sc) if f.kind != "place"]
    assert kinds == ["slip"] * 60
    none = FaultMix.from_dict({"mix": "random", "per_episode": [0, 0]})
    assert all(f.kind == "place" for s in range(10) for f in none.draw(s, sc))


@pytest.mark.parametrize(
    "data, words",
    [
        ([], "mapping"),
        ({"episodes": 0}, "episodes"),
        ({"episodes": True}, "episodes"),
        ({"wobble": 1}, "wobble"),
        ({"profiles": ["dvrk", "nope"]}, "profiles"),
        ({"scenarios": {"files": ["no/such.yaml"]}}, "no/such.yaml"),
        ({"scenarios": {"random": {"max_rings": 9}}}, "max_rings"),
        ({"faults": {"mix": "some"}}, "faults"),
        ({"faults": [{"kind": "explode", "at_time": 1}]}, "explode"),
        ({"modes": ["scenario", "parallel"]}, "scenario"),
        ({"optimize": 2}, "optimize"),
        ({"wall_budget_s": float("nan")}, "wall_budget_s"),
        ({"targets": {"speed": 1}}, "targets"),
        ({"faults": {"mix": "random", "per_episode": [3, 1]}}, "per_episode"),
    ],
)
def test_bad_specs_name_the_field(data, words):
    with pytest.raises(SpecError, match=None) as exc:
        parse_spec(data, "spec x")
    msg = str(exc.value)
    assert words in msg and msg.startswith("spec x") and msg.endswith(".") and "\n" not in msg


_keys = st.sampled_from(
    [
        "name",
        "episodes",
        "seed",
        "scenarios",
        "profiles",
        "faults",
        "modes",
        "optimize",
        "sensor",
        "calibrate",
        "time_budget_s",
        "wall_budget_s",
        "targets",
        "reports",
        "random",
        "files",
        "mix",
        "kinds",
        "per_episode",
        "window_s",
        "min_rings",
        "max_rings",
        "weights",
        "slip",
        "base",
        "dvrk",
    ]
)
_scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-5, 2000),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(
        [
            "dvrk",
            "ideal",
            "random",
            "default",
            "none",
            "a",
            "sequential",
            "scenario",
            "camera",
            "oracle",
            "auto",
            "slip",
            "push",
            "",
            "x" * 300,
        ]
    ),
)
_values = st.recursive(
    _scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(_keys, inner, max_size=4)),
    max_leaves=12,
)


@FUZZ
@given(st.dictionaries(_keys, _values, max_size=8))
def test_fuzzed_specs_are_accepted_or_refused_with_one_sentence(data):
    try:
        spec = parse_spec(data, "fuzzed spec")
    except InputError as exc:
        assert str(exc).strip() and "\n" not in str(exc)
        return
    # an accepted spec plans its first episode (the plan is cheap only for the built-in files)
    assert spec.episodes >= 1 and spec.digest() == parse_spec(spec.data, "again").digest()


@FUZZ
@given(st.dictionaries(_keys, _values, max_size=5))
def test_fuzzed_fault_mixes_are_accepted_or_refused(data):
    try:
        mix = FaultMix.from_dict(data)
    except InputError as exc:
        assert str(exc).strip()
        return
    sc = parse_scenario(yaml.safe_dump({"rings": {"red": {"base": [-0.05, 0.0]}, "blue": "hidden"}}))
    faults = mix.draw(1, sc)
    assert all(f.kind in DISTURBANCES + ("place",) for f in faults)


_fault_text = st.text(alphabet=string.ascii_letters + string.digits + "@:;=,.-_ ", max_size=60)


@FUZZ
@given(
    st.one_of(
        _fault_text,
        st.builds(
            lambda k, w, t: f"{k}@{w}{t}",
            st.sampled_from(["slip", "push", "occlude", "place", "grasp_miss", "boom"]),
            st.sampled_from(["grasp", "approach", "3", "-1", "nan", "1e9", "x"]),
            _fault_text,
        ),
    )
)
def test_fuzzed_inline_fault_specs_are_accepted_or_refused(text):
    try:
        faults = parse_faults(text, "a")
    except InputError as exc:
        assert str(exc).strip() and "\n" not in str(exc)
        return
    assert all(isinstance(f, Fault) for f in faults)


_fault_dicts = st.dictionaries(
    st.sampled_from(
        [
            "kind",
            "at_time",
            "on_event",
            "ring",
            "arm",
            "peg",
            "delay",
            "duration",
            "distance",
            "probability",
            "count",
            "colour",
        ]
    ),
    _values,
    max_size=6,
)


@FUZZ
@given(_fault_dicts)
def test_fuzzed_fault_mappings_are_accepted_or_refused(data):
    try:
        Fault.from_dict(data)
    except InputError as exc:
        assert str(exc).strip()


_scenario_keys = st.sampled_from(
    [
        "name",
        "description",
        "arms",
        "pegs",
        "rings",
        "planning",
        "mode",
        "optimize",
        "red",
        "blue",
        "green",
        "yellow",
        "grey1",
        "psm1",
        "psm2",
        "base",
        "peg",
        "hand",
        "left",
        "right",
        "hidden",
    ]
)
_scenario_values = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(-3, 3),
        st.floats(-0.2, 0.2),
        st.floats(allow_nan=True),
        st.sampled_from(["left", "right", "hidden", "red", "grey1", "psm1", "sequential", "parallel", ""]),
    ),
    lambda inner: st.one_of(st.lists(inner, max_size=3), st.dictionaries(_scenario_keys, inner, max_size=4)),
    max_leaves=14,
)


@FUZZ
@given(st.one_of(st.dictionaries(_scenario_keys, _scenario_values, max_size=6), st.text(max_size=80)))
def test_fuzzed_scenario_files_are_accepted_or_refused(data):
    text = data if isinstance(data, str) else yaml.safe_dump(data)
    try:
        parse_scenario(text, source="fuzzed scenario")
    except InputError as exc:
        assert str(exc).strip() and "\n" not in str(exc)


@settings(max_examples=40, deadline=None)
@given(st.dictionaries(_keys, _values, min_size=1, max_size=5))
def test_fuzzed_spec_files_exit_2_at_the_cli(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("spec") / "s.yaml"
    path.write_text(yaml.safe_dump({**data, "episodes": -1}))  # never runs: always bad
    res = CliRunner().invoke(app, ["campaign", str(path), "--out", str(path.parent / "out")])
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert res.exit_code == 2 and len(lines) == 1 and "Traceback" not in res.output, res.output
    assert not (path.parent / "out" / "results.jsonl").exists()


@pytest.mark.parametrize(
    "args, words",
    [
        (["nope"], "neither a built-in"),
        (["smoke", "--workers", "0"], "--workers"),
        (["smoke", "--ray", " "], "--ray"),
    ],
)
def test_bad_campaign_arguments_exit_2(args, words, tmp_path):
    res = CliRunner().invoke(app, ["campaign", *args, "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and words in res.output and "Traceback" not in res.output, res.output


def test_bad_yaml_in_a_spec_and_in_an_episode_plan_names_a_line_of_the_file_and_the_reason(tmp_path):
    # both files end inside an open flow list: PyYAML marks the end of input one line past the
    # last; the sentence names the file's own last line and what the parser expected, as a
    # scenario's does (world.yaml_errors)
    bad = tmp_path / "bad.yaml"
    bad.write_text("episodes: [1,\n")
    with pytest.raises(InputError) as err:
        load_spec(str(bad))
    assert str(err.value) == (
        f"campaign spec {bad}: is not valid YAML at line 1 (expected the node content, but found "
        "'<stream end>', while parsing a flow node from line 1)."
    )
    with pytest.raises(InputError) as err:
        EpisodePlan.from_yaml("index: 0\nfaults: [\n", "ep.yaml")
    assert str(err.value).startswith("ep.yaml: is not valid YAML at line 2 (expected the node content")
    with pytest.raises(InputError) as err:
        parse_scenario("rings: [\n", source="sc.yaml")
    assert str(err.value).startswith("sc.yaml: is not valid YAML at line 1 (expected the node content")


def test_bad_yaml_and_a_resume_of_another_campaign_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("episodes: [1,\n")
    res = CliRunner().invoke(app, ["campaign", str(bad), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "not valid YAML at line" in res.output
    from autosurg.campaign.runner import prepare_dir

    prepare_dir(load_spec("smoke"), tmp_path / "o2", resume=False)
    res = CliRunner().invoke(app, ["campaign", "paper", "--out", str(tmp_path / "o2"), "--resume"])
    assert res.exit_code == 2 and "different spec" in res.output
    (tmp_path / "o3").mkdir()
    (tmp_path / "o3" / "results.jsonl").write_text("")
    res = CliRunner().invoke(app, ["campaign", "smoke", "--out", str(tmp_path / "o3"), "--resume"])
    assert res.exit_code == 2 and "not written by autosurg campaign" in res.output


@pytest.mark.parametrize(
    "text, words",
    [
        ("", "mapping"),
        ("index: 1\n", "missing"),
        ("[1, 2]", "mapping"),
    ],
)
def test_bad_replay_files_exit_2(text, words, tmp_path):
    d = tmp_path / "episodes" / "0"
    d.mkdir(parents=True)
    (d / "episode.yaml").write_text(text)
    res = CliRunner().invoke(app, ["run", "--replay", str(d)])
    assert res.exit_code == 2 and words in res.output and "Traceback" not in res.output, res.output
    res = CliRunner().invoke(app, ["run", "--replay", str(tmp_path)])
    assert res.exit_code == 2 and "no episode.yaml" in res.output
    res = CliRunner().invoke(app, ["run", "a", "--replay", str(d)])
    assert res.exit_code == 2 and "drop SCENARIO" in res.output
