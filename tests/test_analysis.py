"""dynfrac.analysis.analyze_run: measurements recomputed from a run directory, figures, idempotence."""
import json
import math

import numpy as np
import pytest

from dynfrac.analysis import analyze_run, json_safe
from dynfrac.diagnostics.gamma import gamma_from_timeseries, gamma_measurements
from dynfrac.diagnostics.oscillation import analyze_path
from dynfrac.io import (
    RunDirectory,
    TimeseriesWriter,
    config_from_dict,
    list_checkpoints,
    read_checkpoint,
    read_timeseries,
)
from dynfrac.simulation import TIMESERIES_COLUMNS

STRIP_DOC = {"grid": {"height": 10.0, "width": 20.0}, "loading": {"w_over_gamma0": 2.0},
             "setup": {"noise": 1e-6, "seed": 3},
             "time": {"dt": 8e-4, "phi_substeps": 1},  # pinned: the test counts rows of the paper's scheme
             "run": {"max_steps": 1500, "progress": False, "threads": 1},
             "output": {"timeseries_every": 100, "fields_every": 0.4, "figures": False}}

KEYS = {"setup", "rows", "tip_series", "source", "tip", "split", "ell", "ell_full", "eps_yy", "path", "state",
        "state_from", "state_quantities", "energy", "gamma", "figures"}


def strict_json(path):
    """Parse JSON refusing NaN / Infinity."""
    def bad(c):
        raise ValueError(f"non-finite number {c} in JSON")

    return json.loads(path.read_text(), parse_constant=bad)


def run_sim(doc, out):
    from dynfrac.simulation import Simulation

    return Simulation(config_from_dict(doc), out, log=lambda m: None).run()


@pytest.fixture(scope="module")
def strip_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("strip") / "run"
    run_sim(STRIP_DOC, out)
    return out


def test_analyze_strip_run(strip_run):
    out = strip_run
    before = json.loads((out / "summary.json").read_text())
    (out / "figures").mkdir(exist_ok=True)
    (out / "figures" / "energy.png").write_bytes(b"the run's budget figure")  # (this run draws none)
    summary = analyze_run(out)
    assert (out / "figures" / "energy.png").read_bytes() == b"the run's budget figure"  # not overwritten
    an = summary["analysis"]
    assert KEYS <= set(an)
    on_disk = json.loads((out / "summary.json").read_text())
    strict_json(out / "summary.json")["analysis"]  # the analysis has no NaN / inf
    assert on_disk["analysis"] == an
    for k, v in before.items():  # the run's own keys are kept
        if k != "analysis":
            assert on_disk[k] == v or (isinstance(v, float) and math.isnan(v) and math.isnan(on_disk[k])), k
    for name in ("tip_path.png", "energy_totals.png", "eps_yy.png"):
        assert name in an["figures"] and (out / "figures" / name).stat().st_size > 1000
    ts = read_timeseries(out / "timeseries.csv")
    assert an["rows"] == len(ts["step"]) == 16
    # the snapshot used is the final checkpoint (newer than or equal to the last field snapshot)
    step, path = list_checkpoints(out / "checkpoints")[-1]
    assert an["source"]["kind"] == "checkpoint" and an["source"]["step"] == step == 1500
    assert an["source"]["v"] == ts["v"][-1]
    s, _ = read_checkpoint(path)
    assert an["tip"]["x"] == pytest.approx(ts["x_tip"][-1], abs=1e-12)
    cfg = RunDirectory(out).load_config()
    assert cfg.model_params().energy == "neo-hookean"
    # ℓ over the whole grid against an independent count written from the SPEC (not nonlinear_length)
    assert an["ell_full"] == pytest.approx(_hand_ell(s.ux, s.uy, s.phi), abs=1e-12)
    assert an["ell_full"] > 0.5  # 𝒲/Γ0 = 2 at H = 10ξ: a strained strip, the count is not empty
    assert 0 < an["ell"] <= an["ell_full"]
    # ε_yy ahead of the tip: the profile relaxes to the grip strain 2δ_y/H within H/2
    eps = an["eps_yy"]
    d, e = np.array(eps["x_minus_tip"]), np.array(eps["eps_yy"])
    assert d[0] < 0 and d[-1] <= 5.0 + 1e-9 and np.all(np.diff(d) > 0)
    assert e[-1] == pytest.approx(eps["far_field_strain"], rel=0.02)
    assert eps["negative"] is False and eps["min"] > 0  # a slow crack: ε_yy > 0 everywhere ahead
    # straight, unsplit crack; path numbers are those of analyze_path on the time series
    assert an["state"] == "straight" and an["split"]["split"] is False and an["split"]["n_branches"] == 1
    pa = analyze_path(ts["x_tip"], ts["y_tip"])
    assert an["path"]["oscillating"] is False and an["path"]["noise"] == pytest.approx(pa.noise)
    # the energy budget is the time series'
    en = an["energy"]
    for c in ("T", "U", "dissipated", "E_total"):
        assert en["last"][c] == ts[c][-1] and en["first"][c] == ts[c][0]
    assert en["last"]["dissipated"] > 0
    # the tip (x ≈ 12.3) is still within 0.3H = 3ξ of the initial crack's end (x = 10 + 2·crack_width):
    # the dissipation window would count the seed's frozen step, so no snapshot Γ_diss
    assert an["tip"]["x"] - 0.3 * 10.0 < 10.0 + 2.0
    assert an["gamma"]["Gamma_diss_snapshot"] is None


