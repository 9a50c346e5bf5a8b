"""The simulator's clock for whoever drives a :class:`~.world.SimWorld` through the interfaces."""

from __future__ import annotations

from typing import Any


class SimClock:
    """A :class:`autosurg.interfaces.Clock` on a :class:`~.world.SimWorld`: one control cycle
    (``world.control_dt`` s) per ``step()``."""

    def __init__(self, world: Any) -> None:
        self.world = world
        self.dt = world.control_dt

    @property
    def time(self) -> float:
        return self.world.time

    def step(self) -> None:
        self.world.step(control_steps=1)
