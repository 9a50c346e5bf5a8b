"""Recorded executions of a gesture: the in-memory type, our on-disk format, a JIGSAWS reader.

On-disk format (one file per execution; ``.npz`` or ``.csv``), world frame, SI units:

* NPZ (``numpy.savez``, no pickle): ``timestamps (n,)`` s, ``position (n, 3)`` m (tool tip),
  ``quaternion (n, 4)`` (w, x, y, z) of the tool frame, ``jaw (n,)`` rad, and ``meta`` a
  0-d string array holding a JSON object (``gesture``, ``arm``, ``target``, ``user``,
  ``trial``, ``frame``, ``seed`` ...).
* CSV: a first line ``# {json meta}``, a header ``t,x,y,z,qw,qx,qy,qz,jaw``, one row per sample.

JIGSAWS kinematics (Gao et al. 2014) are whitespace-separated text files with 76 columns per
line, sampled at 30 Hz; 1-based columns used here: slave left tool tip position 39-41,
rotation matrix 42-50 (row-major), gripper angle 57; slave right 58-60, 61-69, 76.
Positions are in the JIGSAWS camera frame (not our world frame); the loader says so in ``meta``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from autosurg.world import InputError
from autosurg.world.rotations import check_quaternions, matrix_to_quaternion

CSV_HEADER = "t,x,y,z,qw,qx,qy,qz,jaw"
JIGSAWS_COLUMNS = 76
JIGSAWS_RATE_HZ = 30.0
# 0-based slices of the JIGSAWS slave manipulators: (position, rotation, gripper)
_JIGSAWS = {"left": (slice(38, 41), slice(41, 50), 56), "right": (slice(57, 60), slice(60, 69), 75)}


@dataclass(frozen=True)
class Demonstration:
    """One execution of a gesture.

    Attributes
    ----------
    timestamps : (n,) s, increasing
    position : (n, 3) m, tool tip in ``meta["frame"]`` (default world)
    quaternion : (n, 4) (w, x, y, z), unit
    jaw : (n,) rad
    meta : JSON-serialisable description (gesture, arm, target, user, trial, seed, ...)
    """

    timestamps: np.ndarray
    position: np.ndarray
    quaternion: np.ndarray
    jaw: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        name = self.name
        t = np.asarray(self.timestamps, dtype=float).reshape(-1)
        p = np.asarray(self.position, dtype=float)
        q = np.asarray(self.quaternion, dtype=float)
        j = np.asarray(self.jaw, dtype=float).reshape(-1)
        n = t.shape[0]
        if p.shape != (n, 3) or q.shape != (n, 4) or j.shape != (n,):
            raise InputError(
                f"{name}: expected position (n, 3), quaternion (n, 4) and jaw (n,) for {n} timestamps, "
                f"got {p.shape}, {q.shape} and {j.shape}."
            )
        if n == 0:
            raise InputError(f"{name}: has no samples.")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p)) and np.all(np.isfinite(j))):
            raise InputError(f"{name}: contains NaN or infinite values.")
        q = check_quaternions(q, name)
        for k, v in (("timestamps", t), ("position", p), ("quaternion", q), ("jaw", j)):
            object.__setattr__(self, k, v)

    @property
    def name(self) -> str:
        m = self.meta or {}
        return str(m.get("name") or m.get("source") or "demonstration")

    @property
    def gesture(self) -> str | None:
        return (self.meta or {}).get("gesture")

    @property
    def duration(self) -> float:
        return float(self.timestamps[-1] - self.timestamps[0])


def save_demonstration(demo: Demonstration, path: str | Path) -> Path:
    """Write ``demo`` to ``path`` (format chosen by the suffix, ``.npz`` or ``.csv``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = json.dumps(demo.meta, sort_keys=True)
    if path.suffix == ".npz":
        np.savez(
            path,
            timestamps=demo.timestamps,
            position=demo.position,
            quaternion=demo.quaternion,
            jaw=demo.jaw,
            meta=np.array(meta),
        )
    elif path.suffix == ".csv":
        data = np.column_stack([demo.timestamps, demo.position, demo.quaternion, demo.jaw])
        with open(path, "w") as fh:
            fh.write(f"# {meta}\n{CSV_HEADER}\n")
            np.savetxt(fh, data, delimiter=",", fmt="%.9g")
    else:
        raise InputError(f"{path}: expected a .npz or .csv file name.")
    return path


def load_demonstration(path: str | Path) -> Demonstration:
    """Read one demonstration written by :func:`save_demonstration`."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such demonstration file.")
    try:
        if path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as z:
                missing = {"timestamps", "position", "quaternion", "jaw"} - set(z.files)
                if missing:
                    raise InputError(f"{path}: missing arrays {', '.join(sorted(missing))}.")
                meta = json.loads(str(z["meta"])) if "meta" in z.files else {}
                arrays = [z[k] for k in ("timestamps", "position", "quaternion", "jaw")]
        elif path.suffix == ".csv":
            with open(path) as fh:
                first = fh.readline()
                header = fh.readline().strip()
            if not first.startswith("#") or header != CSV_HEADER:
                raise InputError(f"{path}: expected a '# {{meta}}' line and the header {CSV_HEADER}.")
            meta = json.loads(first[1:])
            data = np.atleast_2d(np.loadtxt(path, delimiter=",", skiprows=2))
            if data.shape[1] != 9:
                raise InputError(f"{path}: expected 9 columns, got {data.shape[1]}.")
            arrays = [data[:, 0], data[:, 1:4], data[:, 4:8], data[:, 8]]
        else:
            raise InputError(f"{path}: expected a .npz or .csv demonstration file.")
    except (OSError, ValueError, json.JSONDecodeError) as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(f"{path}: cannot be read as a demonstration ({exc.__class__.__name__}).") from None
    meta = dict(meta)
    meta.setdefault("source", str(path))
    meta["name"] = str(path)
    t, position, quaternion, jaw = arrays
    return Demonstration(t, position, quaternion, jaw, meta=meta)


def load_demonstrations(folder: str | Path) -> list[Demonstration]:
    """All ``*.npz`` / ``*.csv`` demonstrations under ``folder`` (recursively, sorted by path)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder}: is not a directory of demonstrations.")
    files = sorted(p for p in folder.rglob("*") if p.suffix in (".npz", ".csv") and p.is_file())
    if not files:
        raise InputError(f"{folder}: contains no .npz or .csv demonstration files.")
    return [load_demonstration(p) for p in files]


