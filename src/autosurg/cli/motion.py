"""``autosurg demos generate`` and ``autosurg learn``: demonstrations and the gesture library."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import typer

from ._common import fail, user_errors


def register(app: typer.Typer) -> None:
    demos_app = typer.Typer(help="Synthetic demonstrations of the peg-and-ring gestures.", no_args_is_help=True)
    app.add_typer(demos_app, name="demos")

    @demos_app.command("generate")
    @user_errors
    def generate(
        out: Path = typer.Option(..., "--out", metavar="DIR", help="Directory to write one file per execution into."),
        seed: int = typer.Option(0, "--seed", metavar="N", min=0, help="Seed of the generator (recorded in every file)."),
        fmt: str = typer.Option("npz", "--format", metavar="FORMAT", help="npz or csv."),
    ) -> None:
        """Generate 3 users x 5 trials: 120 move_ring, 60 move_peg, 60 move_center executions."""
        from autosurg.motion import generate_demonstrations

        if fmt not in ("npz", "csv"):
            raise fail(f"--format: expected npz or csv, got {fmt!r}.")
        if out.exists() and not out.is_dir():
            raise fail(f"--out {out}: exists and is not a directory.")
        demos = generate_demonstrations(seed=seed, out=out, fmt=fmt)
        counts: dict[str, int] = {}
        for d in demos:
            counts[d.gesture] = counts.get(d.gesture, 0) + 1
        summary = ", ".join(f"{n} {g}" for g, n in counts.items())
        typer.echo(f"wrote {len(demos)} demonstrations ({summary}) to {out} with seed {seed}")

    @app.command("learn")
    @user_errors
    def learn(
        folder: Path = typer.Argument(..., metavar="FOLDER", help="Directory of demonstrations (as written by 'demos generate')."),
        out: Path = typer.Option(..., "--out", metavar="FILE.npz", help="Gesture library file to write (.npz)."),
        plot: Optional[Path] = typer.Option(None, "--plot", metavar="FIG.png", help="Also draw raw, roto-dilated and learned trajectories (PNG)."),
        basis: str = typer.Option("mollifier", "--basis", metavar="BASIS", help="mollifier or gaussian."),
        rotation: str = typer.Option("upright", "--rotation", metavar="ROTATION", help="upright (keeps world z up) or minimal (the paper's)."),
    ) -> None:
        """Learn one Cartesian DMP per gesture and save the library; print reproduction errors."""
        from autosurg.motion import DMPConfig, GestureLibrary, load_demonstrations
        from autosurg.motion.evaluation import reproduction_errors

        if not folder.is_dir():
            raise fail(f"{folder}: is not a directory of demonstrations.")
        if out.suffix != ".npz":
            raise fail(f"--out {out}: expected a .npz file name.")
        if plot is not None and plot.suffix.lower() != ".png":
            raise fail(f"--plot {plot}: expected a .png file name.")
        demos = load_demonstrations(folder)
        lib = GestureLibrary.from_demonstrations(demos, DMPConfig(basis=basis, rotation=rotation))
        for name in lib.names():
            group = [d for d in demos if d.gesture == name]
            err = reproduction_errors(lib[name], group)
            lib.info[name].update({k: float(v) for k, v in err.items()})
            typer.echo(
                f"{name}: {len(group)} demonstrations, mean duration {np.mean([d.duration for d in group]):.2f} s, "
                f"batch fit {err['batch_fit_error_mm']:.3f} mm, single-demo reproduction {err['reproduction_error_mm']:.3f} mm, "
                f"spread of the demonstrations about the DMP {err['demo_deviation_mm']:.2f} mm"
            )
        lib.save(out)
        typer.echo(f"wrote {out}")
        if plot is not None:
            _plot(lib, demos, plot)
            typer.echo(f"wrote {plot}")


def _plot(lib, demos, path: Path) -> None:
    """Paper Fig. 4 per gesture: raw demonstrations, roto-dilated ones, the learned DMP (red dashed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from autosurg.motion.evaluation import normalised_demonstration, normalised_rollout

    names = lib.names()
    fig = plt.figure(figsize=(10, 4.2 * len(names)))
    for row, name in enumerate(names):
        group = [d for d in demos if d.gesture == name]
        ax = fig.add_subplot(len(names), 2, 2 * row + 1, projection="3d")
        for d in group:
            colour = "tab:blue" if d.meta.get("arm") == "psm1" else "tab:orange"
            ax.plot(*(d.position.T * 1000), color=colour, lw=0.6, alpha=0.6)
        ax.set_title(f"{name}: {len(group)} demonstrations (blue PSM1, orange PSM2)")
        ax.set_xlabel("x [mm]"), ax.set_ylabel("y [mm]"), ax.set_zlabel("z [mm]")
        ax2 = fig.add_subplot(len(names), 2, 2 * row + 2, projection="3d")
        dmp = lib[name]
        for d in group:
            ax2.plot(*normalised_demonstration(d, dmp.config.rotation).T, color="0.5", lw=0.5, alpha=0.5)
        ax2.plot(*normalised_rollout(dmp).T, "r--", lw=2.0, label="learned DMP")
        ax2.set_title("roto-dilated to start at 0 and end at 1")
        ax2.legend(loc="upper left")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
