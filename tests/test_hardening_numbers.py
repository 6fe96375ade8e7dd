"""Numbers at the edges of float64 and values that are not numbers: degenerate rewards on wide
or extreme bounds, huge Python integers, text and dates, and the memory limit's own syntax.
Each ends in an StlcError or an exact StlcWarning, never a traceback or a silent coercion."""

import warnings

from stlc.cli import main
from stlc.compiler.degeneracy import StlcWarning
from stlc.compiler.reward import compile_reward


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    if code:
        assert err.startswith("error: ") or ": error: " in err.splitlines()[0], err
    return code, out, err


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
    code, _, err = run(capsys, "compile", path, "--problem", "2A", "--delta", "1", "-o", "-")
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
