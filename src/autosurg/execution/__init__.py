"""Execution: the supervisor that closes the loop sense -> plan -> act -> monitor -> recover.

* :mod:`.supervisor` — :class:`Supervisor` (the loop), :class:`SupervisorConfig`, :class:`Outcome`;
* :mod:`.executors` — per-cycle action executors (learned gestures, lines, jaw);
* :mod:`.sensing` — camera + perception sensor, ground-truth oracle;
* :mod:`.episode` — one simulated episode end to end, judged by ground truth, with safety;
* :mod:`.faultspec` — the ``--faults`` SPEC and the built-in runs' default faults;
* :mod:`.log`, :mod:`.report` — the JSON-lines episode log and the self-contained HTML report.

This is the only package that wires reasoning, motion, perception and awareness together.
"""

from .episode import EpisodeResult, gesture_library, judge, run_episode
from .faultspec import DEFAULT_FAULTS, default_faults, parse_faults
from .log import EpisodeLog, read_log
from .supervisor import Outcome, Supervisor, SupervisorConfig

__all__ = [
    "DEFAULT_FAULTS", "EpisodeLog", "EpisodeResult", "Outcome", "Supervisor", "SupervisorConfig", "default_faults",
    "gesture_library", "judge", "parse_faults", "read_log", "run_episode",
]
