"""The encoding loader: rules a file replaces ("% replaces: RULE" in shortest.lp) are dropped
from the program that loads that file, and only from it."""

from __future__ import annotations

import re
from collections.abc import Iterator

import pytest
from clingo import ast

from autosurg.reasoning import program as program_module
from autosurg.reasoning.program import ENCODING, SHORTEST_ENCODING, encoding_statements, encoding_text


def _rules(text: str) -> list[str]:
    out: list[str] = []
    ast.parse_string(text, lambda s: out.append(str(s)) if s.ast_type != ast.ASTType.Program else None)
    return out


def test_shortest_program_drops_exactly_the_rules_it_replaces() -> None:
    replaced = re.findall(r"^% replaces: (.+)$", encoding_text(("shortest.lp",)), re.MULTILINE)
    assert len(replaced) == 4
    dropped = [rule for text in replaced for rule in _rules(text)]
    domain = _rules(encoding_text(("domain.lp",)))
    assert all(domain.count(rule) == 1 for rule in dropped)  # each names one rule of the paper's domain
    shortest = [str(s) for s in encoding_statements(SHORTEST_ENCODING)]
    full = [str(s) for s in encoding_statements(ENCODING)]
    assert not set(dropped) & set(shortest)
    assert set(dropped) <= set(full)  # the full program keeps the paper's rules
    # and nothing else: every statement of its files but the dropped ones
    parsed: list[ast.AST] = []
    ast.parse_string(encoding_text(SHORTEST_ENCODING), parsed.append)
    assert len(shortest) == len(parsed) - len(dropped)


@pytest.fixture
def stale_replacement(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """shortest.lp naming a rule that domain.lp does not hold."""
    text = program_module.encoding_text.__wrapped__

    def with_stale(names: tuple[str, ...] = ENCODING) -> str:
        extra = "\n% replaces: at_peg(A,P,t) :- move_peg(A,P,t), arm(A).\n" if "shortest.lp" in names else ""
        return text(names) + extra

    program_module.encoding_statements.cache_clear()
    monkeypatch.setattr(program_module, "encoding_text", with_stale)
    yield
    monkeypatch.undo()
    program_module.encoding_statements.cache_clear()


def test_a_replaced_rule_the_domain_does_not_hold_is_refused(stale_replacement: None) -> None:
    with pytest.raises(
        RuntimeError,
        match=r"replaces the rule 'at_peg\(A,P,t\) :- move_peg\(A,P,t\), arm\(A\)\.', which it holds 0 times",
    ):
        program_module.encoding_statements(SHORTEST_ENCODING)
    program_module.encoding_statements(ENCODING)  # the full program replaces nothing
