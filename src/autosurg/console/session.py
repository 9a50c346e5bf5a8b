"""Wires a prepared episode (:func:`autosurg.execution.episode.prepare_episode`) to the
console: the event stream, the camera frames and 3-D data, the controls.

:class:`LiveConsole` adds, before ``episode.run()``:

* a listener on the episode log: each record becomes a message (:mod:`.schema`);
* an observer (run by the supervisor every control cycle): when the sensor took a new
  frame, its RGB image, the rings the supervisor now believes in, the tool tips and a
  subsample of the cloud go to the server, which annotates and encodes them in a worker
  thread (so the control loop only copies references);
* a :class:`autosurg.execution.control.SupervisorControl` and a
  :class:`~autosurg.execution.control.PausableClock` on the supervisor; a fault injected
  from the page is added to the simulator's :class:`autosurg.sim.faults.FaultInjector`, to
  fire now (over ROS, sent to the sim node's ``/sim/fault`` topic).

Over ROS the supervisor is made inside
:func:`autosurg.execution.ros_episode.run_ros_episode`, which hands it to
:meth:`LiveConsole.attach_ros` before it runs; the stream is the same.
"""

from __future__ import annotations

import base64
import json
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from autosurg.execution.control import ACTIONS, PausableClock, SupervisorControl

from .schema import INJECTABLE, dumps, from_record, message, now_ms
from .server import ConsoleServer, jpeg_base64

if TYPE_CHECKING:
    from autosurg.execution.actions import ActionRun
    from autosurg.execution.supervisor import Supervisor

#: The 3-D view's cloud unit (m): int16 multiples of it (as the 4 decimals of the JSON it replaced).
CLOUD_UNIT = 1e-4
#: How long a ring stays hidden after "occlude" from the page (s of the world's time).
OCCLUDE_S = 2.0
#: Cloud points sent per frame to the 3-D view (a seeded subsample: the same every frame size).
CLOUD_POINTS = 3000


