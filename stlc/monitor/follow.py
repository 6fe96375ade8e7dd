"""Following a CSV stream: one online `Monitor` per named formula, each verdict printed when final.

This module owns the streaming format behind `stlc monitor SPEC - --follow [--json]`. The input
is CSV with a header row first, read row by row as it arrives. The columns follow the offline
loader (`stlc.monitor.csvfile`): every column must hold finite numbers, except a column named
time, t or timestamp, which is ignored unless a formula reads a signal of that name. Each
verdict is handed to a writer the moment it is final (sample t + hrz - 1 read), per formula and
sample. At the end of the input every monitor's `finish()` holds the last sample and the
remaining verdicts are written. A malformed row raises a `TraceError` naming its line;
everything written before it stays written.

The CLI reads the raw file descriptor (`fd_lines`): UTF-8 (a byte-order mark is skipped), a
line at most MAX_LINE characters, an error naming the line for bytes that are not UTF-8. Its
output (`Output`) is batched: lines are collected and written, and flushed, whenever the
input has nothing more to give right now (before every read that may wait) and every
BATCH_LINES lines, so a verdict never waits for input that has not arrived, and a fast input
is not one system call per line. A failed write is named as a write error.
"""

from __future__ import annotations

import codecs
import json
import math
import os
from collections.abc import Callable, Iterable, Iterator, Mapping
from typing import TextIO

from stlc.errors import StlcError, TraceError, did_you_mean
from stlc.monitor.csvfile import MAX_LINE, Header, csv_rows
from stlc.monitor.online import Monitor, Verdict, Verdicts
from stlc.semantics.api import FormulaLike

#: Receives each formula's newly final verdicts: write(name, verdicts).
Writer = Callable[[str, Verdicts], None]
#: The most lines the CLI's output holds before it writes them.
BATCH_LINES = 1 << 14
_READ = 1 << 16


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
            if len(verdicts):
                write(name, verdicts)
    for name, monitor in monitors.items():
        write(name, monitor.finish())


def fd_lines(fd: int, source: str, before_wait: Callable[[], None]) -> Iterator[str]:
    """The lines of the input behind file descriptor `fd`, each decoded as UTF-8 (a leading
    byte-order mark skipped); `before_wait()` is called before every read that may wait."""
    pending, number = b"", 0
    while True:
        before_wait()
        try:
            data = os.read(fd, _READ)
        except OSError as exc:
            raise StlcError(f"cannot read trace {source}: {exc.strerror or exc}") from None
        pending += data
        *complete, pending = pending.split(b"\n")
        if not data and pending:
            complete.append(pending)
        for raw in complete:
            if number == 0 and raw.startswith(codecs.BOM_UTF8):
                raw = raw[len(codecs.BOM_UTF8) :]
            number += 1
            try:
                line = raw.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise TraceError(
                    f"{source}:{number}: the input is not UTF-8 text ({exc.reason})"
                ) from None
            yield line + "\n"
        if len(pending) > MAX_LINE:
            raise TraceError(
                f"{source}:{number + 1}: the line is longer than {MAX_LINE} characters"
            )
        if not data:
            return


class Output:
    """The CLI's batched output of verdict lines on a text stream (module docstring)."""

    def __init__(self, stream: TextIO, json_lines: bool) -> None:
        self._stream, self._json = stream, json_lines
        self._lines: list[str] = []

    def write(self, name: str, verdicts: Verdicts) -> None:
        """A `Writer`: render the verdicts (as `stlc.report.verdict_lines` does) and keep them."""
        render = _json_line if self._json else _text_line
        self._lines.extend(render(name, v) for v in verdicts)
        if len(self._lines) >= BATCH_LINES:
            self.flush()

    def flush(self) -> None:
        if not self._lines:
            return
        text, self._lines = "".join(self._lines), []
        try:
            self._stream.write(text)
            self._stream.flush()
        except BrokenPipeError:  # the reader left: the CLI stops quietly
            raise
        except OSError as exc:
            raise StlcError(f"cannot write the output: {exc.strerror or exc}") from None


def _text_line(name: str, v: Verdict) -> str:
    t, rho, sat, theta, delayed = v
    verdict = "satisfied" if sat else "violated"
    tail = "" if delayed is None else f" rho_delta={delayed}"
    return f"{name}: t={t} {verdict} rho={rho} theta-={theta}{tail}\n"


def _number(x: float) -> str:
    """A float as json_text writes it: infinities and NaN as strings."""
    if math.isfinite(x):
        return repr(x)
    return '"nan"' if math.isnan(x) else ('"inf"' if x > 0 else '"-inf"')


def _json_line(name: str, v: Verdict) -> str:
    t, rho, sat, theta, delayed = v
    tail = "" if delayed is None else f', "delayed_robustness": {_number(delayed)}'
    return (
        f'{{"t": {t}, "name": {json.dumps(name)}, "satisfied": {"true" if sat else "false"}, '
        f'"robustness": {_number(rho)}, "theta_left": {_number(theta)}{tail}}}\n'
    )
