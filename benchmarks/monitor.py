"""Monitor throughput: stlc vs rtamt vs a plain numpy baseline, side by side in one run.

    python benchmarks/monitor.py [--sizes 10000 100000 1000000] [--repeat 3]

Formula: G[0,100)(F[0,10)(x > 0.5) & y < 0.8), rho at every sample of random traces, and
theta- (Definition 2) at every sample. The numpy baseline is what one writes by hand:
sliding_window_view over the hold-padded signal, then min/max over each window (O(n * window)).
rtamt is the discrete-time offline monitor. Every result is checked against the others where
their conventions overlap (rtamt truncates windows at the end of the trace).
Goals: at 10^6 samples stlc >= 50x rtamt and >= the numpy baseline; theta- within 2x
of rho's cost.

Online, in the same run: stlc's `Monitor` against rtamt's online monitor
(`StlDiscreteTimeSpecification`, declared variables, `parse()` then `pastify()`, `update(t,
[('x', x), ('y', y)])` per sample). Why the comparison is fair:
- the same formula and the same random samples, in one process, measured back to back, best of
  `--repeat` runs, after a warm-up (stlc's compiled engine is loaded from numba's cache once,
  outside the timing; rtamt's spec is parsed and pastified outside the timing too);
- both loops hand over one sample per call from Python and read the robustness that the call
  returns; `push` returns the verdict for t = i - hrz + 1 = i - 108 at sample i. Both are checked:
  stlc's against the offline semantics, rtamt's against what its pastified spec computes. rtamt
  0.4.10's pastifier delays y twice (`once[9,9]((once[9,9](y)) < 0.8)`, the predicate bug of
  nickovic/rtamt pull request 188), so its value at step i is that of
  G[0,100)(F[9,19)(x > 0.5) & y < 0.8) at t = i - 117: the same operators and windows plus
  one 10-sample delay buffer, O(1) per update, so the cost comparison stands;
- stlc does more per sample: `push` computes rho, the Boolean verdict and theta- (rtamt: rho);
- the per-sample loops are timed in CPU time (time.process_time), as the mstlo table below;
- `push_many` (chunks of `--chunk` samples, then `finish()`) is compared with the offline
  monitor on the whole trace, for rho alone and for the same outputs (rho, sat, theta-).
Goals: push >= 10x rtamt's update (50x aimed for); push_many >= 10^6 samples/s (the offline
speed aimed for).

mstlo (mstlo-python, Rust), in the same run, on the F/G formula and on `x > 0 U[0,1000) y > 0`:
- its verdicts are checked equal to stlc's first. mstlo's intervals are closed, `[0,99]` for
  stlc's `[0,100)`; its until also reads the left operand at the instant the right one is
  taken (`l U[a,b] r` is stlc's `l U[a,b+1) (l & r)`), so that is the formula the check uses;
- mstlo takes one sample of one signal per `update(signal, value, t)`: a sample of x and y is
  two calls; each loop reads the robustness of the verdicts a call returns, as stlc's does;
  `update_batch` takes the whole trace at once;
- every figure of this table is CPU time per sample (time.process_time): on a loaded machine
  wall-clock time mostly measures the wait for a core. The tools take turns, one run each per
  round, for `--peer-repeat` rounds, and each figure is its best round: one tool's runs all
  in a row would meet a different load than the other's.
Goals: push <= 2 us on F/G and <= 5 us on U[0,1000), and no more than mstlo's update per
sample on both; push_many >= 10^7 samples/s on F/G.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from functools import partial

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

import stlc
from stlc.monitor.online import Monitor, Verdicts
from stlc.semantics.api import satisfied_signal

FORMULA = "G[0,100) (F[0,10) (x > 0.5) & y < 0.8)"
HRZ = 109
#: what rtamt's online monitor of FORMULA computes (see the docstring), RTAMT_LAG samples late
RTAMT_PASTIFIED, RTAMT_LAG = "G[0,100) (F[9,19) (x > 0.5) & y < 0.8)", 117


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
    parser.add_argument("--push-samples", type=int, default=50_000, help="online, per sample")
    parser.add_argument("--rtamt-samples", type=int, default=10_000, help="rtamt online updates")
    parser.add_argument("--stream", type=int, default=10**6, help="online push_many samples")
    parser.add_argument("--chunk", type=int, default=10_000, help="push_many chunk size")
    parser.add_argument("--no-mstlo", action="store_true", help="skip mstlo-python")
    parser.add_argument("--mstlo-samples", type=int, default=20_000, help="mstlo, per sample")
    parser.add_argument("--peer-repeat", type=int, default=7, help="rounds of the mstlo table")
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
    print()
    online(args)
    if not args.no_mstlo:
        print()
        peers(args)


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


# ---------------------------------------------------------------- online


def rtamt_online(xs: list[float], ys: list[float]) -> tuple[float, list[float]]:
    """rtamt's online monitor, one update per sample: (seconds, robustness per update)."""
    import rtamt

    spec = rtamt.StlDiscreteTimeSpecification()
    spec.declare_var("x", "float")
    spec.declare_var("y", "float")
    spec.spec = "always[0,99]((eventually[0,9](x > 0.5)) and (y < 0.8))"
    spec.parse()
    spec.pastify()
    update, out = spec.update, []
    start = time.process_time()
    for i, (x, y) in enumerate(zip(xs, ys, strict=True)):
        out.append(update(i, [("x", x), ("y", y)]))
    return time.process_time() - start, out


