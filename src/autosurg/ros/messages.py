"""ROS 1 message classes by type name, and the CRTK messages generated from their definitions.

``crtk_msgs`` is not packaged by Debian: its two message types the dVRK's arm interface
uses, ``crtk_msgs/OperatingState`` and ``crtk_msgs/StringStamped``, are defined by the
``.msg`` files shipped beside this module (the field lists of CRTK 1.x,
github.com/collaborative-robotics/crtk_msgs) and turned into Python classes at first use by
``genpy.dynamic.generate_dynamic``, the ROS 1 generator. Their MD5 sums are those of the
definitions' fields, so they interoperate with a dVRK's own ``crtk_msgs``.
"""

from __future__ import annotations

import importlib
import threading
from importlib import resources
from typing import Any  # noqa: F401

CRTK_TYPES = ("OperatingState", "StringStamped")
_CACHE: dict[str, type] = {}
_LOCK = threading.Lock()


class RosUnavailable(ImportError):
    """Debian's ROS 1 Python packages cannot be imported (``make ros`` installs them)."""


def ros_available() -> str:
    """ "" when rospy, genpy and the message packages import, else why not (one sentence)."""
    try:
        import genpy.dynamic  # noqa: F401
        import geometry_msgs.msg  # noqa: F401
        import rospy  # noqa: F401
        import sensor_msgs.msg  # noqa: F401
    except Exception as exc:  # ImportError, or a broken install
        return f"the ROS 1 Python packages are not importable ({exc}); run `make ros` (as root) to install them."
    return ""


def _generate_crtk() -> None:
    import genpy.dynamic
    from std_msgs.msg import Header

    header = Header._full_text
    for name in CRTK_TYPES:
        text = resources.files(__package__).joinpath("msg").joinpath(f"{name}.msg").read_text()
        full = text + "\n" + "=" * 80 + "\nMSG: std_msgs/Header\n" + header
        classes = genpy.dynamic.generate_dynamic(f"crtk_msgs/{name}", full)
        _CACHE[f"crtk_msgs/{name}"] = classes[f"crtk_msgs/{name}"]


def message_class(msg_type: str) -> type:
    """The class of ``msg_type`` (``"package/Name"``): CRTK types generated, others imported
    from their ROS 1 package.

    Raises
    ------
    RosUnavailable
        when the ROS 1 packages are missing; ValueError for a malformed or unknown name.
    """
    with _LOCK:
        if msg_type in _CACHE:
            return _CACHE[msg_type]
        why = ros_available()
        if why:
            raise RosUnavailable(why)
        pkg, _, name = msg_type.partition("/")
        if not pkg or not name:
            raise ValueError(f"Expected a message type 'package/Name', got {msg_type!r}.")
        if pkg == "crtk_msgs":
            if name not in CRTK_TYPES:
                raise ValueError(f"Expected a crtk_msgs type of {CRTK_TYPES}, got {name!r}.")
            _generate_crtk()
        else:
            try:
                _CACHE[msg_type] = getattr(importlib.import_module(f"{pkg}.msg"), name)
            except (ImportError, AttributeError):
                raise ValueError(f"Expected an installed ROS 1 message type, got {msg_type!r}.") from None
        return _CACHE[msg_type]


__all__ = ["CRTK_TYPES", "RosUnavailable", "message_class", "ros_available"]
