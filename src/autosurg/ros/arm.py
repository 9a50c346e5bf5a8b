"""A dVRK PSM over its CRTK topics, behind :class:`autosurg.interfaces.JointArm`.

Topics under the arm's namespace (``/PSM1``; dVRK 2.x, no ``/dvrk`` prefix):

* readings (about 100 Hz): ``measured_cp`` (``geometry_msgs/PoseStamped``, tool tip in the
  arm's base frame, i.e. ``base_frame x local/measured_cp``), ``measured_js`` and
  ``jaw/measured_js`` (``sensor_msgs/JointState``), ``operating_state``
  (``crtk_msgs/OperatingState``, sent on change, latched);
* commands: ``servo_cp`` (PoseStamped, read in the ``measured_cp`` frame, reachable within
  one tick), ``servo_jp`` (JointState), ``jaw/move_jp`` (JointState, the jaw's own
  trajectory), ``state_command`` (``crtk_msgs/StringStamped``: enable, disable, home,
  unhome, pause, resume), ``hold`` (``std_msgs/Empty``, CRTK's stop-where-you-are).

``T_world_base`` maps the ``measured_cp`` frame to autosurg's ``world`` frame (identity when
the robot's base frame is set to the board, as the simulator's node does; on a real dVRK the
registration of the arms to the board). Jaw angles: closed is commanded at -20 deg, as the
dVRK Python client does (a squeeze), open at :data:`JAW_OPEN`.

Readings are stamped (header) and timed on arrival; a :class:`Watchdog` declares them stale
when none arrived for ``stale_cycles`` reading periods and stops the arms (``hold``).
Commands need the arm ENABLED and homed (:meth:`CrtkArm.enable`, :meth:`CrtkArm.home`);
otherwise :class:`RobotNotReady` says which state it is in.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from autosurg.world import Pose
from autosurg.world.errors import AutosurgError

from .convert import joint_msg, msg_pose, pose_msg

#: Reading period of a dVRK arm (s): 100 Hz by default.
READING_PERIOD = 0.01
#: Readings older than this many periods are stale (the issue's safety rule).
STALE_CYCLES = 3
#: Jaw goals (rad): the dVRK Python client closes at -20 deg; open at 40 deg.
JAW_CLOSED = math.radians(-20.0)
JAW_OPEN = math.radians(40.0)


class RosError(AutosurgError):
    """A failure of the robot link while running (``kind`` a short tag for the log)."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind, self.message = kind, message


class StaleReadings(RosError):
    """No reading arrived within the stale limit; the arms were told to hold."""

    def __init__(self, message: str) -> None:
        super().__init__("stale_readings", message)


class RobotNotReady(RosError):
    """The arm is not ENABLED and homed, or did not become so in time."""

    def __init__(self, message: str) -> None:
        super().__init__("robot_not_ready", message)


@dataclass
class _Reading:
    value: Any = None
    stamp: float = -math.inf  # header stamp (s, the publisher's wall clock)
    arrival: float = -math.inf  # when it arrived here (s, wall clock)


@dataclass
class LinkStats:
    """Timing of one arm's link (wall clock, s): command publication times, reading->command
    latency (publication time minus the stamp of the newest ``measured_cp``) and reading
    transport delay (arrival minus stamp)."""

    command_times: list[float] = field(default_factory=list)
    command_latency: list[float] = field(default_factory=list)
    reading_delay: list[float] = field(default_factory=list)


