"""A local ROS 1 master (``roscore``) on 127.0.0.1 and a free port: what the tests and
``autosurg sim-node --master auto`` start, so that nothing listens beyond loopback."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import time


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def ros_env(uri: str, base: dict | None = None) -> dict:
    """An environment whose ROS 1 programs use the master at ``uri`` over loopback."""
    env = dict(os.environ if base is None else base)
    env.update(ROS_MASTER_URI=uri, ROS_IP="127.0.0.1", ROS_HOSTNAME="127.0.0.1")
    env.setdefault("ROS_HOME", os.path.join(os.environ.get("TMPDIR", "/tmp"), "autosurg-ros-home"))
    return env


class LocalMaster:
    """``roscore -p PORT`` on loopback, stopped by :meth:`stop` (or as a context manager).

    Raises
    ------
    FileNotFoundError
        when ``roscore`` is not installed; TimeoutError when it does not answer in ``timeout`` s.
    """

    def __init__(self, port: int | None = None, timeout: float = 20.0) -> None:
        exe = shutil.which("roscore")
        if exe is None:
            raise FileNotFoundError("roscore is not installed (run `make ros` as root).")
        self.port = port or free_port()
        self.uri = f"http://127.0.0.1:{self.port}"
        self.env = ros_env(self.uri)
        os.makedirs(self.env["ROS_HOME"], exist_ok=True)
        self.proc = subprocess.Popen(
            [exe, "-p", str(self.port)],
            env=self.env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        t_end = time.time() + timeout
        while time.time() < t_end:
            if self.proc.poll() is not None:
                raise RuntimeError(f"roscore exited with code {self.proc.returncode}.")
            if self._answers():
                return
            time.sleep(0.1)
        self.stop()
        raise TimeoutError(f"roscore did not answer on {self.uri} within {timeout:g} s.")

    def _answers(self) -> bool:
        import xmlrpc.client

        try:
            reply = xmlrpc.client.ServerProxy(self.uri).getSystemState("/autosurg")
            # the master's answer is [code, status message, system state]; code 1 is success
            return isinstance(reply, list) and len(reply) == 3 and reply[0] == 1
        except OSError:
            return False

    def stop(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)  # the roscore's own process group (rosmaster, rosout)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)

    def __enter__(self) -> LocalMaster:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


__all__ = ["LocalMaster", "free_port", "ros_env"]
