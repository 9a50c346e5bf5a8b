"""``autosurg run SCENARIO [--mode sequential|parallel] [--optimize/--no-optimize] [--faults SPEC]
[--seed N] [--time-budget S] [--realism PROFILE] [--out DIR] [--oracle] [--json]``.

Runs the scenario end to end in simulation: camera frames through perception (or, with
``--oracle``, the simulator's ground truth), situation awareness, the ASP planner, learned
gestures, failure detection and re-planning. Writes ``DIR/episode.jsonl`` and a
self-contained ``DIR/report.html``, whatever the outcome. Exit 0 only if the supervisor
reports success and the simulator's ground truth agrees (every ring in play on the peg of
its colour, nobody holding it); 1 otherwise, the reason on stderr (also for a runtime
failure: no usable camera frame, inconsistent sensing, the time budget); 2 for bad input,
including an ``--out`` that is a file or cannot be created or written (checked before any
work). ``--faults`` takes ``none``, ``default``, a YAML/JSON file or an inline
``KIND@WHEN[:FIELD=VALUE,...]`` list separated by ``;`` (see :mod:`autosurg.execution.faultspec`).
``--realism`` selects the simulator's error model (``ideal``, ``ideal-contact``, ``dvrk``, the
default, ``harsh`` or a YAML file, :mod:`autosurg.sim.realism`); with any error the episode
calibrates the camera and the arms at start (:mod:`autosurg.execution.start_calibration`).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from autosurg.world import InputError

from ._common import EXIT_FAILED, fail, user_errors

if TYPE_CHECKING:  # the command imports the episode machinery only when it runs
    from autosurg.execution.episode import EpisodeResult
    from autosurg.world import Scenario


def register(app: typer.Typer) -> None:
    @app.command("run")
    @user_errors
    def run(
        scenario: str | None = typer.Argument(
            None,
            metavar="SCENARIO",
            help="Built-in scenario name (a, a-transfer, b, c, complete) or a YAML file; not with --replay.",
        ),
        mode: str | None = typer.Option(
            None, "--mode", metavar="MODE", help="sequential or parallel (default: the scenario's)."
        ),
        optimize: bool | None = typer.Option(
            None,
            "--optimize/--no-optimize",
            help="Among shortest plans, approach the closest ring first; default: the scenario's.",
        ),
        faults: str = typer.Option(
            "default",
            "--faults",
            metavar="SPEC",
            help="none, default (the built-in run's faults), a YAML or JSON file, or faults KIND@WHEN[:FIELD=VALUE,...] joined by ';', e.g. slip@grasp:delay=0.5;drop_frames@3:duration=1",
        ),
        seed: int = typer.Option(
            0, "--seed", metavar="N", min=0, help="Seed of faults, camera noise, perception and demonstrations."
        ),
        time_budget: float = typer.Option(
            400.0,
            "--time-budget",
            metavar="SECONDS",
            help="Simulated seconds for the whole episode (calibration, sensing, plans, recoveries).",
        ),
        realism: str = typer.Option(
            "dvrk",
            "--realism",
            metavar="PROFILE",
            help="Simulator error model: ideal, ideal-contact, dvrk, harsh or a YAML file; with errors the episode calibrates at start.",
        ),
        out: Annotated[
            Path | None,
            typer.Option(
                "--out", metavar="DIR", help="Directory for episode.jsonl and report.html (default out/run-SCENARIO)."
            ),
        ] = None,
        oracle: bool = typer.Option(
            False, "--oracle", help="Use the simulator's ground truth instead of the camera (debugging aid)."
        ),
        gestures: Annotated[
            Path | None,
            typer.Option(
                "--gestures",
                metavar="FILE",
                help="Gesture library (.npz, from 'autosurg learn') to execute; default: learned from the seeded synthetic demonstrations.",
            ),
        ] = None,
        as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout and nothing else."),
        ros: bool = typer.Option(
            False,
            "--ros",
            help="Drive whatever answers on the ROS 1 topics (a dVRK, or `autosurg sim-node`) at ROS_MASTER_URI instead of the in-process simulator.",
        ),
        camera_topics: str | None = typer.Option(
            None,
            "--camera-topics",
            metavar="TOPICS",
            help="With --ros: color=/TOPIC,depth=/TOPIC,info=/TOPIC (default realsense-ros's).",
        ),
        record: Annotated[
            Path | None,
            typer.Option("--record", metavar="FILE.bag", help="With --ros: write the run's topics to this bag file."),
        ] = None,
        stale_cycles: int = typer.Option(
            3,
            "--stale-cycles",
            metavar="N",
            min=1,
            help="With --ros: readings older than this many 10 ms cycles stop the arms.",
        ),
        calibrate: bool = typer.Option(
            True,
            "--calibrate/--no-calibrate",
            help="With --ros: calibrate the camera and the arms at start (the sim node's tools carry the targets when its profile has errors).",
        ),
        realtime: bool = typer.Option(
            False,
            "--realtime",
            help="With --ros: run the control loop at SCHED_FIFO priority 9 (perception stays at normal priority in its own process; needs CAP_SYS_NICE).",
        ),
        replay: Annotated[
            Path | None,
            typer.Option(
                "--replay",
                metavar="DIR",
                help="Run a campaign's episode again from its directory DIR/episodes/N (its episode.yaml); no SCENARIO or episode options then.",
            ),
        ] = None,
    ) -> None:
        """Run SCENARIO end to end in simulation and write its episode log and report."""
        if replay is not None:
            given = [
                n
                for n, v in (
                    ("SCENARIO", scenario),
                    ("--mode", mode),
                    ("--optimize", optimize),
                    ("--oracle", oracle or None),
                    ("--gestures", gestures),
                    ("--ros", ros or None),
                )
                if v is not None
            ]
            if given:
                raise fail(f"--replay takes the episode from its episode.yaml; drop {given[0]}.")
            _replay(replay, out, as_json)
            return
        if scenario is None:
            raise fail("run needs a SCENARIO (a built-in name or a YAML file), or --replay DIR/episodes/N.")
        from autosurg.world import load_scenario
        from autosurg.world.scenario import MODES

        if mode is not None and mode not in MODES:
            raise fail(f"--mode must be one of {', '.join(MODES)}, got {mode!r}.")
        if not (math.isfinite(time_budget) and time_budget > 0):
            raise fail(f"--time-budget must be a positive number of seconds, got {time_budget!r}.")
        sc = load_scenario(scenario)
        from autosurg.execution import SupervisorConfig, check_out_dir, parse_faults, run_episode

        schedule = parse_faults(faults, sc.name)
        from autosurg.sim.realism import load_realism

        profile = load_realism(realism)
        if gestures is not None:
            from autosurg.execution.episode import load_gestures

            try:
                load_gestures(gestures)  # refused before any simulation starts
            except InputError as exc:
                raise fail(f"--gestures: {exc}") from None
        out_dir = out if out is not None else Path("out") / f"run-{sc.name}"
        try:
            check_out_dir(out_dir)
        except InputError as exc:
            raise fail(f"--out: {exc}") from None
        if ros:
            result, doc = run_over_ros(
                sc,
                mode,
                optimize,
                seed,
                out_dir,
                time_budget,
                oracle,
                faults,
                camera_topics,
                record,
                stale_cycles,
                realtime,
                calibrate,
            )
        else:
            if camera_topics is not None or record is not None:
                raise fail("--camera-topics and --record need --ros.")
            result = run_episode(
                sc,
                mode=mode,
                optimize=optimize,
                faults=schedule,
                seed=seed,
                out_dir=out_dir,
                oracle=oracle,
                config=SupervisorConfig(time_budget=time_budget),
                realism=profile,
                gestures=gestures,
            )
            doc = result.summary()
        if as_json:
            print(json.dumps(doc, default=str))
        else:
            _print(result, doc)
        if not result.success and as_json:
            print(f"autosurg: {result.reason}", file=sys.stderr)
        if ros:
            # rospy's threads can keep a finished process alive (seen here: minutes after the
            # report was written); everything is written and flushed, so leave at once
            sys.stdout.flush()
            sys.stderr.flush()
            import os

            os._exit(0 if result.success else EXIT_FAILED)
        if not result.success:
            raise typer.Exit(EXIT_FAILED)


def run_over_ros(
    sc: Scenario,
    mode: str | None,
    optimize: bool | None,
    seed: int,
    out_dir: Path,
    time_budget: float,
    oracle: bool,
    faults: str,
    camera_topics: str | None,
    record: Path | None,
    stale_cycles: int,
    realtime: bool = False,
    calibrate: bool = True,
    on_supervisor: Any = None,
) -> tuple[EpisodeResult, dict]:
    """``--ros``: the ROS composition root (:func:`autosurg.execution.ros_episode.run_ros_episode`);
    ``on_supervisor`` as there (``autosurg console --ros`` hooks the console in)."""
    from autosurg.execution import SupervisorConfig
    from autosurg.execution.ros_episode import run_ros_episode

    from .ros import master_or_fail, parse_camera_topics, ros_or_fail

    if oracle:
        raise fail("--oracle needs the in-process simulator, not --ros.")
    if faults not in ("default", "none"):
        raise fail(
            "--faults with --ros: faults belong to the robot side (autosurg sim-node --faults, or its /sim/fault topic)."
        )
    topics = parse_camera_topics(camera_topics)
    if record is not None and (record.is_dir() or not record.parent.is_dir()):
        raise fail(f"--record: {record} is not a file in an existing directory.")
    ros_or_fail()
    master_or_fail()
    priority = "normal priority"
    if realtime:
        from autosurg.ros.clock import raise_priority

        priority = raise_priority(True, 9)
    result, timing = run_ros_episode(
        sc,
        mode=mode,
        optimize=optimize,
        seed=seed,
        out_dir=out_dir,
        config=SupervisorConfig(time_budget=time_budget),
        camera_topics=topics,
        record=record,
        stale_cycles=stale_cycles,
        calibrate=calibrate,
        on_supervisor=on_supervisor,
    )
    doc = result.summary()
    doc["transport"] = "ros1"
    doc["link_timing"] = timing | {"priority": priority}
    return result, doc


def _replay(episode_dir: Path, out: Path | None, as_json: bool) -> None:
    """``--replay DIR/episodes/N``: run the episode of its ``episode.yaml`` again and compare
    its trace with the campaign's record (DIR/results.jsonl), when there is one."""
    from autosurg.campaign.episodes import PLAN_FILE, EpisodePlan, run_plan
    from autosurg.campaign.store import RESULTS_FILE, ResultsStore
    from autosurg.execution import check_out_dir

    plan_file = episode_dir / PLAN_FILE
    if not plan_file.is_file():
        raise fail(f"--replay {episode_dir}: no {PLAN_FILE} there (expected a campaign's DIR/episodes/N).")
    try:
        text = plan_file.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise fail(f"--replay {plan_file}: cannot be read ({type(exc).__name__}).") from None
    plan = EpisodePlan.from_yaml(text, str(plan_file))
    out_dir = out if out is not None else episode_dir / "replay"
    try:
        check_out_dir(out_dir)
    except InputError as exc:
        raise fail(f"--out: {exc}") from None
    rec = {k: v for k, v in run_plan(plan, out_dir).items() if k != "_samples"}
    recorded = None
    results = episode_dir.parent.parent / RESULTS_FILE
    if results.is_file():
        try:
            recorded = ResultsStore(results).load().get(plan.index)
        except InputError:
            recorded = None
    same = None if recorded is None else recorded.get("trace_sha256") == rec["trace_sha256"]
    rec["replay_of"] = {
        "campaign": plan.campaign,
        "index": plan.index,
        "recorded": recorded is not None,
        "same_trace": same,
    }
    if as_json:
        print(json.dumps(rec, default=str))
    else:
        print(
            f"replay of campaign {plan.campaign} episode {plan.index} ({plan.scenario_name}, {plan.profile}, seed "
            f"{plan.episode_seed}): {'success' if rec['success'] else 'failed'}, task time {rec['task_time_s']} s; "
            + (
                "no recorded result to compare"
                if same is None
                else "same trace as recorded"
                if same
                else "DIFFERENT trace from the recorded run"
            )
            + f"; report {out_dir / 'report.html'}"
        )
    if not rec["success"]:
        print(f"autosurg: {rec['reason']}", file=sys.stderr)
        raise typer.Exit(EXIT_FAILED)