def stlc_push(samples: list[dict[str, float]]) -> tuple[float, list[float]]:
    """stlc's online monitor, one push per sample: (seconds, robustness of each verdict)."""
    push, out = Monitor(FORMULA).push, []
    start = time.process_time()
    for sample in samples:
        v = push(sample)
        if len(v):
            out.append(v.robustness[0])
    return time.process_time() - start, out


def stlc_chunks(x: np.ndarray, y: np.ndarray, chunk: int) -> Verdicts:
    monitor = Monitor(FORMULA)
    parts = [
        monitor.push_many({"x": x[s : s + chunk], "y": y[s : s + chunk]})
        for s in range(0, len(x), chunk)
    ]
    return Verdicts.concat([*parts, monitor.finish()])


def best_of(fn: Callable[[], tuple[float, list[float]]], repeat: int) -> tuple[float, list[float]]:
    runs = [fn() for _ in range(repeat)]
    return min(r[0] for r in runs), runs[0][1]


def online(args: argparse.Namespace) -> None:
    """The online table: per-sample push vs rtamt's update, push_many vs offline."""
    rng = np.random.default_rng(12)
    n = max(args.push_samples, args.rtamt_samples)
    x, y = rng.random(n), rng.random(n)
    xs, ys = x.tolist(), y.tolist()
    samples = [{"x": a, "y": b} for a, b in zip(xs, ys, strict=True)]
    stlc_push(samples[:1000])  # warm-up: load the compiled engine
    t_push, ours = best_of(lambda: stlc_push(samples[: args.push_samples]), args.repeat)
    print(f"online: {FORMULA}, hrz = {HRZ}; verdict t is returned with sample t + {HRZ - 1}")
    print(
        f"  stlc Monitor.push        {args.push_samples / t_push:11.3g} samples/s CPU"
        f"  ({t_push / args.push_samples * 1e6:.2f} us per sample: rho, sat, theta-)"
    )
    offline = stlc.robustness_signal(FORMULA, {"x": x, "y": y})
    assert np.array_equal(ours, offline[: len(ours)]), "online and offline disagree"
    if not args.no_rtamt:
        m = args.rtamt_samples
        t_rt, theirs = best_of(lambda: rtamt_online(xs[:m], ys[:m]), args.repeat)
        expected = stlc.robustness_signal(RTAMT_PASTIFIED, {"x": x, "y": y})
        assert np.allclose(theirs[RTAMT_LAG:], expected[: m - RTAMT_LAG]), "rtamt is off"
        print(
            f"  rtamt update (pastified) {m / t_rt:11.3g} samples/s CPU"
            f"  ({t_rt / m * 1e6:.2f} us per sample: rho)"
        )
        ratio = (t_rt / m) / (t_push / args.push_samples)
        print(f"  push vs rtamt update     {ratio:10.1f}x  (goal >= 10x, aim 50x)")
    chunks(args)


