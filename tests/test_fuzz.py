"""Bad input of any shape gets an StlcError (library) or exit code 1/2 (CLI), never a crash."""

import contextlib
import copy
import json
import math
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stlc
from stlc import strategies as sst
from stlc.cli import main
from stlc.errors import StlcError
from stlc.report import check_report

SPEC_ALPHABET = "signal pred spec := FGU!&|()[],.<>=-+*/ xyAB0123456789 in inf true\n#"


@given(st.text(alphabet=SPEC_ALPHABET, max_size=80))
def test_loads_spec_only_raises_stlc_errors(text):
    with contextlib.suppress(StlcError):
        spec = stlc.loads_spec(text)
        check_report(spec, 1, {})  # what `stlc check --delta 1` renders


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


ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    """A scratch directory with copies of specs/ and examples/: whatever the CLI writes lands
    here, and it is removed with pytest's other temporary directories."""
    root = tmp_path_factory.mktemp("stlc-fuzz")
    shutil.copytree(ROOT / "specs", root / "specs")
    shutil.copytree(ROOT / "examples", root / "examples")
    return root


# the slow commands (train, reproduce, optimum) have their own tests below or elsewhere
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
def test_cli_never_crashes(scratch, argv):
    with contextlib.chdir(scratch):
        assert main(argv) in (0, 1, 2)


# ---------------------------------------------------------------- train and eval on mutated configs

CONFIGS = ("patrol-1A", "reach-2A", "corridor")
BASES = {name: tomllib.loads((ROOT / "specs" / f"{name}.toml").read_text()) for name in CONFIGS}
#: Values of every type, and numbers that are negative, not a number, or huge: 10**12 episodes,
#: rollouts or grid sizes must be refused before anything is allocated. (A valid but merely large
#: value such as 10**6 rollouts would run for minutes, so the huge ones are far beyond any limit.)
VALUES = [
    -5,
    -1,
    0,
    1,
    2,
    10**12,
    2**63 - 1,
    0.5,
    1.5,
    -0.0,
    math.nan,
    math.inf,
    -math.inf,
    True,
    False,
    "",
    "x",
    "1A",
    "2A",
    "product",
    "tau+time",
    "grid",
    "graph",
    "uniform",
    [],
    [0, 0],
    [True, False],
    [-1, 2],
    [[1, 1]],
    ["left", "left"],
    {},
    {"pos": math.nan},
]
SIZES = [10**6, 10**12, 0, -1, 1, 2]  # grid sizes: tiny, or refused
KEYS = {
    "world": ["kind", "size", "start", "slip", "slip_probability", "obstacles", "actions"],
    "task": ["spec", "name", "problem", "delta", "beta"],
    "learning": ["protocol", "state", "seed", "episodes", "alpha0", "gamma", "epsilon", "ties"],
    "evaluation": ["rollouts", "seed"],
}
UNKNOWN = ["obstacle", "episodez", "Seed", "paper", "x y"]


def _toml(value):
    """A TOML literal (inline tables and arrays for nested values)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return "{" + ", ".join(f"{json.dumps(k)} = {_toml(v)}" for k, v in value.items()) + "}"


def _config_text(data):
    lines = []
    for section, table in data.items():
        lines.append(f"[{section}]" if isinstance(table, dict) else f"{section} = {_toml(table)}")
        if isinstance(table, dict):
            lines += [f"{json.dumps(k)} = {_toml(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


@st.composite
def mutated_configs(draw):
    """(base, config text): a bundled experiment with a few keys set to wrong, odd or huge
    values, keys and sections added or removed, and sometimes a few characters of junk."""
    base = draw(st.sampled_from(CONFIGS))
    data = copy.deepcopy(BASES[base])
    for _ in range(draw(st.integers(1, 3))):
        section = draw(st.sampled_from([*KEYS, *KEYS, "paper", "nonsense"]))
        table = data.setdefault(section, {})
        if not isinstance(table, dict):
            continue
        known = KEYS.get(section, ["q_entries"])
        key = draw(st.sampled_from(known * 4 + UNKNOWN))
        action = draw(st.sampled_from(["set"] * 6 + ["drop", "replace the section"]))
        if action == "drop":
            table.pop(key, None)
        elif action == "replace the section":
            data[section] = draw(st.sampled_from(VALUES))
        else:
            table[key] = draw(st.sampled_from(SIZES if key == "size" else VALUES))
    text = _config_text(data)
    if draw(st.integers(0, 4)) == 0:
        at = draw(st.integers(0, len(text)))
        text = text[:at] + draw(st.text(alphabet="[]{}=\"'#.,\n x1", max_size=4)) + text[at + 2 :]
    return base, text


@pytest.fixture(scope="module")
def trained(scratch):
    """A checkpoint of a short run of each base experiment, for `stlc eval`."""
    paths = {}
    with contextlib.chdir(scratch):
        for name in CONFIGS:
            out = scratch / "runs" / name
            assert main(["train", f"specs/{name}.toml", "--episodes", "5", "--out", str(out)]) == 0
            paths[name] = out / "checkpoint.npz"
    return paths


@settings(max_examples=15)
@given(mutated_configs(), st.booleans())
def test_train_and_eval_on_mutated_configs_never_crash(scratch, trained, case, json_output):
    """Every generated config is refused with exit code 1 or 2, or runs: never a traceback."""
    base, text = case
    path = scratch / "specs" / "fuzz.toml"  # beside the specs that the configs name
    path.write_text(text, encoding="utf-8")
    extra = ["--json"] if json_output else []
    with contextlib.chdir(scratch):
        out = ["--out", "runs/fuzz", "--force"]
        assert main(["train", str(path), "--episodes", "5", *out, *extra]) in (0, 1, 2)
        checkpoint = str(trained[base])
        assert main(["eval", str(path), checkpoint, "--rollouts", "5", *extra]) in (0, 1, 2)


@pytest.mark.parametrize("value", ["[]", '["authors"]', "{}"])
@pytest.mark.parametrize("command", ["train", "eval"])
def test_a_protocol_of_a_wrong_kind_is_a_config_error(scratch, trained, value, command):
    """The fuzz found `protocol = []` (any array or table) ending in TypeError: unhashable."""
    text = (ROOT / "specs" / "patrol-1A.toml").read_text()
    path = scratch / "specs" / "fuzz-protocol.toml"
    path.write_text(text.replace('protocol = "authors"', f"protocol = {value}"), encoding="utf-8")
    argv = {
        "train": ["train", str(path), "--episodes", "5", "--out", "runs/fuzz", "--force"],
        "eval": ["eval", str(path), str(trained["patrol-1A"]), "--rollouts", "5"],
    }[command]
    with contextlib.chdir(scratch):
        assert main(argv) == 1
