"""Execution: the supervisor that closes the loop sense -> plan -> act -> monitor -> recover.

* :mod:`.supervisor` — :class:`Supervisor` (the loop);
* :mod:`.records` — :class:`SupervisorConfig`, :class:`Outcome`, action records and reasons;
* :mod:`.schedule` — when a planned action may start (the dependency rule);
* :mod:`.scheduler` — one plan run on the clock: actions by that rule, released arms going
  home in the background, the clearance between the arms' motions;
* :mod:`.actions` — planned actions turned into executors with their SA checks;
* :mod:`.executors` — per-cycle action executors (learned gestures, lines, jaw);
* :mod:`.timing` — how fast an arm's motions run (time laws from its speed limits);
* :mod:`.errors` — :class:`RunFailure`: what goes wrong while the job runs (not bad input);
* :mod:`.sensing` — camera + perception sensor, ground-truth oracle;
* :mod:`.episode` — one simulated episode end to end, judged by ground truth, with safety
  (:mod:`.monitor`) and where its time went (:mod:`.profile`);
* :mod:`.faultspec` — the ``--faults`` SPEC and the built-in runs' default faults;
* :mod:`.log`, :mod:`.report` — the JSON-lines episode log and the self-contained HTML report.

This is the only package that wires reasoning, motion, perception and awareness together.
"""

from .episode import Episode, EpisodeResult, check_out_dir, gesture_library, judge, prepare_episode, run_episode
from .errors import BudgetExceeded, RunFailure
from .faultspec import DEFAULT_FAULTS, default_faults, parse_faults
from .log import EpisodeLog, read_log
from .records import Outcome, SupervisorConfig, action_why
from .supervisor import Supervisor

__all__ = [
    "BudgetExceeded",
    "DEFAULT_FAULTS",
    "Episode",
    "EpisodeLog",
    "EpisodeResult",
    "Outcome",
    "RunFailure",
    "Supervisor",
    "SupervisorConfig",
    "action_why",
    "check_out_dir",
    "default_faults",
    "gesture_library",
    "judge",
    "parse_faults",
    "prepare_episode",
    "read_log",
    "run_episode",
]
