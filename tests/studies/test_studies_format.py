"""The sweep file: parsing, validation messages, points, labels, the results Dataset layout."""
import math

import pytest

from dynfrac.studies import SweepError, load_sweep, sweep_from_dict
from dynfrac.studies.results import RESULT_COLUMNS, _csv_text, results_dataset


def spec_of(axes: dict, **kw):
    doc = {"sweep": {"name": "t", **kw.pop("sweep", {})}, "base": kw.pop("base", {}), "axes": axes, **kw}
    return sweep_from_dict(doc)


def test_range_forms_give_the_documented_values():
    s = spec_of({"model.beta": {"start": 0.28, "stop": 2.8, "num": 3},
                 "model.g_delta": {"start": 1e-3, "stop": 1.0, "num": 4, "log": True},
                 "setup.seed": {"start": 0, "stop": 4, "step": 2},
                 "loading.w_over_gamma0": {"start": 1.12, "stop": 1.2, "step": 0.01}})
    ax = {a.key: a.values for a in s.axes}
    assert ax["model.beta"] == (0.28, 1.54, 2.8)
    assert ax["model.g_delta"] == (0.001, 0.01, 0.1, 1.0)
    assert ax["setup.seed"] == (0, 2, 4) and all(type(v) is int for v in ax["setup.seed"])
    assert ax["loading.w_over_gamma0"] == (1.12, 1.13, 1.14, 1.15, 1.16, 1.17, 1.18, 1.19, 1.2)
    assert s.shape == (3, 4, 3, 9) and s.n_points == 324


def test_grid_points_outer_product_first_axis_slowest_and_labels():
    s = spec_of({"loading.w_over_gamma0": [1.5, 2.0], "model.beta": [0.28, 2.8, 5.0]})
    pts = s.points()
    assert [p.values for p in pts[:4]] == [
        {"loading.w_over_gamma0": 1.5, "model.beta": 0.28}, {"loading.w_over_gamma0": 1.5, "model.beta": 2.8},
        {"loading.w_over_gamma0": 1.5, "model.beta": 5.0}, {"loading.w_over_gamma0": 2.0, "model.beta": 0.28}]
    assert pts[4].dirname == "004-w_over_gamma0-2_beta-2.8"
    assert pts[4].position == (1, 1)
    assert len({p.dirname for p in pts}) == 6


def test_zip_mode_and_linked_keys():
    s = spec_of({"model.e_c": [0.05, 0.1, 0.2], "loading.w_over_gamma0": [2.0, 2.5, 3.0]}, sweep={"mode": "zip"},
                linked={"grid.height": {"values": [40.0, 40.0, 60.0]}})
    pts = s.points()
    assert s.shape == (3,)
    assert pts[2].values == {"model.e_c": 0.2, "loading.w_over_gamma0": 3.0, "grid.height": 60.0}
    g = spec_of({"model.beta": [0.28, 2.8], "model.g_delta": [0.001, 1.0]},
                linked={"loading.w_over_gamma0": {"with": "model.beta", "values": [2.0, 3.8]}})
    vals = [(p.values["model.beta"], p.values["loading.w_over_gamma0"]) for p in g.points()]
    assert vals == [(0.28, 2.0), (0.28, 2.0), (2.8, 3.8), (2.8, 3.8)]


def test_unquoted_dotted_axis_keys_are_accepted():
    s = spec_of({"model": {"beta": [0.28, 2.8]}, "loading": {"w_over_gamma0": {"start": 1.0, "stop": 2.0, "num": 2}}})
    assert [a.key for a in s.axes] == ["model.beta", "loading.w_over_gamma0"]


def test_base_file_merged_under_inline_base(tmp_path):
    (tmp_path / "base.toml").write_text("[model]\ne_c = 0.2\nbeta = 1.0\n[grid]\nheight = 10.0\n", encoding="utf-8")
    f = tmp_path / "s.toml"
    f.write_text('[sweep]\nbase = "base.toml"\n[base]\nmodel.gamma0 = 0.3\ngrid.height = 12.0\n'
                 '[axes]\n"model.beta" = [0.5]\n', encoding="utf-8")
    s = load_sweep(f)
    assert s.name == "s"
    assert s.base == {"model": {"beta": 1.0, "gamma0": 0.3}, "grid": {"height": 12.0}}  # gamma0 replaced e_c


