"""`stlc sweep`: a grid of experiments run into a store, summarised, plotted."""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path
from typing import Any

from stlc.commands.common import add_backend_options, check_backend, emit, jobs_int, seeds_int


def _cmd_sweep(args: argparse.Namespace) -> int:
    from stlc.fileio import output_directory, write_atomic
    from stlc.report import json_text
    from stlc.sweep import load_sweep, read_rows, run_sweep, summarize, summary_text
    from stlc.sweep.plan import check_cells, dry_run, dry_run_text
    from stlc.sweep.store import RUNS

    check_backend(args, "sweep")
    sweep = load_sweep(args.sweep)
    out = Path(args.out or f"runs/sweep-{Path(args.sweep).stem}")
    if args.plot is not None:  # refused before any run
        output_directory(Path(args.plot))
    if args.dry_run:
        infos = check_cells(sweep, plan=True)
        done = {(r["cell"], r["seed_index"]) for r in read_rows(out)}
        report = dry_run(sweep, infos, done)
        emit(args, report, dry_run_text(report))
        return 0
    payload: dict[str, Any]
    if args.summary:  # the cells' keys are all it needs: nothing is validated or run
        rows = read_rows(out)
        payload = {"store": str(out / RUNS), "ran": 0, **summarize(sweep, rows)}
    else:
        # stdout is the summary's alone: what Ray prints while it runs (a retried task) goes
        # to stderr
        with contextlib.redirect_stdout(sys.stderr):
            outcome = run_sweep(sweep, out, args.backend, args.jobs, args.address, args.chunk)
        rows = outcome.rows
        payload = {"store": str(out / RUNS), "ran": outcome.ran, **summarize(sweep, rows)}
        write_atomic(out / "summary.json", json_text(payload) + "\n")
    emit(args, payload, summary_text(payload))
    if args.plot is not None:
        from stlc.sweep.plots import write_plots

        written = write_plots(sweep, rows, Path(args.plot))
        print(f"plots: {', '.join(str(p) for p in written) or 'none'}", file=sys.stderr)
    return 0


def add_sweep(sub: Any) -> None:
    p = sub.add_parser("sweep", help="run a grid of experiments over configs, axes and seeds")
    p.add_argument("sweep", help="sweep file (.toml), e.g. specs/sweeps/small.toml")
    p.add_argument("--out", help="the store's directory (default runs/sweep-NAME)")
    add_backend_options(p)
    p.add_argument("--jobs", type=jobs_int, help="worker processes (default: all cores)")
    p.add_argument(
        "--chunk", type=seeds_int, help="seeds per task (default: about a second of work)"
    )
    what = p.add_mutually_exclusive_group()
    what.add_argument(
        "--dry-run", action="store_true", help="list the cells, runs and largest plan, and stop"
    )
    what.add_argument(
        "--summary", action="store_true", help="summarise the store without running anything"
    )
    p.add_argument("--plot", metavar="DIR", help="write learning curves and heatmaps to DIR")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(run=_cmd_sweep)
