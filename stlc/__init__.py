"""stlc: Signal Temporal Logic specs, monitors and temporally-robust reward plug-ins."""

from stlc.check import Spec, SpecFormula, hrz, load_spec, loads_spec
from stlc.errors import StlcError
from stlc.semantics.api import (
    delayed_robustness,
    robustness,
    robustness_signal,
    satisfied,
    temporal_robustness,
    temporal_robustness_signal,
)
from stlc.syntax.parser import parse
from stlc.syntax.printer import to_text
from stlc.trace import load_csv

__version__ = "0.1.0"

__all__ = [
    "Spec",
    "SpecFormula",
    "StlcError",
    "__version__",
    "delayed_robustness",
    "hrz",
    "load_csv",
    "load_spec",
    "loads_spec",
    "parse",
    "robustness",
    "robustness_signal",
    "satisfied",
    "temporal_robustness",
    "temporal_robustness_signal",
    "to_text",
]
