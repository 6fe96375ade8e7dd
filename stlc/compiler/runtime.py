"""The fixed part of every reward plug-in: windows in, rb / min_d rho / rewards out.

Plug-ins embed this module's source (after `kernels`), and pass their generated formula
function `phi(columns, shape, boolean)` and their constants explicitly. Needs numpy only.
"""

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

Phi = Callable[[list[Any], tuple[int, ...], bool], NDArray[np.float64]]


def check_windows(windows: Any, tau: int, n_signals: int) -> NDArray[np.float64]:
    """`windows` as float (n, tau, n_signals); a single (tau, n_signals) window becomes n = 1."""
    w = np.asarray(windows, dtype=np.float64)
    if w.ndim == 2:
        w = w[None]
    if w.ndim != 3 or w.shape[1:] != (tau, n_signals):
        raise ValueError(
            f"a window has shape (TAU, len(SIGNALS)) = {(tau, n_signals)} (newest sample last), "
            f"got {np.shape(windows)}"
        )
    if not np.all(np.isfinite(w)):
        raise ValueError("windows must hold finite numbers (found NaN or infinity)")
    return w


def by_delay(
    phi: Phi, windows: NDArray[np.float64], tau: int, hrz_inner: int, delta: int, boolean: bool
) -> NDArray[np.float64]:
    """phi's rho (or truth as +-1) on the h-sample sub-window ending d steps before the newest,
    for d = 0..delta: shape (n, delta + 1)."""
    columns = [windows[:, :, j] for j in range(windows.shape[2])]
    with np.errstate(all="ignore"):
        values = phi(columns, windows.shape[:2], boolean)
    starts = [tau - hrz_inner - d for d in range(delta + 1)]
    out: NDArray[np.float64] = values[:, starts]
    if np.isnan(out).any():
        raise ValueError("a predicate is undefined (NaN) on this window")
    return out


def reward_argument(
    phi: Phi,
    windows: NDArray[np.float64],
    problem: str,
    tau: int,
    hrz_inner: int,
    delta: int,
    rho_low: float,
    rho_high: float,
) -> NDArray[np.float64]:
    """rb (1A) or min_d rho clipped to [rho_low, rho_high] (2A), one value per window."""
    if problem == "1A":
        return np.all(by_delay(phi, windows, tau, hrz_inner, delta, True) > 0, axis=1).astype(float)
    rho = np.min(by_delay(phi, windows, tau, hrz_inner, delta, False), axis=1)
    clipped: NDArray[np.float64] = np.clip(rho, rho_low, rho_high)
    return clipped
