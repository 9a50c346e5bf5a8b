"""Capture time and physics speed of the simulator, error model on and off (issue 12).

Run from a worktree: ``PYTHONPATH=src python benchmarks/realism_speed.py [--base DIR]``.
Prints one JSON object: per configuration the median CPU time of ``SimCamera.capture()``
(``capture_cpu_ms``, process time, so other load on the host counts less than in wall time)
and the median wall time, over ``--frames`` frames of scenario ``c``; and the real-time factor
of 1 s of physics of the ``bench sim`` scene (scenario ``c``, both arms holding their homes,
four rings on the board), from wall time and from CPU time (``physics_cpu_realtime_factor``). With ``--base DIR`` (a checkout of the code before the error model),
the same figures are measured there in subprocesses interleaved with ours, so the ratios
compare runs on the same host load.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

os.environ.setdefault("MUJOCO_GL", "egl")


def measure(realism: str | None, frames: int, physics_runs: int) -> dict:
    from autosurg.sim import SimWorld
    from autosurg.world import load_scenario

    world = SimWorld(load_scenario("c"), seed=1, realism=realism)
    cam = world.camera()
    for _ in range(3):
        cam.capture()
    cpu, wall = [], []
    for _ in range(frames):
        t0, c0 = time.perf_counter(), time.process_time()
        cam.capture()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - t0)
    cam.close()
    rtf, rtf_cpu = [], []
    world.step(0.2)
    for _ in range(physics_runs):
        t0, c0 = time.perf_counter(), time.process_time()
        world.step(1.0)
        rtf_cpu.append(1.0 / (time.process_time() - c0))
        rtf.append(1.0 / (time.perf_counter() - t0))
    return {
        "capture_cpu_ms": 1e3 * statistics.median(cpu),
        "capture_wall_ms": 1e3 * statistics.median(wall),
        "physics_realtime_factor": statistics.median(rtf),
        "physics_cpu_realtime_factor": statistics.median(rtf_cpu),
        "backend": cam.backend,
        "pipeline": getattr(cam, "pipeline", "direct"),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--base", help="source tree of the code before the error model (its src/ is used)")
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--physics-runs", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--one", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one is not None:
        print(json.dumps(measure(None if args.one == "-" else args.one, args.frames, args.physics_runs)))
        return
    configs = [("base", "-")] if args.base else []
    configs += [("ideal", "ideal"), ("ideal-contact", "ideal-contact"), ("dvrk", "dvrk"), ("harsh", "harsh")]
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src")
    results: dict[str, list[dict]] = {name: [] for name, _ in configs}
    for _ in range(args.rounds):
        for name, realism in configs:
            src = os.path.join(args.base, "src") if name == "base" else here
            env = dict(os.environ, PYTHONPATH=src)
            out = subprocess.run(
                [
                    sys.executable,
                    os.path.abspath(__file__),
                    "--one",
                    realism,
                    "--frames",
                    str(args.frames),
                    "--physics-runs",
                    str(args.physics_runs),
                ],
                env=env,
                capture_output=True,
                text=True,
                check=True,
            )
            results[name].append(json.loads(out.stdout.strip().splitlines()[-1]))
    summary = {}
    for name, rows in results.items():
        keys = ("capture_cpu_ms", "capture_wall_ms", "physics_realtime_factor", "physics_cpu_realtime_factor")
        summary[name] = {k: statistics.median(r[k] for r in rows) for k in keys}
        summary[name].update(backend=rows[0]["backend"], pipeline=rows[0]["pipeline"])
    if "base" in summary:
        for name in summary:
            summary[name]["capture_cpu_vs_base"] = summary[name]["capture_cpu_ms"] / summary["base"]["capture_cpu_ms"]
            summary[name]["physics_cpu_vs_base"] = (
                summary[name]["physics_cpu_realtime_factor"] / summary["base"]["physics_cpu_realtime_factor"]
            )
    print(
        json.dumps(
            {"benchmark": "realism_speed", "rounds": args.rounds, "frames": args.frames, "results": summary}, indent=1
        )
    )


if __name__ == "__main__":
    main()
