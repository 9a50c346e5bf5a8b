"""``autosurg bench realism``: the Wilson interval, the figures built from episode records,
the worker pool's crash and hang handling, the tip-error setting, the CLI's bad arguments and
one tiny real run with its JSON schema."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from autosurg.bench import realism
from autosurg.bench.realism_metrics import (
    TruthRecordingSensor,
    grasp_figures,
    profile_row,
    sweep_row,
    wilson_interval,
)
from autosurg.campaign import random_scenario
from autosurg.cli import app
from autosurg.sim.faults import KINDS
from autosurg.world import InputError


# Newcombe (1998), "Two-sided confidence intervals for the single proportion", Table I,
# method 3 (score interval without continuity correction)
@pytest.mark.parametrize(
    "k, n, lo, hi",
    [(81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0, 0.1611), (1, 29, 0.0061, 0.1718)],
)
def test_wilson_interval_matches_published_values(k: int, n: int, lo: float, hi: float) -> None:
    got = wilson_interval(k, n)
    assert got == pytest.approx((lo, hi), abs=1e-4)


def test_wilson_interval_edges() -> None:
    assert wilson_interval(0, 0) == (0.0, 1.0)
    lo, hi = wilson_interval(10, 10)
    assert hi == pytest.approx(1.0) and lo == pytest.approx(10 / (10 + 1.959963984540054**2))  # closed form at k = n
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


def _action(atom: str, status: str, t0: float, t1: float, helper: bool = False) -> dict[str, Any]:
    return {
        "plan": 1,
        "step": 1,
        "arm": atom[atom.index("(") + 1 :].split(",")[0],
        "atom": atom,
        "t0": t0,
        "t1": t1,
        "status": status,
        "why": "",
        "helper": helper,
    }


def test_first_grasp_per_ring_leaves_out_injected_misses() -> None:
    actions = [
        _action("move(psm1,ring,red)", "done", 0, 1),
        _action("grasp(psm1,ring,red)", "failed", 1, 2),
        _action("grasp(psm1,ring,red)", "done", 3, 4),
        _action("grasp(psm2,ring,red)", "done", 6, 7),
        _action("grasp(psm2,ring,blue)", "failed", 8, 9),
        _action("grasp(psm1,ring,green)", "stopped", 9, 9.5),
        _action("grasp(psm1,ring,green)", "done", 10, 11),
        _action("approach ring at hand-over (move(psm1,center))", "done", 5, 6, helper=True),
    ]
    log = [
        {"time": 8.5, "kind": "grasp_miss", "detail": "psm2 closed on ring blue but missed it", "fired": True},
        {"time": 1.5, "kind": "slip", "detail": "ring red slipped from psm1", "fired": True},
    ]
    g = grasp_figures(actions, log)
    assert g["first_grasps"] == {
        "red": {"arm": "psm1", "success": False, "injected_miss": False},
        "blue": {"arm": "psm2", "success": False, "injected_miss": True},
        "green": {"arm": "psm1", "success": True, "injected_miss": False},
    }
    # attempts: red x3, green x1 (the stopped one is no attempt; blue's was the fault's)
    assert (g["grasp_attempts"], g["grasp_successes"]) == (4, 3)


def _record(
    success: bool,
    per_ring: float | None,
    firsts: dict[str, dict[str, Any]],
    detections: tuple[int, int] = (10, 10),
    unsafe: int = 0,
    centre: tuple[float, ...] = (0.1, 0.2),
    wall: float = 5.0,
    group: str = "dvrk",
    tip: float | None = None,
) -> dict[str, Any]:
    return {
        "group": group,
        "index": 0,
        "profile": "dvrk",
        "tip_error_mm": tip,
        "success": success,
        "stop": "goal" if success else "no_plan",
        "error": None,
        "task_time_per_ring_s": per_ring,
        "first_grasps": firsts,
        "grasp_attempts": len(firsts),
        "grasp_successes": sum(f["success"] for f in firsts.values()),
        "replans": 0 if success else 2,
        "detection_trials": detections[0],
        "detections": detections[1],
        "false_detections": 0,
        "unsafe": {"peg_contacts": unsafe},
        "unsafe_events": unsafe,
        "safety": {"min_tip_distance_mm": 40.0},
        "wall_s": wall,
        "centre_error_mm": {"median": float(np.median(centre))},
        "normal_error_deg": {"median": 1.0},
        "_samples": {"centre_error_mm": list(centre), "normal_error_deg": [1.0] * len(centre)},
    }


def test_profile_row_from_synthetic_records() -> None:
    ok = {"success": True, "injected_miss": False}
    bad = {"success": False, "injected_miss": False}
    miss = {"success": False, "injected_miss": True}
    recs = [
        _record(True, 6.0, {"red": ok, "blue": ok}, centre=(0.1, 0.3)),
        _record(True, 9.0, {"red": ok}, detections=(10, 9), centre=(0.5,)),
        _record(True, 7.0, {"green": miss}, wall=7.0),
        _record(False, 30.0, {"red": bad}, unsafe=2, centre=(4.0, 5.0), wall=9.0),
    ]
    row = profile_row("dvrk", recs)
    assert row["name"] == "realism/dvrk" and row["runs"] == row["episodes"] == 4 and row["successes"] == 3
    assert row["success_rate"] == 0.75 and row["success_rate_ci95"] == pytest.approx(wilson_interval(3, 4), abs=1e-4)
    assert row["first_grasp_success_rate"] == 0.75 and row["first_grasp_rings"] == 4
    assert row["first_grasp_injected_misses"] == 1
    assert row["task_time_per_ring_s"] == 7.0  # successful episodes only: 6, 9, 7
    assert row["replans_per_episode"] == 0.5
    assert row["detection_rate"] == pytest.approx(39 / 40, abs=1e-4)
    assert row["centre_error_mm"] == pytest.approx(float(np.median([0.1, 0.3, 0.5, 0.1, 0.2, 4.0, 5.0])))
    assert row["unsafe_events"] == 2 and row["median_s"] == 6.0
    targets = {t["key"]: t for t in row["targets"]}
    assert not targets["success_rate"]["met"] and "40" in targets["success_rate"]["note"]
    assert not targets["first_grasp_success_rate"]["met"] and targets["centre_error_mm"]["met"]
    assert not targets["detection_rate"]["met"] and targets["task_time_per_ring_s"]["met"]
    assert not targets["unsafe_events"]["met"] and row["targets_met"] is False
    # ideal: 100 % and no unsafe event is met
    ideal = profile_row("ideal", [_record(True, 5.0, {"red": ok}) for _ in range(3)])
    assert ideal["targets_met"] and [t["key"] for t in ideal["targets"]] == ["success_rate", "unsafe_events"]


def test_sweep_row_reports_each_level() -> None:
    ok = {"success": True, "injected_miss": False}
    bad = {"success": False, "injected_miss": False}
    levels = {
        0.0: [_record(True, 6.0, {"red": ok}, group="sweep", tip=0.0)] * 2,
        5.0: [
            _record(False, None, {"red": bad}, group="sweep", tip=5.0),
            _record(True, 8.0, {"red": ok}, group="sweep", tip=5.0),
        ],
    }
    row = sweep_row("dvrk", levels)
    assert row["name"] == "realism/tip-error-sweep" and row["runs"] == 4
    assert [(lv["tip_error_mm"], lv["success_rate"], lv["first_grasp_success_rate"]) for lv in row["levels"]] == [
        (0.0, 1.0, 1.0),
        (5.0, 0.5, 0.5),
    ]


class _Sighting:
    def __init__(self, centre: Sequence[float], normal: Sequence[float]) -> None:
        self.centre, self.normal = np.asarray(centre, float), np.asarray(normal, float)


class _World:
    def __init__(self) -> None:
        self.T = {c: np.eye(4) for c in ("red", "green", "blue", "yellow")}
        self.T["red"][:3, 3] = [0.01, 0.02, 0.0]

    def ring_in_play(self, c: str) -> bool:
        return c != "yellow"

    def ring_in_view(self, c: str) -> bool:
        return c in ("red", "green")  # blue occluded, yellow parked

    def ring_holders(self, c: str) -> tuple[str, ...]:
        return ("psm1",) if c == "green" else ()

    def ring_transform(self, c: str) -> np.ndarray:
        return self.T[c]


class _Sensor:
    frames = 7

    def __init__(self, out: object) -> None:
        self.out = out

    def sense(self, t: float) -> object:
        return self.out


def test_truth_recording_sensor_compares_with_ground_truth() -> None:
    tilt = np.radians(3.0)
    sightings = {
        "red": _Sighting([0.011, 0.02, 0.0], [0, -np.sin(tilt), -np.cos(tilt)]),  # flipped normal
        "green": _Sighting([0, 0, 0.002], [0, 0, 1]),
        "blue": _Sighting([0, 0, 0], [0, 0, 1]),
        "yellow": None,
    }
    s = TruthRecordingSensor(_Sensor(sightings), _World())
    assert s.sense(0.0) is sightings and s.frames == 7  # passes through
    assert s.centre_errors_mm == pytest.approx([1.0, 2.0, 0.0])
    assert s.normal_errors_deg == pytest.approx([3.0, 0.0, 0.0])
    assert (s.detection_trials, s.detections, s.false_detections) == (1, 1, 1)  # red; blue seen while occluded
    s._sensor.out = None  # a dropped frame records nothing
    s.sense(0.1)
    assert s.detection_trials == 1 and len(s.centre_errors_mm) == 3


TWO_HIDDEN = """\
arms: {psm1: left, psm2: right}
rings:
  red: {base: [-0.045, -0.02]}
  blue: hidden
  yellow: hidden
