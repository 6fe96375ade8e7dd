"""The bundled specs and experiment configs: inside the wheel, or `specs/` in a checkout."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from stlc.errors import StlcError

TABLE_I = ("reach-1A.toml", "reach-2A.toml", "patrol-1A.toml", "patrol-2A.toml")


def specs_dir() -> Path:
    packaged = Path(str(resources.files("stlc").joinpath("specs")))
    if packaged.is_dir():
        return packaged
    checkout = Path(__file__).resolve().parents[1] / "specs"
    if checkout.is_dir():
        return checkout
    raise StlcError(f"the bundled specs are missing (looked in {packaged} and {checkout})")


def table_i_configs() -> list[Path]:
    return [specs_dir() / name for name in TABLE_I]
