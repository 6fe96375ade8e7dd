"""rho_delta at many instants: 20 point calls against one `delayed_robustness_signal` call.

    .venv/bin/python benchmarks/delayed.py [--samples 100000] [--calls 20] [--delta 4]
                                           [--repeat 5]

Formula: G[0,100) (F[0,10) (x > 0.5) & y < 0.8) on a random trace of `--samples` samples.
(a) `--calls` calls of `stlc.delayed_robustness(phi, trace, delta, t)` at instants spread over
    the trace (a user measured 20 calls on 10^5 samples at 0.14 s), against (b) one call of
    `stlc.delayed_robustness_signal(phi, trace, delta)`, which gives rho_delta at every one of
    the samples. Also (c), the vectorised version a user writes with the public API before this
    function existed: `robustness_signal` of each of the delta + 1 delayed traces, then their
    elementwise minimum.

Why the baseline is fair:
- (a) is the public point function, called as a user calls it, on the same formula and trace
  in the same process; nothing is re-parsed (formulas are cached by text), and each call does
  only what the function must: validate the trace, one rho pass, a minimum over delta + 1
  entries. That one call costs a whole pass is the point function's cost, not a strawman: it
  is why 20 calls are slow.
- (a) yields `--calls` values and (b) all of them, so the ratio printed first, time(a) /
  time(b), understates (b)'s advantage; the cost per value is printed too.
- (c) is a competent vectorised baseline at every t, with stlc's own fast rho kernels:
  O(n (delta + 1)) against (b)'s O(n) for any delta.
- every result is checked: (b) equals (a) at each of its instants and (c) at every t, exactly
  (the same float64 minima); each timing is the best of `--repeat` runs after a warm-up.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import stlc

FORMULA = "G[0,100) (F[0,10) (x > 0.5) & y < 0.8)"


def best(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    fn()  # warm-up
    times, out = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return min(times), out


def delayed(trace: dict[str, np.ndarray], d: int) -> dict[str, np.ndarray]:
    """The trace delayed by d, as `delayed_robustness` delays it: s(t - d), d copies of the
    first sample in front and every sample kept (n + d samples, the last one held after)."""
    return {k: np.concatenate([np.repeat(v[:1], d), v]) for k, v in trace.items()}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument("--calls", type=int, default=20)
    parser.add_argument("--delta", type=int, default=4)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    n, delta = args.samples, args.delta
    rng = np.random.default_rng(0)
    trace = {"x": rng.random(n), "y": rng.random(n)}
    last = n - stlc.hrz(FORMULA)
    instants = np.linspace(0, last, args.calls).astype(int).tolist()

    def points() -> list[float]:
        return [stlc.delayed_robustness(FORMULA, trace, delta, t) for t in instants]

    def signal() -> np.ndarray:
        return stlc.delayed_robustness_signal(FORMULA, trace, delta)

    def by_hand() -> np.ndarray:
        rhos = [stlc.robustness_signal(FORMULA, delayed(trace, d))[:n] for d in range(delta + 1)]
        return np.minimum.reduce(rhos)

    t_points, at_points = best(points, args.repeat)
    t_signal, every = best(signal, args.repeat)
    t_hand, hand = best(by_hand, args.repeat)
    assert every[instants].tolist() == at_points, "the signal differs from the point function"
    assert np.array_equal(every, hand), "the signal differs from the hand-written minimum"

    print(f"{FORMULA}, delta = {delta}, {n} samples, best of {args.repeat}")
    rows = [
        (f"(a) {args.calls} x delayed_robustness", t_points, args.calls),
        ("(b) 1 x delayed_robustness_signal", t_signal, n),
        (f"(c) by hand: {delta + 1} rho passes + minimum", t_hand, n),
    ]
    for label, seconds, values in rows:
        print(f"{label:40} {seconds:8.4f} s  ({values} values)")
    print(f"ratio (a) / (b): {t_points / t_signal:.1f}x faster for {n // args.calls}x the values")
    per_a, per_b = t_points / args.calls, t_signal / n
    print(f"per value: {per_a * 1e6:.1f} us against {per_b * 1e6:.3f} us ({per_a / per_b:.0f}x)")
    print(f"ratio (c) / (b): {t_hand / t_signal:.1f}x")


if __name__ == "__main__":
    main()