def load_jigsaws_kinematics(
    path: str | Path, side: str = "left", rate_hz: float = JIGSAWS_RATE_HZ, meta: dict[str, Any] | None = None
) -> Demonstration:
    """Read one slave manipulator of a JIGSAWS kinematics file as a :class:`Demonstration`.

    Parameters
    ----------
    path : text file, 76 whitespace-separated numbers per line
    side : "left" or "right" slave manipulator
    rate_hz : sampling rate (JIGSAWS: 30 Hz); timestamps are ``k / rate_hz``
    """
    path = Path(path)
    if side not in _JIGSAWS:
        raise InputError(f"side: expected left or right, got {side!r}.")
    if not path.is_file():
        raise InputError(f"{path}: no such JIGSAWS kinematics file.")
    try:
        data = np.atleast_2d(np.loadtxt(path))
    except ValueError:
        raise InputError(f"{path}: is not a table of numbers.") from None
    if data.shape[1] != JIGSAWS_COLUMNS:
        raise InputError(
            f"{path}: expected {JIGSAWS_COLUMNS} columns per line (JIGSAWS kinematics), got {data.shape[1]}."
        )
    ps, rs, gi = _JIGSAWS[side]
    R = data[:, rs].reshape(-1, 3, 3)
    info = {"source": str(path), "format": "jigsaws", "side": side, "frame": "jigsaws_camera", "rate_hz": rate_hz}
    info.update(meta or {})
    info["name"] = f"{path}:{side}"
    return Demonstration(
        np.arange(data.shape[0]) / rate_hz, data[:, ps], matrix_to_quaternion(R), data[:, gi], meta=info
    )
