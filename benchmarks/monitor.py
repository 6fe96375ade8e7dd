"""Monitor throughput: stlc vs rtamt vs a plain numpy baseline, side by side in one run.

    python benchmarks/monitor.py [--sizes 10000 100000 1000000] [--repeat 3]

Formula: G[0,100)(F[0,10)(x > 0.5) & y < 0.8), rho at every sample of random traces, and
theta- (Definition 2) at every sample. The numpy baseline is what one writes by hand:
sliding_window_view over the hold-padded signal, then min/max over each window (O(n * window)).
rtamt is the discrete-time offline monitor. Every result is checked against the others where
their conventions overlap (rtamt truncates windows at the end of the trace).
Goals (issue 3): at 10^6 samples stlc >= 50x rtamt and >= the numpy baseline; theta- within 2x
of rho's cost.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

import stlc

FORMULA = "G[0,100) (F[0,10) (x > 0.5) & y < 0.8)"
HRZ = 109


def numpy_baseline(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    def window(a: np.ndarray, w: int, reduce: Callable[..., np.ndarray]) -> np.ndarray:
        padded = np.concatenate([a, np.repeat(a[-1:], w - 1)])
        return reduce(sliding_window_view(padded, w), axis=1)

    f = window(x - 0.5, 10, np.max)
    return window(np.minimum(f, 0.8 - y), 100, np.min)


def rtamt_robustness(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    import rtamt

    spec = rtamt.StlDiscreteTimeSpecification()
    spec.declare_var("x", "float")
    spec.declare_var("y", "float")
    spec.spec = "always[0,99]((eventually[0,9](x > 0.5)) and (y < 0.8))"
    spec.parse()
    out = spec.evaluate({"time": list(range(len(x))), "x": x.tolist(), "y": y.tolist()})
    return np.array([v for _, v in out])


def best_time(fn: Callable[[], object], repeat: int) -> tuple[float, object]:
    best, result = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - start)
    return best, result


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10**4, 10**5, 10**6])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-rtamt", action="store_true", help="skip rtamt (slow at 10^6)")
    args = parser.parse_args(argv)
    phi = stlc.parse(FORMULA)
    header = (
        f"{'samples':>9} | {'stlc rho/s':>11} {'numpy rho/s':>11} {'rtamt rho/s':>11} | "
        f"{'vs rtamt':>8} {'vs numpy':>8} | {'stlc theta-/s':>13} {'theta/rho cost':>14}"
    )
    print(f"formula: {FORMULA}")
    print(header)
    print("-" * len(header))
    for n in args.sizes:
        print(row(phi, n, args.repeat, not args.no_rtamt))


def row(phi: stlc.syntax.ast.Formula, n: int, repeat: int, with_rtamt: bool) -> str:
    """One line of the table: every monitor on the same random trace of n samples."""
    rng = np.random.default_rng(n)
    x, y = rng.random(n), rng.random(n)
    trace = {"x": x, "y": y}
    t_ours, rho = best_time(lambda: stlc.robustness_signal(phi, trace), repeat)
    t_np, base = best_time(lambda: numpy_baseline(x, y), repeat)
    t_theta, _ = best_time(lambda: stlc.temporal_robustness_signal(phi, trace), repeat)
    assert np.array_equal(np.asarray(rho), np.asarray(base)), "stlc and numpy disagree"
    rt_text, ratio_rt = "-", "-"
    if with_rtamt:
        t_rt, theirs = best_time(lambda: rtamt_robustness(x, y), 1 if n >= 10**6 else repeat)
        inside = n - HRZ + 1
        ok = np.allclose(np.asarray(rho)[:inside], np.asarray(theirs)[:inside])
        assert ok, "stlc and rtamt disagree"
        rt_text, ratio_rt = f"{n / t_rt:11.3g}", f"{t_rt / t_ours:7.1f}x"
    return (
        f"{n:>9} | {n / t_ours:11.3g} {n / t_np:11.3g} {rt_text:>11} | "
        f"{ratio_rt:>8} {t_np / t_ours:7.1f}x | {n / t_theta:13.3g} {t_theta / t_ours:13.2f}x"
    )


if __name__ == "__main__":
    main()