def _hand_ell(ux, uy, phi, h=0.2, jmin=0.2):
    """√(Δ² · #elements with corner-mean φ > ½ and ‖P_NH − P_le‖/‖P_le‖ > ½) from SPEC alone: element F by
    averaged corner differences, P_NH = F − J⁻³ cof F, P_le = 2 tr ε I + 2ε (neo-Hookean strip)."""
    def d(a, axis):
        if axis == 1:
            return 0.5 * ((a[:-1, 1:] - a[:-1, :-1]) + (a[1:, 1:] - a[1:, :-1])) / h
        return 0.5 * ((a[1:, :-1] - a[:-1, :-1]) + (a[1:, 1:] - a[:-1, 1:])) / h
    Fxx, Fxy, Fyx, Fyy = 1 + d(ux, 1), d(ux, 0), d(uy, 1), 1 + d(uy, 0)
    J = Fxx * Fyy - Fxy * Fyx
    intact = 0.25 * (phi[:-1, :-1] + phi[1:, :-1] + phi[:-1, 1:] + phi[1:, 1:]) > 0.5
    assert J[intact].min() > jmin  # intact material stays in the unregularised branch
    Jc = np.where(J > jmin, J, 1.0)
    P = np.stack([Fxx - Fyy / Jc ** 3, Fxy + Fyx / Jc ** 3, Fyx + Fxy / Jc ** 3, Fyy - Fxx / Jc ** 3])
    exx, eyy, exy = Fxx - 1, Fyy - 1, 0.5 * (Fxy + Fyx)
    tr = exx + eyy
    Pl = np.stack([2 * tr + 2 * exx, 2 * exy, 2 * exy, 2 * tr + 2 * eyy])
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.sqrt(((P - Pl) ** 2).sum(0)) / np.sqrt((Pl ** 2).sum(0))
    return float(np.sqrt((intact & (r > 0.5)).sum() * h * h))


def test_analyze_is_idempotent(strip_run):
    first = analyze_run(strip_run)
    figs = {n: (strip_run / "figures" / n).read_bytes() for n in first["analysis"]["figures"]}
    second = analyze_run(strip_run)
    assert second == first
    for n, b in figs.items():
        assert (strip_run / "figures" / n).read_bytes() == b, n


