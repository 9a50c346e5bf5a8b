"""The one small layer between autosurg and a ROS client library.

Everything else in :mod:`autosurg.ros` talks to a :class:`Transport`: publish and subscribe
by topic name and message type name (``"geometry_msgs/PoseStamped"``), make messages, and
convert header stamps. :mod:`.ros1` implements it on ``rospy`` (ROS 1 Noetic, Debian's
packages); :class:`Loopback` implements it in memory (same message classes, no master) for
unit tests. A ROS 2 implementation on ``rclpy`` is one module beside :mod:`.ros1`; the
mapping it needs is in :data:`ROS2_MAPPING` (it cannot run here: only ROS 1 is installable).

Times are wall-clock seconds (``time.time()``), the clock both ends of a topic share on one
machine (a robot and its controller on several machines need NTP/PTP, as with any ROS set-up).
"""

from __future__ import annotations

import threading
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any, Protocol


class Transport(Protocol):
    """Publish/subscribe by name; the message classes and stamps of one ROS client library."""

    def publisher(
        self, topic: str, msg_type: str, latch: bool = False, queue_size: int | None = 1
    ) -> Callable[[Any], None]:
        """A function that publishes one message on ``topic`` (``latch``: late subscribers get
        the last message, the ROS 1 way to send state "on change"; ``queue_size`` None: the
        call itself writes to the subscribers' sockets, no writer thread in between)."""
        ...

    def subscribe(self, topic: str, msg_type: str, callback: Callable[[Any], None], queue_size: int = 1) -> Any:
        """Call ``callback(msg)`` for every message on ``topic`` (from the client's threads)."""
        ...

    def pending(self, topic: str) -> bool:
        """True when messages of ``topic`` were delivered to this process but not yet handed to
        its callback (bytes waiting in a socket): the stale-data watchdog does not blame the
        robot for this process's own delay in reading them."""
        ...

    def message(self, msg_type: str) -> type:
        """The message class of a type name such as ``"sensor_msgs/JointState"``."""
        ...

    def stamp(self, t: float) -> Any:
        """A header stamp of ``t`` (s, wall clock)."""
        ...

    def seconds(self, stamp: Any) -> float:
        """Seconds of a header stamp."""
        ...

    def camera_matrix(self, info: Any) -> list[float]:
        """The 9 row-major values of a ``sensor_msgs/CameraInfo``'s K (ROS 1 ``K``, ROS 2 ``k``)."""
        ...

    def set_camera_matrix(self, info: Any, K: list[float]) -> None: ...

    def now(self) -> float:
        """Wall-clock time (s)."""
        ...

    def shutdown(self) -> None: ...


#: How a ROS 2 (rclpy, e.g. dVRK 2.4 on Jazzy) transport maps onto this layer.
ROS2_MAPPING = {
    "names": "the same topic names under the arm's namespace (/PSM1/measured_cp, /PSM1/jaw/servo_jp, ...); "
    "ROS 2 message modules are imported as geometry_msgs.msg.PoseStamped etc., the type names stay.",
    "messages": "crtk_msgs/msg/OperatingState and crtk_msgs/msg/StringStamped come from the crtk_msgs ROS 2 package "
    "(same fields); std_msgs/Header has no seq; builtin_interfaces/Time has sec and nanosec "
    "(stamp()/seconds()); sensor_msgs/CameraInfo's matrices are lower case (k, d, r, p).",
    "qos": {
        "readings (measured_cp, measured_js, jaw/measured_js, setpoint_*)": "sensor data: best effort, keep last 1, volatile",
        "commands (servo_cp, servo_jp, jaw/servo_jp)": "reliable, keep last 1, volatile (a late goal is useless)",
        "move_* and state_command": "reliable, keep last 10",
        "operating_state (sent on change)": "reliable, keep last 1, transient local (the ROS 1 latched topic)",
        "camera images and camera_info": "sensor data QoS (best effort, keep last 1), as realsense-ros publishes",
    },
    "latching": "latch=True becomes durability TRANSIENT_LOCAL; queue_size becomes the history depth "
    "(None, rospy's synchronous publishing: keep last 1; rclpy publishes from the calling thread anyway).",
    "threads": "rclpy needs an executor spinning in a thread (MultiThreadedExecutor); callbacks then run there, "
    "as rospy's subscriber threads do here.",
    "pending": "rclpy has no view of a subscription's unread data: pending() returns False there, and the "
    "watchdog judges the arrival times alone (as if this process never lagged).",
}


class Ros1Messages:
    """The message side of a :class:`Transport` on ROS 1's message classes (:mod:`.messages`,
    ``genpy`` stamps, ``CameraInfo.K``), shared by :class:`Loopback` and
    :class:`~.ros1.Ros1Transport`."""

    def message(self, msg_type: str) -> type:
        from .messages import message_class

        return message_class(msg_type)

    def stamp(self, t: float) -> Any:
        import genpy

        return genpy.Time.from_sec(t)

    def seconds(self, stamp: Any) -> float:
        return stamp.to_sec()

    def camera_matrix(self, info: Any) -> list[float]:
        return list(info.K)

    def set_camera_matrix(self, info: Any, K: list[float]) -> None:
        info.K = list(K)

    def now(self) -> float:
        return time.time()


class Loopback(Ros1Messages):
    """An in-memory :class:`Transport` (no master, no sockets): a publish calls every
    subscriber of the topic at once, in the publisher's thread. Uses the ROS 1 message
    classes (:mod:`.messages`), so it needs Debian's ROS 1 Python packages too."""

    def __init__(self) -> None:
        self._subs: dict[str, list[Callable[[Any], None]]] = defaultdict(list)
        self._latched: dict[str, Any] = {}
        self._lock = threading.Lock()
        #: Every message published, (topic, msg), for tests.
        self.sent: list[tuple[str, Any]] = []

    def publisher(
        self, topic: str, msg_type: str, latch: bool = False, queue_size: int | None = 1
    ) -> Callable[[Any], None]:
        def publish(msg: Any) -> None:
            with self._lock:
                self.sent.append((topic, msg))
                if latch:
                    self._latched[topic] = msg
                subs = list(self._subs[topic])
            for cb in subs:
                cb(msg)

        return publish

    def subscribe(self, topic: str, msg_type: str, callback: Callable[[Any], None], queue_size: int = 1) -> Any:
        with self._lock:
            self._subs[topic].append(callback)
            last = self._latched.get(topic)
        if last is not None:
            callback(last)
        return callback

    def pending(self, topic: str) -> bool:
        return False  # a publish calls its subscribers at once: nothing ever waits

    def shutdown(self) -> None:
        with self._lock:
            self._subs.clear()


__all__ = ["Loopback", "ROS2_MAPPING", "Ros1Messages", "Transport"]
