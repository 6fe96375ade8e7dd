"""The window-reward pipeline, the one implementation of it: windows in, rb / min_d rho /
step rewards out.

`Reward` (in process) and every generated plug-in call these same functions; a plug-in embeds
this module's source after `kernels` and passes its generated formula function
`phi(columns, shape, boolean)` and its constants explicitly. Needs numpy only.
"""

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stlc.semantics.kernels import exp_reward

Phi = Callable[[list[Any], tuple[int, ...], bool], NDArray[np.float64]]


def check_windows(windows: Any, tau: int, n_signals: int) -> NDArray[np.float64]:
    """`windows` as float (n, tau, n_signals): a batch, never a single (tau, n_signals)
    window (the single-window functions take one)."""
    if np.iscomplexobj(windows):
        raise ValueError("windows must hold real numbers, got complex values")
    w = np.asarray(windows, dtype=np.float64)
    if w.ndim == 2:
        raise ValueError(
            f"a batch of windows has 3 axes (n, TAU, len(SIGNALS)) = (n, {tau}, {n_signals}), "
            f"got one window of shape {w.shape}: pass windows[None], or use the single-window "
            "function (reward, rb, rho_delayed)"
        )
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
        raise ValueError(
            "a predicate is undefined on this window: its value is NaN, or its arithmetic "
            "overflows float64 or divides by zero"
        )
    return out


def rb_values(
    phi: Phi, windows: NDArray[np.float64], tau: int, hrz_inner: int, delta: int
) -> NDArray[np.int64]:
    """Definition 4: 1 if phi holds on the sub-window of every delay d = 0..delta, else 0."""
    sat = by_delay(phi, windows, tau, hrz_inner, delta, True) > 0
    return np.all(sat, axis=1).astype(np.int64)


def rho_delayed_values(
    phi: Phi, windows: NDArray[np.float64], tau: int, hrz_inner: int, delta: int
) -> NDArray[np.float64]:
    """min over d = 0..delta of phi's rho on the sub-window ending d before the newest."""
    out: NDArray[np.float64] = np.min(by_delay(phi, windows, tau, hrz_inner, delta, False), axis=1)
    return out


def argument_values(
    phi: Phi, windows: NDArray[np.float64], problem: str, tau: int, hrz_inner: int, delta: int
) -> NDArray[np.float64]:
    """What the reward exponentiates: rb (1A) or min_d rho (2A), one value per window."""
    if problem == "1A":
        return rb_values(phi, windows, tau, hrz_inner, delta).astype(np.float64)
    return rho_delayed_values(phi, windows, tau, hrz_inner, delta)


def step_rewards(
    x: NDArray[np.float64],
    problem: str,
    outer: str,
    beta: float,
    low: float,
    high: float,
    offset: float,
) -> NDArray[np.float64]:
    """The paper's step reward of an argument: exp(beta (x - offset)) for F and
    -exp(-beta (x - offset)) for G, x = rb (1A) or min_d rho clipped to [low, high] (2A)."""
    if problem == "2A":
        x = np.clip(x, low, high)
    return exp_reward(np.asarray(x, dtype=np.float64), outer, beta, offset)


def reward_range(
    problem: str, outer: str, beta: float, low: float, high: float, offset: float
) -> tuple[float, float]:
    """[low, high] of the step reward (the reward is monotone in its argument)."""
    ends = step_rewards(np.array([low, high]), problem, outer, beta, low, high, offset)
    ends = np.where(np.isnan(ends), math.inf if outer == "F" else -math.inf, ends)
    return float(np.min(ends)), float(np.max(ends))
