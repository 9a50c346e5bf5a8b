"""Plans and planning results: what the planner returns to the supervisor and the CLI."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

STATUSES = ("plan", "unsatisfiable", "timeout")


@dataclass(frozen=True)
class Action:
    """One planned action.

    Attributes
    ----------
    step : int, 1-based time step (an action is identified by its step and atom)
    arm : str, the acting arm
    atom : str, spelled as the paper does, e.g. ``move(psm1,ring,red)``
    enabled_by : facts that held before the step and enabled the action (its preconditions;
        ``not closed_gripper(A)`` for a condition that must not hold)
    achieves : facts this action made hold at its step (did not hold before)
    ends : facts this action ended at its step
    """

    step: int
    arm: str
    atom: str
    enabled_by: tuple[str, ...] = ()
    achieves: tuple[str, ...] = ()
    ends: tuple[str, ...] = ()

    @property
    def kind(self) -> str:
        """``move_ring``, ``move_peg``, ``move_center``, ``grasp``, ``extract`` or ``release``."""
        name = self.atom.split("(", 1)[0]
        if name == "move":
            target = self.atom[:-1].split(",")[1]
            return f"move_{target}"
        return name

    @property
    def args(self) -> tuple[str, ...]:
        """The atom's arguments, e.g. ``("psm1", "ring", "red")``."""
        return tuple(self.atom[self.atom.index("(") + 1 : -1].split(","))

    def to_json(self) -> dict[str, Any]:
        """The action as the CLI's ``--json`` gives it."""
        return {
            "step": self.step,
            "arm": self.arm,
            "atom": self.atom,
            "enabled_by": list(self.enabled_by),
            "achieves": list(self.achieves),
            "ends": list(self.ends),
        }


@dataclass
class PlanResult:
    """Outcome of one planning call.

    Attributes
    ----------
    status : "plan", "unsatisfiable" or "timeout"
    horizon : number of time steps of the plan (the last horizon tried otherwise)
    optimal : True when the horizon is proven minimal
    actions : the plan, ordered by step then arm
    explanation : sentences for a human supervisor
    times : ``ground_s``, ``solve_s``, ``total_s`` (seconds)
    lower_bound : the admissible lower bound the search started from
    cost : optimisation cost (inversions of the closest-first order) when optimising
    core : for an unsatisfiable result, sentences naming the goals and constraints that
        conflict (also at the end of ``explanation``)
    """

    status: str
    horizon: int
    optimal: bool
    actions: list[Action] = field(default_factory=list)
    explanation: list[str] = field(default_factory=list)
    times: dict[str, float] = field(default_factory=dict)
    lower_bound: int = 0
    cost: int | None = None
    core: list[str] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """The CLI's ``--json`` object."""
        return {
            "status": self.status,
            "horizon": self.horizon,
            "optimal": self.optimal,
            "actions": [a.to_json() for a in self.actions],
            "lower_bound": self.lower_bound,
            "cost": self.cost,
            "core": list(self.core),
            "explanation": list(self.explanation),
            "times": {k: round(v, 6) for k, v in self.times.items()},
        }
