"""`stlc monitor`: a trace scored offline at one instant or every sample, or a stream followed."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from stlc.commands.common import (
    TableChoices,
    UsageError,
    nonneg_int,
    same_file,
)
from stlc.errors import StlcError

# ---------------------------------------------------------------- stlc monitor


def _cmd_monitor(args: argparse.Namespace) -> int:
    from stlc.fileio import write_atomic
    from stlc.monitor.csvfile import load_csv
    from stlc.report import json_text, monitor_report, sample_lines
    from stlc.semantics.measures import measure_signals, measures
    from stlc.spec import load_spec

    _check_monitor_options(args)
    spec = load_spec(args.file)
    if args.follow:
        return _follow(args, spec)
    formulas = [spec.select(args.spec)] if args.spec is not None else list(spec)
    signals = {s for f in formulas for s in f.signals}
    trace = load_csv(args.trace, signals, _per_sample(formulas, args))
    if args.all or args.plot:
        every = [measure_signals(f, trace, args.delta) for f in formulas]
        if args.nodes:
            every += _node_measures(spec, formulas, trace, args)
        if args.plot:
            from stlc.monitor.plot import monitor_plot

            monitor_plot(args.plot, trace, every)
    if args.all:
        lines = sample_lines(every, args.json)
    else:
        results = [measures(f, trace, args.at or 0, args.delta) for f in formulas]
        payload, text = monitor_report(results, args.delta)
        lines = iter([json_text(payload) if args.json else text])
    if args.output:
        write_atomic(args.output, lambda fh: fh.writelines(f"{x}\n".encode() for x in lines))
    for line in [] if args.output else lines:
        print(line)
    return 0


def _node_measures(
    spec: Any, formulas: list[Any], trace: Any, args: argparse.Namespace
) -> list[Any]:
    """`--all --nodes`: the rows of each formula's named sub-formulas (its predicates, as the
    spec names them; with --nodes=all also the others as node_0, node_1, ...), named
    FORMULA.NODE, after the formulas' own rows."""
    import dataclasses

    from stlc.monitor.nodes import named_nodes
    from stlc.semantics.measures import measure_signals
    from stlc.syntax.horizon import hrz

    rows = []
    for f in formulas:
        named = named_nodes(spec.predicates, f.name, f.expanded, args.nodes == "all")
        for name, sub in named.items():
            if sub is f.expanded:
                continue
            node = dataclasses.replace(
                f, name=f"{f.name}.{name}", formula=sub, expanded=sub, hrz=hrz(sub)
            )
            rows.append(measure_signals(node, trace, args.delta))
    return rows


def _per_sample(formulas: list[Any], args: argparse.Namespace) -> tuple[int, str]:
    """What `--all` and `--plot` build per sample of the trace, in bytes (measured: the
    measures of a formula take about 96 + 32 per node of it, the lines of --all 160 more, the
    plot 200 more), and how to name it in an error."""
    if not (args.all or args.plot):
        return 0, ""
    from stlc.syntax.structure import size_and_depth

    nodes = sum(size_and_depth(f.expanded)[0] for f in formulas)
    if args.nodes:  # each shown node is measured as a formula of its own
        nodes *= 2
    per = 96 * len(formulas) + 32 * nodes + (32 * len(formulas) if args.delta is not None else 0)
    per += 160 * len(formulas) * bool(args.all) + 200 * len(formulas) * bool(args.plot)
    given = " and ".join(o for o, g in (("--all", args.all), ("--plot", args.plot)) if g)
    return per, f" with {given}"


