"""stlc.experiments.plots: a smoke test of the per-row figure (`stlc reproduce --plots DIR`)."""

import contextlib
import time
from pathlib import Path

import pytest

from stlc.experiments.plots import write_plots
from stlc.experiments.reproduce import reproduce

ROOT = Path(__file__).resolve().parents[1]
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("config", ["specs/corridor.toml", "specs/patrol-1A.toml"])
def test_write_plots_of_one_reproduced_row(tmp_path, config):
    """A graph world, and a grid world (regions shaded on the grid, as in the paper)."""
    start = time.perf_counter()
    with contextlib.chdir(ROOT):  # the configs name their specs relative to themselves
        result = reproduce(
            seeds=1,
            states=("tau",),
            configs=[Path(config)],
            jobs=1,
            keep_plots=True,
            progress=False,
        )
        written = write_plots(result, tmp_path / "plots")
    assert len(result["rows"]) == 1
    assert len(written) == 1
    (png,) = written
    assert png.parent == tmp_path / "plots"
    assert png.suffix == ".png" and png.exists()
    data = png.read_bytes()
    assert data.startswith(PNG)
    assert len(data) > 20_000  # three panels with axes, curves and histograms, not an empty file
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == [png.name]  # nothing else
    assert time.perf_counter() - start < 30  # a smoke test: about 2 s on the project's machine
