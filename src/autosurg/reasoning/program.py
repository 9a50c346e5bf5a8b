"""The clingo programs of the planner: the encoding files, the objects, the sensed externals.

The encoding is parsed once per set of files; a program is a Control holding it and the
objects (rings, pegs) sensed so far; the precondition table the explanations quote is grounded
once per set of objects, in a Control of its own.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from functools import lru_cache
from importlib import resources
from types import MappingProxyType

import clingo
from clingo import ast

from autosurg.world import SensedFacts

from .explain import precondition_table

# the paper's domain, then what lives beside it: canonical-form rules, search heuristic,
# remaining-action bound, preference
ENCODING = ("domain.lp", "pruning.lp", "heuristic.lp", "bound.lp", "optimize.lp")
# the first program of a call: plans of lower-bound length only (shortest.lp)
SHORTEST_ENCODING = ("domain.lp", "heuristic.lp", "bound.lp", "optimize.lp", "shortest.lp")
# the precondition table the explanations quote: the paper's, in domain.lp
PRECONDITION_ENCODING = ("domain.lp",)


@lru_cache(maxsize=8)
def encoding_text(names: tuple[str, ...] = ENCODING) -> str:
    """The concatenated text of encoding files shipped in ``autosurg.reasoning.encoding``."""
    folder = resources.files("autosurg.reasoning") / "encoding"
    return "\n".join((folder / name).read_text() for name in names)


# "% replaces: RULE" in an encoding file: the rule below the line takes RULE's place (shortest.lp)
_REPLACES = re.compile(r"^%\s*replaces:\s*(.+?)\s*$", re.MULTILINE)


@lru_cache(maxsize=8)
def encoding_statements(names: tuple[str, ...] = ENCODING) -> tuple[ast.AST, ...]:
    """The parsed encoding, without the rules a "% replaces: RULE" line of it names (the rule
    below that line takes their place). Adding parsed statements to a new Control costs about
    a quarter of parsing the text again.

    Raises
    ------
    RuntimeError
        when a replaced rule is not in the encoding exactly once (a file was edited without
        the other).
    """
    text = encoding_text(names)
    statements: list[ast.AST] = []
    ast.parse_string(text, statements.append)
    for rule in _REPLACES.findall(text):
        parsed: list[ast.AST] = []
        ast.parse_string(rule, parsed.append)
        wanted = [str(s) for s in parsed if s.ast_type != ast.ASTType.Program]
        found = [i for i, s in enumerate(statements) if [str(s)] == wanted]
        if len(found) != 1:
            raise RuntimeError(
                f"The encoding {names} replaces the rule {rule!r}, which it holds {len(found)} times, not once."
            )
        del statements[found[0]]
    return tuple(statements)


def new_program(rings: tuple[str, ...], pegs: tuple[str, ...], names: tuple[str, ...] = ENCODING) -> clingo.Control:
    """A Control holding the encoding and the objects, nothing grounded yet."""
    ctl = clingo.Control(["--warn=none"])
    with ast.ProgramBuilder(ctl) as builder:
        for statement in encoding_statements(names):
            builder.add(statement)
    ctl.add("base", [], objects_program(rings, pegs))
    return ctl


@lru_cache(maxsize=64)
def preconditions_for(rings: tuple[str, ...], pegs: tuple[str, ...]) -> Mapping[tuple, tuple]:
    """The precondition table (``pre/2``, ``pren/2`` of the encoding's ``preconditions`` part)
    for these objects, as :func:`~autosurg.reasoning.explain.precondition_table` reads it.

    It depends on the objects alone, so it is grounded once, in a Control of its own."""
    ctl = new_program(rings, pegs, PRECONDITION_ENCODING)
    ctl.ground([("base", []), ("preconditions", [])])

    def atoms(name: str) -> list[clingo.Symbol]:
        return [atom.symbol for atom in ctl.symbolic_atoms.by_signature(name, 2)]

    table = precondition_table(atoms("pre"), atoms("pren"))
    return MappingProxyType({action: tuple(needs) for action, needs in table.items()})  # shared: read-only


def sensed_externals(facts: SensedFacts, parallel: bool, optimize: bool = True) -> set[clingo.Symbol]:
    """The externals that are true for ``facts`` (all others are false).

    Distances become ``farther/4`` externals only when optimising: they matter to nothing
    else, and leaving them out lets symmetric rings be told apart by name (pruning.lp).
    """
    F = clingo.Function
    ring, peg = F("ring"), F("peg")
    true = {F("reachable", [F(a), ring, F(c)]) for a, c in facts.reachable_rings}
    true |= {F("reachable", [F(a), peg, F(p)]) for a, p in facts.reachable_pegs}
    true |= {F("on", [ring, F(c), peg, F(p)]) for c, p in facts.on}
    true |= {F("in_hand", [F(a), ring, F(c)]) for a, c in facts.in_hand}
    true |= {F("closed_gripper", [F(a)]) for a in facts.closed_grippers}
    for a1, c1, d1 in facts.distances if optimize else ():
        for a2, c2, d2 in facts.distances:
            if d1 > d2:
                true.add(F("farther", [F(a1), F(c1), F(a2), F(c2)]))
    if parallel:
        true.add(F("parallel"))
    return true


# the sensed externals' signatures in the encoding (what sensed_externals makes true)
SENSED_SIGNATURES = (
    ("parallel", 0),
    ("closed_gripper", 1),
    ("reachable", 3),
    ("in_hand", 3),
    ("farther", 4),
    ("on", 4),
)
_DECLARED: dict[tuple, tuple[clingo.Symbol, ...]] = {}


def declared_sensed_externals(ctl: clingo.Control, key: tuple) -> tuple[clingo.Symbol, ...]:
    """The sensed externals a grounded program declares, read from it (a program with fewer
    pegs declares fewer); cached by ``key``, the encoding and objects that define the program."""
    if key not in _DECLARED:
        _DECLARED[key] = tuple(
            atom.symbol
            for name, arity in SENSED_SIGNATURES
            for atom in ctl.symbolic_atoms.by_signature(name, arity)
            if atom.is_external
        )
    return _DECLARED[key]


def objects_program(rings: tuple[str, ...], pegs: tuple[str, ...]) -> str:
    """The instance: ``ring/1`` and ``peg/1`` facts (a ring's own peg is implied)."""
    return " ".join([f"ring({r})." for r in rings] + [f"peg({p})." for p in pegs])


def sensed_objects(facts: SensedFacts) -> tuple[set[str], set[str]]:
    """Rings and pegs the facts mention (a ring's own peg included)."""
    rings = set(facts.present_rings())
    pegs = {p for _, p in facts.reachable_pegs} | {p for _, p in facts.on} | rings
    return rings, pegs


def pegs_of_home(facts: SensedFacts) -> set[str]:
    """The pegs a plan of lower-bound length can involve: the present rings' own pegs and
    the pegs rings sit on."""
    return set(facts.present_rings()) | {p for _, p in facts.on}
