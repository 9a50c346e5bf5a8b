"""``autosurg demos generate`` and ``autosurg learn``: demonstrations and the gesture library."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import numpy as np
import typer

from ._common import App, fail, user_errors

if TYPE_CHECKING:  # motion and matplotlib are imported when a command runs
    from matplotlib.figure import Figure

    from autosurg.motion import Demonstration, GestureLibrary


def register(app: typer.Typer) -> None:
    demos_app = App(help="Synthetic demonstrations of the peg-and-ring gestures.", no_args_is_help=True)
    app.add_typer(demos_app, name="demos")

    @demos_app.command("generate")
    @user_errors
    def generate(
        out: Annotated[
            Path, typer.Option("--out", metavar="DIR", help="Directory to write one file per execution into.")
        ],
        seed: int = typer.Option(
            0, "--seed", metavar="N", min=0, help="Seed of the generator (recorded in every file)."
        ),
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
            g = d.gesture or "unnamed"  # the generator names every gesture
            counts[g] = counts.get(g, 0) + 1
        summary = ", ".join(f"{n} {g}" for g, n in counts.items())
        typer.echo(f"wrote {len(demos)} demonstrations ({summary}) to {out} with seed {seed}")

    @app.command("learn")
    @user_errors
    def learn(
        folder: Annotated[
            Path, typer.Argument(metavar="FOLDER", help="Directory of demonstrations (as written by 'demos generate').")
        ],
        out: Annotated[Path, typer.Option("--out", metavar="FILE.npz", help="Gesture library file to write (.npz).")],
        plot: Annotated[
            Path | None,
            typer.Option(
                "--plot", metavar="FIG.png", help="Also draw raw, roto-dilated and learned trajectories (PNG)."
            ),
        ] = None,
        basis: str = typer.Option("mollifier", "--basis", metavar="BASIS", help="mollifier or gaussian."),
        rotation: str = typer.Option(
            "upright", "--rotation", metavar="ROTATION", help="upright (keeps world z up) or minimal (the paper's)."
        ),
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


def _angle_from_start_deg(q: np.ndarray) -> np.ndarray:
    """Rotation angle (n,) in degrees of each unit quaternion (n, 4, wxyz) from the first."""
    dots = np.abs(q @ q[0])
    return np.degrees(2 * np.arccos(np.clip(dots, -1.0, 1.0)))


def _plot(lib: GestureLibrary, demos: list[Demonstration], path: Path) -> None:
    """Write :func:`learning_figure` to ``path`` (PNG)."""
    import matplotlib.pyplot as plt

    fig = learning_figure(lib, demos)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def learning_figure(lib: GestureLibrary, demos: list[Demonstration]) -> Figure:
    """Paper Fig. 4 per gesture, and what a DMP reader checks besides the path.

    Per gesture, one row of four panels: the raw demonstrations (world frame, mm); the
    roto-dilated ones with the learned DMP (normalised, unitless); the orientation as the
    angle from the start pose against normalised time, demonstrations and the DMP replayed
    on the first demonstration's start and goal; the tool-tip speed against time (s), with
    the jaw angle of the demonstrations (the DMP does not drive the jaw: the supervisor opens
    and closes it between gestures).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from autosurg.motion.evaluation import DT, normalised_demonstration, normalised_rollout
    from autosurg.world import Pose

    names = lib.names()
    fig = plt.figure(figsize=(20, 4.4 * len(names)))
    for row, name in enumerate(names):
        group = [d for d in demos if d.gesture == name]
        colour = {d.name: "tab:blue" if d.meta.get("arm") == "psm1" else "tab:orange" for d in group}
        ax = fig.add_subplot(len(names), 4, 4 * row + 1, projection="3d")
        for d in group:
            ax.plot(*(d.position.T * 1000), color=colour[d.name], lw=0.6, alpha=0.6)
        ax.set_title(f"{name}: {len(group)} demonstrations\n(blue PSM1, orange PSM2; world frame)", fontsize=9)
        ax.set_xlabel("x (mm)"), ax.set_ylabel("y (mm)"), ax.set_zlabel("z (mm)")
        ax2 = fig.add_subplot(len(names), 4, 4 * row + 2, projection="3d")
        dmp = lib[name]
        for d in group:
            ax2.plot(*normalised_demonstration(d, dmp.config.rotation).T, color="0.5", lw=0.5, alpha=0.5)
        ax2.plot(*normalised_rollout(dmp).T, "r--", lw=2.0, label="learned DMP")
        ax2.set_title("roto-dilated: start at 0, goal at (1, 1, 1)", fontsize=9)
        ax2.set_xlabel("x / goal x"), ax2.set_ylabel("y / goal y"), ax2.set_zlabel("z / goal z")
        ax2.legend(loc="upper left", fontsize=7)
        ax3 = fig.add_subplot(len(names), 4, 4 * row + 3)
        for d in group:
            u = (d.timestamps - d.timestamps[0]) / d.duration
            ax3.plot(u, _angle_from_start_deg(d.quaternion), color=colour[d.name], lw=0.6, alpha=0.6)
        d0 = group[0]
        tr = dmp.open_loop(
            Pose(d0.position[0], d0.quaternion[0]),
            Pose(d0.position[-1], d0.quaternion[-1]),
            tau=d0.duration,
            dt=DT,
            duration=d0.duration,
        )
        if tr.quaternion is not None:
            ax3.plot(
                tr.t / d0.duration,
                _angle_from_start_deg(tr.quaternion),
                "r--",
                lw=1.6,
                label="DMP on the first demonstration's start and goal",
            )
            ax3.legend(fontsize=7)
        ax3.set_xlabel("normalised time t / duration")
        ax3.set_ylabel("rotation from the start pose (deg)")
        ax3.set_title("orientation", fontsize=9)
        ax4 = fig.add_subplot(len(names), 4, 4 * row + 4)
        for d in group:
            t = d.timestamps - d.timestamps[0]
            ax4.plot(
                t[1:],
                np.linalg.norm(np.diff(d.position, axis=0), axis=1) / np.diff(t) * 1000,
                color=colour[d.name],
                lw=0.6,
                alpha=0.6,
            )
        ax4.plot(tr.t[1:], np.linalg.norm(np.diff(tr.position, axis=0), axis=1) / np.diff(tr.t) * 1000, "r--", lw=1.6)
        ax4.set_xlabel("time (s)")
        ax4.set_ylabel("tool-tip speed (mm/s)")
        ax4.set_title(
            f"timing: mean duration {np.mean([d.duration for d in group]):.2f} s (DMP tau {dmp.duration:.2f} s)",
            fontsize=9,
        )
        # the jaw's mean over the demonstrations on normalised time (each one is noisy)
        mean_duration = float(np.mean([d.duration for d in group]))
        u = np.linspace(0.0, 1.0, 101)
        jaws = np.array([np.interp(u, (d.timestamps - d.timestamps[0]) / d.duration, np.degrees(d.jaw)) for d in group])
        jaw = ax4.twinx()
        jaw.plot(u * mean_duration, jaws.mean(axis=0), color="0.2", lw=1.2, ls=":")
        jaw.set_ylabel("jaw angle, mean of the demonstrations (deg, dotted)")
        jaw.set_ylim(-25.0, 85.0)  # the dVRK jaw's range, so sensor noise reads as noise
    fig.tight_layout()
    return fig
