"""``autosurg console SCENARIO [--realism P] [--port N] [--approve] [--out DIR] ...`` and
``autosurg console --replay DIR``.

Serves the live supervisor console (:mod:`autosurg.console`) on 127.0.0.1 with a random
token in the URL (printed on stdout; opened in a browser where a display exists), then runs
the episode on the simulator while the page shows what the supervisor senses, plans and
does, and takes a person's pause, resume, abort, plan approval, single steps and injected
faults. Writes ``DIR/episode.jsonl`` (every control request in it, with who and when),
``DIR/frames.jsonl`` (the frames, for the replay) and ``DIR/report.html``. Exit codes as
``autosurg run``: 0 success, 1 not successful (an abort included), 2 bad input.

With ``--ros`` the supervisor drives whatever robot answers on the ROS master of
``ROS_MASTER_URI`` (``autosurg sim-node SCENARIO`` for the simulator), set up as
``autosurg run --ros`` sets it up (:func:`autosurg.execution.ros_episode.run_ros_episode`);
the page shows the same stream, and a fault injected from it goes to the sim node's
``/sim/fault`` topic.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Annotated, Any

import typer

from ._common import EXIT_FAILED, fail, user_errors


def register(app: typer.Typer) -> None:
    @app.command("console")
    @user_errors
    def console(
        scenario: str | None = typer.Argument(
            None, metavar="SCENARIO", help="Built-in scenario name or a YAML file (not with --replay)."
        ),
        realism: str | None = typer.Option(
            None,
            "--realism",
            metavar="PROFILE",
            help="Simulator error model: ideal, ideal-contact, dvrk (default), harsh or a YAML file (not with --ros: the sim node has its own).",
        ),
        ros: bool = typer.Option(
            False, "--ros", help="Drive the robot over ROS (ROS_MASTER_URI; autosurg sim-node for the simulator)."
        ),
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
            help="With --ros: calibrate the camera and the arms at start (as autosurg run --ros).",
        ),
        realtime: bool = typer.Option(
            False,
            "--realtime",
            help="With --ros: run the control loop at SCHED_FIFO priority 9, as autosurg run --ros --realtime.",
        ),
        port: int = typer.Option(
            0, "--port", metavar="N", min=0, max=65535, help="Port on 127.0.0.1 (default: a free one)."
        ),
        approve: bool = typer.Option(
            False, "--approve", help="Start in approve-each-plan mode (the page can switch it)."
        ),
        mode: str | None = typer.Option(
            None, "--mode", metavar="MODE", help="sequential or parallel (default: the scenario's)."
        ),
        faults: str = typer.Option(
            "none",
            "--faults",
            metavar="SPEC",
            help="Scheduled faults as for 'autosurg run' (default none: inject them from the page).",
        ),
        seed: int = typer.Option(
            0, "--seed", metavar="N", min=0, help="Seed of faults, camera noise, perception and demonstrations."
        ),
        out: Annotated[
            Path | None,
            typer.Option(
                "--out",
                metavar="DIR",
                help="Directory for episode.jsonl, frames.jsonl and report.html (default out/console-SCENARIO).",
            ),
        ] = None,
        oracle: bool = typer.Option(
            False, "--oracle", help="Use the simulator's ground truth instead of the camera (debugging aid)."
        ),
        linger: float = typer.Option(
            10.0, "--linger", metavar="SECONDS", help="Keep serving the final page this long after the episode ends."
        ),
        no_open: bool = typer.Option(False, "--no-open", help="Do not open a browser, even where a display exists."),
        replay: Annotated[
            Path | None,
            typer.Option(
                "--replay", metavar="DIR", help="Replay a recorded episode (DIR/episode.jsonl) instead of running one."
            ),
        ] = None,
        speed: float = typer.Option(1.0, "--speed", metavar="X", help="Replay speed (1: as recorded)."),
    ) -> None:
        """Serve the live supervisor console and run SCENARIO (or --replay DIR)."""
        if not (linger >= 0 and linger < 1e6):
            raise fail(f"--linger must be a number of seconds >= 0, got {linger!r}.")
        if replay is not None:
            if scenario is not None:
                raise fail("give either SCENARIO or --replay DIR, not both.")
            from autosurg.console.replay import Replay

            rep = Replay(replay, port, speed)
            _announce(rep.start(), no_open)
            try:
                rep.run()
                time.sleep(linger)
            finally:
                rep.close()
            return
        if scenario is None:
            raise fail("missing SCENARIO (a built-in name or a YAML file), or --replay DIR.")
        from autosurg.world import load_scenario
        from autosurg.world.scenario import MODES

        if mode is not None and mode not in MODES:
            raise fail(f"--mode must be one of {', '.join(MODES)}, got {mode!r}.")
        sc = load_scenario(scenario)
        from autosurg.execution import check_out_dir, parse_faults

        if not ros and (stale_cycles != 3 or not calibrate or realtime):
            raise fail("--stale-cycles, --no-calibrate and --realtime need --ros.")
        if ros and realism is not None:
            raise fail("--realism with --ros: the error model belongs to the robot side (autosurg sim-node --realism).")
        schedule = parse_faults(faults, sc.name)
        out_dir = out if out is not None else Path("out") / f"console-{sc.name}"
        try:
            check_out_dir(out_dir)
        except Exception as exc:  # InputError: one sentence
            raise fail(f"--out: {exc}") from None
        from autosurg.console import LiveConsole

        if ros:
            from autosurg.execution import SupervisorConfig

            from .run import run_over_ros

            live = LiveConsole(None, port, approve_plans=approve, out=out_dir)

            def run() -> object:
                result, _ = run_over_ros(
                    sc, mode, None, seed, out_dir, SupervisorConfig().time_budget, oracle, faults, None, None, stale_cycles,
                    realtime=realtime, calibrate=calibrate, on_supervisor=live.attach_ros,
                )  # fmt: skip
                return result
        else:
            from autosurg.execution.episode import prepare_episode
            from autosurg.sim.realism import load_realism

            episode = prepare_episode(
                sc, mode=mode, faults=schedule, seed=seed, out_dir=out_dir, oracle=oracle, realism=load_realism(realism or "dvrk")
            )  # fmt: skip
            live = LiveConsole(episode, port, approve_plans=approve)
            run = None  # type: ignore[assignment]
        try:
            _announce(live.start(), no_open)
        except OSError as exc:
            raise fail(f"--port {port}: cannot serve on 127.0.0.1 ({exc.strerror or exc}).") from None
        try:
            result: Any = live.run(run)
            print(f"{'success' if result.success else 'not successful'}: {result.reason}", flush=True)
            print(f"log {result.log_path}, report {result.report_path}", flush=True)
            time.sleep(linger)
        finally:
            live.close()
        if not result.success:
            print(f"autosurg: {result.reason}", file=sys.stderr)
        if ros:
            # as autosurg run --ros: rospy's threads can keep a finished process alive
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(0 if result.success else EXIT_FAILED)
        if not result.success:
            raise typer.Exit(EXIT_FAILED)


def _announce(url: str, no_open: bool) -> None:
    print(f"console: {url}", flush=True)
    if not no_open and (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        import webbrowser

        webbrowser.open(url)
