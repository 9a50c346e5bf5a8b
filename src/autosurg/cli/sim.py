"""``autosurg sim SCENARIO [--snapshot OUT.png] [--steps N] [--realism PROFILE] [--json]``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from autosurg.world import load_scenario

from ._common import EXIT_FAILED, fail, user_errors

#: Width (px) of the depth colour scale beside the depth image, ticks and labels included.
SCALE_WIDTH = 90


def snapshot_image(rgb: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """RGB, depth and the depth's colour scale side by side, shape (H, 2W + SCALE_WIDTH, 3)
    uint8 RGB; depth in a colour map over its valid range (black where there is no return),
    the scale ticked in millimetres along the optical axis."""
    import cv2
    import matplotlib

    valid = depth > 0
    lo, hi = (float(depth[valid].min()), float(depth[valid].max())) if valid.any() else (0.0, 1.0)
    norm = np.clip((depth - lo) / max(hi - lo, 1e-6), 0, 1)
    cmap = matplotlib.colormaps["viridis"]
    dimg = np.where(valid[..., None], cmap(norm)[..., :3] * 255, 0).astype(np.uint8)
    h = rgb.shape[0]
    scale = np.full((h, SCALE_WIDTH, 3), 255, np.uint8)
    top, bottom = 24, h - 12
    ramp = cmap(np.linspace(0.0, 1.0, bottom - top))[:, :3] * 255  # near (low) at the top
    scale[top:bottom, 6:22] = ramp[:, None, :].astype(np.uint8)
    font = cv2.FONT_HERSHEY_SIMPLEX
    for k in range(5):
        y = top + int(round(k / 4 * (bottom - top - 1)))
        cv2.line(scale, (22, y), (27, y), (0, 0, 0), 1)
        cv2.putText(scale, f"{(lo + k / 4 * (hi - lo)) * 1000:.0f}", (30, y + 4), font, 0.38, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(scale, "depth mm", (4, 14), font, 0.38, (0, 0, 0), 1, cv2.LINE_AA)
    out = np.concatenate([rgb, dimg, scale], axis=1)
    w = rgb.shape[1]
    for x, text in ((4, "colour"), (w + 4, "depth (black: no return)")):
        cv2.putText(out, text, (x, 14), font, 0.42, (0, 0, 0), 3, cv2.LINE_AA)
        cv2.putText(out, text, (x, 14), font, 0.42, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def register(app: typer.Typer) -> None:
    @app.command("sim")
    @user_errors
    def sim(
        scenario: str = typer.Argument(
            ..., metavar="SCENARIO", help="Built-in scenario name (a, b, c, complete, ...) or a YAML file."
        ),
        snapshot: Annotated[
            Path | None,
            typer.Option("--snapshot", metavar="OUT.png", help="Write the camera view (RGB | depth) to this PNG."),
        ] = None,
        steps: int | None = typer.Option(
            None,
            "--steps",
            metavar="N",
            min=0,
            help="Run this many 1 ms physics steps and report whether everything stays at rest.",
        ),
        seed: int = typer.Option(
            0, "--seed", metavar="N", help="Seed of the error model's draws and of the camera noise."
        ),
        realism: str = typer.Option(
            "dvrk",
            "--realism",
            metavar="PROFILE",
            help="Error model: ideal, ideal-contact, dvrk, harsh or a YAML file.",
        ),
        as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout and nothing else."),
    ) -> None:
        """Build the MuJoCo scene of a scenario: render the camera view and/or run physics."""
        if snapshot is None and steps is None:
            raise fail("give --snapshot OUT.png and/or --steps N.")
        if snapshot is not None and snapshot.suffix.lower() != ".png":
            raise fail(f"--snapshot {snapshot}: expected a .png file name.")
        if snapshot is not None and snapshot.exists() and snapshot.is_dir():
            raise fail(f"--snapshot {snapshot}: is a directory, expected a file path.")
        from autosurg.sim import SimWorld
        from autosurg.sim.realism import load_realism

        profile = load_realism(realism)
        scen = load_scenario(scenario)
        world = SimWorld(scen, seed=seed, realism=profile)
        out: dict = {"scenario": scen.name, "seed": seed, "realism": world.realism_report()}
        ok = True
        if steps is not None:
            start = {c: world.ring_transform(c)[:3, 3].copy() for c in scen.rings if world.ring_in_play(c)}
            pegs0 = {c: world.ring_peg(c) for c in start}
            n_ctrl = int(np.ceil(steps / world.substeps))
            max_speed = {c: 0.0 for c in start}
            for _ in range(n_ctrl):
                world.step(control_steps=1)
                for c in start:
                    max_speed[c] = max(max_speed[c], world.ring_velocity(c)[0])
            rings = {}
            for c, p0 in start.items():
                moved = float(np.linalg.norm(world.ring_transform(c)[:3, 3] - p0))
                still = (
                    moved < 0.001 and world.ring_peg(c) == pegs0[c] and (world.ring_holders(c) or world.ring_at_rest(c))
                )
                ok &= bool(still)
                rings[c] = {
                    "moved_mm": round(moved * 1000, 3),
                    "max_speed_mm_s": round(max_speed[c] * 1000, 3),
                    "peg": world.ring_peg(c),
                    "held_by": list(world.ring_holders(c)),
                    "at_rest": bool(still),
                }
            out.update({"simulated_s": round(world.time, 6), "at_rest": bool(ok), "rings": rings})
        if snapshot is not None:
            import cv2

            cam = world.camera()
            rgb, depth = cam.render()
            frame = cam.capture()
            if frame is not None:
                rgb, depth = frame.rgb, frame.depth
            snapshot.parent.mkdir(parents=True, exist_ok=True)
            if not cv2.imwrite(str(snapshot), cv2.cvtColor(snapshot_image(rgb, depth), cv2.COLOR_RGB2BGR)):
                raise fail(f"--snapshot {snapshot}: could not be written.")
            out.update({"snapshot": str(snapshot), "camera_backend": cam.backend, "camera_pipeline": cam.pipeline})
            cam.close()
        if as_json:
            print(json.dumps(out))
        else:
            print(f"error model {profile.name}: {profile.description}")
            if "snapshot" in out:
                print(
                    f"wrote {out['snapshot']} (RGB | depth, {out['camera_backend']} renderer, {out['camera_pipeline']} depth)"
                )
            if "rings" in out:
                print(f"scenario {scen.name}: {out['simulated_s']:.3f} s simulated")
                for c, r in out["rings"].items():
                    where = (
                        f"on peg {r['peg']}"
                        if r["peg"]
                        else ("held by " + ", ".join(r["held_by"]) if r["held_by"] else "on the board")
                    )
                    print(
                        f"  ring {c:<6} {where:<18} moved {r['moved_mm']:.3f} mm, max speed {r['max_speed_mm_s']:.2f} mm/s, {'at rest' if r['at_rest'] else 'NOT at rest'}"
                    )
                print("everything stays at rest" if ok else "something moved")
        if not ok:
            raise typer.Exit(EXIT_FAILED)
