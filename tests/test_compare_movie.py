"""dynfrac movie (one frame per snapshot) and dynfrac compare (legends from what differs).

Synthetic run directories (config.toml, fields.zarr, timeseries.csv with the blank speeds of an
unfilled window), so no simulation runs.
"""
from __future__ import annotations

import numpy as np
import pytest

from dynfrac.io import FieldWriter, TimeseriesWriter, load_config
from dynfrac.simulation import TIMESERIES_COLUMNS

BASE = ["grid.height=4.0", "grid.width=20.0", "grid.spacing=1.0"]


def make_run(path, overrides=(), n_snap=4, speed=0.5):
    cfg = load_config(None, [*BASE, *overrides])
    path.mkdir(parents=True)
    (path / "config.toml").write_text(cfg.to_toml())
    ny, nx = cfg.grid.shape
    h = cfg.grid.spacing
    y = -0.5 * cfg.grid.height + h * np.arange(ny)
    X, Y = np.meshgrid(h * np.arange(nx), y)
    with FieldWriter(path / "fields.zarr", (ny, nx), h, np.float64, y0=y[0]) as fw:
        for k in range(n_snap):
            x0 = 0.5 * k
            phi = np.where((np.abs(Y) < 0.6) & (X + x0 < 8.0 + 2 * k), 0.0, 1.0)
            uy = 0.03 * Y + 0.01 * np.sin(X)
            fw.append({"phi": phi, "ux": 0.01 * np.cos(X + k) * Y, "uy": uy, "vx": 0 * X, "vy": 0 * X},
                      time=2.0 * k, step=10 * k, x_offset=x0)
    t = np.arange(0.0, 2.0 * n_snap, 0.25)
    with TimeseriesWriter(path / "timeseries.csv", TIMESERIES_COLUMNS) as ts:
        for i, ti in enumerate(t):
            x = 8.0 + speed * ti
            ts.append({"step": 10 * i, "t": ti, "x_tip": x, "y_tip": 0.1 * np.sin(ti), "d_over_H": (x - 8.0) / 4.0,
                       "v": float("nan") if ti < 1.0 else speed, "x_offset": 0.0})
    return cfg


def test_movie_has_one_frame_per_snapshot(tmp_path):
    from dynfrac.cli import main
    from dynfrac.movie import count_frames, have_ffmpeg, make_movie

    run = tmp_path / "run"
    make_run(run, n_snap=5)
    gif = make_movie(run, "strain", tmp_path / "strain.gif")
    assert gif.suffix == ".gif" and count_frames(gif) == 5
    out = tmp_path / "phi.mp4"
    assert main(["movie", str(run), "--out", str(out)]) == 0
    written = out if have_ffmpeg() else out.with_suffix(".gif")
    assert written.is_file() and count_frames(written) == 5
    with pytest.raises(ValueError):
        make_movie(run, "velocity")


def test_compare_labels_name_only_what_differs(tmp_path):
    from dynfrac.compare import legend_labels

    a = load_config(None, [*BASE, "loading.w_over_gamma0=1.16", "model.g_delta=0.001"])
    b = load_config(None, [*BASE, "loading.w_over_gamma0=2.0", "model.g_delta=0.001"])
    c = load_config(None, [*BASE, "loading.w_over_gamma0=2.0", "model.g_delta=0.01"])
    assert legend_labels([a, b]) == [r"$\mathcal{W}/\Gamma_0$ = 1.16", r"$\mathcal{W}/\Gamma_0$ = 2"]
    # time.dt follows from g_delta ("auto") and is not named beside it
    assert legend_labels([a, c]) == [r"$\mathcal{W}/\Gamma_0$ = 1.16, $g_\delta$ = 0.001",
                                     r"$\mathcal{W}/\Gamma_0$ = 2, $g_\delta$ = 0.01"]
    h = load_config(None, ["grid.height=8.0", "grid.width=20.0", "grid.spacing=1.0", "loading.w_over_gamma0=1.16",
                           "model.g_delta=0.001"])
    assert legend_labels([a, h]) == ["H = 4ξ", "H = 8ξ"]  # with units; Δt (from the strain) not named
    assert legend_labels([a, a], ["r1", "r2"]) == ["r1", "r2"]  # identical: the directory names


def test_compare_command_draws_every_run(tmp_path, capsys):
    from dynfrac.cli import main

    runs = []
    for k, (w, gd) in enumerate([(1.16, 0.001), (2.0, 0.001), (2.0, 0.01)]):
        runs.append(tmp_path / f"r{k}")
        make_run(runs[-1], [f"loading.w_over_gamma0={w}", f"model.g_delta={gd}"], speed=0.3 + 0.2 * k)
    out = tmp_path / "cmp.png"
    assert main(["compare", *map(str, runs), "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    from PIL import Image

    with Image.open(out) as im:
        assert im.size[0] > 1000 and len(np.unique(np.asarray(im.convert("RGB")).reshape(-1, 3), axis=0)) > 50  # drawn, not blank
    assert main(["compare", str(runs[0]), str(tmp_path / "nope")]) == 2
