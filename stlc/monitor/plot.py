"""The per-sample figure of `stlc monitor --plot`: the signals, where each formula holds, rho
and theta-."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from stlc.figures import pyplot, save
from stlc.semantics.measures import MeasureSignals


def monitor_plot(
    path: str | Path, trace: Mapping[str, NDArray[np.float64]], results: Sequence[MeasureSignals]
) -> Path:
    """`stlc monitor --plot PNG`: per formula, the signals it reads over t with the samples
    where it holds shaded, then rho and theta- (infinities drawn at the edge of the axis)."""
    plt = pyplot()
    rows = 2 * max(len(results), 1)
    fig, axes = plt.subplots(rows, 1, figsize=(11, 2.4 * rows), sharex=True, squeeze=False)
    for k, m in enumerate(results):
        top, bottom = axes[2 * k, 0], axes[2 * k + 1, 0]
        t = m.t
        for j, name in enumerate(m.signals):
            top.plot(t, trace[name], drawstyle="steps-mid", lw=1, color=f"C{j}", label=name)
        spans = _runs(m.satisfied)
        top.broken_barh(
            spans, (0, 1), transform=top.get_xaxis_transform(), color="tab:green", alpha=0.18
        )
        held = int(m.satisfied.sum())
        top.set_title(f"{m.name}: shaded where it holds ({held} of {len(m)} samples)")
        top.set_ylabel("signals")
        if m.signals:
            top.legend(loc="upper right", fontsize="small")
        style = {"drawstyle": "steps-mid", "lw": 1}
        rho = bottom.plot(t, _finite(m.robustness), color="tab:blue", label="rho", **style)
        bottom.axhline(0, color="grey", lw=0.6)
        bottom.set_ylabel("rho", color="tab:blue")
        twin = bottom.twinx()
        theta = twin.plot(t, _finite(m.theta_left), color="tab:orange", label="theta-", **style)
        twin.set_ylabel("theta- (samples)", color="tab:orange")
        bottom.legend(handles=[*rho, *theta], loc="upper right", fontsize="small")
        infinite = not (np.isfinite(m.robustness).all() and np.isfinite(m.theta_left).all())
        note = " (+-inf drawn at the edge)" if infinite else ""
        bottom.set_title(f"{m.name}: rho and theta- over t{note}")
    axes[-1, 0].set_xlabel("t (sample)")
    fig.tight_layout()
    return save(fig, path)


def _runs(holds: NDArray[np.bool_]) -> list[tuple[float, float]]:
    """The runs of True as (start - 1/2, length): each sample covers [t - 1/2, t + 1/2)."""
    edges = np.diff(np.concatenate([[0], holds.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(s - 0.5, float(e - s)) for s, e in zip(starts.tolist(), ends.tolist(), strict=True)]


def _finite(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """Infinities replaced by the edge of the finite values' range (a little beyond it)."""
    finite = values[np.isfinite(values)]
    edge = 1.05 * float(np.abs(finite).max()) if finite.size else 1.0
    return np.clip(values, -(edge or 1.0), edge or 1.0)
