"""``autosurg sim-node SCENARIO [--realism P] [--faults SPEC] [--seed N] [--camera-period S]
[--duration S] [--json]``: the simulator served as a dVRK (two PSMs, a RealSense) on the ROS 1
master of ``ROS_MASTER_URI`` (:mod:`autosurg.ros.sim_node`).

Runs until SIGINT/SIGTERM (or ``--duration`` s), then prints where the rings are (ground
truth; one JSON object with ``--json``). Exit 2 for bad input (scenario, profile, fault
SPEC, no ROS 1 packages), 1 when the ROS master cannot be reached.
"""

from __future__ import annotations

import json
import math
import signal

import typer

from ._common import EXIT_FAILED, fail, user_errors


def parse_camera_topics(spec: str | None) -> dict[str, str] | None:
    """``color=TOPIC,depth=TOPIC,info=TOPIC`` (any subset) -> dict; None for None.

    Raises
    ------
    typer.Exit
        (code 2) naming the part that is wrong.
    """
    if spec is None:
        return None
    out = {}
    for part in spec.split(","):
        key, eq, topic = part.strip().partition("=")
        if not eq or key not in ("color", "depth", "info") or not topic.startswith("/"):
            raise fail(
                f"--camera-topics: expected color=/TOPIC, depth=/TOPIC or info=/TOPIC separated by commas, got {part!r}."
            )
        out[key] = topic
    return out


def ros_or_fail() -> None:
    """Exit 2 with the reason when the ROS 1 Python packages cannot be imported."""
    from autosurg.ros import ros_available

    why = ros_available()
    if why:
        raise fail(why)


def master_or_fail() -> None:
    """Exit 1 when no ROS master answers at ``ROS_MASTER_URI``."""
    import os
    import xmlrpc.client

    uri = os.environ.get("ROS_MASTER_URI", "http://localhost:11311")
    try:
        xmlrpc.client.ServerProxy(uri).getSystemState("/autosurg")
    except OSError as exc:
        raise fail(
            f"no ROS master answers at ROS_MASTER_URI={uri} ({exc.strerror or exc}); start roscore first.", EXIT_FAILED
        ) from None


def register(app: typer.Typer) -> None:
    @app.command("sim-node")
    @user_errors
    def sim_node(
        scenario: str = typer.Argument(
            ..., metavar="SCENARIO", help="Built-in scenario name (a, b, c, complete, ...) or a YAML file."
        ),
        realism: str = typer.Option(
            "dvrk",
            "--realism",
            metavar="PROFILE",
            help="Simulator error model: ideal, ideal-contact, dvrk, harsh or a YAML file.",
        ),
        faults: str = typer.Option(
            "default",
            "--faults",
            metavar="SPEC",
            help="none, default (the scenario's), a YAML/JSON file or KIND@WHEN[:FIELD=VALUE,...];...",
        ),
        seed: int = typer.Option(
            0, "--seed", metavar="N", min=0, help="Seed of the error model, faults and camera noise."
        ),
        camera_period: float = typer.Option(
            0.1, "--camera-period", metavar="SECONDS", help="Seconds between camera frames (0: no camera)."
        ),
        camera_topics: str | None = typer.Option(
            None,
            "--camera-topics",
            metavar="TOPICS",
            help="color=/TOPIC,depth=/TOPIC,info=/TOPIC (default realsense-ros's).",
        ),
        duration: float | None = typer.Option(
            None, "--duration", metavar="SECONDS", help="Stop after this many seconds (default: until SIGINT/SIGTERM)."
        ),
        as_json: bool = typer.Option(False, "--json", help="Print the final ground truth as one JSON object."),
        realtime: bool = typer.Option(
            False,
            "--realtime",
            help="Run the physics and publishing loop at SCHED_FIFO priority 10, as a dVRK runs its control loop (needs CAP_SYS_NICE).",
        ),
    ) -> None:
        """Serve SCENARIO's simulated dVRK (two PSMs, a RealSense) over ROS 1 topics."""
        from autosurg.world import load_scenario

        if not (math.isfinite(camera_period) and camera_period >= 0):
            raise fail(f"--camera-period must be a non-negative number of seconds, got {camera_period!r}.")
        if duration is not None and not (math.isfinite(duration) and duration > 0):
            raise fail(f"--duration must be a positive number of seconds, got {duration!r}.")
        topics = parse_camera_topics(camera_topics)
        sc = load_scenario(scenario)
        from autosurg.execution import parse_faults
        from autosurg.sim import SimWorld
        from autosurg.sim.realism import load_realism

        schedule = parse_faults(faults, sc.name)
        profile = load_realism(realism)
        ros_or_fail()
        master_or_fail()
        from autosurg.ros import ros1_transport
        from autosurg.ros.sim_node import SimNode

        priority = "normal priority"
        if realtime:
            from autosurg.ros.clock import raise_priority

            priority = raise_priority(True)
        from autosurg.execution.start_calibration import needs_calibration

        # with an error model the tools carry the calibration targets, as in-process
        world = SimWorld(
            sc,
            faults=list(schedule),
            seed=seed,
            realism=profile,
            calibration_target="both" if needs_calibration(profile) else False,
        )
        node = SimNode(
            world,
            ros1_transport("autosurg_sim", anonymous=False),
            camera_period=camera_period,
            parse_faults=lambda spec: parse_faults(spec, sc.name),
            camera_topics=topics,
        )
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: node.stop())
        if not as_json:
            print(
                f"autosurg sim-node: serving scenario {sc.name} ({profile.name}) as /PSM1, /PSM2 and /camera ({priority})",
                flush=True,
            )
        node.run(duration)
        truth = node.ground_truth()
        if as_json:
            print(json.dumps(truth))
        else:
            for c, r in truth["rings"].items():
                print(
                    f"  {c}: {'on the ' + r['peg'] + ' peg' if r['peg'] else 'off the pegs'}"
                    + (f", held by {', '.join(r['held_by'])}" if r["held_by"] else "")
                )
            print(
                f"simulated {truth['time']:.2f} s, {node.ticks} ticks ({node.overruns} late), {node.frames} camera frames, "
                f"{node.ignored} goals ignored, longest gap between readings {node.max_gap * 1000:.1f} ms"
            )
