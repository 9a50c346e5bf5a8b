"""Perception in its own process, for a robot on a live link (:mod:`.ros_episode`).

:class:`.sensing.CameraSensor` runs the vision pipeline in the caller's interpreter; parts
of it (Open3D's clustering and down-sampling) hold the interpreter lock for tens of
milliseconds, during which the ROS subscriber threads cannot take the arms' readings in, so
they arrive late and the stale-data watchdog (30 ms) stops the robot for nothing (measured:
reading transport p99 39 ms, max 90 ms with perception in the supervisor's process).
:class:`ProcessSensor` captures the frame here and hands it to a :class:`CameraSensor` in a
worker process; while it waits for the answer the lock is free. Same attributes and results
as :class:`CameraSensor` (the instrument's cloud included, for the online correction).
"""

from __future__ import annotations

import contextlib
import time
from typing import Any

import numpy as np

from autosurg.awareness import RingSighting


class _FrameCamera:
    """A camera that returns the frame it was handed (the worker's side)."""

    def __init__(self, intrinsics: Any, T_world_camera: np.ndarray) -> None:
        self.intrinsics, self.T_world_camera = intrinsics, T_world_camera
        self.frame = None

    def capture(self) -> Any:
        f, self.frame = self.frame, None
        return f

    def close(self) -> None:
        pass


def _worker(conn: Any, intrinsics: Any, T_world_camera: np.ndarray, seed: int, expected_pegs: dict) -> None:
    from autosurg.perception import Vision
    from autosurg.ros.clock import normal_priority

    normal_priority()  # long computations: never real-time, whatever the supervisor runs at

    from .sensing import CameraSensor

    cam = _FrameCamera(intrinsics, T_world_camera)
    sensor = CameraSensor(cam, Vision(seed=seed, viewpoint=T_world_camera[:3, 3], expected_pegs=expected_pegs))
    conn.send("ready")
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            return
        if msg is None:
            return
        frame, t, T = msg
        cam.frame, cam.T_world_camera = frame, T
        out = sensor.sense(t)
        conn.send((out, sensor.last_status, sensor.last_cloud, sensor.refused, sensor.pegs()))


class ProcessSensor:
    """A :class:`.sensing.CameraSensor` whose vision runs in a worker process.

    Parameters
    ----------
    camera : DepthCamera (captured here, in the caller's process)
    seed, expected_pegs : of the :class:`autosurg.perception.Vision` built in the worker
    clock : optional :class:`autosurg.ros.WallClock`: each frame is processed inside its
        ``paused()`` block ("stop and look": the loop's time stands still meanwhile)
    """

    name = "camera"

    def __init__(self, camera: Any, seed: int, expected_pegs: dict, clock: Any = None) -> None:
        import multiprocessing as mp

        self.camera, self.clock = camera, clock
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(
            target=_worker,
            args=(child, camera.intrinsics, np.asarray(camera.T_world_camera), seed, dict(expected_pegs)),
            name="autosurg-perception",
            daemon=True,
        )
        self._proc.start()
        self._ready = False
        self.last_rgb: np.ndarray | None = None
        self.last_cloud: tuple[np.ndarray, np.ndarray, float] | None = None
        self.last_status = ""
        self.frames, self.dropped, self.refused = 0, 0, 0
        self.time_s = 0.0
        self._pegs: dict = {}

    def wait_ready(self, timeout: float = 60.0) -> bool:
        """Wait for the worker to import and build its pipeline (True when it did)."""
        if not self._ready and self._conn.poll(timeout):
            self._ready = self._conn.recv() == "ready"
        return self._ready

    def sense(self, t: float) -> dict[str, RingSighting | None] | None:
        """As :meth:`.sensing.CameraSensor.sense`."""
        if self.clock is None:
            return self._sense(t)
        with self.clock.paused():
            return self._sense(t)

    def _sense(self, t: float) -> dict[str, RingSighting | None] | None:
        t0 = time.perf_counter()
        try:
            if not self.wait_ready():
                self.last_status = "the perception process did not start"
                return None
            frame = self.camera.capture()
            if frame is None:
                self.dropped += 1
                self.last_status = "frame dropped"
                return None
            self.frames += 1
            self.last_rgb = frame.rgb
            self._conn.send((frame, t, np.asarray(self.camera.T_world_camera)))
            out, self.last_status, self.last_cloud, self.refused, self._pegs = self._conn.recv()
            return out
        finally:
            self.time_s += time.perf_counter() - t0

    def pegs(self) -> dict[str, tuple[float, float]]:
        return dict(self._pegs)

    def snapshot(self) -> np.ndarray | None:
        return self.last_rgb

    def close(self) -> None:
        with contextlib.suppress(OSError):  # the worker is gone already (BrokenPipeError is an OSError)
            self._conn.send(None)
        self._proc.join(timeout=3.0)
        if self._proc.is_alive():
            self._proc.terminate()
        close = getattr(self.camera, "close", None)
        if close is not None:
            close()


__all__ = ["ProcessSensor"]
