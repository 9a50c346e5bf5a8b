"""Sensors: ring sightings for situation awareness, from the camera or (debugging) ground truth.

:class:`CameraSensor` captures an RGB-D frame from any :class:`autosurg.interfaces.DepthCamera`,
back-projects every ``stride``-th pixel to the world frame (the voxel grid of the vision
pipeline is 1 mm, and at 0.2 m one pixel spans 0.33 mm, so a stride of 2 loses nothing the
pipeline would keep and quarters the cloud) and runs :class:`autosurg.perception.Vision`.
:class:`OracleSensor` reads the simulator's ground truth instead (``--oracle``).
"""

from __future__ import annotations

import time
from typing import Any, Protocol

import numpy as np

from autosurg.awareness import RingSighting
from autosurg.perception import CameraImage
from autosurg.world import RING_COLOURS


class Sensor(Protocol):
    """What the supervisor senses through: ring sightings per frame, the pegs found, the
    counters the outcome reports, and what the corrections and the report look at.

    ``camera``: the DepthCamera frames come from (None: no camera, e.g. an oracle without
    snapshots); ``last_rgb``: the last frame's colour image (H, W, 3) uint8, None before
    one; ``last_cloud``: the last frame's world points (N, 3), colours (N, 3) and time
    (s), None when the sensor makes no cloud (then the instrument is not looked for).
    """

    name: str
    camera: Any
    last_rgb: np.ndarray | None
    last_cloud: tuple[np.ndarray, np.ndarray, float] | None
    last_status: str
    frames: int
    dropped: int
    refused: int
    time_s: float

    def sense(self, t: float) -> dict[str, RingSighting | None] | None: ...

    def pegs(self) -> dict[str, tuple[float, float]]: ...

    def snapshot(self) -> np.ndarray | None: ...

    def close(self) -> None: ...