def test_early_stopped_run_without_fields(tmp_path):
    doc = json.loads(json.dumps(STRIP_DOC))
    doc["run"]["max_steps"] = 100
    doc["output"]["fields_every"] = 0.0
    out = tmp_path / "run"
    run_sim(doc, out)
    an = analyze_run(out)["analysis"]
    strict_json(out / "summary.json")
    assert an["rows"] == 2 and an["source"]["kind"] == "checkpoint" and an["source"]["step"] == 100
    assert an["state"] == "straight" and an["path"]["oscillating"] is False
    # no summary at all (a run killed early) and no checkpoint: the path alone
    (out / "summary.json").unlink()
    for _, p in list_checkpoints(out / "checkpoints"):
        p.unlink()
    an = analyze_run(out)["analysis"]
    assert an["source"] is None and an["tip"] is None and an["eps_yy"] is None
    assert an["state_from"] == "path" and set(strict_json(out / "summary.json")) == {"analysis"}
    assert "eps_yy.png" not in an["figures"]


def _synthetic_run(tmp_path, doc, rows):
    """A run directory holding only config.toml and a time series."""
    cfg = config_from_dict(doc)
    rd = RunDirectory.create(tmp_path / "syn", cfg)
    cols = list(rows)
    with TimeseriesWriter(rd.timeseries, cols) as w:
        for k in range(len(rows[cols[0]])):
            w.append({c: float(rows[c][k]) if c != "step" else int(rows[c][k]) for c in cols})
    return rd.path


def test_oscillating_path_is_measured(tmp_path):
    lam, A = 13.0, 0.6
    x = np.linspace(0.0, 150.0, 1501)
    t = x / 0.9
    rows = {c: np.zeros_like(x) for c in TIMESERIES_COLUMNS}
    rows.update({"step": np.arange(x.size) * 100, "t": t, "x_tip": x, "v": np.full_like(x, 0.9),
                 "y_tip": np.where(x > 40.0, A * np.sin(2 * np.pi * (x - 40.0) / lam), 0.0)})
    out = _synthetic_run(tmp_path, STRIP_DOC, rows)
    an = analyze_run(out)["analysis"]
    assert an["path"]["oscillating"] is True and an["state"] == "oscillatory"
    assert an["path"]["wavelength"] == pytest.approx(lam, rel=0.02)
    assert an["path"]["amplitude"] == pytest.approx(A, rel=0.05)
    assert 40.0 - 1.0 <= an["path"]["onset_x"] <= 40.0 + 1.5 * lam
    assert an["path"]["v_c"] == pytest.approx(0.9)
    assert "tip_path.png" in an["figures"]


