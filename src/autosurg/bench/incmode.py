"""Reference: clingo's standard incremental mode (``#include <incmode>.``) on the paper's domain.

This is how an ASP user runs a planning domain: the instance as facts, the domain, and
clingo's built-in incremental driver, which grounds ``base`` and ``check(0)``, then ``step(t)``
and ``check(t)`` for t = 1, 2, ..., releases ``query(t-1)``, makes ``query(t)`` true and
solves, until a horizon is satisfiable (``istop=SAT``; ``imax`` bounds it). It runs through
:func:`clingo.application.clingo_main` with an :class:`Application` that leaves ``main`` to
clingo, so the loop is clingo's own, not ours, in a child forked from this process for the
time budget (see :class:`IncmodeReference`).

The domain is the planner's ``domain.lp`` (read with
:func:`autosurg.reasoning.planner.encoding_text`, so the reference follows it) without our
pruning rules, remaining-action bound or lower bound; with ``optimize`` the preference
``optimize.lp`` is added. incmode knows the parts ``base``, ``step(t)`` and ``check(t)`` only,
so a thin wrapper (``incmode.lp``) renames the domain's ``state(t)`` part to ``check(t)``
(grounded for t = 0, 1, ... as ``state(t)`` must be) and ``optimize_step(t)`` to ``step(t)``,
on the parsed program; nothing else changes. Every object of the task is in the program (as in
the paper), the sensed facts, goals and the three executability constraints are facts.
The time taken, inside the child, covers reading the program files, parsing, grounding and
solving, not the fork; :meth:`IncmodeReference.parse_s` times the first part alone (``imax=0``).
"""

from __future__ import annotations

import json
import math
import os
import select
import signal
import sys
import tempfile
import time
from collections.abc import Callable
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import NamedTuple

from clingo import MessageCode, Model, ast
from clingo.application import Application, clingo_main

from autosurg.reasoning.explain import CONSTRAINTS
from autosurg.reasoning.planner import encoding_text, objects_program, sensed_externals
from autosurg.world import PEG_NAMES, RING_COLOURS, SensedFacts

#: parts of the domain renamed to the ones incmode grounds
PART_RENAMES = {"state": "check", "optimize_step": "step"}
MAX_HORIZON = 80
# clingo_main's exit code: bit 0 interrupted, 10 sat, 20 exhausted, >= 33 an error (its time
# limit too: "solving stopped by signal")
EXIT_INTERRUPTED, EXIT_ERROR = 1, 33


@lru_cache(maxsize=2)
def incmode_program(optimize: bool) -> str:
    """The wrapper, then the domain (and the preference) with its parts renamed for incmode."""
    names = ("domain.lp", "optimize.lp") if optimize else ("domain.lp",)
    statements: list[str] = []

    def rename(statement: ast.AST) -> None:
        if statement.ast_type == ast.ASTType.Program and statement.name in PART_RENAMES:
            statement = statement.update(name=PART_RENAMES[statement.name])
        statements.append(str(statement))

    ast.parse_string(encoding_text(names), rename)
    wrapper = (resources.files("autosurg.bench") / "incmode.lp").read_text()
    return wrapper + "\n" + "\n".join(statements) + "\n"


def instance_program(facts: SensedFacts, mode: str, optimize: bool) -> str:
    """Facts: every object, a goal per ring, the constraints on, the sensed facts (and the
    distances as ``farther/4`` when optimising, ``parallel`` in parallel mode)."""
    lines = [
        "#program base.",
        objects_program(RING_COLOURS, PEG_NAMES),
        " ".join(f"goal({ring})." for ring in RING_COLOURS),
        " ".join(f"enforce({name})." for name in CONSTRAINTS),
    ]
    lines += sorted(f"{sym}." for sym in sensed_externals(facts, mode == "parallel", optimize))
    return "\n".join(lines) + "\n"


class IncmodeRun(NamedTuple):
    """One run: shortest horizon (None: none found or out of time), wall time (s), and the
    number of inversions of the optimum (0 without ``optimize``; None without a plan)."""

    horizon: int | None
    elapsed_s: float
    cost: int | None


class _LeaveMainToClingo(Application):
    """clingo's application with its default main (the incmode loop); records the horizon."""

    program_name = "autosurg-incmode-reference"

    def __init__(self) -> None:
        self.horizon: int | None = None
        self.cost: list[int] = []
        self.messages: list[str] = []

    def print_model(self, model: Model, printer: Callable[[], None]) -> None:  # noqa: ARG002 - clingo's signature
        # called for every model printed: the last is the optimum when optimising
        queries = [sym.arguments[0].number for sym in model.symbols(shown=True) if sym.name == "query"]
        self.horizon = max(queries) if queries else None
        self.cost = list(model.cost)

    def logger(self, code: MessageCode, message: str) -> None:  # noqa: ARG002 - kept for an error report, not printed
        self.messages.append(message)


