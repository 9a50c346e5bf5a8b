"""A RealSense D435 over the topics of the RealSense ROS driver, behind
:class:`autosurg.interfaces.DepthCamera`.

Topics (realsense-ros defaults, prefix ``/camera``): ``color/image_raw`` (``rgb8``),
``aligned_depth_to_color/image_raw`` (``16UC1`` mm or ``32FC1`` m, registered to the colour
image), ``color/camera_info`` (the intrinsics of both, since depth is aligned to colour).
A colour and a depth image with the same header stamp make one frame.

``T_world_camera`` (the OpenCV optical frame of the colour camera to world) is the hand-eye
calibration the caller gives: the driver does not know where the camera stands.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from autosurg.interfaces import CameraIntrinsics, RGBDFrame

from .convert import msg_image, msg_intrinsics

DEFAULT_TOPICS = {
    "color": "/camera/color/image_raw",
    "depth": "/camera/aligned_depth_to_color/image_raw",
    "info": "/camera/color/camera_info",
}


class RosDepthCamera:
    """An RGB-D camera on ROS image topics (implements :class:`autosurg.interfaces.DepthCamera`).

    Parameters
    ----------
    transport : :class:`~.transport.Transport`
    T_world_camera : array (4, 4), the camera's pose (hand-eye calibration), OpenCV optical frame
    topics : ``{"color", "depth", "info"}`` topic names (default :data:`DEFAULT_TOPICS`)
    max_age : s, :meth:`capture` takes a frame stamped at most this long before the call
    wait : s, longest wait for such a frame in :meth:`capture` (then None: a dropped frame)
    abort : called while waiting: True ends the wait at once (the arms' watchdog tripped)
    pause : a context manager factory (:meth:`autosurg.ros.WallClock.paused`) the wait for a
        frame runs in: the control loop's time stands still while it waits ("stop and look")
    """

    def __init__(
        self,
        transport: Any,
        T_world_camera: np.ndarray,
        topics: dict[str, str] | None = None,
        max_age: float = 0.01,
        wait: float = 1.0,
        abort: Callable[[], bool] | None = None,
        pause: Callable[[], Any] | None = None,
    ) -> None:
        self._tr = transport
        self.topics = {**DEFAULT_TOPICS, **(topics or {})}
        self.T_world_camera = np.asarray(T_world_camera, float).copy()
        self.max_age, self.wait, self.abort, self.pause = float(max_age), float(wait), abort, pause
        self._lock = threading.Condition()
        self._colour: dict[float, np.ndarray] = {}
        self._depth: dict[float, np.ndarray] = {}
        self._frame: RGBDFrame | None = None
        self._given = -math.inf  # stamp of the last frame capture() returned
        self._info: CameraIntrinsics | None = None
        self.frames_received = 0
        transport.subscribe(self.topics["color"], "sensor_msgs/Image", self._on_image(self._colour), queue_size=2)
        transport.subscribe(self.topics["depth"], "sensor_msgs/Image", self._on_image(self._depth), queue_size=2)
        transport.subscribe(self.topics["info"], "sensor_msgs/CameraInfo", self._on_info, queue_size=2)

    def _on_info(self, msg: Any) -> None:
        try:
            K = msg_intrinsics(self._tr, msg)
        except ValueError:
            return
        with self._lock:
            self._info = K
            self._lock.notify_all()

    def _on_image(self, store: dict[float, np.ndarray]) -> Callable[[Any], None]:
        def callback(msg: Any) -> None:
            try:
                a = msg_image(msg)
            except ValueError:
                return
            t = self._tr.seconds(msg.header.stamp)
            with self._lock:
                store[t] = a
                both = sorted(set(self._colour) & set(self._depth))
                if both:
                    ts = both[-1]
                    self._frame = RGBDFrame(self._colour[ts], self._depth[ts], ts)
                    self.frames_received += 1
                    for d in (self._colour, self._depth):
                        for k in [k for k in d if k <= ts]:
                            del d[k]
                for d in (self._colour, self._depth):  # an image whose partner never came
                    for k in sorted(d)[:-3]:
                        del d[k]
                self._lock.notify_all()

        return callback

    def wait_for_info(self, timeout: float = 5.0) -> CameraIntrinsics:
        """The intrinsics from ``camera_info`` (ValueError after ``timeout`` s without one)."""
        with self._lock:
            if not self._lock.wait_for(lambda: self._info is not None, timeout) or self._info is None:
                raise ValueError(f"no camera_info on {self.topics['info']} within {timeout:g} s.")
            return self._info

    @property
    def intrinsics(self) -> CameraIntrinsics:
        """The colour stream's intrinsics (``camera_info``; waits up to 5 s for the first)."""
        return self._info if self._info is not None else self.wait_for_info()

    def capture(self) -> RGBDFrame | None:
        """The first colour+depth pair taken at or after this call (its header stamp at
        most ``max_age`` s before the call: the same instant, give or take the camera's
        clock), waiting up to ``wait`` s; None when none comes (a dropped frame).

        A frame taken before the call would show the tool where it was, not where its
        readings say it is now: the situation would pair a new tool pose with an old ring
        pose (a ring in the jaws seen "away from the jaws")."""
        if self.pause is not None:
            with self.pause():
                return self._capture()
        return self._capture()

    def _capture(self) -> RGBDFrame | None:
        t_call = time.time()
        t_end = t_call + self.wait
        with self._lock:
            while True:
                f = self._frame
                if f is not None and f.timestamp > self._given and f.timestamp >= t_call - self.max_age:
                    self._given = f.timestamp
                    return f
                left = t_end - time.time()
                if left <= 0:
                    return None
                self._lock.wait(min(left, 0.005))
                if self.abort is not None and self.abort():
                    return None

    def point_cloud(self, frame: RGBDFrame) -> tuple[np.ndarray, np.ndarray]:
        """World points (N, 3) and colours (N, 3) in [0, 1] of the pixels with depth."""
        K = self.intrinsics
        v, u = np.nonzero(frame.depth > 0)
        z = frame.depth[v, u].astype(float)
        pc = np.column_stack([(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z])
        T = self.T_world_camera
        return pc @ T[:3, :3].T + T[:3, 3], frame.rgb[v, u].astype(float) / 255.0

    def close(self) -> None:
        pass


__all__ = ["DEFAULT_TOPICS", "RosDepthCamera"]
