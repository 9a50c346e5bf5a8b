"""``autosurg check planner --cases N --seed S [--mode M] [--rings K] [--optimize O] [--timeout S] [--json]``."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING

import typer
from rich.console import Console

from ._common import EXIT_FAILED, App, fail, user_errors

if TYPE_CHECKING:  # imported when the command runs
    from autosurg.reasoning.differential import Report

MODES = {"sequential": ("sequential",), "parallel": ("parallel",), "both": ("sequential", "parallel")}
OPTIMIZE = ("both", "on", "off")


def register(app: typer.Typer) -> None:
    check = App(help="Check a module against an independent reference.", no_args_is_help=True)
    app.add_typer(check, name="check")

    @check.command("planner")
    @user_errors
    def planner(
        cases: int = typer.Option(
            200, "--cases", metavar="N", help="Random cases to generate (each planned in every mode)."
        ),
        seed: int = typer.Option(0, "--seed", metavar="N", help="Seed of the case generator."),
        mode: str = typer.Option("both", "--mode", metavar="MODE", help="sequential, parallel or both."),
        rings: int = typer.Option(
            3, "--rings", metavar="K", help="At most this many rings per case (1-4; 4 makes the search slow)."
        ),
        optimize: str = typer.Option(
            "both", "--optimize", metavar="OPTIMIZE", help="both (at random per case), on or off."
        ),
        timeout: float = typer.Option(
            20.0, "--timeout", metavar="SECONDS", help="Time budget of each planner call, seconds."
        ),
        as_json: bool = typer.Option(False, "--json", help="Print one JSON object and nothing else."),
        max_states: int = typer.Option(
            300_000, "--max-states", metavar="MAX_STATES", help="States the independent search may visit per case."
        ),
    ) -> None:
        """Compare the task planner with breadth-first search over the reference model on random
        sensed facts; print every disagreement as facts to paste into a test; exit 1 if any."""
        if cases < 1:
            raise fail(f"--cases must be at least 1, got {cases}.")
        if mode not in MODES:
            raise fail(f"--mode must be sequential, parallel or both, got {mode!r}.")
        if not 1 <= rings <= 4:
            raise fail(f"--rings must be 1 to 4, got {rings}.")
        if optimize not in OPTIMIZE:
            raise fail(f"--optimize must be both, on or off, got {optimize!r}.")
        if not (timeout > 0) or timeout == float("inf"):
            raise fail(f"--timeout must be a positive number of seconds, got {timeout!r}.")
        if max_states < 1:
            raise fail(f"--max-states must be at least 1, got {max_states!r}.")
        from autosurg.reasoning.differential import run

        console = Console(stderr=True, quiet=as_json)

        def progress(k: int, report: Report) -> None:
            if (k + 1) % 50 == 0 or k + 1 == cases:
                console.print(f"[dim]{k + 1}/{cases} cases, {len(report.disagreements)} disagreement(s)[/dim]")

        report = run(cases, seed, MODES[mode], rings, timeout, optimize, progress, max_states=max_states)
        if as_json:
            print(json.dumps(report.to_json() | {"mode": mode, "rings": rings, "optimize": optimize}))
        else:
            _print(report)
        if report.disagreements:
            raise typer.Exit(EXIT_FAILED)


def _print(report: Report) -> None:
    out = Console()
    out.print(
        f"[bold]check planner[/bold]: {report.cases} cases (seed {report.seed}), {report.checked} planner calls "
        f"compared, {report.skipped} skipped (search too large), {report.cost_unchecked} optimised without the "
        f"fewest inversions searched; {report.seconds:.0f} s"
    )
    out.print("outcomes: " + ", ".join(f"{k} {v}" for k, v in sorted(report.outcomes.items())))
    out.print("patterns: " + ", ".join(f"{k} {v}" for k, v in sorted(report.patterns.items())), highlight=False)
    if not report.disagreements:
        out.print("[green]no disagreement[/green]")
        return
    out.print(f"[red]{len(report.disagreements)} disagreement(s)[/red]:")
    for d in report.disagreements:
        out.print(f"  {d.kind}: {d.detail}", highlight=False)
        out.print(f"    {d.pasteable()}", highlight=False, soft_wrap=True)
