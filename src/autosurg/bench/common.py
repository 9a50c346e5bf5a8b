"""Shared benchmark plumbing: robust timing, machine description, output formats."""

from __future__ import annotations

import json
import os
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table


def time_calls(fn: Callable[[], Any], repeat: int, warmup: int = 1) -> tuple[float, list[float], Any]:
    """Median wall time of ``fn()`` over ``repeat`` calls after ``warmup`` untimed calls.

    Returns
    -------
    median_s : float
    samples : list of float, seconds
    last : the last return value of ``fn`` (so callers can check what was timed)
    """
    last = None
    for _ in range(warmup):
        last = fn()
    samples = []
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        last = fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples), samples, last


def machine() -> dict[str, Any]:
    """CPU model, core count and Python version of this machine."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version()}


def report(
    name: str, rows: list[dict[str, Any]], console: Console, json_file: Path | None, columns: list[str] | None = None
) -> dict[str, Any]:
    """Print ``rows`` as a table and, with ``json_file``, write the DESIGN.md JSON document.

    ``columns`` picks the keys shown in the table (all keys by default); the JSON has them all.
    """
    doc = {"benchmark": name, "machine": machine(), "rows": rows}
    if columns is None:
        columns = []
        for row in rows:
            columns += [k for k in row if k not in columns]
    table = Table(title=f"autosurg bench {name}")
    for col in columns:
        table.add_column(col, justify="left" if col == "name" else "right")
    for row in rows:
        table.add_row(*(_fmt(row.get(c)) for c in columns))
    console.print(table)
    if json_file is not None:
        json_file.parent.mkdir(parents=True, exist_ok=True)
        json_file.write_text(json.dumps(doc, indent=2) + "\n")
    return doc


def _fmt(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        if value != 0 and (abs(value) < 1e-3 or abs(value) >= 1e4):
            return f"{value:.3e}"
        return f"{value:.4g}"
    return str(value)
