"""Seeded, scheduled fault injection for the simulated peg-and-ring world.

A :class:`Fault` fires at a simulated time (``at_time``) or on an event (``on_event``):

=============== ==================================================== =====================
kind            effect                                               triggers
=============== ==================================================== =====================
``slip``        the ring slips out of the gripper (hold released,    ``at_time``, ``grasp``
                the jaws pass through the tube and close on
                nothing) ``delay`` s after the trigger
``grasp_miss``  a pinch that would hold the ring does not (the       ``grasp``
                ring slips out of the closing jaws)
``push``        a rod pushes the ring ``distance`` m along the       ``at_time``,
                board by contact, in a seeded direction whose path   ``approach``
                keeps it on the board and clear of pegs and rings
                (an arm's tip comes within ``APPROACH_DISTANCE`` of
                the ring centre)
``drop_frames`` frames captured in [t, t + ``duration``) are         ``at_time``
                dropped (``capture()`` returns None)
``occlude``     the ring is invisible to the camera in               ``at_time``
                [t, t + ``duration``)
``place``       someone else puts the ring on ``peg`` (a free peg    ``at_time``
                chosen by the seed when None): it appears just
                above the peg top and slides down it
=============== ==================================================== =====================

``ring``/``arm`` restrict a fault to one ring/arm (None: any; for ``at_time`` faults a
seeded choice among the eligible rings). ``probability`` is the chance each eligible
trigger fires it (drawn from the injector's seeded generator), ``count`` how many times it
may fire. The same schedule and seed give the same run; every firing (and every trigger
that could not act, with the reason) is recorded in :attr:`FaultInjector.log`.

The injector acts only through the world's public methods: ``slip``, ``push_ring``,
``drop_ring_above_peg``, ``free_pegs``, ``add_sensor_window`` and the ground-truth queries.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from autosurg.world import ARMS, PEG_NAMES, RING_COLOURS, InputError

KINDS: tuple[str, ...] = ("slip", "grasp_miss", "push", "drop_frames", "occlude", "place")
EVENTS: dict[str, tuple[str, ...]] = {
    "slip": ("grasp",),
    "grasp_miss": ("grasp",),
    "push": ("approach",),
    "drop_frames": (),
    "occlude": (),
    "place": (),
}
#: Numeric fault fields and the unit their values are read in (SI, as everywhere).
_NUMBER_FIELDS: dict[str, str] = {
    "at_time": " of seconds",
    "delay": " of seconds",
    "duration": " of seconds",
    "distance": " of metres",
    "probability": " (a chance in [0, 1])",
}
#: An arm "approaches" a ring when its tool tip is this close to the ring centre (m).
APPROACH_DISTANCE = 0.025


@dataclass(frozen=True)
class Fault:
    """One scheduled fault (see the module docstring for kinds and triggers)."""

    kind: str
    at_time: float | None = None
    on_event: str | None = None
    ring: str | None = None
    arm: str | None = None
    peg: str | None = None
    delay: float = 0.0
    duration: float = 0.5
    distance: float = 0.02
    probability: float = 1.0
    count: int = 1

    def __post_init__(self) -> None:
        if not isinstance(self.kind, str):
            raise InputError(f"fault kind must be a name ({', '.join(KINDS)}), got {self.kind!r}.")
        self._check_types()
        if self.kind not in KINDS:
            raise InputError(f"fault kind {self.kind!r} is unknown; expected one of {', '.join(KINDS)}.")
        if (self.at_time is None) == (self.on_event is None):
            raise InputError(f"fault {self.kind!r} needs exactly one of at_time or on_event.")
        if self.on_event is not None and self.on_event not in EVENTS[self.kind]:
            allowed = ", ".join(EVENTS[self.kind]) or "none (use at_time)"
            raise InputError(f"fault {self.kind!r} cannot fire on event {self.on_event!r}; allowed events: {allowed}.")
        if self.kind == "grasp_miss" and self.at_time is not None:
            raise InputError("fault 'grasp_miss' fires on the 'grasp' event, not at a time.")
        if self.ring is not None and self.ring not in RING_COLOURS:
            raise InputError(f"fault ring {self.ring!r} is not a ring colour ({', '.join(RING_COLOURS)}).")
        if self.arm is not None and self.arm not in ARMS:
            raise InputError(f"fault arm {self.arm!r} is not an arm ({', '.join(ARMS)}).")
        if self.peg is not None and self.peg not in PEG_NAMES:
            raise InputError(f"fault peg {self.peg!r} is not a peg name ({', '.join(PEG_NAMES)}).")
        if not 0.0 <= self.probability <= 1.0:
            raise InputError(f"fault probability must be in [0, 1], got {self.probability}.")
        if self.count < 1 or self.delay < 0 or self.duration <= 0 or self.distance <= 0:
            raise InputError("fault count must be >= 1, delay >= 0, duration and distance > 0.")
        if self.at_time is not None and self.at_time < 0:
            raise InputError(f"fault at_time must be >= 0 s, got {self.at_time}.")

    def _check_types(self) -> None:
        """Each field has its type before any comparison, so a value like '2cm' gets a sentence."""
        for name, unit in _NUMBER_FIELDS.items():
            value = getattr(self, name)
            if value is None and name == "at_time":
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
                raise InputError(f"fault {self.kind!r} field {name!r} must be a finite number{unit}, got {value!r}.")
        if isinstance(self.count, bool) or not isinstance(self.count, int):
            raise InputError(f"fault {self.kind!r} field 'count' must be a whole number, got {self.count!r}.")
        for name in ("on_event", "ring", "arm", "peg"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, str):
                raise InputError(f"fault {self.kind!r} field {name!r} must be a name, got {value!r}.")

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Fault:
        """A fault from a mapping of its field names (e.g. parsed YAML)."""
        if not isinstance(data, dict):
            raise InputError(f"a fault must be a mapping of its fields, got {data!r}.")
        allowed = set(cls.__dataclass_fields__)
        unknown = sorted(set(map(str, data)) - allowed)
        if unknown:
            raise InputError(f"fault field {unknown[0]!r} is unknown; allowed: {', '.join(sorted(allowed))}.")
        if "kind" not in data:
            raise InputError(f"a fault needs a kind ({', '.join(KINDS)}).")
        return cls(**data)


@dataclass
class FaultRecord:
    """One entry of the fault log: simulated time, kind, what happened."""

    time: float
    kind: str
    detail: str
    fired: bool = True


@dataclass
class _Pending:
    fault: Fault
    fired: int = 0
    due: list[tuple[float, dict[str, Any]]] = field(default_factory=list)  # (time, args) of delayed effects


class FaultInjector:
    """Holds a schedule and a seeded generator; the world calls its hooks.

    Parameters
    ----------
    faults : sequence of Fault
    seed : int, recorded in :attr:`seed` for the episode log
    """

    def __init__(self, faults: list[Fault] | tuple[Fault, ...] = (), seed: int = 0) -> None:
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self._pending = [_Pending(f) for f in faults]
        self.log: list[FaultRecord] = []
        #: Called with each record of a fault that fired (the episode takes a report frame).
        self.on_fire: Callable[[FaultRecord], None] | None = None

    def add(self, fault: Fault) -> None:
        """Schedule one more fault while the world runs (its ``at_time`` is simulated time): a
        person injecting one for training from the console, or the ROS node's fault topic; it
        fires like the scheduled ones, at its time or on its event."""
        self._pending.append(_Pending(fault))

    # ---------------------------------------------------------------- helpers
    def _draw(self, fault: Fault) -> bool:
        # always draw, so the random stream does not depend on the probability value
        return bool(self.rng.random() < fault.probability)

    def _note(self, t: float, kind: str, detail: str, fired: bool = True) -> None:
        record = FaultRecord(round(t, 6), kind, detail, fired)
        self.log.append(record)
        if fired and self.on_fire is not None:
            self.on_fire(record)

    def _matches(self, fault: Fault, arm: str | None, ring: str | None) -> bool:
        return (fault.arm is None or fault.arm == arm) and (fault.ring is None or fault.ring == ring)

    # ---------------------------------------------------------------- hooks
    def tick(self, world: Any) -> None:
        """Called by the world every control step: fires due time faults and delayed effects."""
        t = world.time
        for p in self._pending:
            f = p.fault
            for item in [d for d in p.due if d[0] <= t + 1e-12]:
                p.due.remove(item)
                self._apply(world, f, t, **item[1])
            if f.at_time is not None and p.fired < f.count and t + 1e-12 >= f.at_time:
                p.fired += 1
                if not self._draw(f):
                    self._note(t, f.kind, "skipped by probability", fired=False)
                    continue
                if f.kind in ("drop_frames", "occlude"):
                    ring = f.ring if f.kind == "drop_frames" else (f.ring or self._choose(world, f, visible_only=True))
                    self._note(t, f.kind, f"for {f.duration:.3f} s" + (f" (ring {ring})" if ring else ""))
                    world.add_sensor_window(f.kind, t, t + f.duration, ring)
                    continue
                ring = f.ring or self._choose(world, f)
                if ring is None:
                    self._note(t, f.kind, "no eligible ring", fired=False)
                    continue
                if f.delay > 0:
                    p.due.append((t + f.delay, {"ring": ring, "arm": f.arm}))
                else:
                    self._apply(world, f, t, ring=ring, arm=f.arm)

    def on_grasp(self, world: Any, arm: str, ring: str) -> bool:
        """A grasp of ``ring`` by ``arm`` would succeed: False when a ``grasp_miss`` fires.
        Also schedules ``slip`` faults triggered by the grasp."""
        t = world.time
        miss = False
        for p in self._pending:
            f = p.fault
            if f.on_event != "grasp" or p.fired >= f.count or not self._matches(f, arm, ring):
                continue
            # a fault's draw is made only when it could fire (the draws are seeded streams)
            if f.kind == "grasp_miss" and not miss and self._draw(f):
                p.fired += 1
                miss = True
                self._note(t, f.kind, f"{arm} closed on ring {ring} but missed it")
            elif f.kind == "slip" and not miss and self._draw(f):
                p.fired += 1
                p.due.append((t + f.delay, {"ring": ring, "arm": arm}))
        return not miss

    def on_approach(self, world: Any, arm: str, ring: str) -> None:
        """``arm``'s tip came within :data:`APPROACH_DISTANCE` of ``ring``."""
        for p in self._pending:
            f = p.fault
            if f.on_event == "approach" and p.fired < f.count and self._matches(f, arm, ring) and self._draw(f):
                p.fired += 1
                if f.delay > 0:
                    p.due.append((world.time + f.delay, {"ring": ring, "arm": arm}))
                else:
                    self._apply(world, f, world.time, ring=ring, arm=arm)

    # ---------------------------------------------------------------- effects
    def _choose(self, world: Any, fault: Fault, visible_only: bool = False) -> str | None:
        if fault.kind == "slip":
            cands = [
                c
                for c in RING_COLOURS
                if world.ring_holders(c) and (fault.arm is None or fault.arm in world.ring_holders(c))
            ]
        elif fault.kind == "push":
            cands = [c for c in RING_COLOURS if world.ring_on_board(c)]
        elif fault.kind == "place":
            cands = [c for c in RING_COLOURS if not world.ring_holders(c) and world.ring_peg(c) is None]
        else:
            cands = [c for c in RING_COLOURS if world.ring_in_view(c)] if visible_only else list(RING_COLOURS)
        if not cands:
            return None
        return cands[int(self.rng.integers(len(cands)))]

    def _apply(self, world: Any, fault: Fault, t: float, ring: str, arm: str | None = None) -> None:
        if fault.kind == "slip":
            arms = [a for a in world.ring_holders(ring) if arm is None or a == arm]
            if not arms:
                self._note(t, "slip", f"ring {ring} is not held", fired=False)
                return
            for a in arms:
                world.slip(a, ring)
            self._note(t, "slip", f"ring {ring} slipped from {', '.join(arms)}")
        elif fault.kind == "push":
            where = world.push_ring(ring, fault.distance, self.rng)
            if isinstance(where, str):
                self._note(t, "push", f"ring {ring} not pushed: {where}", fired=False)
            else:
                self._note(
                    t,
                    "push",
                    f"ring {ring} pushed {fault.distance * 1000:.0f} mm to {np.round(where * 1000, 1).tolist()} mm"
                    + (f" as {arm} approached" if arm else ""),
                )
        elif fault.kind == "place":
            free = world.free_pegs()
            peg = fault.peg or (free[int(self.rng.integers(len(free)))] if free else None)
            result = world.drop_ring_above_peg(ring, peg) if peg else "no free peg"
            if result:
                self._note(t, "place", f"ring {ring} not placed: {result}", fired=False)
            else:
                self._note(t, "place", f"ring {ring} put on peg {peg} by someone else")


__all__ = ["APPROACH_DISTANCE", "EVENTS", "Fault", "FaultInjector", "FaultRecord", "KINDS"]
