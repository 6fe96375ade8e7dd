"""Where the signal values of a step come from, and what range the observation gives them.

A `LabelSource` turns an env step's (obs, info) into one sample: a float array in the order of
the spec's signals. Three kinds, chosen by the wrapper's `labels=` argument:

    None                      info["labels"], a mapping signal -> value (stlc's own envs)
    {signal: index}           entries of the flattened Box observation
    callable(obs, info)       a mapping signal -> value, or a sequence in the spec's order

Everything that can be checked without stepping the env is checked at construction; a value
that is missing, not finite or beyond float32's range (about 3.4e38, the observation's type) at
run time is a `TraceError` that names the signal and the step. The bounds the observation and the
rewards use are the source's (a Box's) intersected with the spec's declared ranges.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from stlc._arrays import Array
from stlc.errors import ConfigError, TraceError, did_you_mean, require

#: The largest label magnitude: the observation is float32, and robustness stays finite.
FLOAT32_MAX = float(np.finfo(np.float32).max)

LabelFn = Callable[[Any, dict[str, Any]], Any]
LabelsArg = LabelFn | Mapping[str, int] | None


class LabelSource:
    """Reads the spec's signals from (obs, info); `bounds` are what the source guarantees."""

    def __init__(self, signals: tuple[str, ...]) -> None:
        self.signals = signals
        self.bounds = np.full((len(signals), 2), [-math.inf, math.inf])

    def values(self, obs: Any, info: dict[str, Any]) -> Any:
        raise NotImplementedError

    def read(self, obs: Any, info: dict[str, Any], step: int) -> Array:
        """One sample, validated: shape (len(signals),), finite floats."""
        raw = self.values(obs, info)
        if isinstance(raw, Mapping):
            missing = [s for s in self.signals if s not in raw]
            if missing:
                raise TraceError(
                    f"step {step}: the labels have no value for signal '{missing[0]}' "
                    f"(they have: {', '.join(map(str, raw)) or 'nothing'})",
                    hint=did_you_mean(missing[0], map(str, raw)),
                )
            raw = [raw[s] for s in self.signals]
        try:
            x = np.asarray(raw, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise TraceError(f"step {step}: the labels are not numbers: {raw!r}") from None
        if x.shape != (len(self.signals),):
            raise TraceError(
                f"step {step}: expected {len(self.signals)} label values "
                f"({', '.join(self.signals)}), got {x.size}"
            )
        bad = ~np.isfinite(x)
        if bad.any():
            j = int(np.argmax(bad))
            raise TraceError(f"step {step}: signal '{self.signals[j]}' has the value {x[j]}")
        big = np.abs(x) > FLOAT32_MAX
        if big.any():
            j = int(np.argmax(big))
            raise TraceError(
                f"step {step}: signal '{self.signals[j]}' has the value {x[j]:.6g}, outside "
                f"float32's range (|value| <= {FLOAT32_MAX:.6g}), which the observation holds",
                hint="rescale the signal (and its declared range) to smaller units",
            )
        return x


class InfoLabels(LabelSource):
    """info["labels"]: a mapping signal -> value."""

    def values(self, obs: Any, info: dict[str, Any]) -> Any:
        return require(
            info.get("labels"),
            Mapping,
            "info['labels']",
            TraceError,
            expected="a mapping signal -> value",
            show=True,
            hint="pass labels= (a callable or {signal: observation index}) to the wrapper",
        )


class IndexLabels(LabelSource):
    """Entries of the flattened Box observation, one index per signal."""

    def __init__(self, signals: tuple[str, ...], index: Mapping[str, int], box: spaces.Box):
        super().__init__(signals)
        size = int(np.prod(box.shape))
        unknown = [s for s in index if s not in signals]
        if unknown:
            raise ConfigError(
                f"labels maps signal '{unknown[0]}', which the spec does not read "
                f"(it reads: {', '.join(signals)})",
                hint=did_you_mean(str(unknown[0]), signals),
            )
        missing = [s for s in signals if s not in index]
        if missing:
            raise ConfigError(
                f"labels has no observation index for signal '{missing[0]}' "
                f"(the spec reads: {', '.join(signals)})"
            )
        entry = f"an index into the observation, which has {size} entries (0..{size - 1})"
        for s in signals:
            require(
                index[s],
                (int, np.integer),
                f"labels['{s}']",
                ConfigError,
                expected=entry,
                valid=lambda i: 0 <= i < size,
                show=True,
            )
        self.index = np.array([int(index[s]) for s in signals], dtype=np.int64)
        low = np.asarray(box.low, dtype=np.float64).reshape(-1)[self.index]
        high = np.asarray(box.high, dtype=np.float64).reshape(-1)[self.index]
        self.bounds = np.stack([low, high], axis=1)

    def values(self, obs: Any, info: dict[str, Any]) -> Any:
        return np.asarray(obs, dtype=np.float64).reshape(-1)[self.index]


class CallableLabels(LabelSource):
    """A function of (obs, info) returning a mapping, or values in the spec's signal order."""

    def __init__(self, signals: tuple[str, ...], fn: LabelFn) -> None:
        super().__init__(signals)
        self.fn = fn

    def values(self, obs: Any, info: dict[str, Any]) -> Any:
        return self.fn(obs, info)


def env_signals(env: gym.Env[Any, Any]) -> tuple[str, ...] | None:
    """The signals an env declares it labels (stlc's envs do), or None if it does not say."""
    inner = env.unwrapped
    declared = getattr(inner, "signals", None)
    if declared is None:
        declared = getattr(getattr(inner, "world", None), "signals", None)
    if isinstance(declared, Sequence) and all(isinstance(s, str) for s in declared):
        return tuple(declared)
    return None


def label_source(
    labels: LabelsArg, env: gym.Env[Any, Any], signals: tuple[str, ...]
) -> LabelSource:
    """The label source for the wrapper's `labels=` argument, checked against the env."""
    if labels is None:
        declared = env_signals(env)
        missing = [s for s in signals if declared is not None and s not in declared]
        if missing:
            raise ConfigError(
                f"the spec reads signal '{missing[0]}', but the env labels only "
                f"{', '.join(declared or ())} in info['labels']",
                hint=did_you_mean(missing[0], declared or ())
                or "pass labels= (a callable or {signal: observation index})",
            )
        return InfoLabels(signals)
    if isinstance(labels, Mapping):
        box = env.observation_space
        if not isinstance(box, spaces.Box):
            raise ConfigError(
                "labels={signal: index} needs a Box observation space, got "
                f"{type(box).__name__}; pass a callable labels(obs, info) instead"
            )
        return IndexLabels(signals, labels, box)
    if callable(labels):
        return CallableLabels(signals, labels)
    raise ConfigError(
        "labels must be None, a callable (obs, info) -> values or a mapping "
        f"{{signal: observation index}}, got {type(labels).__name__}"
    )


def signal_bounds(source: LabelSource, ranges: Mapping[str, tuple[float, float]]) -> Array:
    """Bounds of each signal: the intersection of what the source guarantees (a Box's bounds,
    or none) and the range the spec declares (or none). Both are promises about the values, so
    both hold: each bound is the tighter of the two, whichever side is finite. An empty
    intersection is an error."""
    out = source.bounds.copy()
    for j, s in enumerate(source.signals):
        if s not in ranges:
            continue
        lo, hi = ranges[s]
        out[j] = (max(out[j, 0], lo), min(out[j, 1], hi))
        if out[j, 0] > out[j, 1]:
            raise ConfigError(
                f"signal '{s}' is declared in [{lo:g}, {hi:g}], but the observation bounds it "
                f"to [{source.bounds[j, 0]:g}, {source.bounds[j, 1]:g}]: the ranges do not meet",
                hint="fix the declared range, or the labels= mapping",
            )
    return out