class CameraSensor:
    """Camera + vision pipeline.

    Parameters
    ----------
    camera : DepthCamera (intrinsics, T_world_camera, capture())
    vision : autosurg.perception.Vision
    stride : pixel stride of the back-projection
    """

    name = "camera"

    def __init__(self, camera: Any, vision: Any, stride: int = 2) -> None:
        from autosurg.perception import STATUS_OK

        self.camera, self.vision, self.stride = camera, vision, int(stride)
        self._ok = STATUS_OK
        K = camera.intrinsics
        v, u = np.mgrid[0 : K.height : self.stride, 0 : K.width : self.stride]
        self._rays = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones(u.shape)], axis=-1).reshape(-1, 3)
        self._sl = (slice(0, K.height, self.stride), slice(0, K.width, self.stride))
        self.last_rgb: np.ndarray | None = None
        #: The last frame's world points (N, 3), colours (N, 3) and time (s): the instrument
        #: is seen in it (:mod:`.corrections`).
        self.last_cloud: tuple[np.ndarray, np.ndarray, float] | None = None
        self.last_status = ""
        self.frames = 0
        self.dropped = 0
        self.refused = 0  # frames perception refused (no board, bad depth, ...)
        self.time_s = 0.0  # wall time spent in capture + cloud + vision

    def cloud(self, rgb: np.ndarray, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points (N, 3) and colours (N, 3) in [0, 1] of the strided pixels with depth."""
        z = depth[self._sl].reshape(-1)
        ok = z > 0
        pc = self._rays[ok] * z[ok, None]
        T = self.camera.T_world_camera
        pts = pc @ T[:3, :3].T + T[:3, 3]
        cols = rgb[self._sl].reshape(-1, 3)[ok].astype(np.float64) / 255.0
        return pts, cols

    def frame_problem(self, frame: Any) -> str:
        """Why a captured frame cannot be used ('' when it can): the colour image must be a
        numeric (H, W, 3) array and the depth a numeric (H, W) array (m), H x W the intrinsics'."""
        K = self.camera.intrinsics
        shape = (int(K.height), int(K.width))
        rgb, depth = getattr(frame, "rgb", None), getattr(frame, "depth", None)
        for name, a, want in (("colour image", rgb, shape + (3,)), ("depth image", depth, shape)):
            if not isinstance(a, np.ndarray):
                return f"the frame's {name} is a {type(a).__name__}, expected an array of shape {want}."
            if a.shape != want:
                return f"the frame's {name} has shape {a.shape}, expected {want}."
            if a.dtype.kind not in "uif":
                return f"the frame's {name} has dtype {a.dtype}, expected numbers."
        return ""

    def sense(self, t: float) -> dict[str, RingSighting | None] | None:
        """Sightings of every ring colour (None: not retrieved), or None for a dropped frame
        or one perception refused (``last_status`` says why): such a frame says nothing about
        the rings, so it must not count as "not seen"."""
        t0 = time.perf_counter()
        frame = self.camera.capture()
        if frame is None:
            self.dropped += 1
            self.last_status = "frame dropped"
            self.time_s += time.perf_counter() - t0
            return None
        self.frames += 1
        problem = self.frame_problem(frame)
        if problem:
            # a camera bridge may hand over anything: such a frame says nothing, like a dropped one
            self.refused += 1
            self.last_status = f"bad_frame: {problem}"
            self.time_s += time.perf_counter() - t0
            return None
        self.last_rgb = frame.rgb
        pts, cols = self.cloud(frame.rgb, frame.depth)
        self.last_cloud = (pts, cols, t)
        # the colour image lets perception find a peg the stereo shadow of a near shaft hides
        # from depth (used on the frame that sets up the scene only)
        image = CameraImage(frame.rgb, frame.depth, self.camera.intrinsics.matrix(), self.camera.T_world_camera)
        res = self.vision.process(pts, cols, t, image=image)
        self.last_status = res.status if not res.message else f"{res.status}: {res.message}"
        if res.status != self._ok:
            self.refused += 1
            self.time_s += time.perf_counter() - t0
            return None
        out: dict[str, RingSighting | None] = {}
        for c in RING_COLOURS:
            o = res.rings[c]
            out[c] = (
                RingSighting(c, np.asarray(o.centre), np.asarray(o.normal), np.asarray(o.points), t)
                if o.retrieved
                else None
            )
        self.time_s += time.perf_counter() - t0
        return out

    def pegs(self) -> dict[str, tuple[float, float]]:
        """Peg positions found on the first frame (empty before), and on the frame after
        :meth:`seek_missing_pegs`."""
        return {n: (float(p.position[0]), float(p.position[1])) for n, p in self.vision.pegs.items()}

    def seek_missing_pegs(self) -> None:
        """Look again, on the next frame, for the expected pegs not found yet."""
        self.vision.seek_missing_pegs()

    def snapshot(self) -> np.ndarray | None:
        """The RGB image (H, W, 3) uint8 of the last frame, or a fresh capture."""
        if self.last_rgb is None:
            f = self.camera.capture()
            if f is not None:
                self.last_rgb = f.rgb
        return self.last_rgb

    def close(self) -> None:
        close = getattr(self.camera, "close", None)
        if close is not None:
            close()


class OracleSensor:
    """Ground-truth sightings from a :class:`autosurg.sim.SimWorld` (a debugging aid): rings in
    view (in play, not occluded by a fault) with their true pose; dropped frames still drop.
    A ring is symmetric under a flip, so, like perception, the sighting's normal points up
    (world +z side) whichever side of the simulated ring body faces up.

    ``camera`` (optional) is used only for report snapshots.
    """

    name = "oracle"

    def __init__(self, world: Any, camera: Any | None = None) -> None:
        self.world, self.camera = world, camera
        self.last_rgb: np.ndarray | None = None
        self.last_cloud: tuple[np.ndarray, np.ndarray, float] | None = None  # no cloud: the instrument is not seen
        self.last_status = ""
        self.frames = 0
        self.dropped = 0
        self.refused = 0
        self.time_s = 0.0

    def sense(self, t: float) -> dict[str, RingSighting | None] | None:
        t0 = time.perf_counter()
        w = self.world
        if w.frame_dropped():
            self.dropped += 1
            self.last_status = "frame dropped"
            return None
        self.last_status = "ok"
        self.frames += 1
        out: dict[str, RingSighting | None] = {}
        for c in RING_COLOURS:
            if w.ring_in_view(c):
                T = w.ring_transform(c)
                normal = T[:3, 2] if T[2, 2] >= 0 else -T[:3, 2]
                out[c] = RingSighting(c, T[:3, 3].copy(), normal.copy(), np.zeros((0, 3)), t)
            else:
                out[c] = None
        self.time_s += time.perf_counter() - t0
        return out

    def pegs(self) -> dict[str, tuple[float, float]]:
        return {p: (float(xy[0]), float(xy[1])) for p, xy in self.world.scenario.pegs.items()}

    def snapshot(self) -> np.ndarray | None:
        if self.camera is None:
            return None
        f = self.camera.capture()
        if f is not None:
            self.last_rgb = f.rgb
        return self.last_rgb

    def close(self) -> None:
        if self.camera is not None:
            self.camera.close()


__all__ = ["CameraSensor", "OracleSensor", "Sensor"]