planning: {mode: sequential, optimize: false}
"""


def test_fault_mix_is_seeded_and_brings_hidden_rings_in() -> None:
    from autosurg.world import parse_scenario

    # the mix reads only which rings are hidden; the generator's hidden pattern is covered
    # in test_campaign_generator
    scenarios = [
        parse_scenario(TWO_HIDDEN, source="two hidden"),
        parse_scenario(TWO_HIDDEN.replace("  blue: hidden\n  yellow: hidden\n", ""), source="none hidden"),
    ]
    kinds = set()
    for sc in scenarios:
        hidden = sorted(c for c, r in sc.rings.items() if r.hidden)
        for seed in range(40):
            mix = realism.random_fault_mix(seed, sc)
            assert mix == realism.random_fault_mix(seed, sc)
            assert sorted(f.ring for f in mix if f.kind == "place") == hidden
            assert all(2 <= f.at_time <= 10 for f in mix if f.kind == "place")
            others = [f for f in mix if f.kind != "place"]
            assert 1 <= len(others) <= 2 and all(f.kind in KINDS for f in others)
            kinds |= {f.kind for f in mix}
    assert kinds == set(KINDS)  # every kind the simulator has is drawn
    assert realism.random_fault_mix(0, scenarios[1]) != realism.random_fault_mix(1, scenarios[1])


def test_episode_seeds_are_recorded_and_distinct() -> None:
    seeds = [realism.episode_seeds(0, i) for i in range(50)]
    assert len({s for pair in seeds for s in pair}) == 100 and all(0 <= s < 2**31 for pair in seeds for s in pair)
    assert realism.episode_seeds(0, 3) == seeds[3] != realism.episode_seeds(1, 3)
    tasks = realism.plan_tasks(0, 2, ("ideal", "dvrk"), True)
    assert len(tasks) == 2 * 2 + 2 * len(realism.SWEEP_LEVELS_MM)
    assert {(t.index, t.scenario_seed) for t in tasks} == {(0, seeds[0][0]), (1, seeds[1][0])}  # paired scenarios


def test_with_tip_error_sets_the_drawn_tip_error() -> None:
    from autosurg.sim.errors import draw_errors
    from autosurg.sim.layout import SceneLayout
    from autosurg.sim.realism import DVRK, IDEAL, with_tip_error

    layout = SceneLayout()
    for level in (0.0, 2.0, 5.0):
        p = with_tip_error(DVRK, level)
        assert p.camera == DVRK.camera and p.kinematics.backlash_outer_deg == DVRK.kinematics.backlash_outer_deg
        for seed in range(2):
            for arm in draw_errors(p, layout, seed).arms.values():
                lo, med, hi = arm.static_tip_error
                if level == 0:
                    assert not np.any(arm.joint_offsets) and not np.any(arm.rcm_offset)
                else:
                    assert level - 0.75 - 1e-6 <= lo * 1e3 <= med * 1e3 <= hi * 1e3 <= level + 0.75 + 1e-6
    for bad in (-1.0, math.nan, 21.0):
        with pytest.raises(InputError):
            with_tip_error(DVRK, bad)
    with pytest.raises(InputError):
        with_tip_error(IDEAL, 2.0)  # no offsets to scale


def test_a_crashed_and_a_hung_episode_are_failed_episodes() -> None:
    crash = realism.EpisodeTask(0, "ideal", 0, 1, 1, "no-such-profile", None, 120.0)
    hang = realism.EpisodeTask(1, "ideal", 1, *realism.episode_seeds(0, 1), "ideal", None, 0.5)
    recs = realism.run_tasks([crash, hang], workers=1)
    assert recs[0]["error"].startswith("the episode crashed: InputError") and not recs[0]["success"]
    assert "wall-clock budget of 0.5 s" in recs[1]["error"] and not recs[1]["success"]
    assert [r["index"] for r in recs] == [0, 1]


@pytest.mark.parametrize(
    "args, words",
    [
        (["--episodes", "0"], "--episodes"),
        (["--workers", "0"], "--workers"),
        (["--profiles", "ideal,wobbly"], "wobbly"),
        (["--profiles", ","], "--profiles"),
        (["--json", "/proc/no/such/realism.json"], "--json"),
        (["--json", "afile/r.json"], "--json"),
        (["--json", "."], "directory"),
        (["--plot", "x.svg"], ".png"),
        (["--no-sweep", "--plot", "s.png"], "--plot"),
        (["--repeat", "3"], "--episodes"),
    ],
)
def test_bad_arguments_exit_2_with_one_sentence(
    args: list[str], words: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("")

    def must_not_run(*a: object, **k: object) -> None:
        raise AssertionError("the benchmark ran despite a bad argument")

    monkeypatch.setattr(realism, "benchmark", must_not_run)
    res = CliRunner().invoke(app, ["bench", "realism", *args])
    assert res.exit_code == 2, res.output
    lines = [line for line in res.output.splitlines() if line.strip()]
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in res.output


def test_realism_options_are_refused_by_other_benchmarks() -> None:
    res = CliRunner().invoke(app, ["bench", "sim", "--episodes", "3"])
    assert res.exit_code == 2 and "only to 'autosurg bench realism'" in res.output


def _one_ring_seed() -> int:
    """A --seed whose episode 0 is a one-ring scenario with that ring held (the shortest task)."""
    from autosurg.campaign import ring_patterns

    for seed in range(500):
        sc = random_scenario(realism.episode_seeds(seed, 0)[0])
        if list(ring_patterns(sc).values()) == ["hand"]:
            return seed
    raise AssertionError("no one-ring held-ring scenario among 500 seeds")


def test_one_real_episode_writes_the_json_document(tmp_path: Path) -> None:
    seed = _one_ring_seed()
    out = tmp_path / "r.json"
    res = CliRunner().invoke(
        app,
        [
            "bench",
            "realism",
            "--episodes",
            "1",
            "--profiles",
            "ideal",
            "--no-sweep",
            "--workers",
            "1",
            "--seed",
            str(seed),
            "--json",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    assert doc["benchmark"] == "realism" and set(doc["machine"]) == {"cpu", "cores", "python"}
    assert doc["seed"] == seed and doc["command"].startswith("autosurg bench realism --episodes 1 --workers 1")
    (row,) = doc["rows"]
    assert row["name"] == "realism/ideal" and row["runs"] == 1 and isinstance(row["median_s"], float)
    assert row["median_s"] > 0 and len(row["success_rate_ci95"]) == 2 and row["targets"]
    (ep,) = doc["episodes"]
    s_seed, e_seed = realism.episode_seeds(seed, 0)
    assert (ep["scenario_seed"], ep["episode_seed"]) == (s_seed, e_seed) and ep["error"] is None, ep["reason"]
    assert ep["scenario"] == random_scenario(s_seed).name and ep["faults"] and ep["realism"] == "ideal"
    assert "_samples" not in ep and ep["centre_error_mm"]["n"] > 0
    # the ideal world's perception: sub-millimetre against ground truth in every frame
    assert ep["centre_error_mm"]["p95"] < 1.0 and row["success_rate"] == float(ep["success"])


def test_plot_sweep_writes_a_png(tmp_path: Path) -> None:
    ok = {"success": True, "injected_miss": False}
    row = sweep_row("dvrk", {lv: [_record(lv < 3, 6.0, {"red": ok}, group="sweep", tip=lv)] for lv in (0.0, 2.5, 5.0)})
    out = tmp_path / "s.png"
    realism.plot_sweep(row, out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 5000
