"""The one sentence for YAML text that does not parse, the same for every file autosurg reads
(scenarios, campaign specs, a campaign's episode plans)."""

from __future__ import annotations


def yaml_problem(exc: BaseException, text: str) -> str:
    """Where and what the YAML parser objects to, as a clause to append (``""`` when the error
    carries no position), with lines clamped to the file's own.

    PyYAML marks an error found at the end of the input one line past the last one (after the
    final newline); a reader of a three-line file must not be sent to line 4.
    """
    last = max(1, len(text.splitlines()))
    mark = getattr(exc, "problem_mark", None)
    if mark is None:
        return ""
    out = f" at line {min(mark.line + 1, last)}"
    problem = getattr(exc, "problem", None)
    context, context_mark = getattr(exc, "context", None), getattr(exc, "context_mark", None)
    if problem:
        out += f" ({problem}"
        if context and context_mark is not None:
            out += f", {context} from line {min(context_mark.line + 1, last)}"
        out += ")"
    return out


def invalid_yaml(source: str, exc: BaseException, text: str) -> str:
    """``"<source>: is not valid YAML at line N (the parser's reason)."``: the sentence for
    ``text`` (read from ``source``) that ``yaml.safe_load`` rejected with ``exc`` (a
    ``yaml.YAMLError``, or a RecursionError/ValueError from input nested too deep)."""
    return f"{source}: is not valid YAML{yaml_problem(exc, text)}."


__all__ = ["invalid_yaml", "yaml_problem"]
