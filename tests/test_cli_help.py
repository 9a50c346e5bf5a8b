"""Every command's help reads right in an 80-column terminal."""

from __future__ import annotations

import pytest
import typer
from typer.testing import CliRunner

from autosurg.cli import app


def _commands(group: object, path: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    out = [path]
    if hasattr(group, "commands"):  # typer's groups are not click.Group subclasses
        for name, sub in group.commands.items():
            out += _commands(sub, (*path, name))
    return out


COMMANDS = _commands(typer.main.get_command(app))


@pytest.mark.parametrize("path", COMMANDS, ids=lambda p: " ".join(p) or "autosurg")
def test_help_fits_80_columns_and_shows_no_value_for_flags(path):
    res = CliRunner().invoke(app, [*path, "--help"], env={"COLUMNS": "80"}, terminal_width=80)
    assert res.exit_code == 0, res.output
    text = res.output
    assert all(len(line) <= 80 for line in text.splitlines()), max(text.splitlines(), key=len)
    assert "<bool>" not in text and "…" not in text  # a flag takes no value; nothing is cut off
    # the usage line names arguments as POSIX usage does: SCENARIO, [SCENARIO] when optional
    usage = next(line for line in text.splitlines() if line.startswith("Usage:"))
    assert "{" not in usage and "[[" not in usage, usage


def test_every_subcommand_is_covered():
    assert {p[0] for p in COMMANDS if p} >= {"plan", "run", "sim", "perceive", "bench", "check", "learn", "demos"}
