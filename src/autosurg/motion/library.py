"""The gesture library: one Cartesian DMP per gesture, saved without pickle.

Gesture names follow the ASP actions of the planner (``move(Arm,ring,Color)`` ->
``move_ring``, ``move(Arm,peg,Color)`` -> ``move_peg``, ``move(Arm,center)`` ->
``move_center``); the arm and colour only choose the start and goal poses, so one primitive
serves both arms and every colour.

File format (``.npz``, ``numpy.load(allow_pickle=False)``): for each gesture ``G`` the arrays
``G/weights_position (n_bases, 3)``, ``G/weights_orientation (n_bases, 3)``, ``G/duration``,
``G/n_demos``, and ``metadata``: a JSON string with the format version, each gesture's
:class:`~autosurg.motion.dmp.DMPConfig` and free-form information (sources, seeds, errors).
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from autosurg.world import InputError

from .demonstrations import Demonstration
from .dmp import CartesianDMP, DMPConfig

GESTURES: tuple[str, ...] = ("move_ring", "move_peg", "move_center")
FORMAT_VERSION = 1


def gesture_of_action(action: str) -> str:
    """Gesture name of an ASP action: ``"move(psm1,ring,red)"`` -> ``"move_ring"``.

    Also accepts the gesture names themselves.
    """
    a = action.replace(" ", "")
    if a in GESTURES:
        return a
    if a.startswith("move(") and a.endswith(")"):
        args = a[5:-1].split(",")
        if len(args) >= 2 and f"move_{args[1]}" in GESTURES:
            return f"move_{args[1]}"
    raise InputError(f"action {action!r}: expected move(Arm,ring,Color), move(Arm,peg,Color) or move(Arm,center).")


class GestureLibrary:
    """A mapping gesture name -> learned :class:`CartesianDMP`, with metadata for reuse."""

    def __init__(self) -> None:
        self.gestures: dict[str, CartesianDMP] = {}
        self.info: dict[str, dict[str, Any]] = {}

    def __contains__(self, name: str) -> bool:
        return name in self.gestures

    def __getitem__(self, name: str) -> CartesianDMP:
        if name not in self.gestures:
            known = ", ".join(self.gestures) or "none"
            raise InputError(f"gesture {name!r}: not in the library (gestures: {known}).")
        return self.gestures[name]

    def names(self) -> list[str]:
        return list(self.gestures)

    def for_action(self, action: str) -> CartesianDMP:
        """The primitive that executes an ASP ``move`` action."""
        return self[gesture_of_action(action)]

    def add(self, name: str, dmp: CartesianDMP, info: dict[str, Any] | None = None) -> None:
        if not isinstance(dmp, CartesianDMP) or not dmp.learned:
            raise InputError(f"gesture {name!r}: expected a learned CartesianDMP.")
        self.gestures[name] = dmp
        self.info[name] = dict(info or {})

    def learn(
        self,
        name: str,
        demos: Iterable[Demonstration],
        config: DMPConfig | None = None,
        info: dict[str, Any] | None = None,
    ) -> CartesianDMP:
        """Learn gesture ``name`` from its demonstrations and add it."""
        demos = list(demos)
        dmp = CartesianDMP(config).learn(demos)
        meta = {"n_demos": len(demos)}
        meta.update(info or {})
        self.add(name, dmp, meta)
        return dmp

    @classmethod
    def from_demonstrations(cls, demos: Iterable[Demonstration], config: DMPConfig | None = None) -> GestureLibrary:
        """Group demonstrations by ``meta["gesture"]`` and learn one primitive per gesture."""
        groups: dict[str, list[Demonstration]] = {}
        for d in demos:
            if not d.gesture:
                raise InputError(f"{d.name}: has no 'gesture' in its metadata.")
            groups.setdefault(d.gesture, []).append(d)
        lib = cls()
        for name in sorted(groups, key=lambda g: (GESTURES.index(g) if g in GESTURES else 99, g)):
            seeds = sorted({seed for d in groups[name] if (seed := d.meta.get("seed")) is not None})
            lib.learn(name, groups[name], config, {"seeds": seeds})
        return lib

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        if path.suffix != ".npz":
            raise InputError(f"{path}: a gesture library is saved as a .npz file.")
        if not self.gestures:
            raise InputError("gesture library: nothing to save, no gesture learned.")
        arrays: dict[str, np.ndarray] = {}
        meta: dict[str, Any] = {
            "format": "autosurg-gestures",
            "version": FORMAT_VERSION,
            "frame": "world",
            "quaternion": "wxyz",
            "gestures": {},
        }
        for name, dmp in self.gestures.items():
            for k, v in dmp.to_arrays().items():
                arrays[f"{name}/{k}"] = np.asarray(v)
            meta["gestures"][name] = {"config": asdict(dmp.config), "info": self.info.get(name, {})}
        arrays["metadata"] = np.array(json.dumps(meta, sort_keys=True, default=_json_default))
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, allow_pickle=False, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path, backend: str | None = None) -> GestureLibrary:
        path = Path(path)
        if not path.is_file():
            raise InputError(f"{path}: no such gesture library file.")
        try:
            with np.load(path, allow_pickle=False) as z:
                if "metadata" not in z.files:
                    raise InputError(f"{path}: is not an autosurg gesture library (no metadata).")
                meta = json.loads(str(z["metadata"]))
                data = {k: z[k] for k in z.files}
        except (OSError, ValueError, json.JSONDecodeError) as exc:
            if isinstance(exc, InputError):
                raise
            raise InputError(f"{path}: cannot be read as a gesture library ({exc.__class__.__name__}).") from None
        if meta.get("format") != "autosurg-gestures" or meta.get("version") != FORMAT_VERSION:
            raise InputError(f"{path}: expected an autosurg-gestures file of version {FORMAT_VERSION}.")
        lib = cls()
        try:
            for name, g in meta["gestures"].items():
                dmp = CartesianDMP(DMPConfig(**g["config"]), backend=backend)
                dmp.load_arrays(
                    {k: data[f"{name}/{k}"] for k in ("weights_position", "weights_orientation", "duration", "n_demos")}
                )
                lib.add(name, dmp, g.get("info", {}))
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            if isinstance(exc, InputError):
                raise
            raise InputError(f"{path}: is a damaged gesture library ({exc.__class__.__name__}: {exc}).") from None
        return lib

    def check_complete(self, source: str = "gesture library") -> GestureLibrary:
        """Self, when it has every gesture the supervisor executes (:data:`GESTURES`), each with
        a finite positive duration and finite weights; otherwise one sentence naming what is wrong.

        Raises
        ------
        InputError
        """
        missing = [g for g in GESTURES if g not in self.gestures]
        if missing:
            raise InputError(
                f"{source}: has no {', '.join(missing)} gesture (a run needs {', '.join(GESTURES)}; "
                f"it has {', '.join(self.gestures) or 'none'})."
            )
        for g in GESTURES:
            dmp = self.gestures[g]
            arrays = dmp.to_arrays()
            if not (np.isfinite(dmp.duration) and dmp.duration > 0):
                raise InputError(f"{source}: gesture {g} has duration {dmp.duration!r} s; expected a positive number.")
            if not all(np.isfinite(np.asarray(v, float)).all() for v in arrays.values()):
                raise InputError(f"{source}: gesture {g} has weights that are not finite numbers.")
        return self


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)