def test_gamma_of_centred_columns(tmp_path):
    """Γ(v) from synthetic J columns of an accelerating crack with known Γ(v) and box energies.

    v(t) = 0.1 + 0.01 t, Γ(v) = Γ0 (1.02 + v/2); the box energies grow as E_k = 1 + c_k t², so the flux
    into box k is 𝒥_k = vΓ + 2 c_k t; the run's own speed lags (v_row = v(t − ½)) and 𝒥_k is written with
    it. The analysis must undo both and recover Γ(v) exactly (up to the one-sided windows at the ends).
    """
    doc = {"grid": {"height": 10.0, "width": 40.0}, "setup": {"kind": "centered"},
           "model": {"energy": "linear", "degradation": "kkl", "e_c": 0.1}}
    G0 = config_from_dict(doc).model_params().Gamma0
    t = np.arange(0, 751) * 0.08
    vt = 0.1 + 0.01 * t
    x = 25.0 + 0.1 * t + 0.005 * t * t
    v_row = 0.1 + 0.01 * (t - 0.5)
    v_row[0] = np.nan
    gam = G0 * (1.02 + 0.5 * vt)
    rows = {c: np.zeros_like(t) for c in TIMESERIES_COLUMNS}
    rows.update({"step": np.arange(t.size) * 100, "t": t, "v": v_row, "x_tip": x, "y_tip": np.zeros_like(t),
                 "x_tip_left": 50.0 - x})
    for k, ck in zip((1, 2, 3), (0.002, 0.004, 0.006)):
        C = 0.1 * k
        J = vt * gam + 2 * ck * t + (v_row - vt) * C
        E = 1.0 + ck * t * t
        if k == 3:
            J[t > 50.0] = np.nan
            E[t > 50.0] = np.nan
        rows.update({f"J_b{k}": J, f"Jc_b{k}": np.full_like(t, C), f"E_b{k}": E})
    # energy consumed (phase-field energy + dissipated), both tips: d/dt = Γ(v) · 2v
    rate = gam * 2 * vt
    consumed = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t))])
    rows.update({"U": 5.0 + 0.7 * consumed, "U_strain": 5.0 * np.ones_like(t), "dissipated": 0.3 * consumed})
    rows["Gamma_J"] = np.where(v_row > 0.02, rows["J_b2"] / v_row, np.nan)
    gd_true = gam / 1.04
    rows["Gamma_diss"] = np.where(v_row > 0.02, G0 + (gd_true - G0) * v_row / vt, np.nan)
    out = _synthetic_run(tmp_path, doc, rows)
    ts = read_timeseries(out / "timeseries.csv")
    gs = gamma_from_timeseries(ts, G0)
    inner = (t >= 0.5) & (t <= t[-1] - 0.5)
    assert np.allclose(gs["v_c"][inner], vt[inner], rtol=1e-9)
    for k in (1, 2):
        assert np.allclose(gs[f"Gamma_Jc{k}"][inner], gam[inner], rtol=1e-9)
    g3 = gs["Gamma_Jc3"]
    assert np.allclose(g3[inner & (t <= 49.5)], gam[inner & (t <= 49.5)], rtol=1e-9)
    assert np.all(np.isnan(g3[t > 49.5 + 0.08]))  # windows reaching the missing rows give no derivative
    assert np.allclose(gs["Gamma_diss"][inner], gd_true[inner], rtol=1e-9)
    assert np.allclose(gs["Gamma_E"][inner], gam[inner], rtol=1e-4)
    # the paper's 𝒥/v (lagging speed, box term included) is biased high here
    assert np.all(gs["Gamma_J"][inner] > gam[inner])

    an = analyze_run(out)["analysis"]
    g = an["gamma"]
    assert an["setup"] == "centered" and g["Gamma0"] == pytest.approx(G0)
    ls = g["low_speed"]
    assert ls["intercept_Gamma_Jc_over_Gamma0"] == pytest.approx(1.02, abs=1e-9)
    assert ls["slope"] == pytest.approx(0.5, abs=1e-9)
    v_lo = vt[(x - x[0] >= 2.0) & (vt <= 0.3)]
    assert ls["mean_Gamma_Jc_over_Gamma0"]["b2"] == pytest.approx(1.02 + 0.5 * v_lo.mean(), rel=1e-6)
    bi = g["b_independence"]
    assert bi["Jc_b1_over_Jc_b2"] == pytest.approx(1.0, abs=1e-9) and bi["max_abs_Jc_spread"] < 1e-9
    assert bi["J_b3_over_J_b2"] != pytest.approx(1.0, abs=1e-3)  # the raw 𝒥 differs between boxes
    assert g["agreement"]["mean_Gamma_Jc_over_Gamma_diss"] == pytest.approx(1.04, rel=1e-3)
    assert g["agreement"]["mean_Gamma_Jc_over_Gamma_E"] == pytest.approx(1.0, rel=1e-3)
    b = g["bins"]
    vb, gb = np.array(b["v_c"]), np.array(b["Gamma_Jc_over_Gamma0"])
    full = np.array(b["n_Jc"]) > 5
    assert np.allclose(gb[full], 1.02 + 0.5 * vb[full], rtol=2e-3)
    assert "gamma_v.png" in an["figures"]
    # a strip-like series without J columns gives no Γ(v)
    assert gamma_measurements({"v": vt}, G0) is None


def test_json_safe():
    obj = {"a": float("nan"), "b": [np.float64(1.5), np.inf, np.int64(3)], "c": np.array([1.0, np.nan]),
           "d": (np.bool_(True), None, "s")}
    assert json_safe(obj) == {"a": None, "b": [1.5, None, 3], "c": [1.0, None], "d": [True, None, "s"]}
    json.dumps(json_safe(obj), allow_nan=False)


