"""Numbers at the edges of float64 and values that are not numbers: degenerate rewards on wide
or extreme bounds, huge Python integers, text and dates, and the memory limit's own syntax.
Each ends in an StlcError or an exact StlcWarning, never a traceback or a silent coercion."""

import math
import re
import warnings
from decimal import Decimal
from fractions import Fraction

import numpy as np
import pytest

import stlc
from stlc.compiler.reward import compile_reward
from stlc.errors import StlcError, StlcWarning
from stlc.limits import check_memory, memory_limit
from tests.cli_helpers import run


def warned(spec, problem="2A", delta=1, **kwargs):
    """The StlcWarning messages of compile_reward, in order."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        compile_reward(spec, problem, delta, **kwargs)
    return [str(w.message) for w in caught if issubclass(w.category, StlcWarning)]


# ---------------------------------------------------------------- degenerate rewards

PREFIX = "Problem 2A reward of 's' (beta = 50): "
RANGE = (
    PREFIX + "beta x (high - low) = 50 x {w} = {p} exceeds float64's exponent range (about "
    "709.78): no normalisation keeps every reward of min_d rho in [{lo}, {hi}] finite and "
    "nonzero (declare tighter signal ranges, pass tighter --rho-bounds LOW HIGH, or use beta "
    "<= {b})"
)
INFINITE = (
    PREFIX + "rewards can be infinite: exp overflows and the reward is +inf for min_d rho above "
    "14.2 (normalization 'none', min_d rho in [{lo}, {hi}]) (use --normalize shift (or auto) "
    "to keep rewards in [-1, 1], or a smaller beta)"
)


def test_wide_finite_bounds_warn_instead_of_crashing(capsys, tmp_path):
    spec = "signal x in [-1e308, 1e308]\nspec s := F[0,3) x > 0\n"
    big = "more than 1.798e+308"
    assert warned(spec) == [RANGE.format(w=big, p=big, lo="-1e+308", hi="1e+308", b="3.54e-306")]
    assert warned(spec, "1A") == []
    path = tmp_path / "wide.stl"
    path.write_text(spec)
    assert run(capsys, "check", path)[0] == 0
    plugin = tmp_path / "wide.py"  # never a file in the working directory
    code, _, err = run(capsys, "compile", path, "--problem", "2A", "--delta", "1", "-o", plugin)
    assert code == 0 and "exceeds float64's exponent range" in err


def test_equal_infinite_rewards_are_not_a_collapse():
    # Every reward above 14.2 is +inf: an overflow, said once, and not a collapse as well.
    spec = "signal x in [0, 100]\nspec s := F[0,3) x > 0"
    assert warned(spec, normalize="none") == [
        INFINITE.format(lo=0, hi=100),
        RANGE.format(w=100, p=5000, lo=0, hi=100, b="7.09"),
    ]


def test_a_finite_collapse_is_found_beside_an_overflow_at_the_other_end():
    spec = "signal x in [-100, 100]\nspec s := F[0,3) x > 0"
    assert warned(spec, normalize="none") == [
        INFINITE.format(lo=-100, hi=100),
        RANGE.format(w=200, p="1e+04", lo=-100, hi=100, b="3.54"),
        PREFIX + "distinct values of min_d rho map to the same float64 reward at and below "
        "min_d rho = -14.88: min_d rho = -14.8906 and -14.8828 both give 4.94066e-324; exp "
        "underflows there (below 2.23e-308) (use --normalize shift (or auto), or a smaller beta)",
    ]


def test_a_collapse_of_finite_rewards_over_the_whole_range():
    spec = "signal x in [-1, 1]\nspec s := F[0,3) x > 0"
    assert warned(spec, normalize="none") == []
    assert warned(spec, normalize="none", beta=1e-17) == [
        "Problem 2A reward of 's' (beta = 1e-17): distinct values of min_d rho map to the same "
        "float64 reward over the whole range [-1, 1]: min_d rho = 0.999512 and 1 both give 1; "
        "beta = 1e-17 is too small to tell them apart (use a larger beta)"
    ]


# ---------------------------------------------------------------- huge integers

HUGE = 10**400


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: stlc.robustness("x > 0", {"x": [HUGE, 1]}), "too large for float64: an integer"),
        (
            lambda: stlc.satisfied_signal("x > 0", {"x": np.array([1, -HUGE], dtype=object)}),
            "-10^400",
        ),
        (
            lambda: stlc.robustness("x > 0", {"x": [1.0, 2.0]}, HUGE),
            "t = an integer of about 10^400",
        ),
        (lambda: stlc.delayed_robustness("x > 0", {"x": [1.0]}, HUGE), "got an integer of about"),
        (
            lambda: compile_reward("signal x in [0,1]\nspec s := F[0,2) x > 0", "2A", 1, beta=HUGE),
            "beta is too large",
        ),
        (
            lambda: compile_reward("spec s := F[0,2) x > 0", "2A", 1, rho_bounds=(0, HUGE)),
            "rho_bounds holds a number too large",
        ),
        (
            lambda: compile_reward(
                "spec s := F[0,2) x > 0", "2A", 1, signal_ranges={"x": (-HUGE, 0)}
            ),
            "too large for float64",
        ),
    ],
)
def test_huge_integers_are_errors_that_show_their_size(call, message):
    with pytest.raises(StlcError, match=re.escape(message)) as info:
        call()
    assert len(str(info.value)) < 300  # never the 401 digits


# ---------------------------------------------------------------- the memory limit's syntax


@pytest.mark.parametrize(
    "value, expected",
    [
        ("8G", 8 << 30),
        ("8gb", 8 << 30),
        ("512M", 512 << 20),
        ("1.5K", 1536),
        ("100B", 100),
        (" 7 ", 7),
    ],
)
def test_memory_sizes_are_read(monkeypatch, value, expected):
    monkeypatch.setenv("STLC_MAX_MEMORY", value)
    assert memory_limit() == expected


@pytest.mark.parametrize(
    "value, message",
    [
        ("inf", "must be a size such as 512M or 8G, got 'inf'"),
        ("1e400", "must be a size such as"),
        ("nan", "must be a size such as"),
        ("B", "must be a size such as 512M or 8G, got 'B'"),
        ("KB", "must be a size such as"),
        ("0.5", "must be at least 1 byte, got '0.5'"),
        ("0", "must be at least 1 byte"),
        ("-4G", "must be at least 1 byte"),
    ],
)
def test_memory_sizes_that_are_no_size_are_refused(monkeypatch, value, message):
    monkeypatch.setenv("STLC_MAX_MEMORY", value)
    with pytest.raises(StlcError, match=re.escape(message)):
        memory_limit()
    with pytest.raises(StlcError, match=re.escape(message)):
        check_memory("a table", 10)


# ---------------------------------------------------------------- one rule for what is a number

pd = pytest.importorskip("pandas")

NOT_NUMBERS = {
    "text in a list": ["0.7", 1],
    "text in an object array": np.array(["0.7", 1.0], dtype=object),
    "a pandas object column": pd.Series(["0.7", "1"], dtype=object),
    "a pandas string column": pd.Series(["0.7", "1"], dtype="string"),
    "a date in an object array": np.array([np.datetime64("2020-01-01"), 1], dtype=object),
    "a duration in an object array": np.array([np.timedelta64(3, "s"), 1], dtype=object),
    "datetime64": np.array(["2020-01-01", "2020-01-02"], dtype="datetime64[D]"),
    "pandas dates": pd.Series(pd.to_datetime(["2020-01-01", "2020-01-02"])),
    "Decimal": np.array([Decimal("0.7"), 1], dtype=object),
    "complex": np.array([1j, 1.0], dtype=object),
    "bytes": np.array([b"1", 1.0], dtype=object),
}


@pytest.mark.parametrize("name", sorted(NOT_NUMBERS))
@pytest.mark.parametrize(
    "function", [stlc.robustness, stlc.robustness_signal, stlc.temporal_robustness]
)
def test_values_that_are_not_numbers_are_refused_not_coerced(name, function):
    with pytest.raises(StlcError, match="signal 'x' is not numeric"):
        function("F[0,2) x > 0", {"x": NOT_NUMBERS[name]})
    with pytest.raises(StlcError, match="signal 'x' is not numeric"):
        function("F[0,2) x > 0", pd.DataFrame({"x": NOT_NUMBERS[name]}))


def test_masked_entries_are_refused_and_unmasked_arrays_read():
    masked = np.ma.masked_array([5.0, -1.0], mask=[True, False])
    with pytest.raises(StlcError, match="signal 'x' has a masked value at sample 0"):
        stlc.robustness("F[0,2) x > 0", {"x": masked})
    assert stlc.robustness("F[0,2) x > 0", {"x": np.ma.masked_array([5.0, -1.0])}) == 5.0


def test_real_numbers_of_every_kind_are_read():
    for values in ([True, 2], [Fraction(1, 2), 2], np.array([np.int8(1), 2.5], dtype=object)):
        assert stlc.robustness("x > 0", {"x": values}) > 0


# ---------------------------------------------------------------- columns never read


@pytest.mark.parametrize(
    "formula, rho", [("true", math.inf), ("0 >= 0", 0.0), ("F[0,2) false", -math.inf)]
)
def test_a_formula_that_reads_no_signal_ignores_every_column(formula, rho):
    dates = pd.to_datetime(["2020-01-01", "2020-01-02", "2020-01-03"])
    frame = pd.DataFrame({"time": dates, "x": [1.0, 2.0, 3.0]})
    structured = np.array([("a", 1.0), ("b", 2.0)], dtype=[("label", "U4"), ("x", "f8")])
    for trace in (frame, structured, {"note": ["a", "b"], "x": [1.0, np.nan]}):
        assert stlc.robustness(formula, trace) == rho
        assert stlc.robustness_signal(formula, trace).shape == (len(trace),)
    with pytest.raises(StlcError, match="no samples"):
        stlc.robustness(formula, {"time": []})


def test_a_nan_in_a_csv_column_no_formula_reads_is_ignored(capsys, tmp_path):
    (tmp_path / "t.csv").write_text("x,y\n1,nan\n2,3\n")
    (tmp_path / "s.stl").write_text("signal x\nspec s := F[0,2) x > 0\n")
    assert stlc.load_csv(tmp_path / "t.csv", signals=["x"])["x"].tolist() == [1.0, 2.0]
    assert run(capsys, "monitor", tmp_path / "s.stl", tmp_path / "t.csv")[0] == 0
    with pytest.raises(StlcError, match="column 'y' is nan"):
        stlc.load_csv(tmp_path / "t.csv")  # no formula given: every column is read
    (tmp_path / "u.csv").write_text("x,y\nnan,1\n")
    code, _, err = run(capsys, "monitor", tmp_path / "s.stl", tmp_path / "u.csv")
    assert code == 1 and "column 'x' is nan" in err


@pytest.mark.parametrize(
    ("need", "example"),
    [
        (10, "16G"),
        (16 << 30, "16G"),
        ((16 << 30) + 1, "32G"),
        (int(45.8 * (1 << 30)), "64G"),
        (3 << 40, "4T"),
    ],
)
def test_the_memory_hint_names_a_limit_that_holds_the_need(monkeypatch, need, example):
    monkeypatch.setenv("STLC_MAX_MEMORY", "1")
    with pytest.raises(StlcError) as caught:
        check_memory("a table", need)
    assert caught.value.hint.endswith(f"e.g. STLC_MAX_MEMORY={example}")