class IncmodeReference:
    """Run clingo's incremental mode on problems; program files live in a temporary folder.

    Each run is a child forked from this process (so it shares its loaded libraries and
    warm caches), timed inside the child around the clingo run alone, so the fork is not
    timed. The child is needed for the budget: clingo's application stops a run at its
    ``--time-limit`` with a signal, and after that its signal handling is left in a state in
    which a later run in the same process can end the process; a forked child takes that state
    with it. The parent kills a child that overruns the budget by more than ``GRACE_S``.
    """

    GRACE_S = 5.0

    def __init__(self) -> None:
        self._dir = tempfile.TemporaryDirectory(prefix="autosurg-incmode-")

    def close(self) -> None:
        self._dir.cleanup()

    def _files(self, facts: SensedFacts, mode: str, optimize: bool) -> list[str]:
        folder = Path(self._dir.name)
        domain = folder / f"domain{'_optimize' if optimize else ''}.lp"
        if not domain.exists():
            domain.write_text(incmode_program(optimize))
        instance = folder / "instance.lp"
        instance.write_text(instance_program(facts, mode, optimize))
        return [str(domain), str(instance)]

    def _run(self, files: list[str], options: list[str], budget: float) -> IncmodeRun:
        sys.stdout.flush()
        sys.stderr.flush()
        read_end, write_end = os.pipe()
        started = time.perf_counter()
        pid = os.fork()
        if pid == 0:  # the child: run clingo, report, leave without Python's clean-up
            try:
                os.close(read_end)
                try:
                    found = _run_clingo(files, options)
                except Exception as exc:  # noqa: BLE001 - reported to the parent, which raises it
                    found = {"error": f"{type(exc).__name__}: {exc}"}
                os.write(write_end, json.dumps(found).encode())
            finally:
                os._exit(0)
        os.close(write_end)
        try:
            report = _read_within(read_end, budget + self.GRACE_S)
        finally:
            os.close(read_end)
        if report is None:  # overran its budget
            os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        if report is None:
            return IncmodeRun(None, budget, None)
        if not report:  # clingo's application ended the child: it exits on a signal it cannot pass on
            if time.perf_counter() - started >= budget:
                return IncmodeRun(None, budget, None)
            raise RuntimeError("clingo's incremental mode ended its process without a result")
        found = json.loads(report)
        if "error" in found:
            raise RuntimeError(found["error"])
        return IncmodeRun(found["horizon"], found["elapsed_s"], found["cost"])

    def solve(
        self, facts: SensedFacts, mode: str, optimize: bool, timeout: float, max_horizon: int = MAX_HORIZON
    ) -> IncmodeRun:
        """The shortest horizon found by clingo's incremental mode (None when there is none up
        to ``max_horizon`` or the time ran out), the wall time of the whole clingo run and the
        optimum's cost; ``timeout`` (s, rounded up to whole seconds for clingo's
        ``--time-limit``) bounds it."""
        options = ["-c", f"imax={max_horizon + 1}", f"--time-limit={max(1, math.ceil(timeout))}"]
        options += ["--opt-mode=opt", "0"] if optimize else ["1"]
        return self._run(self._files(facts, mode, optimize), options, float(math.ceil(timeout)))

    def parse_s(self, facts: SensedFacts, mode: str, optimize: bool) -> float:
        """Wall time of the same clingo run with ``imax=0``: reading and parsing the program
        and the application's set-up, no grounding or solving."""
        return self._run(self._files(facts, mode, optimize), ["-c", "imax=0"], 60.0).elapsed_s


def _read_within(fd: int, seconds: float) -> bytes | None:
    """Everything written to the pipe ``fd`` until it closes, or None after ``seconds``."""
    deadline = time.perf_counter() + seconds
    chunks: list[bytes] = []
    while True:
        remaining = deadline - time.perf_counter()
        if remaining <= 0 or not select.select([fd], [], [], remaining)[0]:
            return None
        chunk = os.read(fd, 65536)
        if not chunk:
            return b"".join(chunks)
        chunks.append(chunk)


def _run_clingo(files: list[str], options: list[str]) -> dict:
    """In the child: clingo's application on ``files``, its output kept off our terminal;
    horizon (None: none or out of time), wall time of the run and cost, or an error."""
    app = _LeaveMainToClingo()
    with tempfile.TemporaryFile() as said:
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 1)  # clingo prints its result line on the C stdout
        os.dup2(said.fileno(), 2)
        t0 = time.perf_counter()
        code = clingo_main(app, files + ["-V0", "--warn=none"] + options)
        elapsed = time.perf_counter() - t0
        if code >= EXIT_ERROR:
            said.seek(0)
            notes = said.read().decode(errors="replace")
            if "stopped by signal" not in notes:  # its time limit is reported as an error too
                return {
                    "error": f"clingo's incremental mode failed (exit code {code}): "
                    f"{' '.join(app.messages + [notes]).strip()[-400:]}"
                }
            return {"horizon": None, "elapsed_s": elapsed, "cost": None}
    if code & EXIT_INTERRUPTED or app.horizon is None:
        return {"horizon": None, "elapsed_s": elapsed, "cost": None}
    return {"horizon": app.horizon, "elapsed_s": elapsed, "cost": app.cost[0] if app.cost else 0}
