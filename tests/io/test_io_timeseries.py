"""Time series CSV: exact floats, resume continuation, truncation, partial lines."""
from __future__ import annotations

import numpy as np
import pytest

from dynfrac.io import OutputError, TimeseriesWriter, read_timeseries, truncate_timeseries

COLS = ["step", "time", "tip_x", "v", "state"]


def _rows(n, seed=0):
    rng = np.random.default_rng(seed)
    return [
        {"step": 100 * (i + 1), "time": (i + 1) * 0.08, "tip_x": float(rng.standard_normal() * 1e3),
         "v": np.float32(rng.random()), "state": "straight" if i % 2 else "tip, split"}
        for i in range(n)
    ]


def test_append_and_read_back_exactly(tmp_path):
    p = tmp_path / "ts.csv"
    rows = _rows(20)
    rows[3]["tip_x"] = 5e-324
    rows[4]["tip_x"] = float("nan")
    rows[5]["tip_x"] = -0.0
    with TimeseriesWriter(p, COLS) as w:
        for r in rows:
            w.append(r)
    assert p.read_text().splitlines()[0] == ",".join(COLS)
    d = read_timeseries(p)
    assert d["step"].dtype == np.int64 and list(d["step"]) == [r["step"] for r in rows]
    expect = np.array([r["tip_x"] for r in rows])
    assert d["tip_x"].tobytes() == expect.tobytes()  # bitwise, NaN and -0.0 included
    assert d["time"].tobytes() == np.array([r["time"] for r in rows]).tobytes()
    assert np.array_equal(d["v"].astype(np.float32), np.array([r["v"] for r in rows], dtype=np.float32))
    assert list(d["state"]) == [r["state"] for r in rows]  # commas survive quoting


def test_missing_values_and_unknown_columns(tmp_path):
    p = tmp_path / "ts.csv"
    w = TimeseriesWriter(p, ["step", "a"])
    w.append({"step": 1})
    w.append({"step": 2, "a": None})
    w.append({"step": 3, "a": 2.5})
    with pytest.raises(KeyError):
        w.append({"step": 4, "b": 1.0})
    w.close()
    d = read_timeseries(p)
    assert list(d["step"]) == [1, 2, 3]
    assert np.isnan(d["a"][0]) and np.isnan(d["a"][1]) and d["a"][2] == 2.5


def test_reopen_continues_and_checks_header(tmp_path):
    p = tmp_path / "ts.csv"
    rows = _rows(6)
    with TimeseriesWriter(p, COLS) as w:
        for r in rows[:3]:
            w.append(r)
    with TimeseriesWriter(p, COLS) as w:
        for r in rows[3:]:
            w.append(r)
    assert list(read_timeseries(p)["step"]) == [100, 200, 300, 400, 500, 600]
    assert p.read_text().count("step,") == 1
    with pytest.raises(OutputError, match="columns"):
        TimeseriesWriter(p, ["step", "other"])


def test_partial_last_line_is_dropped_on_reopen(tmp_path):
    p = tmp_path / "ts.csv"
    with TimeseriesWriter(p, COLS) as w:
        for r in _rows(2):
            w.append(r)
    with open(p, "a") as f:
        f.write("300,0.24,12.5")  # a kill in the middle of a row
    assert list(read_timeseries(p)["step"]) == [100, 200]
    with TimeseriesWriter(p, COLS) as w:
        w.append(_rows(3)[2])
    d = read_timeseries(p)
    assert list(d["step"]) == [100, 200, 300] and d["tip_x"][2] == _rows(3)[2]["tip_x"]


def test_truncate_after(tmp_path):
    p = tmp_path / "ts.csv"
    rows = _rows(10)
    w = TimeseriesWriter(p, COLS)
    for r in rows:
        w.append(r)
    assert w.truncate_after(450) == 4
    assert list(read_timeseries(p)["step"]) == [100, 200, 300, 400]
    w.append(rows[4])  # still appendable after truncation
    w.close()
    assert list(read_timeseries(p)["step"]) == [100, 200, 300, 400, 500]
    assert truncate_timeseries(p, 0) == 0
    assert read_timeseries(p)["step"].size == 0
    assert p.read_text() == ",".join(COLS) + "\n"


def test_resume_gives_identical_file(tmp_path):
    """Write 10 rows straight vs. write 7, 'crash', truncate to 5, rewrite 6..10: same bytes."""
    rows = _rows(10, seed=3)
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    with TimeseriesWriter(a, COLS) as w:
        for r in rows:
            w.append(r)
    with TimeseriesWriter(b, COLS) as w:
        for r in rows[:7]:
            w.append(r)
    with TimeseriesWriter(b, COLS) as w:
        w.truncate_after(rows[4]["step"])
        for r in rows[5:]:
            w.append(r)
    assert a.read_bytes() == b.read_bytes()
