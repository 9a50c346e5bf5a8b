"""The episode log: one JSON object per line, written as the episode runs.

Every record has ``t`` (simulated seconds), ``wall`` (seconds since the episode started) and
``event``; the events are

``episode`` (scenario, mode, seed, faults, sensor, time budget), ``observation`` (what SA
noticed between plans: pegs perception did not find, a held ring seen away from the jaws,
facts that cannot all hold), ``sense`` (facts as ASP atoms, ring estimates), ``plan``
(version, status, horizon, actions, explanation, planning time), ``target``,
``action_start`` (atom, arm, step, why, and the action's own ``enabled_by`` / ``achieves`` /
``ends``) / ``action_end`` (stamped when the action ended: done, failed or stopped),
``failure`` (kind, action, sentence; runtime failures too), ``recovery`` (what was done, new
plan version), ``correction`` (:mod:`.corrections`: ``kind`` online or retry, arm, ring,
``measured`` and ``changed`` in mm and deg, a sentence), ``fault`` (a fault the simulator fired: only for the record, the supervisor
never reads it), ``supervisor_end`` (success, ``stop``, reason), ``result`` (the verdict of
the supervisor and of the ground truth), ``control`` (a person's request from the
console, :mod:`.control`: action, who, at_utc, detail).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np


def json_default(o: Any) -> Any:
    """JSON for the log's values: numpy scalars and arrays, sets (sorted), else their text."""
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (set, frozenset)):
        return sorted(o)
    return str(o)


class EpisodeLog:
    """Collects records in memory and appends them to ``path`` (JSON lines) when given."""

    def __init__(self, path: str | Path | None = None) -> None:
        self.records: list[dict[str, Any]] = []
        self.path = Path(path) if path is not None else None
        self._fh = None
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = self.path.open("w")
        self._wall0 = time.perf_counter()
        #: ``f(record)`` called after each record is written (the live console's event stream)
        self.listeners: list[Callable[[dict[str, Any]], None]] = []

    def write(self, event: str, t: float, **fields: Any) -> dict[str, Any]:
        rec = {"t": round(float(t), 4), "wall": round(time.perf_counter() - self._wall0, 4), "event": event}
        rec.update(fields)
        self.records.append(rec)
        if self._fh is not None:
            self._fh.write(json.dumps(rec, default=json_default) + "\n")
            self._fh.flush()
        for f in self.listeners:
            f(rec)
        return rec

    def events(self, kind: str) -> list[dict[str, Any]]:
        return [r for r in self.records if r["event"] == kind]

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def read_log(path: str | Path) -> list[dict[str, Any]]:
    """The records of an episode log file."""
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]


__all__ = ["EpisodeLog", "read_log"]
