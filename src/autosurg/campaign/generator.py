"""A seeded generator of valid random scenario files.

Every scenario it returns loads with :func:`autosurg.world.parse_scenario` and passes the
simulator's :func:`autosurg.sim.layout.realisability_problems` (every grasp, extraction,
placing and hand-over pose within the arms' joint limits). Patterns it draws, per ring:

* on the base, anywhere on the board clear of pegs and other rings (either side, the centre
  strip reachable by both arms included);
* on a grey peg, or on another colour's peg (it must be freed first);
* on its own peg (already done: the planner must leave it alone);
* held by an arm (at most one ring per hand);
* hidden (not part of the task until seen).

The default peg layout is kept (the realism benchmark compares profiles on the scene the
paper used); ``jitter_pegs`` moves each peg by up to that many metres. A scenario in which no
ring needs any work is redrawn: it measures nothing. The seed is written into the name and
description, so a file alone says how to draw it again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import yaml

from autosurg.world import ARMS, GREY_PEGS, RING_COLOURS, InputError, Scenario, parse_scenario
from autosurg.world.scene import (
    BOARD_SIZE,
    DEFAULT_PEGS,
    MIN_PEG_SPACING,
    MIN_RING_PEG_CLEARANCE,
    MIN_RING_SPACING,
    RING_MAJOR_RADIUS,
    RING_TUBE_RADIUS,
)

#: Where a ring may start, with the default drawing weights (our choice: the task's hard
#: cases, rings on wrong pegs and held rings, are drawn about as often as easy ones).
PATTERNS: tuple[str, ...] = ("base", "grey_peg", "wrong_peg", "own_peg", "hand", "hidden")
DEFAULT_WEIGHTS: dict[str, float] = {
    "base": 0.4,
    "grey_peg": 0.15,
    "wrong_peg": 0.15,
    "own_peg": 0.07,
    "hand": 0.13,
    "hidden": 0.10,
}
#: Draws before giving up on one scenario (a valid one is found within a few almost always).
MAX_ATTEMPTS = 200


@dataclass(frozen=True)
class GeneratorSpec:
    """What the generator draws.

    Attributes
    ----------
    min_rings, max_rings : number of rings in the file (1..4)
    weights : pattern -> relative weight (:data:`PATTERNS`)
    modes : planning modes to draw from
    optimize : probability that the scenario asks for optimisation
    jitter_pegs : maximum displacement of each default peg (m)
    """

    min_rings: int = 1
    max_rings: int = 4
    weights: tuple[tuple[str, float], ...] = tuple(DEFAULT_WEIGHTS.items())
    modes: tuple[str, ...] = ("sequential", "parallel")
    optimize: float = 0.5
    jitter_pegs: float = 0.0

    def __post_init__(self) -> None:
        if not 1 <= self.min_rings <= self.max_rings <= len(RING_COLOURS):
            raise InputError(f"Expected 1 <= min_rings <= max_rings <= 4, got {self.min_rings} and {self.max_rings}.")
        unknown = sorted({p for p, _ in self.weights} - set(PATTERNS))
        if unknown:
            raise InputError(f"Unknown ring pattern {unknown[0]!r}; expected one of {', '.join(PATTERNS)}.")
        if any(not w >= 0 for _, w in self.weights) or sum(w for _, w in self.weights) <= 0:
            raise InputError("Pattern weights must be non-negative with a positive sum.")
        if not 0.0 <= self.optimize <= 1.0:
            raise InputError(f"Expected an optimisation probability in [0, 1], got {self.optimize!r}.")
        if not 0.0 <= self.jitter_pegs <= 0.01:
            raise InputError(f"Expected a peg jitter between 0 and 0.01 m, got {self.jitter_pegs!r}.")


def random_scenario_data(seed: int, spec: GeneratorSpec = GeneratorSpec()) -> dict:
    """A valid random scenario as a YAML-ready mapping (see the module docstring).

    Raises
    ------
    InputError
        when no valid scenario was drawn in :data:`MAX_ATTEMPTS` tries (a spec that allows
        none, e.g. only held rings with four rings).
    """
    from autosurg.sim.layout import realisability_problems

    rng = np.random.default_rng([int(seed), 0x5CE7])
    for _ in range(MAX_ATTEMPTS):
        data = _draw(rng, spec)
        if data is None:
            continue
        data["name"] = f"random-{seed}"
        data["description"] = f"Random scenario drawn by autosurg.campaign.generator with seed {seed}."
        sc = parse_scenario(yaml.safe_dump(data, sort_keys=False), source=f"random scenario {seed}")
        if not realisability_problems(sc):
            return data
    raise InputError(f"No valid scenario drawn in {MAX_ATTEMPTS} attempts with seed {seed} and this generator spec.")


def random_scenario(seed: int, spec: GeneratorSpec = GeneratorSpec()) -> Scenario:
    """:func:`random_scenario_data`, loaded."""
    data = random_scenario_data(seed, spec)
    return parse_scenario(
        yaml.safe_dump(data, sort_keys=False), source=f"random scenario {seed}", default_name=data["name"]
    )


def random_scenario_yaml(seed: int, spec: GeneratorSpec = GeneratorSpec()) -> str:
    """:func:`random_scenario_data` as YAML text (a scenario file)."""
    return yaml.safe_dump(random_scenario_data(seed, spec), sort_keys=False)


def ring_patterns(scenario: Scenario) -> dict[str, str]:
    """The pattern (:data:`PATTERNS`) of each ring of a scenario."""
    out = {}
    for colour, ring in scenario.rings.items():
        if ring.hidden:
            out[colour] = "hidden"
        elif ring.hand is not None:
            out[colour] = "hand"
        elif ring.base is not None:
            out[colour] = "base"
        elif ring.peg == colour:
            out[colour] = "own_peg"
        elif ring.peg in GREY_PEGS:
            out[colour] = "grey_peg"
        else:
            out[colour] = "wrong_peg"
    return out


def _draw(rng: np.random.Generator, spec: GeneratorSpec) -> dict | None:
    pegs = _pegs(rng, spec.jitter_pegs)
    n = int(rng.integers(spec.min_rings, spec.max_rings + 1))
    colours = [str(c) for c in rng.permutation(RING_COLOURS)[:n]]
    names, w = zip(*spec.weights, strict=True)
    p = np.asarray(w, float) / sum(w)
    rings: dict[str, object] = {}
    free_pegs = set(pegs)
    free_hands = list(ARMS)
    bases: list[tuple[float, float]] = []
    for colour in colours:
        pattern = str(rng.choice(names, p=p))
        if pattern == "hidden":
            rings[colour] = "hidden"
        elif pattern == "hand":
            if not free_hands:
                return None
            arm = free_hands.pop(int(rng.integers(len(free_hands))))
            rings[colour] = {"hand": arm}
        elif pattern == "own_peg":
            if colour not in free_pegs:
                return None
            free_pegs.discard(colour)
            rings[colour] = {"peg": colour}
        elif pattern in ("grey_peg", "wrong_peg"):
            choices = sorted(p_ for p_ in free_pegs if (p_ in GREY_PEGS) == (pattern == "grey_peg") and p_ != colour)
            if not choices:
                return None
            peg = str(rng.choice(choices))
            free_pegs.discard(peg)
            rings[colour] = {"peg": peg}
        else:
            xy = _base_point(rng, pegs, bases)
            if xy is None:
                return None
            bases.append(xy)
            rings[colour] = {"base": [round(xy[0], 4), round(xy[1], 4)]}
    # something must need work: a ring on the base, held, or on a peg other than its own
    if not any(isinstance(v, dict) and v.get("peg") != c for c, v in rings.items()):
        return None
    # a ring sitting on another ring's own peg while that ring is absent from the file is fine:
    # it still occupies the peg and must be moved only if it is in the task
    mode = str(rng.choice(spec.modes))
    return {
        "arms": {"psm1": "left", "psm2": "right"},
        "pegs": {k: [round(v[0], 4), round(v[1], 4)] for k, v in pegs.items()},
        "rings": rings,
        "planning": {"mode": mode, "optimize": bool(rng.random() < spec.optimize)},
    }


def _pegs(rng: np.random.Generator, jitter: float) -> dict[str, tuple[float, float]]:
    if jitter <= 0:
        return dict(DEFAULT_PEGS)
    for _ in range(50):
        pegs = {
            k: (x + float(rng.uniform(-jitter, jitter)), y + float(rng.uniform(-jitter, jitter)))
            for k, (x, y) in DEFAULT_PEGS.items()
        }
        names = list(pegs)
        if all(
            np.hypot(pegs[a][0] - pegs[b][0], pegs[a][1] - pegs[b][1]) >= MIN_PEG_SPACING + 1e-4
            for i, a in enumerate(names)
            for b in names[i + 1 :]
        ):
            return pegs
    return dict(DEFAULT_PEGS)


def _base_point(rng: np.random.Generator, pegs: dict, bases: list) -> tuple[float, float] | None:
    margin = RING_MAJOR_RADIUS + RING_TUBE_RADIUS + 0.004
    hx, hy = BOARD_SIZE[0] / 2 - margin, BOARD_SIZE[1] / 2 - margin
    for _ in range(100):
        xy = (float(rng.uniform(-hx, hx)), float(rng.uniform(-hy, hy)))
        if all(np.hypot(xy[0] - q[0], xy[1] - q[1]) >= MIN_RING_PEG_CLEARANCE + 5e-4 for q in pegs.values()) and all(
            np.hypot(xy[0] - b[0], xy[1] - b[1]) >= MIN_RING_SPACING + 5e-4 for b in bases
        ):
            return xy
    return None


__all__ = [
    "DEFAULT_WEIGHTS",
    "GeneratorSpec",
    "PATTERNS",
    "random_scenario",
    "random_scenario_data",
    "random_scenario_yaml",
    "ring_patterns",
]
