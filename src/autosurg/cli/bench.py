"""``autosurg bench NAME [--json FILE] [--repeat N]``."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console

from autosurg.bench import BENCHMARKS
from autosurg.bench.common import report

from ._common import fail, user_errors


def register(app: typer.Typer) -> None:
    @app.command("bench")
    @user_errors
    def bench(
        name: str = typer.Argument(..., help=f"Benchmark to run: {', '.join(BENCHMARKS)}."),
        json_file: Optional[Path] = typer.Option(None, "--json", help="Write the results as JSON to this file."),
        repeat: Optional[int] = typer.Option(None, "--repeat", min=1, help="Timed runs per row (default per benchmark, at least 10 where a run is short)."),
    ) -> None:
        """Run a benchmark, print its table and optionally write JSON (format of DESIGN.md)."""
        if name not in BENCHMARKS:
            raise fail(f"unknown benchmark {name!r}; expected one of {', '.join(BENCHMARKS)}.")
        if json_file is not None and json_file.exists() and json_file.is_dir():
            raise fail(f"--json {json_file}: is a directory, expected a file path.")
        try:
            module = importlib.import_module(BENCHMARKS[name])
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.startswith("autosurg.bench"):
                raise fail(f"benchmark {name!r} is not implemented yet.", 1) from None
            raise fail(f"benchmark {name!r} needs the optional package {exc.name!r}: pip install 'autosurg[bench]'.", 1) from None
        # a wide table even when piped to a file (rich assumes 80 columns then)
        console = Console(width=None if sys.stdout.isatty() else 200)
        rows = module.run(repeat=repeat, console=console)
        report(name, rows, console, json_file, getattr(module, "TABLE_COLUMNS", None))
