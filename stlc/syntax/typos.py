"""Hints for the commonest slip in a spec file: a misspelt declaration keyword."""

from __future__ import annotations

import difflib

from stlc.errors import Location, SpecSyntaxError
from stlc.syntax.depth import source_line

__all__ = ["misspelt_declaration"]


def misspelt_declaration(
    text: str, filename: str, line: int, column: int, keywords: frozenset[str]
) -> SpecSyntaxError | None:
    """The error to give where a syntax error at (line, column) follows the line's first word,
    and that word is a misspelt `signal`, `pred` or `spec`: `spce s := x > 0` reads as a formula
    `spce` followed by a stray name, which would otherwise be all the error says."""
    source = source_line(text, line)
    stripped = source.lstrip()
    word = stripped.split(maxsplit=1)[0] if stripped else ""
    start = len(source) - len(stripped) + 1
    if not word.isidentifier() or word in keywords:
        return None
    if source[start - 1 + len(word) : column - 1].strip():  # the error is not the next token
        return None
    close = difflib.get_close_matches(word, ("signal", "pred", "spec"), n=1, cutoff=0.6)
    if not close:
        return None
    loc = Location(filename, line, start, source)
    return SpecSyntaxError(f"unknown declaration '{word}'", loc, hint=f"did you mean '{close[0]}'?")
