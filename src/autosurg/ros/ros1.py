"""The :class:`~.transport.Transport` on ``rospy`` (ROS 1; Debian's ``python3-rospy``).

One ROS 1 node per process (``rospy.init_node`` may run once): :func:`ros1_transport`
creates it on first use, anonymous unless a name is given, with signal handlers off (the
caller owns the process's signals). ``ROS_MASTER_URI`` (and ``ROS_IP``/``ROS_HOSTNAME``)
come from the environment as for any ROS 1 program.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from typing import Any

from .messages import message_class
from .transport import Ros1Messages

_NODE: Ros1Transport | None = None


class Ros1Transport(Ros1Messages):
    """ROS 1 topics through rospy (see :class:`~.transport.Transport`); the messages, stamps
    and camera matrices as :class:`~.transport.Ros1Messages` makes them."""

    def __init__(self, node_name: str, anonymous: bool = True) -> None:
        import rospy

        self._rospy = rospy
        rospy.init_node(node_name, anonymous=anonymous, disable_signals=True, disable_rosout=False)
        self._pubs: list[Any] = []
        self._subs: list[Any] = []
        self._by_topic: dict[str, list[Any]] = {}

    def publisher(
        self, topic: str, msg_type: str, latch: bool = False, queue_size: int | None = 1
    ) -> Callable[[Any], None]:
        # queue_size None is rospy's synchronous publishing (the caller writes the sockets),
        # chosen here: rospy's warning that it was not chosen would only mislead
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="The publisher should be created with an explicit keyword")
            pub = self._rospy.Publisher(
                topic, message_class(msg_type), queue_size=queue_size, latch=latch, tcp_nodelay=True
            )
        self._pubs.append(pub)
        return pub.publish

    def subscribe(self, topic: str, msg_type: str, callback: Callable[[Any], None], queue_size: int = 1) -> Any:
        # tcp_nodelay: readings and goals are small and periodic; Nagle's delay would add latency
        sub = self._rospy.Subscriber(
            topic, message_class(msg_type), callback, queue_size=queue_size, tcp_nodelay=True, buff_size=2**24
        )
        self._subs.append(sub)
        self._by_topic.setdefault(sub.resolved_name, []).append(sub)
        return sub

    def pending(self, topic: str) -> bool:
        """True when bytes of ``topic`` wait unread in a socket of this process's subscription
        (``FIONREAD``): the publisher sent them, the subscriber thread has not taken them in
        yet. rospy's own partial-message buffer is not counted: a publisher that died in the
        middle of a message would leave it there for ever."""
        import fcntl
        import struct
        import termios

        for sub in self._by_topic.get(self._rospy.names.resolve_name(topic), []):
            for conn in list(getattr(sub.impl, "connections", None) or []):
                sock = getattr(conn, "socket", None)
                if sock is None:
                    continue
                try:
                    n = struct.unpack("i", fcntl.ioctl(sock.fileno(), termios.FIONREAD, b"\0\0\0\0"))[0]
                except (OSError, ValueError):  # closed meanwhile
                    continue
                if n > 0:
                    return True
        return False

    def stamp(self, t: float) -> Any:
        # rospy's Time (a genpy.Time) as rospy's own messages carry it
        return self._rospy.Time.from_sec(t)

    def wait_for_subscribers(self, timeout: float) -> None:
        """Wait until each publisher has a subscriber or ``timeout`` s (for the first goals)."""
        t_end = time.time() + timeout
        while time.time() < t_end and any(p.get_num_connections() == 0 for p in self._pubs):
            time.sleep(0.01)

    def shutdown(self) -> None:
        for s in self._subs:
            s.unregister()
        for p in self._pubs:
            p.unregister()
        self._subs, self._pubs, self._by_topic = [], [], {}


def ros1_transport(node_name: str = "autosurg", anonymous: bool = True) -> Ros1Transport:
    """This process's ROS 1 node (created on the first call)."""
    global _NODE
    if _NODE is None:
        _NODE = Ros1Transport(node_name, anonymous)
    return _NODE


__all__ = ["Ros1Transport", "ros1_transport"]