def chunks(args: argparse.Namespace) -> None:
    """push_many in chunks (then finish) vs the offline monitor on the whole trace."""
    rng = np.random.default_rng(13)
    n, chunk = args.stream, args.chunk
    x, y = rng.random(n), rng.random(n)
    trace = {"x": x, "y": y}
    t_many, v = best_time(lambda: stlc_chunks(x, y, chunk), args.repeat)
    t_rho, rho = best_time(lambda: stlc.robustness_signal(FORMULA, trace), args.repeat)

    def same_outputs() -> tuple[object, ...]:
        return (
            stlc.robustness_signal(FORMULA, trace),
            satisfied_signal(FORMULA, trace),
            stlc.temporal_robustness_signal(FORMULA, trace),
        )

    t_all, (_, sat, theta) = best_time(same_outputs, args.repeat)  # type: ignore[misc]
    assert isinstance(v, Verdicts)
    assert np.array_equal(v.robustness, rho) and np.array_equal(v.satisfied, sat)
    assert np.array_equal(v.theta_left, theta), "online and offline disagree"
    print(
        f"  stlc push_many ({chunk}/chunk, {n} samples) {n / t_many:11.3g} samples/s"
        f" (rho, sat, theta-; goal >= 1e6)"
    )
    print(
        f"  offline rho_signal                      {n / t_rho:11.3g} samples/s"
        f"   push_many / offline: {t_rho / t_many:.2f}x"
    )
    print(
        f"  offline rho + sat + theta-              {n / t_all:11.3g} samples/s"
        f"   push_many / offline: {t_all / t_many:.2f}x"
    )


# ---------------------------------------------------------------- mstlo

UNTIL = "x > 0 U[0,1000) y > 0"
#: stlc formula, mstlo formula, stlc formula with mstlo's verdicts (see the docstring)
PEER_FORMULAS = (
    (FORMULA, "G[0,99](F[0,9](x > 0.5) && y < 0.8)", FORMULA),
    (UNTIL, "x > 0 U[0,999] y > 0", "x > 0 U[0,1000) (x > 0 & y > 0)"),
)


def cpu_best(fn: Callable[[], object], repeat: int) -> tuple[float, object]:
    """The least CPU time of `repeat` runs (process_time), and the result of the last."""
    best, result = float("inf"), None
    for _ in range(repeat):
        start = time.process_time()
        result = fn()
        best = min(best, time.process_time() - start)
    return best, result


def mstlo_update(theirs: str, xs: list[float], ys: list[float]) -> dict[float, float]:
    """mstlo's online monitor, one update per signal sample: {t: robustness}."""
    import mstlo_python as mstlo

    update = mstlo.Monitor(mstlo.parse_formula(theirs), semantics="DelayedQuantitative").update
    out: dict[float, float] = {}
    for i, (x, y) in enumerate(zip(xs, ys, strict=True)):
        t = float(i)
        for ts, value in update("x", x, t).verdicts():
            out[ts] = value
        for ts, value in update("y", y, t).verdicts():
            out[ts] = value
    return out


