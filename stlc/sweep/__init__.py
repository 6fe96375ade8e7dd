"""Sweeps: grids of experiments over configs, axes of config keys and seeds, run on one machine
or a Ray cluster into an append-only store, and summarised with bootstrap intervals
(docs/sweeps.md)."""

from stlc.sweep.driver import Outcome, run_sweep
from stlc.sweep.store import read_rows
from stlc.sweep.summary import summarize, summary_text
from stlc.sweep.sweepfile import Cell, Sweep, load_sweep, sweep_of

__all__ = [
    "Cell",
    "Outcome",
    "Sweep",
    "load_sweep",
    "read_rows",
    "run_sweep",
    "summarize",
    "summary_text",
    "sweep_of",
]
