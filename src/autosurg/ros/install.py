"""Make Debian's ROS 1 Python packages importable from the project's virtual environment.

``python -m autosurg.ros.install`` (what ``make ros`` runs, after installing the Debian
packages) creates ``<venv site-packages>/../ros-debian/`` holding symbolic links to the
ROS modules of ``/usr/lib/python3/dist-packages`` (Debian's python3 is 3.11, like the
venv's, so their pure-Python and C extension modules load) and to those of their
dependencies the venv cannot import itself, and a ``zz_ros_debian.pth`` that *appends*
that directory to ``sys.path``. Only the linked names become visible, and they come after
the venv's own packages: Debian's numpy, yaml, setuptools etc. never shadow the venv's.
Idempotent: links are refreshed, nothing else is touched.
"""

from __future__ import annotations

import importlib.util
import site
import sys
from pathlib import Path

DEBIAN_DIST = Path("/usr/lib/python3/dist-packages")
#: The ROS client, the message packages and the bag API (always taken from Debian).
ROS_MODULES = (
    "rospy",
    "rosgraph",
    "roslib",
    "rospkg",
    "genpy",
    "genmsg",
    "std_msgs",
    "geometry_msgs",
    "sensor_msgs",
    "rosgraph_msgs",
    "catkin",
    "rosbag",
    "roslz4",
    "rosmaster",
    "rosparam",
    "rostopic",
    "rosnode",
    "roscpp",
)
#: Their dependencies, linked only when the venv lacks them.
DEPENDENCIES = (
    "defusedxml",
    "netifaces",
    "Cryptodome",
    "gnupg",
    "distro",
    "catkin_pkg",
    "docutils",
    "yaml",
    "dateutil",
    "pyparsing",
    "six",
)
PTH_NAME = "zz_ros_debian.pth"


def _entries(name: str) -> list[Path]:
    """Debian's files for a top-level module ``name`` (package dir, module file or extension)."""
    return sorted(
        p
        for p in DEBIAN_DIST.glob(f"{name}*")
        if p.name == name or p.name == f"{name}.py" or (p.name.startswith(f"{name}.") and p.suffix == ".so")
    )


def install(site_dir: Path | None = None) -> Path:
    """Create (or refresh) the link directory and the ``.pth`` file; return the directory.

    Raises
    ------
    FileNotFoundError
        when Debian's ``rospy`` is not installed (run ``make ros`` as root first).
    """
    if not _entries("rospy"):
        raise FileNotFoundError(f"Expected Debian's python3-rospy in {DEBIAN_DIST}; install it with `make ros`.")
    site_dir = Path(site_dir or site.getsitepackages()[0])
    links = site_dir.parent / "ros-debian"
    links.mkdir(exist_ok=True)
    names = list(ROS_MODULES) + [d for d in DEPENDENCIES if importlib.util.find_spec(d) is None or (links / d).exists()]
    for name in names:
        for src in _entries(name):
            dst = links / src.name
            if dst.is_symlink() or dst.exists():
                dst.unlink()
            dst.symlink_to(src)
    # a .pth line is appended to sys.path after the site-packages directory itself
    (site_dir / PTH_NAME).write_text(f"{links}\n")
    return links


if __name__ == "__main__":
    try:
        print(f"ROS 1 modules linked in {install()}")
    except FileNotFoundError as exc:
        print(f"autosurg: {exc}", file=sys.stderr)
        sys.exit(2)
