"""Sensed facts: the planner's view of the world, in the paper's ASP vocabulary.

``SensedFacts`` is the contract between situation awareness (which produces it from
scenario geometry or camera observations) and the task planner (which turns it into clingo
externals). Atoms are spelled as in the paper, e.g. ``reachable(psm1,ring,red)``,
``on(ring,red,peg,grey1)``, ``in_hand(psm2,ring,blue)``, ``closed_gripper(psm2)``,
``distance(psm1,ring,red,42)`` (integer millimetres).
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass, field

from .errors import InconsistentFactsError
from .vocabulary import ARMS, PEG_NAMES, RING_COLOURS


@dataclass(frozen=True)
class SensedFacts:
    """A snapshot of sensed facts.

    Attributes
    ----------
    reachable_rings : frozenset of (arm, ring colour)
    reachable_pegs : frozenset of (arm, peg name)
    on : tuple of (ring colour, peg name); a list, not a mapping, so that contradictions
        (one ring on two pegs) can be represented and refused by :meth:`validate`
    in_hand : tuple of (arm, ring colour)
    closed_grippers : frozenset of arms
    distances : tuple of (arm, ring colour, millimetres)
    """

    reachable_rings: frozenset[tuple[str, str]] = field(default_factory=frozenset)
    reachable_pegs: frozenset[tuple[str, str]] = field(default_factory=frozenset)
    on: tuple[tuple[str, str], ...] = ()
    in_hand: tuple[tuple[str, str], ...] = ()
    closed_grippers: frozenset[str] = field(default_factory=frozenset)
    distances: tuple[tuple[str, str, int], ...] = ()

    # ------------------------------------------------------------------ checks
    def validate(self) -> SensedFacts:
        """Refuse facts that cannot all hold; return ``self`` when they can.

        Raises
        ------
        InconsistentFactsError
            naming the first offending atom and why.
        """
        for arm, ring in self.reachable_rings:
            _check_name(arm, ARMS, "arm", f"reachable({arm},ring,{ring})")
            _check_name(ring, RING_COLOURS, "ring colour", f"reachable({arm},ring,{ring})")
        for arm, peg in self.reachable_pegs:
            _check_name(arm, ARMS, "arm", f"reachable({arm},peg,{peg})")
            _check_name(peg, PEG_NAMES, "peg", f"reachable({arm},peg,{peg})")
        for ring, peg in self.on:
            _check_name(ring, RING_COLOURS, "ring colour", f"on(ring,{ring},peg,{peg})")
            _check_name(peg, PEG_NAMES, "peg", f"on(ring,{ring},peg,{peg})")
        for arm, ring in self.in_hand:
            _check_name(arm, ARMS, "arm", f"in_hand({arm},ring,{ring})")
            _check_name(ring, RING_COLOURS, "ring colour", f"in_hand({arm},ring,{ring})")
        for arm in self.closed_grippers:
            _check_name(arm, ARMS, "arm", f"closed_gripper({arm})")
        for arm, ring, mm in self.distances:
            _check_name(arm, ARMS, "arm", f"distance({arm},ring,{ring},{mm})")
            _check_name(ring, RING_COLOURS, "ring colour", f"distance({arm},ring,{ring},{mm})")
            if not isinstance(mm, int) or mm < 0:
                raise InconsistentFactsError(
                    f"distance({arm},ring,{ring},{mm}) must give a non-negative integer number of millimetres."
                )

        _no_duplicates([r for r, _ in self.on], "ring {} is on two pegs ({})", self.on, key=0)
        _no_duplicates([p for _, p in self.on], "peg {} holds two rings ({})", self.on, key=1)
        _no_duplicates([r for _, r in self.in_hand], "ring {} is in two hands ({})", self.in_hand, key=1)
        _no_duplicates([a for a, _ in self.in_hand], "arm {} holds two rings ({})", self.in_hand, key=0)
        for arm, ring in self.in_hand:
            if arm not in self.closed_grippers:
                raise InconsistentFactsError(
                    f"in_hand({arm},ring,{ring}) needs closed_gripper({arm}), which is not sensed."
                )
        seen: dict[tuple[str, str], int] = {}
        for arm, ring, mm in self.distances:
            if seen.setdefault((arm, ring), mm) != mm:
                raise InconsistentFactsError(
                    f"distance({arm},ring,{ring},_) is given twice with different values "
                    f"({seen[(arm, ring)]} and {mm} mm)."
                )
        return self

    # ------------------------------------------------------------------ views
    def ring_on(self, ring: str) -> str | None:
        """The peg ``ring`` sits on, or None."""
        return next((p for r, p in self.on if r == ring), None)

    def holder(self, ring: str) -> str | None:
        """The arm holding ``ring``, or None."""
        return next((a for a, r in self.in_hand if r == ring), None)

    def distance(self, arm: str, ring: str) -> int | None:
        """Distance in mm from ``arm`` to ``ring``, or None when not sensed."""
        return next((mm for a, r, mm in self.distances if a == arm and r == ring), None)

    def present_rings(self) -> list[str]:
        """Rings the facts mention as reachable, on a peg or in a hand, in vocabulary order."""
        named = {r for _, r in self.reachable_rings} | {r for r, _ in self.on} | {r for _, r in self.in_hand}
        return [c for c in RING_COLOURS if c in named]

    def goal_rings(self) -> list[str]:
        """Rings the goal is about: reachable by an arm or held (the paper: "all reachable
        rings"), in vocabulary order. A ring seen on a peg no arm reaches is not among them."""
        named = {r for _, r in self.reachable_rings} | {r for _, r in self.in_hand}
        return [c for c in RING_COLOURS if c in named]

    def to_atoms(self) -> list[str]:
        """The facts as ASP atoms in the paper's spelling, sorted by kind then name."""
        atoms = [f"reachable({a},ring,{c})" for a, c in sorted(self.reachable_rings)]
        atoms += [f"reachable({a},peg,{p})" for a, p in sorted(self.reachable_pegs)]
        atoms += [f"on(ring,{c},peg,{p})" for c, p in sorted(self.on)]
        atoms += [f"in_hand({a},ring,{c})" for a, c in sorted(self.in_hand)]
        atoms += [f"closed_gripper({a})" for a in sorted(self.closed_grippers)]
        atoms += [f"distance({a},ring,{c},{mm})" for a, c, mm in sorted(self.distances)]
        return atoms

    @classmethod
    def from_atoms(cls, atoms: list[str] | tuple[str, ...]) -> SensedFacts:
        """Parse atoms in the paper's spelling (the inverse of :meth:`to_atoms`).

        Raises
        ------
        InconsistentFactsError
            for an atom that is not one of the sensed kinds.
        """
        rr, rp, on, ih, cg, dist = set(), set(), [], [], set(), []
        for text in atoms:
            m = _ATOM.fullmatch(text.replace(" ", ""))
            if not m:
                raise InconsistentFactsError(
                    f"{text!r} is not a sensed fact (reachable, on, in_hand, closed_gripper, distance)."
                )
            name, args = m.group(1), m.group(2).split(",")
            if name == "reachable" and len(args) == 3 and args[1] == "ring":
                rr.add((args[0], args[2]))
            elif name == "reachable" and len(args) == 3 and args[1] == "peg":
                rp.add((args[0], args[2]))
            elif name == "on" and len(args) == 4 and args[0] == "ring" and args[2] == "peg":
                on.append((args[1], args[3]))
            elif name == "in_hand" and len(args) == 3 and args[1] == "ring":
                ih.append((args[0], args[2]))
            elif name == "closed_gripper" and len(args) == 1:
                cg.add(args[0])
            elif name == "distance" and len(args) == 4 and args[1] == "ring" and args[3].isdigit():
                dist.append((args[0], args[2], int(args[3])))
            else:
                raise InconsistentFactsError(
                    f"{text!r} is not a sensed fact (reachable, on, in_hand, closed_gripper, distance)."
                )
        return cls(frozenset(rr), frozenset(rp), tuple(on), tuple(ih), frozenset(cg), tuple(dist))


_ATOM = re.compile(r"([a-z_]+)\(([a-z0-9_,]+)\)")


def _check_name(value: str, allowed: tuple[str, ...], what: str, atom: str) -> None:
    if value not in allowed:
        raise InconsistentFactsError(f"{atom} names unknown {what} {value!r}; expected one of {', '.join(allowed)}.")


def _no_duplicates(values: list[str], message: str, pairs: tuple[tuple[str, str], ...], key: int) -> None:
    for value, count in Counter(values).items():
        if count > 1:
            where = ", ".join(str(p[1 - key]) for p in pairs if p[key] == value)
            raise InconsistentFactsError(message.format(value, where) + ".")
