"""matplotlib without a display, and figures written as PNG files atomically."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

from stlc.fileio import write_atomic


def pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig: Any, path: str | Path) -> Path:
    """Render to memory, then write the PNG atomically."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    pyplot().close(fig)
    return write_atomic(path, buffer.getvalue())