@pytest.mark.parametrize("doc, where, words", [
    ({"sweep": {}}, "axes", "missing"),
    ({"axes": {}}, "axes", "empty"),
    ({"axes": {"model.betta": [1.0]}}, 'axes."model.betta"', "unknown key"),
    ({"axes": {"modle.beta": [1.0]}}, 'axes."modle.beta"', "unknown section"),
    ({"axes": {"model.beta": []}}, 'axes."model.beta"', "empty array"),
    ({"axes": {"model.beta": {"start": 1.0, "stop": 2.0}}}, 'axes."model.beta"', "exactly one of num"),
    ({"axes": {"model.beta": {"start": 1.0, "stop": 2.0, "num": 0}}}, 'axes."model.beta".num', "integer"),
    ({"axes": {"model.beta": {"start": 2.0, "stop": 1.0, "step": 0.5}}}, 'axes."model.beta".step', "away"),
    ({"axes": {"model.beta": {"start": 0.0, "stop": 1.0, "num": 3, "log": True}}}, 'axes."model.beta"', "> 0"),
    ({"axes": {"model.beta": {"start": 1.0, "stop": 2.0, "nun": 3}}}, 'axes."model.beta".nun', "unknown key"),
    ({"axes": {"model.beta": [1.0, 1.0]}}, 'axes."model.beta"', "distinct"),
    ({"sweep": {"mode": "zip"}, "axes": {"model.beta": [1.0, 2.0], "model.e_c": [0.1]}}, "axes", "equal length"),
    ({"sweep": {"mode": "diagonal"}, "axes": {"model.beta": [1.0]}}, "sweep.mode", "grid"),
    ({"sweep": {"colour": 1}, "axes": {"model.beta": [1.0]}}, "sweep.colour", "unknown key"),
    ({"axes": {"model.beta": [1.0]}, "bases": {}}, "bases", "unknown top-level"),
    ({"axes": {"model.beta": [1.0]}, "base": {"grid": {"heigth": 2.0}}}, "base.grid.heigth", "unknown key"),
    ({"axes": {"model.beta": [1.0]}, "linked": {"grid.height": {"with": "model.beta", "values": [1.0, 2.0]}}},
     'linked."grid.height".values', "needs 1 values"),
    ({"axes": {"model.beta": [1.0]}, "linked": {"grid.height": {"with": "model.e_c", "values": [1.0]}}},
     'linked."grid.height".with', "must name an axis"),
    ({"axes": {"model.beta": [1.0]}, "linked": {"model.beta": {"with": "model.beta", "values": [1.0]}}},
     'linked."model.beta"', "already swept"),
    ({"sweep": {"plot": "nope"}, "axes": {"model.beta": [1.0]}}, "sweep.plot", "unknown study"),
])
def test_malformed_sweeps_raise_one_line_naming_the_place(doc, where, words):
    with pytest.raises(SweepError) as ei:
        sweep_from_dict(doc)
    msg = str(ei.value)
    assert "\n" not in msg
    assert msg.startswith(where + ":"), msg
    assert words in msg, msg


def test_toml_syntax_error_names_the_file(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[axes\n", encoding="utf-8")
    with pytest.raises(SweepError) as ei:
        load_sweep(f)
    assert str(ei.value).startswith(f"{f}: TOML syntax error") and "\n" not in str(ei.value)


def test_value_errors_are_not_sweep_errors():
    # out of range for the configuration: still a valid sweep (the point fails when run)
    s = spec_of({"grid.spacing": [0.2, -1.0]})
    assert s.n_points == 2


def _rows(spec, statuses):
    rows = []
    for p, st in zip(spec.points(), statuses):
        r = {"index": p.index, "point": p.dirname, **p.values, **{c: None for c in RESULT_COLUMNS}}
        r.update(status=st, steps=200 if st == "finished" else None, v_max=0.5 + p.index if st == "finished" else None)
        rows.append(r)
    return rows


def test_dataset_dims_grid_and_zip():
    g = spec_of({"loading.w_over_gamma0": [1.5, 2.0], "model.degradation": ["kkl", "modified"]},
                linked={"grid.height": {"with": "loading.w_over_gamma0", "values": [10.0, 12.0]}})
    ds = results_dataset(g, _rows(g, ["finished", "invalid", "finished", "error"]))
    assert ds["v_max"].dims == ("loading.w_over_gamma0", "model.degradation")
    assert list(ds["model.degradation"].values) == ["kkl", "modified"]
    assert ds["grid.height"].dims == ("loading.w_over_gamma0",)
    assert ds["status"].sel({"loading.w_over_gamma0": 2.0, "model.degradation": "modified"}).item() == "error"
    assert ds["v_max"].sel({"loading.w_over_gamma0": 2.0, "model.degradation": "kkl"}).item() == 2.5
    assert math.isnan(ds["v_max"].values[0, 1])
    z = spec_of({"model.e_c": [0.05, 0.1], "model.beta": [0.28, 2.8]}, sweep={"mode": "zip"})
    dz = results_dataset(z, _rows(z, ["finished", "finished"]))
    assert dz["v_max"].dims == ("point",) and list(dz["model.beta"].values) == [0.28, 2.8]


def test_csv_columns_and_float_round_trip():
    g = spec_of({"model.beta": [0.1 + 0.2, 2.8]})
    text = _csv_text(g, _rows(g, ["finished", "invalid"]))
    header, first, second = text.splitlines()
    assert header.split(",")[:3] == ["index", "point", "model.beta"]
    assert header.split(",")[3:] == RESULT_COLUMNS
    assert first.split(",")[2] == repr(0.1 + 0.2)  # shortest round-trip, not rounded
    assert second.split(",")[3] == "invalid"