def _check_monitor_options(args: argparse.Namespace) -> None:
    """Refuse, before any work, the options of `stlc monitor` that do not go together."""
    given = [o for o, g in (("--all", args.all), ("-o", args.output), ("--plot", args.plot)) if g]
    if args.follow and given:
        raise UsageError(f"stlc monitor: error: {given[0]} does not apply with --follow")
    if not args.follow and args.trace == "-":
        raise UsageError("stlc monitor: error: TRACE '-' (standard input) needs --follow")
    if args.nodes and not args.all:
        raise UsageError("stlc monitor: error: --nodes needs --all")
    if args.at is not None and (args.follow or args.all):
        where = "--follow" if args.follow else "--all"
        raise UsageError(f"stlc monitor: error: --at does not apply with {where}")
    if args.output and args.plot and same_file(args.output, args.plot):
        raise UsageError("stlc monitor: error: -o and --plot name the same file")
    for target in filter(None, (args.output, args.plot)):
        for source, what in ((args.trace, "trace"), (args.file, "spec")):
            if same_file(target, source):
                raise StlcError(f"cannot write {target}: it is the {what} file")


def _follow(args: argparse.Namespace, spec: Any) -> int:
    """`stlc monitor SPEC TRACE --follow`: online, each verdict printed as soon as it is final
    (stlc.monitor.follow: the input read from its file descriptor, the output batched)."""
    from stlc.monitor.follow import Output, fd_lines, follow

    formulas = {args.spec: spec.select(args.spec)} if args.spec else dict(spec.formulas)
    output = Output(sys.stdout, args.json)
    try:
        if args.trace == "-":
            fd = _stdin_fd()
            follow(formulas, args.delta, fd_lines(fd, "<stdin>", output.flush), output.write)
        else:
            try:
                fh = open(args.trace, "rb")  # noqa: SIM115 (closed below, after the stream)
            except OSError as exc:
                raise StlcError(f"cannot read trace {args.trace}: {exc.strerror or exc}") from None
            with fh:
                lines = fd_lines(fh.fileno(), args.trace, output.flush)
                follow(formulas, args.delta, lines, output.write, source=args.trace)
    except StlcError:
        output.flush()  # what was final before the error stays written
        raise
    output.flush()
    return 0


def _stdin_fd() -> int:
    """Standard input's file descriptor, or a clear error when it is closed."""
    try:
        if sys.stdin is None:
            raise ValueError
        return sys.stdin.fileno()
    except (ValueError, OSError, AttributeError):
        raise StlcError("cannot read trace <stdin>: standard input is closed") from None


def add_monitor(sub: Any) -> None:
    p = sub.add_parser("monitor", help="score a recorded trace: sat, rho, theta-/theta+, rho_delta")
    p.add_argument("file", help="spec file (.stl)")
    p.add_argument("trace", help="CSV with a header row of signal names (a time column is ignored)")
    p.add_argument("--spec", help="only the formula with this name")
    p.add_argument("--delta", type=nonneg_int, help="also report rho_delta for delays 0..delta")
    p.add_argument("--at", type=nonneg_int, help="time index to evaluate at (default 0)")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.add_argument(
        "--follow",
        action="store_true",
        help="online: read CSV rows from TRACE ('-' = stdin) as they arrive and print each "
        "verdict the moment it is final, one line per sample (JSON lines with --json)",
    )
    p.add_argument(
        "--all",
        action="store_true",
        help="every sample: name, t, satisfied, robustness, theta_left, theta_right (and "
        "delayed_robustness with --delta) as CSV, or JSON lines with --json",
    )
    p.add_argument(
        "--nodes",
        nargs="?",
        const="named",
        choices=TableChoices("stlc.monitor.nodes", "NODE_CHOICES"),
        metavar="WHICH",
        help="%(choices)s; with --all: also rows FORMULA.NODE for each predicate the formula "
        "uses, named as in the spec (--nodes=all: every other sub-formula too, as node_0, "
        "node_1, ...)",
    )
    p.add_argument("-o", "--output", metavar="FILE", help="write the output to FILE (atomically)")
    p.add_argument(
        "--plot",
        metavar="PNG",
        help="draw the signals with the samples where each formula holds shaded, rho and theta-",
    )
    p.set_defaults(run=_cmd_monitor)