class LiveConsole:
    """The console of one live episode.

    Parameters
    ----------
    episode : a prepared, not yet run, :class:`autosurg.execution.episode.Episode` (the
        simulator in this process), or None: the console is put on the supervisor later,
        with :meth:`attach` (over ROS, :meth:`attach_ros`)
    port : 0 for a free port
    approve_plans : start in approve-each-plan mode
    out : the directory for ``frames.jsonl`` without an episode (default: the episode's)
    """

    def __init__(
        self, episode: Any = None, port: int = 0, approve_plans: bool = False, out: str | Path | None = None
    ) -> None:
        self.episode = episode
        self.control = SupervisorControl(approve_plans=approve_plans, inject=self._inject)
        self.control.listeners.append(self._on_state)
        self.control.action_listeners.append(self._on_action)
        self.server = ConsoleServer(
            port, on_control=self._on_control, encode_frame=encode_frame, on_frame=self._record_frame
        )
        self.sup: Supervisor | None = None
        self.log: Any = None
        self._injector: Callable[[str], str] | None = None
        self._last_rgb_id: int | None = None
        self._rng = np.random.default_rng(0)
        self.ended = False
        #: wall seconds the console's hooks took in the supervisor's thread (observer, log
        #: listener, path of each action; the control checks count in ``control.cost_s``)
        self.hook_s = 0.0
        self._frames_fh = None
        self._frames_lock = threading.Lock()
        out = episode.out if episode is not None else out
        if out is not None:
            self._frames_fh = (Path(out) / "frames.jsonl").open("w")
        if episode is not None:
            self._injector = self._inject_sim
            self.attach(episode.supervisor, episode.log)

    def attach(self, sup: Supervisor, log: Any) -> None:
        """Put the console on supervisor ``sup`` (not yet running) and its episode log: its
        controls, a pausable clock, the frame observer; the records logged so far are sent
        at once, the others as they are written."""
        self.sup, self.log = sup, log
        sup.control = self.control
        sup.clock = PausableClock(sup.clock)
        sup.observers = tuple(sup.observers) + (self._observe,)
        for rec in list(log.records):
            self._on_record(rec)
        log.listeners.append(self._on_record)
        self._on_state(self.control.state())

    def attach_ros(self, sup: Supervisor, transport: Any) -> None:
        """:meth:`attach` for a supervisor over ROS (the ``on_supervisor`` hook of
        :func:`autosurg.execution.ros_episode.run_ros_episode`): faults injected from the page
        go to the sim node's ``/sim/fault`` topic."""
        pub = transport.publisher("/sim/fault", "crtk_msgs/StringStamped", queue_size=10)
        msg_type = transport.message("crtk_msgs/StringStamped")

        def inject(kind: str) -> str:
            spec = f"{kind}@0" + (f":duration={OCCLUDE_S}" if kind == "occlude" else "")
            msg = msg_type()
            msg.string = spec
            pub(msg)
            return (
                f"{spec} sent on /sim/fault (the sim node fires it at its next cycle; its fault log says what it did)."
            )

        self._injector = inject
        self.attach(sup, sup.log)

    # ------------------------------------------------------------ lifecycle
    def start(self) -> str:
        """Start the server; returns the page's URL (with its token)."""
        self.server.start()
        self.server.publish(message("state", self._state()))
        return self.server.url

    def run(self, run: Callable[[], Any] | None = None) -> Any:
        """Run the episode in this thread, ``run()`` or the prepared episode's, and return
        its result; a run that never attached the console (a start-up failure over ROS) has
        its records sent at the end."""
        try:
            result = run() if run is not None else self.episode.run()
            if self.log is None:
                for rec in getattr(result, "records", []):
                    self._on_record(rec)
        finally:
            self.ended = True
            self.server.publish(message("state", self._state()))
        return result

    def close(self) -> None:
        self.server.stop()
        with self._frames_lock:
            if self._frames_fh is not None:
                self._frames_fh.close()
                self._frames_fh = None

    # ------------------------------------------------------------ hooks
    def _state(self) -> dict:
        return self.control.state() | {"ended": self.ended, "replay": False, "injectable": list(INJECTABLE)}

    def _on_state(self, st: dict) -> None:
        self.server.publish(message("state", self._state(), self.sup.clock.time if self.sup is not None else None))

    def _on_record(self, rec: dict) -> None:
        t0 = time.perf_counter()
        # a copy made now: the record may hold arrays the supervisor goes on changing
        self.server.publish(from_record(json.loads(dumps(rec))))
        self.hook_s += time.perf_counter() - t0

    def _on_control(self, action: str, args: dict, who: str) -> None:
        if action not in ACTIONS:
            raise ValueError(f"unknown control {action!r}")
        if action == "inject" and args.get("kind") not in INJECTABLE:
            raise ValueError(f"fault kind must be one of {', '.join(INJECTABLE)}")
        import getpass

        self.control.request(action, f"{getpass.getuser()} at {who}", **args)

    def _on_action(self, run: ActionRun) -> None:
        t0 = time.perf_counter()
        self._publish_path(run)
        self.hook_s += time.perf_counter() - t0

    def _publish_path(self, run: ActionRun) -> None:
        paths = []
        for ex in run.executors:
            try:
                p = np.asarray(ex.predicted_path(), float)
            except (AttributeError, TypeError, ValueError):
                continue
            if p.ndim == 2 and len(p) > 1 and ex.moves:
                step = max(1, len(p) // 100)
                paths.append(np.round(p[::step], 5).tolist())
        if paths and self.sup is not None:
            sup = self.sup
            self.server.publish(
                message("path", {"atom": run.action.atom, "arm": run.action.arm, "paths": paths}, sup.clock.time)
            )

    def _inject(self, kind: str) -> str:
        """Runs in the supervisor's thread (a control request): inject a fault of ``kind`` now."""
        if self._injector is None:
            return f"no simulator to inject into: {kind} not injected."
        return self._injector(kind)

    def _inject_sim(self, kind: str) -> str:
        """The simulator in this process: the fault fires at the world's next cycle."""
        from autosurg.sim.faults import Fault

        world = self.episode.world
        fields: dict = {"kind": kind, "at_time": world.time}
        if kind == "occlude":
            # long enough to outlast SA's 0.6 s "not retrieved" limit during a move to the ring
            # when injected just before it (the world goes on while a person clicks)
            fields["duration"] = OCCLUDE_S
        world.faults.add(Fault(**fields))
        return f"{kind} injected at simulated time {world.time:.3f} s (fires at the next cycle; the fault log says what it did)."

    def _observe(self, sup: Supervisor) -> None:
        t0 = time.perf_counter()
        self._take_frame(sup)
        self.hook_s += time.perf_counter() - t0

    def _take_frame(self, sup: Supervisor) -> None:
        rgb = sup.sensor.last_rgb
        if rgb is None or id(rgb) == self._last_rgb_id:
            return
        self._last_rgb_id = id(rgb)
        cam = sup.sensor.camera
        cloud = sup.sensor.last_cloud
        pts = cols = None
        if cloud is not None and len(cloud[0]):
            n = len(cloud[0])
            idx = self._rng.integers(0, n, CLOUD_POINTS) if n > CLOUD_POINTS else slice(None)
            pts, cols = cloud[0][idx], cloud[1][idx]
        sa = sup.sa
        rings = (
            {c: (np.array(s.centre, float), np.array(s.normal, float)) for c, s in sa.rings.items() if sa.visible(c)}
            if sa is not None
            else {}
        )
        tips = {a: r.tip[:3, 3].copy() for a, r in sa.arms.items()} if sa is not None else {}
        payload = {
            "rgb": rgb,
            "K": cam.intrinsics.matrix() if cam is not None else None,
            "T": np.array(cam.T_world_camera) if cam is not None else None,
            "rings": rings,
            "tips": tips,
            "pegs": dict(sa.pegs) if sa is not None else {},
            "cloud": pts,
            "cloud_rgb": cols,
            "wall": round(time.perf_counter() - self.log._wall0, 4),
            "t": sup.clock.time,
            "label": "live" if not sup.starting_up else "calibration at start",
        }
        self.server.publish_frame(payload, sup.clock.time)

    def _record_frame(self, msg: dict) -> None:
        with self._frames_lock:
            if self._frames_fh is not None:
                self._frames_fh.write(json.dumps(msg, separators=(",", ":")) + "\n")


def _b64(a: np.ndarray) -> str:
    return base64.b64encode(a.tobytes()).decode("ascii")


class _Sighting:
    def __init__(self, centre: np.ndarray, normal: np.ndarray) -> None:
        self.centre, self.normal = centre, normal


def encode_frame(p: dict) -> dict:
    """A frame payload (from the control loop) to a ``frame`` message's data (worker thread)."""
    from autosurg.execution.frames import annotate_frame

    rgb = p["rgb"]
    if p["K"] is not None:
        rgb = annotate_frame(rgb, p["K"], p["T"], {c: _Sighting(*v) for c, v in p["rings"].items()}, p["t"], p["label"])
    data = {
        "jpeg": jpeg_base64(rgb),
        "width": int(rgb.shape[1]),
        "height": int(rgb.shape[0]),
        "rings": {
            c: {"centre": np.round(v[0], 5).tolist(), "normal": np.round(v[1], 4).tolist()}
            for c, v in p["rings"].items()
        },
        "tips": {a: np.round(v, 5).tolist() for a, v in p["tips"].items()},
        "pegs": {k: [round(float(x), 5), round(float(y), 5)] for k, (x, y) in p["pegs"].items()},
    }
    if p["cloud"] is not None:
        # binary in base64, not JSON lists of numbers: a third of the message, and neither the
        # server (json.dumps) nor the page (JSON.parse) has to go through 12 000 numbers a frame
        q = np.round(np.asarray(p["cloud"], float).ravel() / CLOUD_UNIT)
        data["cloud_i16"] = _b64(np.clip(q, -32767, 32767).astype("<i2"))
        data["cloud_unit_m"] = CLOUD_UNIT
        cols = np.asarray(p["cloud_rgb"], float)
        if cols.size and cols.max() <= 1.0:
            cols = cols * 255
        data["cloud_rgb_u8"] = _b64(np.asarray(np.clip(np.round(cols), 0, 255), np.uint8).ravel())
    data["wall"] = p["wall"]
    data["encoded_ms"] = round(now_ms(), 2)
    return data


__all__ = ["CLOUD_POINTS", "CLOUD_UNIT", "LiveConsole", "OCCLUDE_S", "encode_frame"]
