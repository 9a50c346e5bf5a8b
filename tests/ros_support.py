"""Shared by the ROS tests: skip (with the reason printed) only where Debian's ROS 1
packages are not installed and cannot be installed."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _try_install() -> None:
    # `make ros` links Debian's modules into the venv; with the packages present but not
    # linked (a fresh venv), link them now
    if Path("/usr/lib/python3/dist-packages/rospy").is_dir():
        subprocess.run(
            [sys.executable, "-m", "autosurg.ros.install"],
            cwd=ROOT,
            capture_output=True,
            env={"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"},
        )


def require_ros(master: bool = False) -> None:
    """Skip the calling test module, saying why, when ROS 1 is not usable here."""
    from autosurg.ros import ros_available

    why = ros_available()
    if why:
        _try_install()
        import importlib
        import site

        importlib.invalidate_caches()
        for d in site.getsitepackages():  # the .pth written just now
            site.addsitedir(d)
        why = ros_available()
    if why:
        print(f"skipping the ROS tests: {why}", file=sys.stderr)
        pytest.skip(why, allow_module_level=True)
    if master and shutil.which("roscore") is None:
        why = "roscore is not installed (make ros installs Debian's ros-core)."
        print(f"skipping the ROS tests: {why}", file=sys.stderr)
        pytest.skip(why, allow_module_level=True)
