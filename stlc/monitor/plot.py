"""The per-sample figure of `stlc monitor --plot`: the signals, where each formula holds, rho
and theta-."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from stlc.errors import StlcError
from stlc.figures import pyplot, save
from stlc.semantics.measures import MeasureSignals

#: The most formulas one figure draws: two rows each, and 20 formulas already make a tall
#: figure (matplotlib refuses images of more than 2^16 pixels a side).
MAX_PLOT_FORMULAS = 20
#: Values are drawn clipped to +-DRAWN_MAX: matplotlib's axis ticks fail near float64's maximum.
DRAWN_MAX = 1e300


def monitor_plot(
    path: str | Path, trace: Mapping[str, NDArray[np.float64]], results: Sequence[MeasureSignals]
) -> Path:
    """`stlc monitor --plot PNG`: per formula, the signals it reads over t with the samples
    where it holds shaded, then rho and theta- (infinities drawn at the edge of the axis)."""
    if len(results) > MAX_PLOT_FORMULAS:
        raise StlcError(
            f"--plot draws at most {MAX_PLOT_FORMULAS} formulas, and {len(results)} were scored",
            hint="choose the formula to draw with --spec NAME (one figure per run)",
        )
    plt = pyplot()
    rows = 2 * max(len(results), 1)
    fig, axes = plt.subplots(rows, 1, figsize=(11, 2.4 * rows), sharex=True, squeeze=False)
    for k, m in enumerate(results):
        top, bottom = axes[2 * k, 0], axes[2 * k + 1, 0]
        t = m.t
        for j, name in enumerate(m.signals):
            values = np.clip(trace[name], -DRAWN_MAX, DRAWN_MAX)
            top.plot(t, values, drawstyle="steps-mid", lw=1, color=f"C{j}", label=name)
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
        for what, values in (("rho", m.robustness), ("theta-", m.theta_left)):
            if values.size and not np.isfinite(values).any():  # no edge to draw them at
                note += f"; {what} = {_signs(values)} everywhere, not drawn"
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
    """Infinities replaced by the edge of the finite values' range (a little beyond it, and
    at most DRAWN_MAX); a series without a finite value is not drawn (all NaN)."""
    finite = values[np.isfinite(values)]
    if not finite.size:
        return np.full(values.shape, np.nan)
    edge = min(1.05 * float(np.abs(finite).max()), DRAWN_MAX)
    return np.clip(values, -(edge or 1.0), edge or 1.0)


def _signs(values: NDArray[np.float64]) -> str:
    signs = sorted({"+inf" if v > 0 else "-inf" for v in values[np.isinf(values)].tolist()})
    return " or ".join(signs) or "NaN"
