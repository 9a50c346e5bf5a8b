"""Scenario files: the initial state of a peg-and-ring task, validated on load.

A scenario is a YAML mapping (the README documents it with an example)::

    name: a                          # optional, defaults to the file stem
    description: free text           # optional
    arms: {psm1: left, psm2: right}  # side of the board each arm serves (left: x < 0)
    pegs: {red: [-0.06, 0.035], ...} # optional; changes to the default layout: peg name ->
                                     #   [x, y] in metres (world frame) moves or adds it, null removes it
    homes: {psm1: [x, y, z], ...}    # optional; tool-tip start positions in metres
    rings:                           # ring colour -> where it is
      red: {peg: grey1}              #   sitting on a peg
      yellow: {base: [-0.03, -0.01]} #   lying on the base at [x, y]
      blue: {hand: psm2}             #   held by an arm (its gripper is closed)
      green: hidden                  #   not visible: not part of the task until seen
    planning: {mode: sequential, optimize: false}

Frames and units: ``world`` frame (board centre, z up, board top at z = 0), metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from .errors import ScenarioError
from .scene import (
    BOARD_SIZE,
    DEFAULT_HOMES,
    DEFAULT_PEGS,
    MIN_PEG_SPACING,
    MIN_RING_PEG_CLEARANCE,
    MIN_RING_SPACING,
    PEG_RADIUS,
    RING_MAJOR_RADIUS,
    RING_TUBE_RADIUS,
)
from .vocabulary import ARMS, GREY_PEGS, PEG_NAMES, RING_COLOURS, SIDES

MODES: tuple[str, ...] = ("sequential", "parallel")


@dataclass(frozen=True)
class RingState:
    """Where a ring is at the start: exactly one of ``base``, ``peg``, ``hand``, or hidden."""

    colour: str
    base: tuple[float, float] | None = None
    peg: str | None = None
    hand: str | None = None

    @property
    def hidden(self) -> bool:
        return self.base is None and self.peg is None and self.hand is None


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. Positions are in the world frame, metres."""

    name: str
    description: str
    arm_sides: dict[str, str]
    pegs: dict[str, tuple[float, float]]
    homes: dict[str, tuple[float, float, float]]
    rings: dict[str, RingState]
    mode: str = "sequential"
    optimize: bool = False
    source: str = "<built-in>"
    extra: dict[str, Any] = field(default_factory=dict)

    def arm_for_side(self, side: str) -> str:
        return next(a for a, s in self.arm_sides.items() if s == side)

    def ring_position(self, colour: str) -> tuple[float, float] | None:
        """The ring's (x, y) on the board (its peg's position when on a peg), None if held or hidden."""
        ring = self.rings.get(colour)
        if ring is None or ring.hand is not None:
            return None
        if ring.base is not None:
            return ring.base
        return None if ring.peg is None else self.pegs[ring.peg]  # no peg either: hidden


