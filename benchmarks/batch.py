"""Batched evaluation: one call over N traces against a loop of N single-trace calls.

    .venv/bin/python benchmarks/batch.py [--traces 1000] [--samples 1000] [--loop 100]
                                         [--repeat 3]

Formula: G[0,100) (F[0,10) (x > 0.5) & y < 0.8) on N = `--traces` random traces of T =
`--samples` samples each, given as {"x": (N, T), "y": (N, T)}. Measured, in samples per second
(N * T divided by the time):
(a) `stlc.robustness(phi, batch)`, rho at t = 0 of every trace: shape (N,);
(b) `stlc.robustness_signal(phi, batch)`, rho at every sample of every trace: shape (N, T);
(c) `stlc.satisfied(phi, batch)` and (d) `stlc.delayed_robustness(phi, batch, 4)`, shape (N,);
(e) the baseline: a Python loop of `stlc.robustness(phi, {"x": x[i], "y": y[i]})` over
    `--loop` of the traces, scaled to samples per second the same way.

Why the baseline is fair:
- (e) is what a user writes without batching: the public single-trace function, called as a
  user calls it, on the same formula and the same rows, in the same process; the formula is
  parsed once (formulas are cached by text), and each call reads only the samples rho at t = 0
  needs, exactly as (a) does. Its per-call overhead (validating the trace, dispatching the
  vectorised kernels on short rows) is the cost batching removes, not a strawman.
- (a), (c), (d) read the hrz(phi) = 110 samples rho at 0 needs of each trace, as the single-trace
  calls do; (b) evaluates all N * T samples. Both are reported, so that neither hides the other.
- every result is checked: (a) equals (e) on the looped rows and (b)'s column 0, exactly; each
  timing is the best of `--repeat` runs after a warm-up.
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


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--traces", type=int, default=1000)
    parser.add_argument("--samples", type=int, default=1000)
    parser.add_argument("--loop", type=int, default=100)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    n, length, looped = args.traces, args.samples, min(args.loop, args.traces)
    rng = np.random.default_rng(0)
    batch = {"x": rng.random((n, length)), "y": rng.random((n, length))}

    def loop() -> list[float]:
        rows = range(looped)
        return [stlc.robustness(FORMULA, {k: v[i] for k, v in batch.items()}) for i in rows]

    t_rho, rho = best(lambda: stlc.robustness(FORMULA, batch), args.repeat)
    t_signal, signal = best(lambda: stlc.robustness_signal(FORMULA, batch), args.repeat)
    t_sat, _ = best(lambda: stlc.satisfied(FORMULA, batch), args.repeat)
    t_delayed, _ = best(lambda: stlc.delayed_robustness(FORMULA, batch, 4), args.repeat)
    t_loop, one_by_one = best(loop, args.repeat)
    assert rho.shape == (n,) and signal.shape == (n, length)
    assert rho[:looped].tolist() == one_by_one, "the batch differs from single-trace calls"
    assert np.array_equal(signal[:, 0], rho), "the signal differs from rho at 0"

    total = n * length
    print(f"{FORMULA}, N = {n} traces of T = {length} samples, best of {args.repeat}")
    rows = [
        ("(a) robustness(phi, batch) -> (N,)", t_rho, total),
        ("(b) robustness_signal(phi, batch) -> (N, T)", t_signal, total),
        ("(c) satisfied(phi, batch) -> (N,)", t_sat, total),
        ("(d) delayed_robustness(phi, batch, 4) -> (N,)", t_delayed, total),
        (f"(e) loop of {looped} single-trace robustness", t_loop, looped * length),
    ]
    for label, seconds, samples in rows:
        print(f"{label:48} {seconds:8.4f} s  {samples / seconds / 1e6:8.1f} M samples/s")
    per_loop = t_loop / looped
    print(f"(a) against (e): {per_loop * n / t_rho:.0f}x faster per trace")


if __name__ == "__main__":
    main()