def mstlo_batch(theirs: str, xs: list[float], ys: list[float]) -> dict[float, float]:
    import mstlo_python as mstlo

    monitor = mstlo.Monitor(mstlo.parse_formula(theirs), semantics="DelayedQuantitative")
    ts = [float(i) for i in range(len(xs))]
    steps = {"x": list(zip(xs, ts, strict=True)), "y": list(zip(ys, ts, strict=True))}
    return dict(monitor.update_batch(steps).verdicts())


def stlc_pushes(formula: str, samples: list[dict[str, float]]) -> list[float]:
    push, out = Monitor(formula).push, []
    for sample in samples:
        for v in push(sample):
            out.append(v.robustness)
    return out


def stlc_values(formula: str, xs: list[float], ys: list[float]) -> list[float]:
    push, out = Monitor(formula).push_values, []
    for x, y in zip(xs, ys, strict=True):
        for v in push(x, y):
            out.append(v.robustness)
    return out


def peers(args: argparse.Namespace) -> None:
    """stlc against mstlo: verdicts checked equal, then CPU time per sample."""
    n = args.mstlo_samples
    print(
        f"mstlo-python: {n} samples, CPU time per sample (best of {args.peer_repeat} rounds, "
        "the tools taking turns)"
    )
    print(f"  {'formula':<40} {'tool':<34} {'us/sample':>9}")
    for ours, theirs, same in PEER_FORMULAS:
        rng = np.random.default_rng(22)
        x, y = rng.random(n) - (0.5 if ours == UNTIL else 0.0), rng.random(n)
        y = y - 0.5 if ours == UNTIL else y
        xs, ys = x.tolist(), y.tolist()
        samples = [{"x": a, "y": b} for a, b in zip(xs, ys, strict=True)]
        expected = stlc.robustness_signal(same, {"x": x, "y": y})
        got = mstlo_update(theirs, xs, ys)
        assert got and all(got[t] == expected[int(t)] for t in got), "mstlo and stlc disagree"
        batch = mstlo_batch(theirs, xs, ys)
        assert all(batch[t] == expected[int(t)] for t in batch), "mstlo's batch disagrees"
        mine = stlc.robustness_signal(ours, {"x": x, "y": y})
        stlc_pushes(ours, samples[:500])  # warm-up: the compiled engine is loaded once
        runs: list[tuple[str, Callable[[], object]]] = [
            ("stlc Monitor.push (dict)", partial(stlc_pushes, ours, samples)),
            ("stlc Monitor.push_values", partial(stlc_values, ours, xs, ys)),
            ("mstlo update (x, then y)", partial(mstlo_update, theirs, xs, ys)),
            ("mstlo update_batch", partial(mstlo_batch, theirs, xs, ys)),
        ]
        best = dict.fromkeys((name for name, _ in runs), float("inf"))
        for _ in range(args.peer_repeat):  # round robin: every tool meets the same load
            for name, fn in runs:
                seconds, result = cpu_best(fn, 1)
                if name.startswith("stlc"):
                    same = np.array_equal(result, mine[: len(result)])
                    assert same, "online and offline disagree"
                best[name] = min(best[name], seconds)
        cost = {name: seconds / n * 1e6 for name, seconds in best.items()}
        for name, _ in runs:
            print(f"  {ours:<40} {name:<34} {cost[name]:9.2f}")
        ratio = cost["mstlo update (x, then y)"] / cost["stlc Monitor.push (dict)"]
        print(f"  {ours:<40} {'push vs mstlo update':<34} {ratio:8.2f}x  (goal >= 1x)")
    m = args.stream
    rng = np.random.default_rng(23)
    x, y = rng.random(m), rng.random(m)
    seconds, _ = cpu_best(lambda: stlc_chunks(x, y, args.chunk), args.repeat)
    print(
        f"  {FORMULA:<40} {'stlc push_many (' + str(args.chunk) + '/chunk)':<34} "
        f"{seconds / m * 1e6:9.3f}  = {m / seconds:.3g} samples/s (goal >= 1e7)"
    )


if __name__ == "__main__":
    main()
