"""The append-only results file of a campaign: ``DIR/results.jsonl``, one JSON line per
finished episode, each line written whole, flushed and fsynced before the next episode is
counted.

Only the campaign process writes it, so a kill at any moment (SIGKILL included) leaves
every line that was fsynced plus at most one partial last line. :meth:`ResultsStore.load`
keeps the complete lines, cuts the partial one off the file (its episode is then re-run)
and ignores a second line for an episode already recorded (the first one counts), so no
episode is lost and none is counted twice. Episodes that were running when the campaign was
killed have no line and are run again on ``--resume``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, overload

from autosurg.world import InputError

RESULTS_FILE = "results.jsonl"


class ResultsStore:
    """``path``: the JSON-lines file (created on the first :meth:`append`)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.records: dict[int, dict] = {}
        self.duplicates = 0
        self.truncated_bytes = 0

    def load(self) -> dict[int, dict]:
        """Read the file (module docstring) and return {episode index: record}.

        Raises
        ------
        InputError
            when a complete line in the middle is not a JSON record with an ``index``
            (the file was edited or is not a results file).
        """
        self.records, self.duplicates, self.truncated_bytes = {}, 0, 0
        if not self.path.exists():
            return self.records
        data = self.path.read_bytes()
        end = data.rfind(b"\n") + 1  # everything after the last newline is a partial line
        lines = data[:end].split(b"\n")[:-1]
        for n, line in enumerate(lines, 1):
            try:
                rec = json.loads(line)
            except (json.JSONDecodeError, UnicodeDecodeError):
                rec = None
            if not isinstance(rec, dict) or not isinstance(rec.get("index"), int):
                raise InputError(
                    f"results file {self.path}: line {n} is not an episode record; "
                    f"the file was changed by something other than autosurg campaign."
                )
            if rec["index"] in self.records:
                self.duplicates += 1
                continue
            self.records[rec["index"]] = rec
        if end < len(data):
            self.truncated_bytes = len(data) - end
            with open(self.path, "r+b") as f:
                f.truncate(end)
                f.flush()
                os.fsync(f.fileno())
        return self.records

    def append(self, record: dict) -> bool:
        """Append ``record`` (with an int ``index``) as one line, flushed and fsynced; False
        (nothing written) when that episode is already recorded."""
        index = record["index"]
        if index in self.records:
            self.duplicates += 1
            return False
        line = json.dumps(record, default=str, allow_nan=False, separators=(",", ":")) + "\n"
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            buf = line.encode()
            while buf:
                buf = buf[os.write(fd, buf) :]
            os.fsync(fd)
        finally:
            os.close(fd)
        self.records[index] = record
        return True


@overload
def clean_json(value: dict[str, Any]) -> dict[str, Any]: ...


@overload
def clean_json(value: object) -> object: ...


def clean_json(value: object) -> object:
    """``value`` with non-finite floats replaced by None (JSON has no NaN)."""
    import math

    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: clean_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [clean_json(v) for v in value]
    return value


__all__ = ["RESULTS_FILE", "ResultsStore", "clean_json"]
