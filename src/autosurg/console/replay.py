"""Replay a recorded episode in the console: ``autosurg console --replay DIR``.

The records of ``DIR/episode.jsonl`` (and the frames of ``DIR/frames.jsonl``, written by a
live console) are pushed to the page in the order and at the pace they were written (their
``wall`` stamps, divided by ``speed``), as the same messages a live episode sends
(:mod:`.schema`); the page's controls are off.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from autosurg.execution.log import read_log
from autosurg.world import InputError

from .schema import from_record, message
from .server import ConsoleServer


def load_replay(directory: str | Path) -> list[tuple[float, dict]]:
    """(wall s, message) of a recorded episode, in order.

    Raises
    ------
    InputError
        the directory or its ``episode.jsonl`` is missing or is not an episode log.
    """
    d = Path(directory)
    log = d / "episode.jsonl"
    if not log.is_file():
        raise InputError(
            f"replay directory {d} has no episode.jsonl (record one with 'autosurg console' or 'autosurg run --out')."
        )
    try:
        records = read_log(log)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{log} is not an episode log: {exc}.") from None
    if not records or any(not isinstance(r, dict) or "event" not in r for r in records):
        raise InputError(f"{log} is not an episode log: every line must be a record with an 'event'.")
    items = [(float(r.get("wall", 0.0)), from_record(r)) for r in records]
    frames = d / "frames.jsonl"
    if frames.is_file():
        w0 = records[0].get("wall", 0.0)
        for line in frames.read_text().splitlines():
            try:
                m = json.loads(line)
            except json.JSONDecodeError:
                continue  # a frame cut short when the console was stopped
            items.append((float(m.get("data", {}).get("wall", w0)), m))
    items.sort(key=lambda x: x[0])
    return items


class Replay:
    """Serves a recorded episode (see the module docstring)."""

    def __init__(self, directory: str | Path, port: int = 0, speed: float = 1.0) -> None:
        if not speed > 0:
            raise InputError(f"replay speed must be positive, got {speed}.")
        self.items = load_replay(directory)
        self.speed = float(speed)
        self.server = ConsoleServer(port, on_control=None, replay=True)

    def start(self) -> str:
        self.server.start()
        self.server.publish(
            message(
                "state",
                {
                    "replay": True,
                    "ended": False,
                    "paused": False,
                    "approve_plans": False,
                    "step_mode": False,
                    "waiting_for": "",
                },
            )
        )
        return self.server.url

    def run(self) -> int:
        """Push every message at its pace; returns how many were sent."""
        t0, w0 = time.perf_counter(), self.items[0][0] if self.items else 0.0
        for wall, msg in self.items:
            wait = (wall - w0) / self.speed - (time.perf_counter() - t0)
            if wait > 0:
                time.sleep(wait)
            msg = dict(msg)
            msg.pop("seq", None)
            msg["emitted"] = time.time() * 1000.0
            self.server.publish(msg)
        self.server.publish(
            message(
                "state",
                {
                    "replay": True,
                    "ended": True,
                    "paused": False,
                    "approve_plans": False,
                    "step_mode": False,
                    "waiting_for": "",
                },
            )
        )
        return len(self.items)

    def close(self) -> None:
        self.server.stop()


__all__ = ["Replay", "load_replay"]
