"""The console's event stream: one versioned message schema, pushed over the WebSocket.

Every message is one JSON object::

    {"schema": "autosurg.console/2", "seq": 17, "kind": "plan", "t": 3.52, "emitted": 1765795200123.4,
     "sent": 1765795200125.0, "data": {...}}

``seq``
    increasing per console (the page detects a gap), ``t`` simulated seconds (the supervisor's
    clock), ``emitted`` when the event happened and ``sent`` when the server pushed it (Unix
    ms, the machine's clock: page and server run on the same host, so the page measures
    event-to-screen latency as its render time minus ``emitted``).
``kind`` and ``data``
    * every record of the episode log (:mod:`autosurg.execution.log`) is one message whose
      ``kind`` is the record's ``event`` and whose ``data`` is the record itself, unchanged:
      ``episode``, ``sense`` (``facts``: ASP atoms), ``plan`` (``version``, ``actions``,
      ``explanation``, ``reason``), ``action_start`` (``atom``, ``arm``, ``step``, ``why``),
      ``action_end`` (``status``), ``target``, ``failure`` (``kind``, ``action``, ``message``),
      ``recovery``, ``correction``, ``observation``, ``scene_change``, ``control`` (a
      person's request: ``action``, ``who``, ``at_utc``, ``detail``), ``supervisor_end``,
      ``result``, ...; so the page, the report and the replay read the same records;
    * ``frame``: a camera frame, ``jpeg`` (base64 JPEG of the RGB image with the perceived
      rings drawn, :func:`autosurg.execution.frames.annotate_frame`), ``width``/``height``,
      and the 3-D view's data in the world frame, in metres: ``cloud_i16`` (a subsample,
      base64 of little-endian int16 x, y, z, x, ... in units of ``cloud_unit_m``, 0.1 mm),
      ``cloud_rgb_u8`` (base64 of uint8 r, g, b, r, ...; schema 1 had JSON lists ``cloud``
      and ``cloud_rgb``, which the page still reads in an old recording), ``rings`` (colour ->
      ``centre`` (3,), ``normal`` (3,)), ``tips`` (arm -> (3,) the measured tool tips),
      ``pegs`` (name -> (x, y)); frames are not in the episode log (the console writes them
      to ``frames.jsonl`` beside it for the replay);
    * ``path``: the tool-tip path an action is about to execute (``atom``, ``arm``,
      ``points``: list of (3,) world m, the DMP rollout predicted by its executors);
    * ``state``: the controls' state (``paused``, ``approve_plans``, ``step_mode``,
      ``waiting_for``, ``aborted``, ``ended``, ``replay``);
    * ``hello``: first message of a connection (``schema``, ``replay``, ``controls``: the
      requests the page may send).

The page sends requests as ``{"control": ACTION, ...args}``, ACTION one of
:data:`autosurg.execution.control.ACTIONS` (``inject`` takes ``kind``: one of
:data:`INJECTABLE`).
"""

from __future__ import annotations

import json
import time

from autosurg.execution.log import json_default  # the log and the stream encode values alike

SCHEMA = "autosurg.console/2"  # 2: the cloud in binary (base64), not JSON lists
#: Fault kinds the page can inject (:mod:`autosurg.sim.faults`).
INJECTABLE: tuple[str, ...] = ("slip", "push", "occlude", "place")
#: Message kinds that are not episode log records.
OWN_KINDS: tuple[str, ...] = ("frame", "path", "state", "hello")


def now_ms() -> float:
    """Unix time in milliseconds (the clock page and server share)."""
    return time.time() * 1000.0


def message(kind: str, data: dict, t: float | None = None, emitted: float | None = None) -> dict:
    """A message without its ``seq`` and ``sent`` (the server stamps them)."""
    return {
        "schema": SCHEMA,
        "kind": kind,
        "t": None if t is None else round(float(t), 4),
        "emitted": round(emitted if emitted is not None else now_ms(), 2),
        "data": data,
    }


def from_record(rec: dict, emitted: float | None = None) -> dict:
    """The message of one episode log record."""
    return message(str(rec["event"]), rec, rec.get("t"), emitted)


def dumps(msg: dict) -> str:
    return json.dumps(msg, default=json_default, separators=(",", ":"))


__all__ = ["INJECTABLE", "OWN_KINDS", "SCHEMA", "dumps", "from_record", "message", "now_ms"]
