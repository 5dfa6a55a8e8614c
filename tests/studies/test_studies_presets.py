"""Presets parse and every point validates; the study figures draw from a results Dataset; the
``dynfrac sweep`` command rejects malformed sweep files with exit 2 and one line."""
import json

import numpy as np
import pytest

from studykit import dynfrac_cli
from dynfrac.io import ConfigError
from dynfrac.studies import sweep_from_dict
from dynfrac.studies.figures import STUDIES, plot_study
from dynfrac.studies.presets import list_presets, load_preset
from dynfrac.studies.results import RESULT_COLUMNS, results_dataset
from dynfrac.studies.spec import point_config

STUDY_NAMES = ["phase-diagram", "phase-diagram-modified", "vc-gdelta", "lambda-ell", "amplitude-load", "gamma-v"]


def test_every_study_has_a_cpu_and_a_paper_preset():
    names = set(list_presets())
    for s in STUDY_NAMES:
        assert {f"{s}-cpu", f"{s}-paper"} <= names, s
    assert len(names) == 2 * len(STUDY_NAMES)


@pytest.mark.parametrize("name", list_presets())
def test_preset_parses_and_every_point_validates(name):
    spec = load_preset(name)
    assert spec.name == name
    assert spec.preset["size"] in ("cpu", "paper") and name.endswith(spec.preset["size"])
    assert spec.plot in STUDIES and spec.preset["study"] == spec.plot
    for p in spec.points():
        try:
            cfg = point_config(spec, p)
        except ConfigError as e:  # pragma: no cover - the assertion message is the point
            pytest.fail(f"{name} point {p.dirname}: {e}")
        for key, value in p.values.items():
            section, k = key.split(".")
            assert getattr(getattr(cfg, section), k) == value
        if spec.preset["size"] == "cpu":  # laptop size: at most 60 ξ high, minutes per point
            assert cfg.grid.height <= 60 and cfg.grid.nx * cfg.grid.ny <= 400_000
            assert cfg.run.max_time is not None


def test_paper_presets_use_the_paper_parameters():
    pd = load_preset("phase-diagram-paper")
    assert {p.values["grid.height"] for p in pd.points()} == {200.0, 300.0, 400.0, 600.0}
    vc = load_preset("vc-gdelta-paper")
    pairs = {(p.values["model.beta"], p.values["loading.w_over_gamma0"]) for p in vc.points()}
    assert pairs == {(0.28, 2.0), (2.8, 3.8)}
    cfg = point_config(vc, vc.points()[0])
    assert (cfg.grid.height, cfg.grid.width, cfg.model.degradation) == (300.0, 300.0, "kkl")
    amp = point_config(load_preset("amplitude-load-paper"), load_preset("amplitude-load-paper").points()[0])
    assert (amp.model.energy, amp.model.degradation, amp.grid.height, amp.grid.width) == ("linear", "modified", 200.0, 200.0)
    gv = load_preset("gamma-v-paper")
    cfg = point_config(gv, gv.points()[0])
    assert (cfg.setup.kind, cfg.model.energy, cfg.model.e_c, cfg.grid.height, cfg.grid.width) == \
        ("centered", "linear", 0.5, 300.0, 900.0)
    assert {p.values["model.beta"] for p in gv.points()} == {0.28, 2.8}


def _fake(spec, rng):
    states = ["straight", "oscillatory", "tip-split", "tip-split-after-oscillation", None]
    rows = []
    for p in spec.points():
        r = {"index": p.index, "point": p.dirname, **p.values, **{c: None for c in RESULT_COLUMNS}}
        st = states[p.index % len(states)]
        r.update(status="finished" if p.index % 7 else "invalid", state=st, v_max=0.5 + 0.4 * rng.random(),
                 v_c=0.9 if st not in (None, "straight") else None, wavelength=13 + 5 * rng.random(),
                 amplitude=rng.random() if st == "oscillatory" else None, ell=rng.random(), gamma=0.3)
        rows.append(r)
    return results_dataset(spec, rows)


@pytest.mark.parametrize("name", [f"{s}-cpu" for s in STUDY_NAMES] + ["phase-diagram-paper"])
def test_study_figure_draws_from_a_results_dataset(name, tmp_path):
    spec = load_preset(name)
    ds = _fake(spec, np.random.default_rng(0))
    png = plot_study(ds, tmp_path / "fig.png")
    assert png.stat().st_size > 5000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_gamma_v_figure_reads_the_points_gamma_bins(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    spec = load_preset("gamma-v-cpu")
    ds = _fake(spec, np.random.default_rng(1))
    for p in spec.points():
        d = tmp_path / "points" / p.dirname
        d.mkdir(parents=True)
        bins = {"v": [0.1, 0.3, 0.5], "Gamma_J_over_Gamma0": [1.0, 1.0 + p.index, 1.1]}
        (d / "summary.json").write_text(json.dumps({"model": {"Gamma0": 0.33}, "analysis": {"gamma": {"bins": bins}}}))
    ds.attrs["out_dir"] = str(tmp_path)
    import matplotlib.pyplot as plt

    drawn = []
    orig = plt.Axes.plot

    def spy(self, *a, **k):
        drawn.append((list(a[0]), list(a[1])))
        return orig(self, *a, **k)

    plt.Axes.plot = spy
    try:
        plot_study(ds, tmp_path / "g.png")
    finally:
        plt.Axes.plot = orig
    assert ([0.1, 0.3, 0.5], [1.0, 4.0, 1.1]) in drawn  # point 3's curve, from its analysis bins


@pytest.mark.parametrize("content, words", [
    ("[axes\n", "TOML syntax error"),
    ('[sweep]\nname = "x"\n', "axes: missing"),
    ('[axes]\n"model.betta" = [1.0]\n', 'axes."model.betta": unknown key; [model] allows:'),
    ('[axes]\n"model.beta" = { start = 1.0, stop = 2.0 }\n', "exactly one of num"),
    ('[sweep]\nmode = "zip"\n[axes]\n"model.beta" = [1.0, 2.0]\n"model.e_c" = [0.1]\n', "zip mode needs axes of equal length"),
])
def test_cli_malformed_sweep_file_exits_2_with_one_line(tmp_path, content, words):
    f = tmp_path / "bad.toml"
    f.write_text(content, encoding="utf-8")
    r = dynfrac_cli("sweep", f, "--out", tmp_path / "out")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith(f"dynfrac: error: {f}: ") and words in lines[0], lines[0]
    assert not (tmp_path / "out").exists()  # nothing written


def test_cli_unknown_preset_exits_2_listing_the_presets(tmp_path):
    r = dynfrac_cli("sweep", "--preset", "phase-diagramm-cpu", "--out", tmp_path / "o")
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [r.stderr.strip()]
    assert "unknown preset 'phase-diagramm-cpu'; available:" in r.stderr and "phase-diagram-cpu" in r.stderr
    ok = dynfrac_cli("sweep", "list", "--preset")
    assert ok.returncode == 0 and len(ok.stdout.strip().splitlines()) == len(list_presets())


def test_sweep_file_can_name_a_study_figure():
    s = sweep_from_dict({"sweep": {"plot": "amplitude-load"}, "axes": {"loading.w_over_gamma0": [1.1, 1.2]}})
    assert s.plot == "amplitude-load"
