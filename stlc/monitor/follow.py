"""Following a CSV stream: one online `Monitor` per named formula, each verdict printed when final.

This module owns the streaming format behind `stlc monitor SPEC - --follow [--json]`. The input
is CSV with a header row first, read row by row as it arrives. The columns follow the offline
loader (`stlc.monitor.csvfile`): every column must hold finite numbers, except a column named
time, t or timestamp, which is ignored unless a formula reads a signal of that name. Each
verdict is handed to a writer the moment it is final (sample t + hrz - 1 read), per formula and
sample (stlc.report renders them as text or JSON lines). At the end of the input every
monitor's `finish()` holds the last sample and the remaining verdicts are written. A malformed
row raises a `TraceError` naming its line; everything written before it stays written.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping

from stlc.errors import StlcError, TraceError, did_you_mean
from stlc.monitor.csvfile import Header, csv_rows
from stlc.monitor.online import Monitor, Verdicts
from stlc.semantics.api import FormulaLike

#: Receives each formula's newly final verdicts: write(name, verdicts).
Writer = Callable[[str, Verdicts], None]


def follow(
    formulas: Mapping[str, FormulaLike],
    delta: int | None,
    lines: Iterable[str],
    write: Writer,
    source: str = "<stdin>",
) -> None:
    """Monitor the CSV rows of `lines` online; hand every verdict to `write` when it is final.

    `formulas` maps names to formulas (e.g. `spec.formulas`); `source` names the input in errors.
    """
    monitors = {name: Monitor(f, delta) for name, f in formulas.items()}
    if not monitors:
        raise StlcError("nothing to follow: no formula was given")
    needed = sorted({s for m in monitors.values() for s in m.signals})
    rows = csv_rows(lines, source)
    first = next(rows, None)
    if first is None:
        raise TraceError(f"{source}: the input is empty (expected a header row of signal names)")
    header = Header.parse(first[1], source, first[0], needed)
    columns = [header.names[j] for j in header.keep]
    missing = [s for s in needed if s not in columns]
    if missing:
        raise TraceError(
            f"{source}:{first[0]}: the header has no column '{missing[0]}' (it has: "
            f"{', '.join(header.names)})",
            hint=did_you_mean(missing[0], header.names),
        )
    for line, cells in rows:
        sample = dict(zip(columns, header.values(cells, source, line), strict=True))
        for name, monitor in monitors.items():
            try:
                verdicts = monitor.push(sample)
            except TraceError as exc:
                raise TraceError(f"{source}:{line}: {exc.message}", hint=exc.hint) from None
            write(name, verdicts)
    for name, monitor in monitors.items():
        write(name, monitor.finish())
