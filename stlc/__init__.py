"""stlc: Signal Temporal Logic specs, monitors and temporally-robust reward plug-ins."""

from stlc._version import __version__
from stlc.compiler.exact import compile_exact
from stlc.compiler.plugin import load_plugin
from stlc.compiler.reward import compile_reward
from stlc.errors import StlcError, StlcWarning
from stlc.monitor.csvfile import load_csv
from stlc.monitor.online import Monitor, Verdicts
from stlc.semantics.api import (
    delayed_robustness,
    delayed_robustness_signal,
    robustness,
    robustness_signal,
    satisfied,
    satisfied_signal,
    temporal_robustness,
    temporal_robustness_signal,
)
from stlc.semantics.api import formula_hrz as hrz
from stlc.spec import Spec, SpecFormula, load_spec, loads_spec
from stlc.syntax.parser import parse
from stlc.syntax.printer import to_text

__all__ = [
    "Monitor",
    "Spec",
    "SpecFormula",
    "StlcError",
    "StlcWarning",
    "Verdicts",
    "__version__",
    "compile_exact",
    "compile_reward",
    "delayed_robustness",
    "delayed_robustness_signal",
    "hrz",
    "load_csv",
    "load_plugin",
    "load_spec",
    "loads_spec",
    "parse",
    "robustness",
    "robustness_signal",
    "satisfied",
    "satisfied_signal",
    "temporal_robustness",
    "temporal_robustness_signal",
    "to_text",
]