# ---------------------------------------------------------------- slow: ε_yy ahead of a fast ℓ = 0 crack
@pytest.mark.slow
def test_eps_yy_ahead_of_a_fast_linear_crack_dips_below_the_grip_strain(tmp_path):
    """validation/eps_yy.py's strip (linear energy, modified set, H = 40ξ, 𝒲/Γ0 = 1.6) up to t = 22 ξ/c_s,
    where the tip passes 0.87 c_s (~1 min of one core). At this size ε_yy(x, 0) is non-monotonic — it falls
    from the tip to a minimum well below the grip strain at a few ξ and recovers towards the grip strain by H/2 —
    but does not turn negative (validation/eps_yy.md)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "validation" / "eps_yy.py"
    spec = importlib.util.spec_from_file_location("_validation_eps_yy", path)
    ev = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ev)
    out = tmp_path / "run"
    ev.run(ev.strip_doc(load=1.6, height=40.0, width=80.0, max_time=22.0, threads=1), out, log=lambda m: None)
    setup, params, ts, vc, grid, prof, info, skipped = ev.measure(out)
    assert len(info) >= 1
    strain = setup.strain
    for p, i in zip(prof, info):
        assert abs(i["v"] - 0.87) <= 0.02 and i["split"] is False
        ok = np.isfinite(p) & (grid >= 0.5)
        g, e = grid[ok], p[ok]
        k = int(np.argmin(e))
        assert 1.0 <= g[k] <= 6.0, i
        assert e[k] < 0.85 * strain, i
        assert e[0] > 2 * e[k]  # rising again towards the tip: non-monotonic
        assert e[-1] == pytest.approx(strain, rel=0.1)  # 0.94 of it at t = 19–20 (still recovering)


def test_path_measurements_give_the_speed_at_the_split_point():
    from dynfrac.diagnostics.oscillation import SPLIT_LEAD, path_measurements

    t = np.linspace(0.0, 100.0, 1001)
    v_true = 0.5 + 0.004 * t  # accelerating: v = 0.5 … 0.9
    x = 10.0 + 0.5 * t + 0.002 * t**2
    ts = {"t": t, "x_tip": x, "y_tip": np.zeros_like(t), "v": v_true}
    t_s = 60.0
    x_s = 10.0 + 0.5 * t_s + 0.002 * t_s**2
    _, d = path_measurements(ts, split_x=x_s)
    assert d["v_fork"] == pytest.approx(0.5 + 0.004 * t_s, abs=2e-3)
    t_lead = (-0.5 + np.sqrt(0.25 + 0.008 * (x_s - SPLIT_LEAD - 10.0))) / 0.004  # when x = x_s − SPLIT_LEAD
    assert d["v_split"] == pytest.approx(0.5 + 0.004 * t_lead, abs=2e-3)
    assert d["v_split"] < d["v_fork"]
    _, d = path_measurements(ts)
    assert np.isnan(d["v_split"])


def test_branch_that_leaves_the_crack_line_is_a_split(tmp_path):
    """The leading front switches to a branch running off to a grip (y jumps by 20ξ between two rows):
    tip-split at that x, even with no branches in any snapshot; a smooth large oscillation is not."""
    x = np.linspace(0.0, 150.0, 1501)
    t = x / 0.9
    rows = {c: np.zeros_like(x) for c in TIMESERIES_COLUMNS}
    y = np.where(x > 100.0, -20.0 - 0.05 * (x - 100.0), 0.0)
    rows.update({"step": np.arange(x.size) * 100, "t": t, "x_tip": x, "v": np.full_like(x, 0.9), "y_tip": y})
    an = analyze_run(_synthetic_run(tmp_path / "a", STRIP_DOC, rows))["analysis"]
    assert an["state"] in ("tip-split", "tip-split-after-oscillation")
    assert an["branch_switch_x"] == pytest.approx(x[x > 100.0][0])
    # an oscillation of amplitude 3ξ (|Δy| per row ≤ 0.15ξ) is a path, not a branch switch
    rows["y_tip"] = np.where(x > 40.0, 3.0 * np.sin(2 * np.pi * (x - 40.0) / 13.0), 0.0)
    an = analyze_run(_synthetic_run(tmp_path / "b", STRIP_DOC, rows))["analysis"]
    assert an["branch_switch_x"] is None and an["state"] == "oscillatory"