def _print(result: EpisodeResult, doc: dict) -> None:
    from rich.console import Console

    con = Console()
    o = result.outcome
    con.print(
        f"scenario {doc['scenario']} ({doc['mode']}), seed {doc['seed']}, sensor "
        f"{'oracle (ground truth)' if result.records and result.records[0].get('sensor') == 'oracle' else 'camera + perception'}"
    )
    for p in o.plans:
        if p["status"] == "plan" and not p["actions"]:
            what = "goal reached, nothing left to do"
        elif p["status"] == "plan":
            what = f"{len(p['actions'])} actions (horizon {p['horizon']})"
        else:
            what = f"no plan ({p['status']})"
        con.print(f"plan {p['version']} at {p['t']:.2f} s: {what}; {p.get('reason', '')}", highlight=False)
    for a in o.actions:
        if not a.helper:
            con.print(f"  {a.t0:7.2f}-{a.t1:7.2f} s  [{a.plan}:{a.step:>2}] {a.atom:<26} {a.status}", highlight=False)
    # padded: a failure that ended the episode has no recovery, the shorter list is meant
    for f, r in zip(o.failures, o.recoveries + [None] * len(o.failures), strict=False):
        con.print(f"failure at {f['time']:.2f} s in {f['action']}: {f['message']}" + (" -> re-planned" if r else ""))
    from autosurg.execution.fault_summary import fault_fates

    for fate in fault_fates(result.fault_log, o.failures, o.recoveries, result.records):
        con.print(fate.sentence(), highlight=False)
    if result.faults and not result.fault_log:
        con.print(f"{len(result.faults)} fault(s) scheduled, none triggered", highlight=False)
    s = doc["safety"]
    if "source" in s:  # over ROS: what the readings show
        con.print(
            f"safety ({s['source']}): closest tool tips {s['min_tip_distance_mm']} mm, "
            f"{s['joint_limit_violations']} readings outside the joint limits"
        )
    else:
        con.print(
            f"safety: closest tool tips {s['min_tip_distance_mm']:.1f} mm, {s['joint_limit_violations']} joint-limit violations, "
            f"{len(s['peg_contacts'])} tool-peg contacts"
        )
    lt = doc.get("link_timing")
    if lt:

        def fmt(d: dict | None) -> str:
            if d is None:
                return "n/a"
            return f"median {d['median_ms']:.2f} ms, p99 {d['p99_ms']:.2f} ms, max {d['max_ms']:.1f} ms"

        con.print(
            f"ROS link: control loop period {fmt(lt['loop_period'])}; command period {fmt(lt['command_period'])}; "
            f"reading->command {fmt(lt['reading_to_command'])}; reading transport {fmt(lt['reading_transport'])}"
        )
        if lt["stale_stop"]:
            con.print(
                f"stale-data stop: {lt['stale_stop']['reason']} ({lt['stale_stop']['stop_after_limit_ms']} ms after the limit)"
            )
    c = doc.get("calibration")
    if c is not None and c["accepted"]:
        cam = c.get("truth_camera_board_point_error_mm")
        con.print(
            f"calibration at start: {c['sim_time_s']:.1f} s simulated, residual {c['residual_rms_mm']:.2f} mm RMS, camera moved "
            f"{c['camera_moved_mm']:.1f} mm / {c['camera_turned_deg']:.2f} deg from the nominal pose"
            + (f" (ground truth: board-point error {cam['nominal']:.2f} -> {cam['calibrated']:.2f} mm)" if cam else "")
        )
    elif c is not None:
        con.print(f"calibration at start rejected: {c['reason']}")
    con.print(
        f"task time {doc['task_time_s']:.2f} s simulated, {doc['wall_s']:.1f} s wall; log {doc['log']}, report {doc['report']}"
    )
    con.print(
        f"supervisor: {'success' if o.success else 'not successful'} ({o.stop}); ground truth: "
        f"{'success' if result.ground_truth_success else 'not successful'}",
        highlight=False,
    )
    if result.success:
        con.print(f"[green]success[/green]: {result.reason}", highlight=False)
    else:
        print(f"autosurg: {result.reason}", file=sys.stderr)
