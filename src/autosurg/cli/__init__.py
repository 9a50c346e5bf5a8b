"""The ``autosurg`` command line.

One thin module per subcommand; each exposes ``register(app)``. Exit codes: 0 success,
1 the job ran but did not succeed, 2 bad input (one sentence on stderr, no traceback).
"""

from __future__ import annotations

import importlib

from ._common import App

app = App(
    name="autosurg",
    help="Autonomous peg-and-ring on a simulated dVRK: ASP planning, DMP motion, situation awareness.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # Plain help, as click writes it: Rich's panels cut the options' help at 80 columns
    # (the faults example ended in "…") and showed <bool> beside flags that take no value.
    rich_markup_mode=None,
)

# Subcommand modules, registered in this order (their help lists them so).
_COMMAND_MODULES = [
    "autosurg.cli.plan",
    "autosurg.cli.check",
    "autosurg.cli.bench",
    "autosurg.cli.sim",
    "autosurg.cli.perceive",
    "autosurg.cli.motion",
    "autosurg.cli.run",
    "autosurg.cli.ros",
    "autosurg.cli.campaign",
    "autosurg.cli.console",
]

for _name in _COMMAND_MODULES:
    importlib.import_module(_name).register(app)


def main() -> None:
    """Console-script entry point."""
    app()
