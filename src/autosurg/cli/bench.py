"""``autosurg bench NAME [--json FILE] [--repeat N]``; ``bench realism`` takes more options
(``--episodes``, ``--workers``, ``--profiles``, ``--seed``, ``--sweep/--no-sweep``, ``--plot``)."""

from __future__ import annotations

import importlib
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from autosurg.bench import BENCHMARKS
from autosurg.bench.common import report

from ._common import fail, user_errors


#: Options only ``bench realism`` takes, with their defaults (given to another benchmark:
#: exit 2).
@dataclass(frozen=True)
class RealismDefaults:
    """What ``autosurg bench realism`` runs when an option is not given."""

    episodes: int = 10
    workers: int = 2
    profiles: str = "ideal,dvrk,harsh"
    seed: int = 0
    sweep: bool = True


REALISM_DEFAULTS = RealismDefaults()


def register(app: typer.Typer) -> None:
    @app.command("bench")
    @user_errors
    def bench(
        name: str = typer.Argument(..., metavar="NAME", help=f"Benchmark to run: {', '.join(BENCHMARKS)}."),
        json_file: Annotated[
            Path | None, typer.Option("--json", metavar="FILE", help="Write the results as JSON to this file.")
        ] = None,
        repeat: int | None = typer.Option(
            None,
            "--repeat",
            metavar="N",
            help="Timed runs per row (default per benchmark, at least 10 where a run is short).",
        ),
        episodes: int | None = typer.Option(
            None,
            "--episodes",
            metavar="EPISODES",
            help="realism: random scenarios per profile and sweep level (default 10).",
        ),
        workers: int | None = typer.Option(
            None, "--workers", metavar="WORKERS", help="realism: worker processes (default 2)."
        ),
        profiles: str | None = typer.Option(
            None, "--profiles", metavar="PROFILES", help="realism: comma-separated profiles (default ideal,dvrk,harsh)."
        ),
        seed: int | None = typer.Option(
            None, "--seed", metavar="N", help="realism: seed of the scenario and episode seeds (default 0)."
        ),
        sweep: bool | None = typer.Option(
            None, "--sweep/--no-sweep", help="realism: run the dvrk tip-error sweep 0-5 mm (default on)."
        ),
        plot: Annotated[
            Path | None,
            typer.Option("--plot", metavar="FIG.png", help="realism: draw success against tip error to this PNG."),
        ] = None,
    ) -> None:
        """Run a benchmark, print its table and optionally write JSON (format of DESIGN.md)."""
        if name not in BENCHMARKS:
            raise fail(f"unknown benchmark {name!r}; expected one of {', '.join(BENCHMARKS)}.")
        if repeat is not None and repeat < 1:
            raise fail(f"--repeat must be at least 1, got {repeat}.")
        if json_file is not None and json_file.exists() and json_file.is_dir():
            raise fail(f"--json {json_file}: is a directory, expected a file path.")
        given = {
            k: v
            for k, v in dict(
                episodes=episodes, workers=workers, profiles=profiles, seed=seed, sweep=sweep, plot=plot
            ).items()
            if v is not None
        }
        if name != "realism" and given:
            raise fail(f"--{next(iter(given))} applies only to 'autosurg bench realism'.")
        # a wide table even when piped to a file (rich assumes 80 columns then)
        console = Console(width=None if sys.stdout.isatty() else 200)
        if name == "realism":
            if repeat is not None:
                raise fail("bench realism takes --episodes, not --repeat.")
            d = REALISM_DEFAULTS
            _realism(
                json_file,
                console,
                episodes=d.episodes if episodes is None else episodes,
                workers=d.workers if workers is None else workers,
                profiles=d.profiles if profiles is None else profiles,
                seed=d.seed if seed is None else seed,
                sweep=d.sweep if sweep is None else sweep,
                plot=plot,
            )
            return
        try:
            module = importlib.import_module(BENCHMARKS[name])
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.startswith("autosurg.bench"):
                raise fail(f"benchmark {name!r} is not implemented yet.", 1) from None
            raise fail(
                f"benchmark {name!r} needs the optional package {exc.name!r}: pip install 'autosurg[bench]'.", 1
            ) from None
        rows = module.run(repeat=repeat, console=console)
        report(name, rows, console, json_file, getattr(module, "TABLE_COLUMNS", None))


def _realism(
    json_file: Path | None,
    console: Console,
    episodes: int,
    workers: int,
    profiles: str,
    seed: int,
    sweep: bool,
    plot: Path | None,
) -> None:
    from autosurg.bench import realism

    names = realism.check_arguments(episodes, workers, profiles, json_file, plot)
    if plot is not None and not sweep:
        raise fail("--plot draws the tip-error sweep: drop --no-sweep or --plot.")
    rows, records = realism.benchmark(episodes, workers, names, seed, sweep, console)
    report("realism", rows, console, None, realism.TABLE_COLUMNS)
    for row in rows:
        for t in row.get("targets", []):
            console.print(
                f"{row['name']}: {t['target']}: measured {t['measured']} -> {'met' if t['met'] else 'NOT met'}"
                + (f" ({t['note']})" if t.get("note") else "")
            )
        for lv in row.get("levels", []):
            console.print(
                f"{row['name']}: tip {lv['tip_error_mm']:g} mm: success {lv['successes']}/{lv['episodes']}, "
                f"first grasp {lv['first_grasp_success_rate']}"
            )
    if json_file is not None:
        # the command as parsed (sys.argv is the caller's when the CLI is invoked in-process)
        argv = [
            "autosurg",
            "bench",
            "realism",
            "--episodes",
            str(episodes),
            "--workers",
            str(workers),
            "--profiles",
            ",".join(names),
            "--seed",
            str(seed),
            "--sweep" if sweep else "--no-sweep",
            "--json",
            str(json_file),
        ]
        doc = realism.document(rows, records, seed, argv + (["--plot", str(plot)] if plot is not None else []))
        json_file.parent.mkdir(parents=True, exist_ok=True)
        json_file.write_text(json.dumps(doc, indent=2) + "\n")
    if plot is not None:
        realism.plot_sweep(next(r for r in rows if r["name"] == "realism/tip-error-sweep"), plot)