class CrtkArm:
    """One PSM over CRTK topics (implements :class:`autosurg.interfaces.JointArm`).

    Parameters
    ----------
    transport : :class:`~.transport.Transport`
    name : autosurg's arm id (``psm1``)
    namespace : the arm's topic namespace (``/PSM1``)
    T_world_base : array (4, 4), ``measured_cp`` frame to world (default identity)
    """

    def __init__(self, transport: Any, name: str, namespace: str, T_world_base: np.ndarray | None = None) -> None:
        self.name, self.ns, self._tr = name, namespace.rstrip("/"), transport
        self.T_world_base = np.eye(4) if T_world_base is None else np.asarray(T_world_base, float)
        self._T_base_world = np.linalg.inv(self.T_world_base)
        self._lock = threading.Lock()
        self._cp, self._js, self._jaw, self._state = _Reading(), _Reading(), _Reading(), _Reading()
        self.stats = LinkStats()
        self.held = False  # a safe stop was commanded: no more goals are sent
        self.frame_id = ""
        tr, ns = transport, self.ns
        self._pub_cp = tr.publisher(f"{ns}/servo_cp", "geometry_msgs/PoseStamped")
        self._pub_jp = tr.publisher(f"{ns}/servo_jp", "sensor_msgs/JointState")
        self._pub_jaw = tr.publisher(f"{ns}/jaw/move_jp", "sensor_msgs/JointState", queue_size=10)
        self._pub_state = tr.publisher(f"{ns}/state_command", "crtk_msgs/StringStamped", queue_size=10)
        self._pub_hold = tr.publisher(f"{ns}/hold", "std_msgs/Empty", queue_size=10)
        tr.subscribe(f"{ns}/measured_cp", "geometry_msgs/PoseStamped", self._on(self._cp, self._cp_value))
        tr.subscribe(
            f"{ns}/measured_js", "sensor_msgs/JointState", self._on(self._js, lambda m: np.array(m.position, float))
        )
        tr.subscribe(
            f"{ns}/jaw/measured_js", "sensor_msgs/JointState", self._on(self._jaw, lambda m: float(m.position[0]))
        )
        tr.subscribe(
            f"{ns}/operating_state",
            "crtk_msgs/OperatingState",
            self._on(self._state, lambda m: (m.state, bool(m.is_homed), bool(m.is_busy))),
            queue_size=10,
        )

    # ------------------------------------------------------------------ readings
    def _cp_value(self, msg: Any) -> np.ndarray:
        self.frame_id = msg.header.frame_id
        return msg_pose(msg).as_matrix()

    def _on(self, slot: _Reading, value: Callable[[Any], Any]) -> Callable[[Any], None]:
        def callback(msg: Any) -> None:
            try:
                v = value(msg)
            except (ValueError, IndexError):
                return  # a malformed reading is no reading (the watchdog sees the gap)
            now = time.time()
            stamp = self._tr.seconds(msg.header.stamp)
            with self._lock:
                slot.value, slot.stamp, slot.arrival = v, stamp, now
                if slot is self._cp:
                    self.stats.reading_delay.append(now - stamp)

        return callback

    def last_arrival(self) -> float:
        """Wall time (s) of the oldest of the newest readings of the streaming topics
        (measured_cp, measured_js, jaw/measured_js): -inf before all three arrived."""
        with self._lock:
            return min(self._cp.arrival, self._js.arrival, self._jaw.arrival)

    def readings_pending(self) -> bool:
        """True when a reading of a streaming topic waits in this process, unread (the
        transport's :meth:`~.transport.Transport.pending`; False when it cannot tell)."""
        pending = getattr(self._tr, "pending", None)
        if pending is None:
            return False
        return any(pending(f"{self.ns}/{t}") for t in ("measured_cp", "measured_js", "jaw/measured_js"))

    def _value(self, slot: _Reading, what: str) -> Any:
        with self._lock:
            v = slot.value
        if v is None:
            raise StaleReadings(f"no {self.ns}/{what} reading has arrived.")
        return v

    def measured_pose(self) -> Pose:
        """Tool-tip pose in the world frame (``T_world_base x measured_cp``)."""
        return Pose.from_matrix(self.T_world_base @ self._value(self._cp, "measured_cp"))

    def measured_joints(self) -> np.ndarray:
        """Joint readings (6,) of ``measured_js``."""
        return self._value(self._js, "measured_js").copy()

    def jaw_angle(self) -> float:
        """Jaw angle (rad) of ``jaw/measured_js``."""
        return float(self._value(self._jaw, "jaw/measured_js"))

    @property
    def operating_state(self) -> tuple[str, bool, bool] | None:
        """(state, is_homed, is_busy) of the last ``operating_state``, None before one."""
        with self._lock:
            return self._state.value

    # ------------------------------------------------------------------ commands
    def _check_ready(self) -> bool:
        if self.held:
            return False
        s = self.operating_state
        if s is None or s[0] != "ENABLED" or not s[1]:
            what = "no operating_state received" if s is None else f"it is {s[0]}, {'homed' if s[1] else 'not homed'}"
            raise RobotNotReady(f"{self.ns} cannot take goals: {what} (enable and home it first).")
        return True

    def _sent(self, now: float) -> None:
        with self._lock:
            stamp = self._cp.stamp
        self.stats.command_times.append(now)
        self.stats.command_latency.append(now - stamp)

    def servo_pose(self, pose: Pose) -> None:
        """``servo_cp`` of a world-frame tool-tip pose (in the ``measured_cp`` frame)."""
        if not self._check_ready():
            return
        now = time.time()
        self._pub_cp(pose_msg(self._tr, self._T_base_world @ pose.as_matrix(), now, self.frame_id))
        self._sent(now)

    def servo_joints(self, q: np.ndarray) -> None:
        """``servo_jp`` of joints (6,)."""
        if not self._check_ready():
            return
        now = time.time()
        self._pub_jp(joint_msg(self._tr, np.asarray(q, float), now))
        self._sent(now)

    def open_jaw(self) -> None:
        """``jaw/move_jp`` to :data:`JAW_OPEN`."""
        if self._check_ready():
            self._pub_jaw(joint_msg(self._tr, [JAW_OPEN], time.time()))

    def close_jaw(self) -> None:
        """``jaw/move_jp`` to :data:`JAW_CLOSED` (a squeeze)."""
        if self._check_ready():
            self._pub_jaw(joint_msg(self._tr, [JAW_CLOSED], time.time()))

    def hold(self) -> None:
        """Safe stop: ``hold`` (stay where you are) and no further goals from this side."""
        self.held = True
        self._pub_hold(self._tr.message("std_msgs/Empty")())

    def state_command(self, command: str) -> None:
        """Send ``state_command`` (enable, disable, home, unhome, pause, resume)."""
        if command not in ("enable", "disable", "home", "unhome", "pause", "resume"):
            raise ValueError(
                f"Expected a CRTK state command (enable, disable, home, unhome, pause, resume), got {command!r}."
            )
        msg = self._tr.message("crtk_msgs/StringStamped")()
        msg.header.stamp, msg.string = self._tr.stamp(time.time()), command
        self._pub_state(msg)

    def _wait(self, ok: Callable[[tuple], bool], timeout: float, what: str, resend: Callable[[], None]) -> None:
        t_end, t_resend = time.time() + timeout, time.time() + 0.5
        while time.time() < t_end:
            s = self.operating_state
            if s is not None and ok(s):
                return
            if time.time() >= t_resend:  # a command sent before the subscription connected is lost
                resend()
                t_resend = time.time() + 0.5
            time.sleep(0.005)
        s = self.operating_state
        now = "no operating_state received" if s is None else f"it is {s[0]}, {'homed' if s[1] else 'not homed'}"
        raise RobotNotReady(f"{self.ns} did not become {what} within {timeout:g} s ({now}).")

    def enable(self, timeout: float = 5.0) -> None:
        """``enable`` and wait for ``operating_state`` ENABLED (RobotNotReady after ``timeout`` s)."""
        s = self.operating_state
        if s is not None and s[0] == "ENABLED":
            return
        self.state_command("enable")
        self._wait(lambda s: s[0] == "ENABLED", timeout, "ENABLED", lambda: self.state_command("enable"))

    def home(self, timeout: float = 10.0) -> None:
        """``home`` and wait until homed and not busy (RobotNotReady after ``timeout`` s)."""
        s = self.operating_state
        if s is not None and s[0] == "ENABLED" and s[1] and not s[2]:
            return
        self.state_command("home")
        self._wait(
            lambda s: s[0] == "ENABLED" and s[1] and not s[2], timeout, "homed", lambda: self.state_command("home")
        )

    def wait_for_readings(self, timeout: float = 5.0) -> None:
        """Wait until every streaming topic has delivered (StaleReadings after ``timeout`` s)."""
        t_end = time.time() + timeout
        while time.time() < t_end:
            if self.last_arrival() > -math.inf and self.operating_state is not None:
                return
            time.sleep(0.005)
        missing = [
            t
            for t, s in (
                ("measured_cp", self._cp),
                ("measured_js", self._js),
                ("jaw/measured_js", self._jaw),
                ("operating_state", self._state),
            )
            if s.value is None
        ]
        raise StaleReadings(
            f"no reading on {', '.join(f'{self.ns}/{m}' for m in missing)} within {timeout:g} s "
            f"(is the robot or `autosurg sim-node` running on this ROS master?)."
        )


