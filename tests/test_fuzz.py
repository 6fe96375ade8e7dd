"""Bad input of any shape gets an StlcError (library) or exit code 1/2 (CLI), never a crash."""

import contextlib
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

import stlc
from stlc import strategies as sst
from stlc.cli import main
from stlc.errors import StlcError

SPEC_ALPHABET = "signal pred spec := FGU!&|()[],.<>=-+*/ xyAB0123456789 in inf true\n#"


@given(st.text(alphabet=SPEC_ALPHABET, max_size=80))
def test_loads_spec_only_raises_stlc_errors(text):
    with contextlib.suppress(StlcError):
        spec = stlc.loads_spec(text)
        for f in spec:
            f.summary(1 if f.outer else None)


@given(sst.spec_texts(), st.integers(0, 20), st.text(alphabet=SPEC_ALPHABET, max_size=5))
def test_mutated_spec_texts_only_raise_stlc_errors(text, position, junk):
    mutated = text[:position] + junk + text[position + len(junk) :]
    with contextlib.suppress(StlcError):
        stlc.loads_spec(mutated)


@given(
    sst.formulas(("x", "y"), max_leaves=4),
    st.dictionaries(
        st.sampled_from(["x", "y", "z"]),
        st.lists(
            st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.just("a")), max_size=6
        ),
        max_size=3,
    ),
    st.integers(-2, 8),
)
def test_semantics_on_arbitrary_traces_only_raise_stlc_errors(phi, trace, t):
    for fn in (stlc.robustness, stlc.satisfied, stlc.temporal_robustness):
        with contextlib.suppress(StlcError):
            value = fn(phi, trace, t)
            assert value == value or isinstance(value, bool)  # never NaN
    with contextlib.suppress(StlcError):
        assert not np.isnan(stlc.delayed_robustness(phi, trace, 1, t))


SCRATCH = Path(tempfile.mkdtemp(prefix="stlc-fuzz-"))
ROOT = Path(__file__).resolve().parents[1]
shutil.copytree(ROOT / "specs", SCRATCH / "specs")
shutil.copytree(ROOT / "examples", SCRATCH / "examples")

# the slow commands (train, reproduce, optimum) have their own tests
WORDS = [
    "check",
    "monitor",
    "compile",
    "eval",
    "--json",
    "--delta",
    "-1",
    "1",
    "x",
    "out.py",
    "specs/patrol.stl",
    "examples/patrol_trace.csv",
    "--problem",
    "1A",
    "-o",
    "--spec",
    "nope",
    "--at",
    "99",
    "missing.toml",
    "specs/patrol-1A.toml",
    "specs/reach.stl",
    "--beta",
    "0",
]


@given(st.lists(st.sampled_from(WORDS), max_size=7))
def test_cli_never_crashes(argv):
    cwd = os.getcwd()
    os.chdir(SCRATCH)  # whatever the CLI writes lands in a scratch directory
    try:
        assert main(argv) in (0, 1, 2)
    finally:
        os.chdir(cwd)
