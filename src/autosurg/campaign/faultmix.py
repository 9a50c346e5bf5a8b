"""Seeds and seeded random fault mixes of campaign episodes.

Seeds: episode ``i`` of a campaign with master seed ``s`` draws its scenario seed and episode
seed from ``numpy.random.SeedSequence([s, i])`` (:func:`episode_seeds`); the episode seed
seeds the fault mix, the world's hidden errors and readings, the camera noise, the RANSAC
and the demonstrations. The built-in scenarios' default schedules name rings of the paper's
scenarios, so random scenarios get a :class:`FaultMix` instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from autosurg.world import InputError

#: Fault kinds a mix draws its disturbances from (all of the simulator's but ``place``,
#: which the mix uses to bring hidden rings into play).
DISTURBANCES: tuple[str, ...] = ("slip", "grasp_miss", "push", "drop_frames", "occlude")


def episode_seeds(seed: int, index: int) -> tuple[int, int]:
    """(scenario seed, episode seed) of episode ``index`` of a run with ``seed``, each in
    [0, 2**31) (some of the seeded libraries take a 32-bit signed seed)."""
    a, b = np.random.SeedSequence([int(seed), int(index)]).generate_state(2) >> 1
    return int(a), int(b)


def sim_budget_s(rings: int) -> float:
    """Simulated-time budget (s) of an episode with ``rings`` rings in its file: 40 s and 20 s
    per ring (our choice: about 2.5x the ideal world's time per ring, so a budget ends only an
    episode that is going nowhere). The calibration at start counts in it."""
    return 40.0 + 20.0 * rings


def _range(name: str, value: Any, lo: float, hi: float) -> tuple[float, float]:
    if (
        not isinstance(value, (list, tuple))
        or len(value) != 2
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)
        or not lo <= value[0] <= value[1] <= hi
    ):
        raise InputError(
            f"fault mix: {name} must be a pair [min, max] with {lo:g} <= min <= max <= {hi:g}, got {value!r}."
        )
    return float(value[0]), float(value[1])


@dataclass(frozen=True)
class FaultMix:
    """A random fault schedule per episode (our choice; every drawn schedule is recorded).

    * every hidden ring is put on a free peg by someone else at a time drawn in
      ``place_s`` (``place``), so the task grows while the robot works;
    * ``per_episode`` (min, max) disturbances, kinds drawn from ``kinds`` with their relative
      rates: ``slip`` 0.3-1.0 s after a grasp, ``grasp_miss`` at a grasp, ``push`` of 10-25 mm
      as an arm approaches a ring, ``drop_frames`` for 0.3-1.5 s or ``occlude`` of a ring for
      0.5-2 s at a time drawn in ``window_s``; each fires at most once and may find nothing to
      act on (the fault log says so).
    """

    kinds: tuple[tuple[str, float], ...] = tuple((k, 1.0) for k in DISTURBANCES)
    per_episode: tuple[int, int] = (1, 2)
    window_s: tuple[float, float] = (1.0, 12.0)
    place_s: tuple[float, float] = (2.0, 10.0)

    def __post_init__(self) -> None:
        if not self.kinds and self.per_episode[1] > 0:
            raise InputError("fault mix: kinds is empty but per_episode asks for disturbances.")
        for k, w in self.kinds:
            if k not in DISTURBANCES:
                raise InputError(f"fault mix: unknown disturbance {k!r}; expected some of {', '.join(DISTURBANCES)}.")
            if isinstance(w, bool) or not isinstance(w, (int, float)) or not (math.isfinite(w) and w >= 0):
                raise InputError(f"fault mix: the rate of {k} must be a non-negative number, got {w!r}.")
        if self.kinds and sum(w for _, w in self.kinds) <= 0:
            raise InputError("fault mix: the kinds' rates must have a positive sum.")
        lo, hi = self.per_episode
        if not (isinstance(lo, int) and isinstance(hi, int) and 0 <= lo <= hi <= 10):
            raise InputError(
                f"fault mix: per_episode must be integers [min, max] with 0 <= min <= max <= 10, got {list(self.per_episode)}."
            )

    @classmethod
    def from_dict(cls, data: Any) -> FaultMix:
        """A mix from its YAML mapping: ``kinds`` (list of names or {name: rate}),
        ``per_episode`` [min, max], ``window_s`` [min, max], ``place_s`` [min, max]."""
        if not isinstance(data, dict):
            raise InputError(f"fault mix: expected a mapping, got {type(data).__name__}.")
        unknown = sorted(set(map(str, data)) - {"mix", "kinds", "per_episode", "window_s", "place_s"})
        if unknown:
            raise InputError(
                f"fault mix: unknown field {unknown[0]!r}; allowed: mix, kinds, per_episode, window_s, place_s."
            )
        kw: dict[str, Any] = {}
        if "kinds" in data:
            k = data["kinds"]
            if isinstance(k, list) and all(isinstance(v, str) for v in k):
                kw["kinds"] = tuple((v, 1.0) for v in k)
            elif isinstance(k, dict):
                kw["kinds"] = tuple((str(n), w) for n, w in k.items())
            else:
                raise InputError("fault mix: kinds must be a list of kind names or a mapping kind: rate.")
        if "per_episode" in data:
            v = data["per_episode"]
            if (
                not isinstance(v, (list, tuple))
                or len(v) != 2
                or not all(isinstance(x, int) and not isinstance(x, bool) for x in v)
            ):
                raise InputError(f"fault mix: per_episode must be a pair of integers [min, max], got {v!r}.")
            kw["per_episode"] = (int(v[0]), int(v[1]))
        if "window_s" in data:
            kw["window_s"] = _range("window_s", data["window_s"], 0.0, 1e4)
        if "place_s" in data:
            kw["place_s"] = _range("place_s", data["place_s"], 0.0, 1e4)
        return cls(**kw)

    def draw(self, seed: int, scenario: Any) -> tuple:
        """The schedule (tuple of :class:`autosurg.sim.faults.Fault`) of an episode with
        ``seed`` on ``scenario``. With the default mix this is the realism benchmark's."""
        from autosurg.sim.faults import Fault

        rng = np.random.default_rng([int(seed), 0xFA17])
        faults = [
            Fault("place", at_time=round(float(rng.uniform(*self.place_s)), 3), ring=c)
            for c, r in sorted(scenario.rings.items())
            if r.hidden
        ]
        names = [k for k, _ in self.kinds]
        w = np.asarray([w for _, w in self.kinds], float)
        uniform = bool(w.size) and bool(np.all(w == w[0]))
        for _ in range(int(rng.integers(self.per_episode[0], self.per_episode[1] + 1))):
            kind = str(rng.choice(names) if uniform else rng.choice(names, p=w / w.sum()))
            at = round(float(rng.uniform(*self.window_s)), 3)
            if kind == "slip":
                faults.append(Fault("slip", on_event="grasp", delay=round(float(rng.uniform(0.3, 1.0)), 3)))
            elif kind == "grasp_miss":
                faults.append(Fault("grasp_miss", on_event="grasp"))
            elif kind == "push":
                faults.append(Fault("push", on_event="approach", distance=round(float(rng.uniform(0.01, 0.025)), 4)))
            elif kind == "drop_frames":
                faults.append(Fault("drop_frames", at_time=at, duration=round(float(rng.uniform(0.3, 1.5)), 3)))
            else:
                faults.append(Fault("occlude", at_time=at, duration=round(float(rng.uniform(0.5, 2.0)), 3)))
        return tuple(faults)

    def to_dict(self) -> dict:
        return {
            "mix": "random",
            "kinds": dict(self.kinds),
            "per_episode": list(self.per_episode),
            "window_s": list(self.window_s),
            "place_s": list(self.place_s),
        }


def random_fault_mix(seed: int, scenario: Any) -> tuple:
    """The default :class:`FaultMix` drawn for ``seed`` on ``scenario``."""
    return FaultMix().draw(seed, scenario)


__all__ = ["DISTURBANCES", "FaultMix", "episode_seeds", "random_fault_mix", "sim_budget_s"]
