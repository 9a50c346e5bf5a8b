"""Runtime failures: what goes wrong while an episode runs, as opposed to bad input.

A :class:`RunFailure` is not an :class:`autosurg.world.InputError`: the user's input was
fine, the job ran and could not go on (the camera gave no usable frame, perception saw two
rings on one peg, the episode's time budget ran out). The supervisor catches it, stops the
arms, writes the reason to the episode log and ends the episode as not successful; the CLI
then exits 1 with the reason, after writing the log and the report.
"""

from __future__ import annotations

from autosurg.world.errors import AutosurgError


class RunFailure(AutosurgError):
    """The episode cannot go on.

    Parameters
    ----------
    kind : short tag for the log: ``no_frame``, ``inconsistent_facts``, ``time_budget``, ...
    message : one sentence for the human supervisor

    ``stop`` is how the episode it ends stopped (``Outcome.stop``; a subclass names its own).
    """

    stop = "runtime_failure"

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind, self.message = kind, message


class BudgetExceeded(RunFailure):
    """The episode's time budget ran out (checked at every control cycle)."""

    stop = "time_budget"

    def __init__(self, budget_s: float) -> None:
        super().__init__("time_budget", f"the episode exceeded its {budget_s:g} s time budget.")


__all__ = ["BudgetExceeded", "RunFailure"]
