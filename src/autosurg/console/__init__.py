"""The live supervisor console: a local web page showing what the supervisor senses, plans
and does, with a person's controls (pause, resume, abort, approve each plan, step, inject a
fault).

* :mod:`.schema` — the versioned event stream (``autosurg.console/2``) pushed over the
  WebSocket: the episode log's records plus frames, paths and the controls' state;
* :mod:`.server` — the aiohttp server, on 127.0.0.1 only, a random token in every URL;
* :mod:`.session` — :class:`LiveConsole` wires a prepared episode to the server;
* :mod:`.replay` — :class:`Replay` serves a recorded episode;
* :mod:`.vendor` — three.js, vendored at set-up time for the page's 3-D view;
* ``static/`` — the page (plain HTML, CSS and a JavaScript module).

The supervisor's side (the control hook checked every cycle, at each plan and before each
action) is :mod:`autosurg.execution.control`.
"""

from .replay import Replay, load_replay
from .schema import INJECTABLE, SCHEMA
from .server import ConsoleServer
from .session import LiveConsole

__all__ = ["ConsoleServer", "INJECTABLE", "LiveConsole", "Replay", "SCHEMA", "load_replay"]
