"""The run's time series: ``timeseries.csv``, one row per sample, durable per row.

Header = the column names. Floats are written with ``format(x, '.17g')``, so
reading them back gives the identical binary value (resumed runs can be
compared bit for bit); integers as integers; booleans as 1/0; None or a
missing column as an empty field (read back as NaN); a NaN float too (e.g. the
tip speed ``v`` before its 1 ξ/c_s window is full: no speed was measured there); strings
as CSV-quoted text. Each ``append`` flushes and fsyncs (every ``fsync_every`` rows), so a
killed run loses at most the row being written; a partial last line is
dropped when the file is reopened or truncated.
"""
from __future__ import annotations

import csv
import io
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import OutputError, atomic_write_text

__all__ = ["TimeseriesWriter", "read_timeseries", "truncate_timeseries", "format_value"]


def format_value(x: Any) -> str:
    """The CSV text of one value (floats exact via '.17g')."""
    if x is None:
        return ""
    if isinstance(x, (bool, np.bool_)):
        return "1" if x else "0"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if isinstance(x, (float, np.floating)):
        return "" if x != x else format(float(x), ".17g")  # NaN: an empty field
    if isinstance(x, np.ndarray) and x.ndim == 0:
        return format_value(x.item())
    if isinstance(x, str):
        return x
    raise TypeError(f"cannot write a {type(x).__name__} to the time series")


def _csv_line(values: Iterable[str]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(list(values))
    return buf.getvalue()


def _read_complete_lines(path: Path) -> list[str]:
    """The file's lines with their newline, without a partial (unterminated) last line."""
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines.pop()
    return lines


def _parse_row(line: str) -> list[str]:
    return next(csv.reader([line]))


class TimeseriesWriter:
    """Append rows to a CSV time series with a fixed column list.

    An existing file is continued (its header must equal ``columns``; a partial
    last line is removed); otherwise the file is created with the header.
    Use as a context manager or call :meth:`close`.
    """

    def __init__(self, path: str | Path, columns: Iterable[str], fsync: bool = True, fsync_every: int = 1,
                 step_column: str = "step"):
        self.path = Path(path)
        self.columns = [str(c) for c in columns]
        if not self.columns:
            raise ValueError("timeseries: need at least one column")
        if len(set(self.columns)) != len(self.columns):
            raise ValueError(f"timeseries: duplicate column names in {self.columns}")
        for c in self.columns:
            if not c or any(ch in c for ch in ',"\n\r'):
                raise ValueError(f"timeseries: bad column name {c!r}")
        self.fsync = bool(fsync)
        self.fsync_every = max(1, int(fsync_every))
        self.step_column = step_column
        self._pending = 0
        self._fh = None
        header = _csv_line(self.columns)
        try:
            if self.path.exists() and self.path.stat().st_size > 0:
                lines = _read_complete_lines(self.path)
                if not lines:
                    atomic_write_text(self.path, header)
                else:
                    existing = _parse_row(lines[0])
                    if existing != self.columns:
                        raise OutputError(
                            f"{self.path}: existing columns {existing} differ from {self.columns}; "
                            "use a new run directory"
                        )
                    self._drop_partial_tail()
            else:
                atomic_write_text(self.path, header)
            self._open()
        except OutputError:
            raise
        except (OSError, UnicodeDecodeError) as e:
            raise OutputError(f"{self.path}: cannot open time series: {e}") from e

    # ------------------------------------------------------------------ internals
    def _open(self) -> None:
        self._fh = open(self.path, "a", encoding="utf-8", newline="")

    def _drop_partial_tail(self) -> None:
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            cut = data.rfind(b"\n") + 1
            os.truncate(self.path, cut)

    # ------------------------------------------------------------------ API
    def append(self, row: Mapping[str, Any]) -> None:
        """Write one row (missing columns empty); flush and fsync per ``fsync_every``."""
        if self._fh is None:
            raise ValueError(f"{self.path}: time series is closed")
        unknown = [k for k in row if k not in self.columns]
        if unknown:
            raise KeyError(f"timeseries: unknown column(s) {unknown}; columns are {self.columns}")
        line = _csv_line(format_value(row.get(c)) for c in self.columns)
        try:
            self._fh.write(line)
            self._fh.flush()
            self._pending += 1
            if self.fsync and self._pending >= self.fsync_every:
                os.fsync(self._fh.fileno())
                self._pending = 0
        except OSError as e:
            raise OutputError(f"{self.path}: cannot append to time series: {e.strerror or e}", e.errno) from e

    def flush(self) -> None:
        if self._fh is not None:
            self._fh.flush()
            os.fsync(self._fh.fileno())
            self._pending = 0

    def truncate_after(self, step: int) -> int:
        """Drop rows whose step column is > ``step`` (atomic rewrite); returns rows kept."""
        was_open = self._fh is not None
        self.close()
        kept = truncate_timeseries(self.path, step, self.step_column)
        if was_open:
            self._open()
        return kept

    def close(self) -> None:
        if self._fh is not None:
            try:
                self.flush()
            finally:
                self._fh.close()
                self._fh = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def truncate_timeseries(path: str | Path, step: int, step_column: str = "step") -> int:
    """Rewrite ``path`` atomically keeping the header and rows with ``step_column`` ≤ ``step``.

    Malformed rows (wrong field count, unparsable step) and a partial last
    line are dropped too. Returns the number of rows kept.
    """
    path = Path(path)
    try:
        lines = _read_complete_lines(path)
    except FileNotFoundError:
        return 0
    except (OSError, UnicodeDecodeError) as e:
        raise OutputError(f"{path}: cannot read time series: {e}") from e
    if not lines:
        return 0
    header = _parse_row(lines[0])
    if step_column not in header:
        raise OutputError(f"{path}: no {step_column!r} column to truncate on")
    idx = header.index(step_column)
    keep = [lines[0]]
    for line in lines[1:]:
        try:
            fields = _parse_row(line)
            if len(fields) != len(header):
                continue
            s = float(fields[idx])
        except (ValueError, StopIteration, csv.Error):
            continue
        if s <= step:
            keep.append(line)
    atomic_write_text(path, "".join(keep))
    return len(keep) - 1


def _convert(values: list[str]) -> np.ndarray:
    try:
        return np.array([int(v) for v in values], dtype=np.int64)
    except ValueError:
        pass
    try:
        return np.array([float(v) if v != "" else np.nan for v in values], dtype=np.float64)
    except ValueError:
        return np.array(values, dtype=str)


def read_timeseries(path: str | Path) -> dict[str, np.ndarray]:
    """The columns of a time series CSV as arrays (int64 if all integers, else float64 with NaN for
    empty fields, else str). Malformed rows and a partial last line are skipped."""
    path = Path(path)
    lines = _read_complete_lines(path)
    if not lines:
        return {}
    header = _parse_row(lines[0])
    cols: list[list[str]] = [[] for _ in header]
    for line in lines[1:]:
        try:
            fields = _parse_row(line)
        except (StopIteration, csv.Error):
            continue
        if len(fields) != len(header):
            continue
        for c, v in zip(cols, fields):
            c.append(v)
    return {name: _convert(vals) for name, vals in zip(header, cols)}