# ---------------------------------------------------------------------- loading
def builtin_names() -> list[str]:
    """Names of the scenarios shipped with the package."""
    folder = resources.files("autosurg.world") / "scenarios"
    return sorted(p.name[: -len(".yaml")] for p in folder.iterdir() if p.name.endswith(".yaml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a built-in scenario by name, or a YAML file by path.

    Raises
    ------
    ScenarioError
        one sentence naming the file, the field and the problem.
    """
    text_name = str(name_or_path)
    if text_name in builtin_names():
        ref = resources.files("autosurg.world") / "scenarios" / f"{text_name}.yaml"
        return parse_scenario(ref.read_text(), source=f"built-in scenario {text_name!r}", default_name=text_name)
    path = Path(text_name)
    if not path.exists():
        raise ScenarioError(
            f"{text_name}: no such scenario file and no built-in scenario of that name "
            f"(built-ins: {', '.join(builtin_names())})."
        )
    if not path.is_file():
        raise ScenarioError(f"{text_name}: is not a file.")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot be read ({exc.__class__.__name__}).") from None
    return parse_scenario(text, source=str(path), default_name=path.stem)


def parse_scenario(text: str, source: str = "<string>", default_name: str = "scenario") -> Scenario:
    """Parse and validate scenario YAML text; ``source`` names it in error messages."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        from .yaml_errors import invalid_yaml

        raise ScenarioError(invalid_yaml(source, exc, text)) from None
    return _Validator(source).scenario(data, default_name)


class _Validator:
    """Turns parsed YAML into a :class:`Scenario`, raising one sentence per problem."""

    _KEYS = {"name", "description", "arms", "pegs", "homes", "rings", "planning"}

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, field_name: str, problem: str) -> ScenarioError:
        return ScenarioError(f"{self.source}: field '{field_name}' {problem}.")

    def scenario(self, data: Any, default_name: str) -> Scenario:
        if not isinstance(data, dict):
            raise ScenarioError(f"{self.source}: expected a YAML mapping at the top level, got {type(data).__name__}.")
        unknown = sorted(set(map(str, data)) - self._KEYS)
        if unknown:
            raise self.fail(unknown[0], f"is not a scenario field (allowed: {', '.join(sorted(self._KEYS))})")
        name = data.get("name", default_name)
        if not isinstance(name, str) or not name:
            raise self.fail("name", "must be a non-empty string")
        description = data.get("description", "")
        if not isinstance(description, str):
            raise self.fail("description", "must be a string")
        sides = self.arms(data.get("arms", {"psm1": "left", "psm2": "right"}))
        pegs = self.pegs(data.get("pegs"))
        homes = self.homes(data.get("homes", DEFAULT_HOMES))
        if "rings" not in data:
            raise self.fail("rings", "is missing")
        rings = self.rings(data["rings"], pegs)
        mode, optimize = self.planning(data.get("planning", {}))
        return Scenario(name, description, sides, pegs, homes, rings, mode, optimize, self.source)

    def arms(self, value: Any) -> dict[str, str]:
        if not isinstance(value, dict) or set(value) != set(ARMS):
            raise self.fail("arms", f"must map both {' and '.join(ARMS)} to a side ({' or '.join(SIDES)})")
        for arm, side in value.items():
            if side not in SIDES:
                raise self.fail(f"arms.{arm}", f"must be {' or '.join(SIDES)}, got {side!r}")
        if len(set(value.values())) != 2:
            raise self.fail("arms", "must give the two arms different sides")
        return {a: value[a] for a in ARMS}

    def point(self, field_name: str, value: Any, dims: int) -> tuple[float, ...]:
        if (
            not isinstance(value, (list, tuple))
            or len(value) != dims
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        ):
            raise self.fail(field_name, f"must be a list of {dims} numbers (metres), got {value!r}")
        pt = tuple(float(v) for v in value)
        if not all(abs(v) < 1e3 for v in pt) or any(v != v for v in pt):
            raise self.fail(field_name, f"must be finite, got {value!r}")
        return pt

    def on_board(self, field_name: str, xy: tuple[float, ...], margin: float) -> None:
        hx, hy = BOARD_SIZE[0] / 2 - margin, BOARD_SIZE[1] / 2 - margin
        if abs(xy[0]) > hx or abs(xy[1]) > hy:
            raise self.fail(
                field_name,
                f"puts {list(xy)} off the {BOARD_SIZE[0]:.2f} x {BOARD_SIZE[1]:.2f} m board "
                f"(|x| <= {hx:.3f}, |y| <= {hy:.3f} m)",
            )

    def pegs(self, value: Any) -> dict[str, tuple[float, float]]:
        """The default layout with the file's changes: a position moves a peg, null removes it."""
        pegs: dict[str, tuple[float, float]] = dict(DEFAULT_PEGS)
        if value is None:
            return pegs
        if not isinstance(value, dict) or not value:
            raise self.fail("pegs", "must map peg names to [x, y] positions (or to null to remove a default peg)")
        given: set[str] = set()
        for peg, xy in value.items():
            if peg not in PEG_NAMES:
                raise self.fail(f"pegs.{peg}", f"is not a peg name (allowed: {', '.join(PEG_NAMES)})")
            if xy is None:
                pegs.pop(peg, None)
                continue
            pt = self.point(f"pegs.{peg}", xy, 2)
            self.on_board(f"pegs.{peg}", pt, PEG_RADIUS)
            pegs[peg] = (pt[0], pt[1])
            given.add(peg)
        if not pegs:
            raise self.fail("pegs", "removes every peg from the board")
        names = [p for p in PEG_NAMES if p in pegs]
        for i, a in enumerate(names):
            for b in names[i + 1 :]:
                if _dist(pegs[a], pegs[b]) < MIN_PEG_SPACING:
                    # name the peg the file placed; a clash between two defaults cannot happen
                    moved, other = (b, a) if b in given else (a, b)
                    hint = "" if other in given else f" (a default peg; remove it with '{other}: null')"
                    raise self.fail(
                        f"pegs.{moved}", f"is closer than {MIN_PEG_SPACING * 1000:.0f} mm to peg {other}{hint}"
                    )
        return {p: pegs[p] for p in names}

    def homes(self, value: Any) -> dict[str, tuple[float, float, float]]:
        if not isinstance(value, dict) or set(value) != set(ARMS):
            raise self.fail("homes", f"must map both {' and '.join(ARMS)} to [x, y, z] tool-tip positions")
        homes = {}
        for arm in ARMS:
            pt = self.point(f"homes.{arm}", value[arm], 3)
            if pt[2] <= 0:
                raise self.fail(f"homes.{arm}", "must be above the board (z > 0)")
            homes[arm] = (pt[0], pt[1], pt[2])
        return homes

    def rings(self, value: Any, pegs: dict[str, tuple[float, float]]) -> dict[str, RingState]:
        if not isinstance(value, dict):
            raise self.fail("rings", "must map ring colours to where each ring is")
        rings: dict[str, RingState] = {}
        for colour, where in value.items():
            key = f"rings.{colour}"
            if colour not in RING_COLOURS:
                raise self.fail(key, f"is not a ring colour (allowed: {', '.join(RING_COLOURS)})")
            if colour not in pegs:
                raise self.fail(
                    key, f"is a ring whose own peg {colour} is not on the board, so the task could never be completed"
                )
            rings[colour] = self.ring(key, colour, where, pegs)
        self.ring_conflicts(rings, pegs)
        return {c: rings[c] for c in RING_COLOURS if c in rings}

    def ring(self, key: str, colour: str, where: Any, pegs: dict[str, tuple[float, float]]) -> RingState:
        if where == "hidden":
            return RingState(colour)
        forms = "{base: [x, y]}, {peg: NAME}, {hand: ARM} or hidden"
        if not isinstance(where, dict) or len(where) != 1:
            raise self.fail(key, f"must be one of {forms}, got {where!r}")
        ((kind, arg),) = where.items()
        if kind == "base":
            xy = self.point(f"{key}.base", arg, 2)
            self.on_board(f"{key}.base", xy, RING_MAJOR_RADIUS + RING_TUBE_RADIUS)
            return RingState(colour, base=(xy[0], xy[1]))
        if kind == "peg":
            if arg not in pegs:
                raise self.fail(f"{key}.peg", f"names peg {arg!r}, which is not on the board (pegs: {', '.join(pegs)})")
            return RingState(colour, peg=arg)
        if kind == "hand":
            if arg not in ARMS:
                raise self.fail(f"{key}.hand", f"must be {' or '.join(ARMS)}, got {arg!r}")
            return RingState(colour, hand=arg)
        raise self.fail(key, f"must be one of {forms}, got {where!r}")

    def ring_conflicts(self, rings: dict[str, RingState], pegs: dict[str, tuple[float, float]]) -> None:
        by_peg: dict[str, str] = {}
        by_hand: dict[str, str] = {}
        for colour, ring in rings.items():
            if ring.peg is not None:
                if ring.peg in by_peg:
                    raise self.fail(
                        f"rings.{colour}.peg",
                        f"puts a second ring on peg {ring.peg} (ring {by_peg[ring.peg]} is there)",
                    )
                by_peg[ring.peg] = colour
            if ring.hand is not None:
                if ring.hand in by_hand:
                    raise self.fail(
                        f"rings.{colour}.hand",
                        f"puts a second ring in {ring.hand}'s hand (ring {by_hand[ring.hand]} is there)",
                    )
                by_hand[ring.hand] = colour
        on_base = [(c, r.base) for c, r in rings.items() if r.base is not None]
        for i, (c, xy) in enumerate(on_base):
            for peg, pxy in pegs.items():
                if _dist(xy, pxy) < MIN_RING_PEG_CLEARANCE:
                    raise self.fail(
                        f"rings.{c}.base",
                        f"puts the ring within {MIN_RING_PEG_CLEARANCE * 1000:.1f} mm of peg {peg}, so it would rest on the peg",
                    )
            for c2, xy2 in on_base[i + 1 :]:
                if _dist(xy, xy2) < MIN_RING_SPACING:
                    raise self.fail(
                        f"rings.{c2}.base", f"overlaps ring {c} (centres closer than {MIN_RING_SPACING * 1000:.0f} mm)"
                    )

    def planning(self, value: Any) -> tuple[str, bool]:
        if not isinstance(value, dict) or set(value) - {"mode", "optimize"}:
            raise self.fail("planning", "must be a mapping with keys mode and optimize")
        mode = value.get("mode", "sequential")
        if mode not in MODES:
            raise self.fail("planning.mode", f"must be {' or '.join(MODES)}, got {mode!r}")
        optimize = value.get("optimize", False)
        if not isinstance(optimize, bool):
            raise self.fail("planning.optimize", f"must be true or false, got {optimize!r}")
        return mode, optimize


def _dist(a: tuple[float, ...], b: tuple[float, ...]) -> float:
    return float(sum((x - y) ** 2 for x, y in zip(a, b, strict=True)) ** 0.5)


__all__ = [
    "GREY_PEGS",
    "MODES",
    "RingState",
    "Scenario",
    "builtin_names",
    "load_scenario",
    "parse_scenario",
]