class Watchdog:
    """Stale-data detection in its own thread (so a long computation of the control loop does
    not delay it): every ``poll`` s it checks each source's last arrival; when one is older
    than ``limit`` s it calls every ``on_trip`` (the arms' :meth:`CrtkArm.hold`) once and
    remembers why. The control loop calls :meth:`check`, which raises :class:`StaleReadings`.

    ``pending`` (per source, optional) says whether readings of it wait unread in this
    process (:meth:`CrtkArm.readings_pending`): the robot sent them, this process has not
    taken them in (its subscriber thread did not get the interpreter or a core). Such a check
    is not held against the robot either, for at most ``lag_allowance`` s past the limit
    (counted in ``receive_lags``): a robot that stopped sending is stopped within the limit
    plus that allowance (40 ms, inside the issue's 50 ms), whatever this process does.

    Attributes
    ----------
    tripped_at : wall time of the safe stop (s), None before
    last_arrival_at : the stale source's last arrival (s)
    """

    def __init__(
        self,
        sources: dict[str, Callable[[], float]],
        limit: float = STALE_CYCLES * READING_PERIOD,
        on_trip: tuple[Callable[[], None], ...] = (),
        poll: float = 0.002,
        grace: float = 2 * READING_PERIOD,
        pending: dict[str, Callable[[], bool]] | None = None,
        lag_allowance: float = 0.04,
    ) -> None:
        self.sources, self.limit, self.on_trip, self.poll = dict(sources), float(limit), tuple(on_trip), float(poll)
        self.grace = float(grace)
        self.pending = dict(pending or {})
        self.lag_allowance = float(lag_allowance)
        self.receive_lags = 0  # checks that found a stale source's readings waiting unread here
        self.max_receive_lag = 0.0  # the largest reading age forgiven so (s)
        self.tripped_at: float | None = None
        self.last_arrival_at: float | None = None
        self.reason = ""
        self.max_gap = 0.0  # the largest reading age seen while armed (s)
        self.self_stalls = 0  # checks skipped because this process itself was stalled
        self.max_self_stall = 0.0
        self._last_poll: float | None = None
        self._grace_until = -math.inf
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def arm(self, now: float | None = None) -> None:
        """Start judging from ``now`` (wall time s), after ``grace``: the readings that came
        while this process was busy before (the start-up's computations) may still wait in
        the sockets, as after a stall."""
        now = time.time() if now is None else now
        self._last_poll, self._grace_until = now, now + self.grace

    def start(self) -> None:
        self.arm()
        self._thread = threading.Thread(target=self._run, name="autosurg-watchdog", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self.poll):
            if self.poll_once():
                return

    def poll_once(self, now: float | None = None) -> bool:
        """One check (True when it tripped, now or before).

        A check that comes late (more than ``2 poll + 3 ms`` after the one before) means this
        process itself was stalled (a long call holding the interpreter lock): the readings
        that came meanwhile wait in the sockets, not yet taken in. It is not judged, and the
        checks within ``grace`` s after it, once the subscriber threads had their turn to take
        the waiting readings in, are not judged either (stalls counted in ``self_stalls``)."""
        if self.tripped_at is not None:
            return True
        clocked = now is not None  # a test's own time line
        now = time.time() if now is None else now
        if self._last_poll is not None and now - self._last_poll > 2 * self.poll + 0.003:  # late
            self.self_stalls += 1
            self.max_self_stall = max(self.max_self_stall, now - self._last_poll)
            self._grace_until = now + self.grace
        self._last_poll = now
        if now < self._grace_until:
            return False
        for name, last in self.sources.items():
            age = now - last()
            if age <= self.limit:
                self.max_gap = max(self.max_gap, age)
                continue
            waiting = self.pending.get(name)
            if age <= self.limit + self.lag_allowance and waiting is not None and waiting():
                self.receive_lags += 1
                self.max_receive_lag = max(self.max_receive_lag, age)
                continue
            self.last_arrival_at = now - age
            for stop in self.on_trip:
                with contextlib.suppress(Exception):  # a dead link may refuse the hold: the stop is still ours
                    stop()
            self.tripped_at = now if clocked else time.time()
            self.reason = (
                f"{name} readings stopped: none for {age * 1000:.0f} ms (limit {self.limit * 1000:.0f} ms, "
                f"{self.limit / READING_PERIOD:.0f} cycles); the arms were told to hold"
            )
            return True
        return False

    def check(self) -> None:
        """Raise :class:`StaleReadings` once the watchdog has tripped."""
        if self.tripped_at is not None:
            raise StaleReadings(self.reason + ".")

    def stop_latency(self) -> float | None:
        """Time (s) from the stale limit (last arrival + limit) to the safe stop."""
        if self.tripped_at is None or self.last_arrival_at is None:
            return None
        return self.tripped_at - (self.last_arrival_at + self.limit)

    def close(self) -> None:
        self._stop.set()


__all__ = [
    "CrtkArm",
    "JAW_CLOSED",
    "JAW_OPEN",
    "LinkStats",
    "READING_PERIOD",
    "RobotNotReady",
    "RosError",
    "STALE_CYCLES",
    "StaleReadings",
    "Watchdog",
]
