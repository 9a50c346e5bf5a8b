"""``autosurg plan SCENARIO [--mode sequential|parallel] [--optimize] [--timeout S] [--json]``."""

from __future__ import annotations

import json

import typer
from rich.console import Console
from rich.table import Table

from autosurg.awareness import facts_from_scenario
from autosurg.reasoning import PlanResult, TaskPlanner
from autosurg.world import load_scenario
from autosurg.world.scenario import MODES

from ._common import EXIT_FAILED, fail, user_errors


def register(app: typer.Typer) -> None:
    @app.command("plan")
    @user_errors
    def plan(
        scenario: str = typer.Argument(
            ..., metavar="SCENARIO", help="Built-in scenario name (a, a-transfer, b, c, complete) or a YAML file."
        ),
        mode: str | None = typer.Option(
            None,
            "--mode",
            metavar="MODE",
            help="sequential (one action per step) or parallel (one per arm); default: the scenario's.",
        ),
        optimize: bool | None = typer.Option(
            None,
            "--optimize/--no-optimize",
            help="Among shortest plans, approach the closest ring first; default: the scenario's.",
        ),
        timeout: float = typer.Option(10.0, "--timeout", metavar="SECONDS", help="Time budget in seconds."),
        as_json: bool = typer.Option(False, "--json", help="Print one JSON object and nothing else."),
    ) -> None:
        """Plan a scenario with the ASP task planner and explain the plan."""
        if mode is not None and mode not in MODES:
            raise fail(f"--mode must be {' or '.join(MODES)}, got {mode!r}.")
        if not (timeout > 0) or timeout != timeout or timeout == float("inf"):
            raise fail(f"--timeout must be a positive number of seconds, got {timeout!r}.")
        spec = load_scenario(scenario)
        facts = facts_from_scenario(spec)
        result = TaskPlanner(timeout=timeout).plan(
            facts, mode or spec.mode, spec.optimize if optimize is None else optimize
        )
        hidden = [c for c, r in spec.rings.items() if r.hidden]
        notes = [f"ring {c} is hidden: it is not part of the plan until it is seen" for c in hidden]
        if as_json:
            print(
                json.dumps(
                    {
                        "scenario": spec.name,
                        "mode": mode or spec.mode,
                        "optimize": spec.optimize if optimize is None else optimize,
                        "facts": facts.to_atoms(),
                        "notes": notes,
                        **result.to_json(),
                    }
                )
            )
        else:
            _print_plan(spec.name, facts.to_atoms(), result, mode or spec.mode, notes)
        if result.status != "plan":
            raise typer.Exit(EXIT_FAILED)


def _print_plan(name: str, atoms: list[str], result: PlanResult, mode: str, notes: list[str]) -> None:
    console = Console()
    console.print(f"[bold]Scenario {name}[/bold] ({mode}); sensed facts:")
    console.print("  " + ", ".join(atoms))
    for note in notes:
        console.print(f"  note: {note}", highlight=False)
    if result.actions:
        table = Table(title=f"Plan: {len(result.actions)} actions in {result.horizon} steps")
        for col in ("step", "arm", "action", "effects"):
            table.add_column(col)
        for a in result.actions:
            # a release or an extraction only ends facts: "no longer" says which
            effects = [*a.achieves, *(f"no longer {x}" for x in a.ends)]
            table.add_row(str(a.step), a.arm, a.atom, ", ".join(effects))
        console.print(table)
    console.print(
        f"[bold]Status:[/bold] {result.status}; horizon {result.horizon}; "
        f"proven shortest: {'yes' if result.optimal else 'no'}"
    )
    console.print("[bold]Explanation:[/bold]")
    for line in result.explanation:
        console.print(f"  {line}", highlight=False)
    t = result.times
    console.print(
        f"Times: ground {t['ground_s'] * 1e3:.1f} ms, solve {t['solve_s'] * 1e3:.1f} ms, total {t['total_s'] * 1e3:.1f} ms"
    )
