"""``autosurg campaign SPEC [--out DIR] [--workers K] [--ray ADDRESS] [--resume] [--json]``.

Runs a campaign (:mod:`autosurg.campaign`): SPEC is a built-in (``smoke``, ``paper``,
``robustness``) or a YAML file. Episodes run in a local process pool (``--workers``, default
the CPUs) or, with ``--ray ADDRESS``, as Ray tasks on an existing cluster. Results are
appended to ``DIR/results.jsonl`` as each episode finishes; a killed campaign continues with
``--resume``. A progress bar (stderr) shows the episodes done, the success so far and the
ETA. At the end ``DIR/summary.json`` and ``DIR/report.html`` are written.

Exit 0 when every episode ran and the spec's targets (if any) are met; 1 when the campaign
ran but a target was missed or an episode crashed or overran its wall budget; 2 for bad
input (spec, options, an ``--out`` that holds another campaign), one sentence, no traceback.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from ._common import EXIT_FAILED, fail, user_errors


def register(app: typer.Typer) -> None:
    @app.command("campaign")
    @user_errors
    def campaign(
        spec: str = typer.Argument(..., metavar="SPEC", help="Campaign spec: smoke, paper, robustness or a YAML file."),
        out: Annotated[
            Path | None, typer.Option("--out", metavar="DIR", help="Campaign directory (default out/campaign-NAME).")
        ] = None,
        workers: int | None = typer.Option(
            None,
            "--workers",
            metavar="K",
            help="Local worker processes (default: the CPUs); with --ray, tasks in flight (default: the cluster's CPUs).",
        ),
        ray_address: str | None = typer.Option(
            None,
            "--ray",
            metavar="ADDRESS",
            help="Run the episodes as Ray tasks on the cluster at this address (e.g. 127.0.0.1:6379 or auto).",
        ),
        resume: bool = typer.Option(
            False, "--resume", help="Continue the campaign in --out: run only the episodes it has no result for."
        ),
        as_json: bool = typer.Option(
            False, "--json", help="Print the summary as one JSON object on stdout and nothing else."
        ),
    ) -> None:
        """Run many randomised episodes and write their results, summary.json and report.html."""
        from autosurg.campaign import load_spec, run_campaign

        if workers is not None and workers < 1:
            raise fail(f"--workers must be at least 1, got {workers}.")
        if ray_address is not None and not ray_address.strip():
            raise fail("--ray needs a cluster address, e.g. 127.0.0.1:6379 or auto.")
        sp = load_spec(spec)
        out_dir = out if out is not None else Path("out") / f"campaign-{sp.name}"
        argv = (
            ["autosurg", "campaign", spec, "--out", str(out_dir)]
            + (["--workers", str(workers)] if workers else [])
            + (["--ray", ray_address] if ray_address else [])
            + (["--resume"] if resume else [])
        )
        with _Progress(sp.name, sp.episodes) as bar:
            summary = run_campaign(
                sp, out_dir, workers=workers, ray_address=ray_address, resume=resume, progress=bar.update, argv=argv
            )
        if as_json:
            print(json.dumps(summary))
        else:
            _print(summary, out_dir)
        if summary["errors"] or not summary["targets_met"]:
            raise typer.Exit(EXIT_FAILED)


class _Progress:
    """A rich progress bar on stderr: episodes done, success so far, ETA."""

    def __init__(self, name: str, total: int) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.console = Console(stderr=True)
        self.progress = Progress(
            TextColumn(f"campaign {name}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[ok]}"),
            TextColumn("elapsed"),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=self.console,
            transient=False,
        )
        self.task = self.progress.add_task("episodes", total=total, ok="success -")
        self.started = False
        self.t0 = time.perf_counter()

    def __enter__(self) -> _Progress:
        self.progress.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.progress.stop()

    def update(self, rec: dict, done: int, total: int, ok: int) -> None:
        self.progress.update(self.task, completed=done, ok=f"success {ok}/{done} ({100 * ok / done:.0f} %)")
        if not rec["success"]:
            self.progress.console.print(
                f"episode {rec['index']} failed ({rec.get('stop')}): {str(rec.get('reason'))[:200]}", highlight=False
            )
        if not self.console.is_terminal:
            # a plain line per episode when stderr is a file (no live bar there)
            self.progress.console.print(
                f"[{done}/{total}] episode {rec['index']}: {'success' if rec['success'] else 'failed'}, "
                f"success so far {ok}/{done}",
                highlight=False,
            )


def _print(s: dict, out: Path) -> None:
    iv = s["success_interval"]
    print(
        f"campaign {s['campaign']}: {s['succeeded']}/{s['episodes']} episodes succeeded "
        f"({100 * (s['success_rate'] or 0):.1f} %, Wilson 95 % interval {100 * iv[0]:.1f}-{100 * iv[1]:.1f} %), "
        f"{s['unsafe_events']} unsafe events, {s['replans_per_episode']} re-plans per episode"
    )
    for t in s["targets"]:
        print(
            f"target {t['key']} {t['op']} {t['value']}: measured {t['measured']} -> {'met' if t['met'] else 'NOT met'}"
        )
    for m in s["failure_modes"]:
        print(f"  {m['count']} x {m['reason'][:160]} (episodes {', '.join(map(str, m['episodes'][:10]))})")
    print(f"results {out / 'results.jsonl'}, summary {out / 'summary.json'}, report {out / 'report.html'}")
    if not s["complete"]:
        print(
            f"autosurg: the campaign is incomplete ({s['episodes']} of {s['planned_episodes']} episodes).",
            file=sys.stderr,
        )
