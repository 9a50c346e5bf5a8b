"""Conversions between autosurg's types and ROS messages (ROS 1 field names; stamps and
the CameraInfo matrix go through the :class:`~.transport.Transport`).

Quaternions: autosurg is (w, x, y, z), ROS is (x, y, z, w): converted here and only here.
Depth images: ``32FC1`` metres or ``16UC1`` millimetres (REP 118, what realsense-ros
publishes for aligned depth); 0 means no return in both.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from autosurg.interfaces import CameraIntrinsics
from autosurg.world import Pose


def rotation_quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """(w, x, y, z), w >= 0, of a rotation matrix ``R`` (3, 3), as :func:`autosurg.world.matrix_to_quaternion`.

    The publishers' hot path (16 poses every 10 ms in the sim node): Shepperd's method on the
    largest diagonal term (Shepperd, J. Guidance and Control 1(3), 1978), a few microseconds,
    where the SVD projection and scipy of ``matrix_to_quaternion`` take about 100. A matrix
    further than 1e-9 from orthonormal (not a product of rotations) takes that robust path."""
    R = np.asarray(R, float)
    if R.shape != (3, 3) or np.abs(R @ R.T - _I3).max() > 1e-9 or np.linalg.det(R) < 0:
        from autosurg.world.rotations import matrix_to_quaternion

        w, x, y, z = (float(v) for v in matrix_to_quaternion(R))
        return w, x, y, z
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    tr = a + e + i
    if tr >= max(a, e, i):
        r = (1.0 + tr) ** 0.5
        w, x, y, z = 0.5 * r, (h - f) / (2 * r), (c - g) / (2 * r), (d - b) / (2 * r)
    elif a >= e and a >= i:
        r = (1.0 + a - e - i) ** 0.5
        w, x, y, z = (h - f) / (2 * r), 0.5 * r, (b + d) / (2 * r), (c + g) / (2 * r)
    elif e >= i:
        r = (1.0 - a + e - i) ** 0.5
        w, x, y, z = (c - g) / (2 * r), (b + d) / (2 * r), 0.5 * r, (f + h) / (2 * r)
    else:
        r = (1.0 - a - e + i) ** 0.5
        w, x, y, z = (d - b) / (2 * r), (c + g) / (2 * r), (f + h) / (2 * r), 0.5 * r
    n = (w * w + x * x + y * y + z * z) ** 0.5
    s = (1.0 if w >= 0 else -1.0) / n
    return w * s, x * s, y * s, z * s


_I3 = np.eye(3)
_I3.setflags(write=False)


def pose_msg(tr: Any, T: np.ndarray, t: float, frame_id: str) -> Any:
    """A ``geometry_msgs/PoseStamped`` of transform ``T`` (4, 4) in ``frame_id`` at ``t`` (s)."""
    msg = tr.message("geometry_msgs/PoseStamped")()
    msg.header.stamp, msg.header.frame_id = tr.stamp(t), frame_id
    T = np.asarray(T, float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"Expected a finite (4, 4) transform, got shape {T.shape}.")
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in T[:3, 3])
    w, x, y, z = rotation_quaternion(T[:3, :3])
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = x, y, z, w
    return msg


def msg_pose(msg: Any) -> Pose:
    """The :class:`Pose` of a ``PoseStamped`` (its frame is ``msg.header.frame_id``).

    Raises
    ------
    ValueError
        for a non-finite position or a quaternion far from unit norm.
    """
    p, o = msg.pose.position, msg.pose.orientation
    q = np.array([o.w, o.x, o.y, o.z], float)
    n = np.linalg.norm(q)
    if not np.isfinite(n) or abs(n - 1.0) > 1e-3:
        raise ValueError(f"Expected a unit quaternion in the pose message, got norm {n:.6g}.")
    return Pose(np.array([p.x, p.y, p.z], float), q / n)


def joint_msg(tr: Any, position: np.ndarray | Sequence[float], t: float, names: tuple[str, ...] = ()) -> Any:
    """A ``sensor_msgs/JointState`` with ``position`` (n,) at ``t``."""
    msg = tr.message("sensor_msgs/JointState")()
    msg.header.stamp = tr.stamp(t)
    msg.name = list(names)
    msg.position = [float(v) for v in np.ravel(position)]
    return msg


def image_msg(tr: Any, array: np.ndarray, t: float, frame_id: str, encoding: str) -> Any:
    """A ``sensor_msgs/Image``: ``rgb8`` (H, W, 3) uint8, ``32FC1`` (H, W) float32 m or
    ``16UC1`` (H, W) uint16 mm."""
    msg = tr.message("sensor_msgs/Image")()
    msg.header.stamp, msg.header.frame_id = tr.stamp(t), frame_id
    a = np.ascontiguousarray(array)
    msg.height, msg.width, msg.encoding, msg.is_bigendian = a.shape[0], a.shape[1], encoding, 0
    msg.step = a.strides[0]
    msg.data = a.tobytes()
    return msg


_DTYPES = {"rgb8": (np.uint8, 3), "bgr8": (np.uint8, 3), "32FC1": (np.float32, 1), "16UC1": (np.uint16, 1)}


def msg_image(msg: Any) -> np.ndarray:
    """The array of an ``Image`` message: (H, W, 3) uint8 RGB for ``rgb8``/``bgr8``, (H, W)
    float32 metres for ``32FC1`` and ``16UC1`` (millimetres converted).

    Raises
    ------
    ValueError
        for another encoding or a data size that does not match the header.
    """
    if msg.encoding not in _DTYPES:
        raise ValueError(f"Expected an image encoding of {tuple(_DTYPES)}, got {msg.encoding!r}.")
    dtype, ch = _DTYPES[msg.encoding]
    dt = np.dtype(dtype).newbyteorder(">" if msg.is_bigendian else "<")
    row = msg.width * ch * dt.itemsize
    if msg.step < row or len(msg.data) < msg.step * msg.height:
        raise ValueError(
            f"Expected {msg.height} rows of {row} bytes in the {msg.encoding} image, got {len(msg.data)} bytes."
        )
    buf = np.frombuffer(msg.data, dtype=np.uint8, count=msg.step * msg.height).reshape(msg.height, msg.step)[:, :row]
    a = np.ascontiguousarray(buf).view(dt).reshape((msg.height, msg.width, ch) if ch > 1 else (msg.height, msg.width))
    if msg.encoding == "bgr8":
        return a[..., ::-1].copy()
    if msg.encoding == "16UC1":
        return a.astype(np.float32) * np.float32(0.001)
    return a.astype(dtype, copy=True)


def camera_info_msg(tr: Any, K: CameraIntrinsics, t: float, frame_id: str) -> Any:
    """A ``sensor_msgs/CameraInfo`` of pinhole intrinsics (no distortion, plumb_bob)."""
    msg = tr.message("sensor_msgs/CameraInfo")()
    msg.header.stamp, msg.header.frame_id = tr.stamp(t), frame_id
    msg.width, msg.height, msg.distortion_model = K.width, K.height, "plumb_bob"
    msg.D = [0.0] * 5
    tr.set_camera_matrix(msg, [K.fx, 0.0, K.cx, 0.0, K.fy, K.cy, 0.0, 0.0, 1.0])
    msg.R = [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0]
    msg.P = [K.fx, 0.0, K.cx, 0.0, 0.0, K.fy, K.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return msg


def msg_intrinsics(tr: Any, msg: Any) -> CameraIntrinsics:
    """The pinhole intrinsics of a ``CameraInfo`` (distortion is ignored: the D435's colour
    stream is rectified).

    Raises
    ------
    ValueError
        for a zero focal length or image size.
    """
    k = tr.camera_matrix(msg)
    if msg.width <= 0 or msg.height <= 0 or k[0] <= 0 or k[4] <= 0:
        raise ValueError(
            f"Expected a camera_info with a positive size and focal lengths, got {msg.width}x{msg.height}, K={k}."
        )
    return CameraIntrinsics(int(msg.width), int(msg.height), float(k[0]), float(k[4]), float(k[2]), float(k[5]))


__all__ = [
    "camera_info_msg",
    "image_msg",
    "joint_msg",
    "msg_image",
    "msg_intrinsics",
    "msg_pose",
    "pose_msg",
    "rotation_quaternion",
]
