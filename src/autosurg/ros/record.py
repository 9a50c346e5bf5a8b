"""``--record FILE``: the run's topics written to a ROS 1 bag (``rosbag`` Python API).

Recorded: every arm topic the supervisor reads or sends (readings, goals, jaw, state
commands, operating_state, hold), the camera's ``camera_info`` and the sim node's ground
truth; the images only with ``images=True`` (about 2 MB a frame).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from .camera import DEFAULT_TOPICS

ARM_TOPICS = {
    "measured_cp": "geometry_msgs/PoseStamped",
    "setpoint_cp": "geometry_msgs/PoseStamped",
    "local/measured_cp": "geometry_msgs/PoseStamped",
    "servo_cp": "geometry_msgs/PoseStamped",
    "measured_js": "sensor_msgs/JointState",
    "setpoint_js": "sensor_msgs/JointState",
    "jaw/measured_js": "sensor_msgs/JointState",
    "jaw/move_jp": "sensor_msgs/JointState",
    "servo_jp": "sensor_msgs/JointState",
    "operating_state": "crtk_msgs/OperatingState",
    "state_command": "crtk_msgs/StringStamped",
    "hold": "std_msgs/Empty",
}


class Recorder:
    """``rosbag record`` of the run's topics into ``path``, in its own process (the C++
    recorder of Debian's ``rosbag``, ``/usr/lib/rosbag/record``: recording some 1600 messages a second from the
    supervisor's interpreter would starve its own subscribers); :meth:`close` stops it
    (SIGINT, so it closes the bag properly).

    Raises
    ------
    autosurg.world.InputError
        when ``rosbag`` is not installed or the recorder exits at once.
    """

    def __init__(
        self,
        transport: Any,
        path: str | Path,
        namespaces: list[str],
        camera_topics: dict[str, str] | None = None,
        images: bool = False,
    ) -> None:
        import subprocess

        from autosurg.world import InputError

        # the recorder itself (the rosbag script starts it in a process group of its own, so a
        # signal to the script leaves it recording)
        exe = "/usr/lib/rosbag/record" if Path("/usr/lib/rosbag/record").is_file() else None
        if exe is None:
            raise InputError("--record needs Debian's rosbag recorder /usr/lib/rosbag/record (run `make ros`).")
        cam = {**DEFAULT_TOPICS, **(camera_topics or {})}
        topics = [f"{ns}/{t}" for ns in namespaces for t in ARM_TOPICS] + [cam["info"], "/sim/ground_truth"]
        if images:
            topics += [cam["color"], cam["depth"]]
        self.path = Path(path)
        # its own process group: the SIGINT of close() must reach the recorder that the
        # rosbag script starts, not only the script
        self._proc = subprocess.Popen(
            [exe, "--tcpnodelay", "-O", str(self.path), *topics],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        time.sleep(0.5)
        if self._proc.poll() is not None:
            err = self._proc.stderr.read().strip()[-300:] if self._proc.stderr is not None else ""  # piped above
            raise InputError(f"--record: rosbag record exited at once ({err}).")
        time.sleep(1.0)  # let it subscribe before the run starts

    def close(self) -> None:
        import os
        import signal
        import subprocess

        if self._proc.poll() is None:
            os.killpg(self._proc.pid, signal.SIGINT)
            try:
                self._proc.wait(60)  # it writes its last chunk and the index first
            except subprocess.TimeoutExpired:
                os.killpg(self._proc.pid, signal.SIGKILL)
                self._proc.wait(5)
        active = self.path.with_name(self.path.name + ".active")
        if active.is_file() and not self.path.is_file():  # killed before it closed the bag
            import shutil

            subprocess.run(
                [shutil.which("rosbag") or "rosbag", "reindex", str(active)], capture_output=True, timeout=120
            )
            for backup in self.path.parent.glob(active.stem + ".orig.active"):
                backup.unlink()
            active.rename(self.path)


__all__ = ["ARM_TOPICS", "Recorder"]
