"""The CLI's one JSON encoder, below every room that writes JSON lines (reports, run stores,
sweeps): JSON has no infinities or NaN, so they are the strings "inf", "-inf" and "nan"."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

__all__ = ["json_text"]


def json_text(payload: Any) -> str:
    """One line of JSON, the one encoder of the CLI: JSON has no infinities or NaN, so they are
    the strings "inf", "-inf" and "nan"."""
    return json.dumps(_plain(payload), allow_nan=False)


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value
