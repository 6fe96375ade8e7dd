"""Finds the one grammar file, `grammars/stl.lark`, in a wheel or in a source checkout."""

from __future__ import annotations

from functools import cache
from importlib import resources
from pathlib import Path

from stlc.errors import StlcError


@cache
def grammar_text() -> str:
    """The text of stl.lark: packaged inside the wheel, or beside the package in a checkout."""
    packaged = resources.files("stlc").joinpath("grammars/stl.lark")
    if packaged.is_file():
        return packaged.read_text(encoding="utf-8")
    checkout = Path(__file__).resolve().parents[2] / "grammars" / "stl.lark"
    if checkout.is_file():
        return checkout.read_text(encoding="utf-8")
    raise StlcError(f"the grammar stl.lark is missing (looked in the package and {checkout})")
