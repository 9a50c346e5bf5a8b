"""A dVRK and a RealSense over ROS (CRTK conventions), and the simulator served the same way.

Notation: topic names under the arm's namespace (``/PSM1/measured_cp``, dVRK 2.x); poses
``geometry_msgs/PoseStamped`` with ROS quaternions (x, y, z, w), converted to autosurg's
(w, x, y, z) in :mod:`.convert` only; wall-clock seconds for stamps; readings every 10 ms.

* :mod:`.transport` — the one layer over a ROS client (:class:`Transport`, the in-memory
  :class:`Loopback`, :data:`ROS2_MAPPING` for an rclpy module beside :mod:`.ros1`);
* :mod:`.ros1` — rospy (Debian's ROS 1 packages; ``make ros`` installs them and
  :mod:`.install` makes them importable from the venv);
* :mod:`.messages` — message classes, ``crtk_msgs`` generated from the shipped ``msg/*.msg``;
* :mod:`.arm` — :class:`CrtkArm` (``interfaces.JointArm``), :class:`Watchdog` (stale data ->
  ``hold``), enable/home through ``state_command``/``operating_state``;
* :mod:`.camera` — :class:`RosDepthCamera` (``interfaces.DepthCamera``) on realsense-ros topics;
* :mod:`.clock` — :class:`WallClock`, the 100 Hz control loop's clock;
* :mod:`.sim_node` — :class:`SimNode`, the MuJoCo world as a dVRK with two PSMs and a camera;
* :mod:`.record` — ``--record``: the run's topics in a bag; :mod:`.master` — a local roscore.

Importing this package needs numpy only; the ROS classes import rospy when first used.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .arm import (
    JAW_CLOSED,
    JAW_OPEN,
    READING_PERIOD,
    STALE_CYCLES,
    CrtkArm,
    LinkStats,
    RobotNotReady,
    RosError,
    StaleReadings,
    Watchdog,
)
from .camera import DEFAULT_TOPICS, RosDepthCamera
from .clock import WallClock
from .messages import RosUnavailable, message_class, ros_available
from .names import NAMESPACES
from .transport import ROS2_MAPPING, Loopback, Transport

if TYPE_CHECKING:  # rospy is imported only when a ROS 1 node is made
    from .ros1 import Ros1Transport


def ros1_transport(node_name: str = "autosurg", anonymous: bool = True) -> Ros1Transport:
    """This process's ROS 1 node (:func:`.ros1.ros1_transport`)."""
    from .ros1 import ros1_transport as make

    return make(node_name, anonymous)


__all__ = [
    "CrtkArm",
    "DEFAULT_TOPICS",
    "JAW_CLOSED",
    "JAW_OPEN",
    "LinkStats",
    "Loopback",
    "NAMESPACES",
    "READING_PERIOD",
    "ROS2_MAPPING",
    "RobotNotReady",
    "RosDepthCamera",
    "RosError",
    "RosUnavailable",
    "STALE_CYCLES",
    "StaleReadings",
    "Transport",
    "WallClock",
    "Watchdog",
    "message_class",
    "ros1_transport",
    "ros_available",
]
