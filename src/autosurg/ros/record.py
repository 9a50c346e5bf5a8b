"""``--record FILE``: the run's topics written to a ROS 1 bag (``rosbag`` Python API).

Recorded: every arm topic the supervisor reads or sends (readings, goals, jaw, state
commands, operating_state, hold), the camera's ``camera_info`` and the sim node's ground
truth; the images only with ``images=True`` (about 2 MB a frame). Each message is written
with its arrival time.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

from .camera import DEFAULT_TOPICS

ARM_TOPICS = {
    "measured_cp": "geometry_msgs/PoseStamped", "setpoint_cp": "geometry_msgs/PoseStamped",
    "local/measured_cp": "geometry_msgs/PoseStamped", "servo_cp": "geometry_msgs/PoseStamped",
    "measured_js": "sensor_msgs/JointState", "setpoint_js": "sensor_msgs/JointState", "jaw/measured_js": "sensor_msgs/JointState",
    "jaw/move_jp": "sensor_msgs/JointState", "servo_jp": "sensor_msgs/JointState",
    "operating_state": "crtk_msgs/OperatingState", "state_command": "crtk_msgs/StringStamped", "hold": "std_msgs/Empty",
}


class Recorder:
    """Subscribe to the run's topics and write them to ``path`` (closed by :meth:`close`).

    Raises
    ------
    autosurg.world.InputError
        when the bag file cannot be created.
    """

    def __init__(self, transport: Any, path: str | Path, namespaces: list[str], camera_topics: dict[str, str] | None = None,
                 images: bool = False) -> None:
        import rosbag

        from autosurg.world import InputError

        try:
            self._bag = rosbag.Bag(str(path), "w")
        except (OSError, ValueError) as exc:
            raise InputError(f"--record: cannot write the bag file {path} ({exc}).") from None
        self._tr, self._lock, self.count = transport, threading.Lock(), 0
        self._open = True
        cam = {**DEFAULT_TOPICS, **(camera_topics or {})}
        topics = {f"{ns}/{t}": kind for ns in namespaces for t, kind in ARM_TOPICS.items()}
        topics[cam["info"]] = "sensor_msgs/CameraInfo"
        topics["/sim/ground_truth"] = "crtk_msgs/StringStamped"
        if images:
            topics[cam["color"]] = topics[cam["depth"]] = "sensor_msgs/Image"
        for topic, kind in topics.items():
            transport.subscribe(topic, kind, self._writer(topic), queue_size=100)

    def _writer(self, topic: str):
        def write(msg: Any) -> None:
            with self._lock:
                if self._open:
                    self._bag.write(topic, msg, self._tr.stamp(time.time()))
                    self.count += 1

        return write

    def close(self) -> None:
        with self._lock:
            if self._open:
                self._open = False
                self._bag.close()


__all__ = ["ARM_TOPICS", "Recorder"]
