"""The centred seed crack (SPEC Setups 2): geometry, boundaries, relaxation, J columns of a short run."""
import math

import numpy as np
import pytest

from dynfrac.diagnostics.jintegral import gamma_from_dissipation, j_integral, static_j_integral
from dynfrac.diagnostics.tip import locate_tip
from dynfrac.io import config_from_dict, list_checkpoints, read_checkpoint, read_timeseries
from dynfrac.kernels.pointwise import stress_on
from dynfrac.kernels.operators import corner_mean, divergence, element_F
from dynfrac.model import DEGRADATIONS, ENERGIES, ModelParameters
from dynfrac.setups import build_setup
from dynfrac.setups.centered import CenteredSetup, box_energy
from dynfrac.setups.strip import DampingBands

H = 0.2


def setup_of(energy="linear", height=10.0, width=60.0, a=15.0, load=1.2, **kw):
    p = ModelParameters(energy=energy, e_c=0.1)
    return CenteredSetup(p, height, width, H, w_over_gamma0=load, crack_length=a, noise=kw.pop("noise", 0.0), **kw)


@pytest.fixture(scope="module")
def relaxed():
    out = {}
    for energy in ("linear", "neo-hookean"):
        st = setup_of(energy)
        s, rep = st.initial_state()
        out[energy] = (st, s, rep)
    return out


def test_geometry_seed_and_coordinates():
    st = setup_of(width=40.2, a=6.0)  # 40.2/0.2 + 1 = 202 nodes → made odd: 203
    g = st.grid
    assert g.nx % 2 == 1 and g.ny % 2 == 1
    assert st.x_centre == pytest.approx(st.centre_col * H) and st.x_centre == pytest.approx(0.5 * g.width)
    assert st.y0 == pytest.approx(-0.5 * st.height) and st.y[(g.ny - 1) // 2] == 0.0
    phi = st.initial_phi()
    x = np.arange(g.nx) * H - st.x_centre
    mid = phi[(g.ny - 1) // 2]
    # the seed spans x_c ± a on y = 0, its φ = ½ contour crack_width (1 ξ) beyond, as the strip's
    assert np.all(mid[np.abs(x) <= 6.0 + 1.0 - 1e-9] < 0.5)
    assert np.all(mid[np.abs(x) >= 6.0 + 1.0 + 1e-9] > 0.5)
    assert np.all(mid[np.abs(x) <= 6.0 - 0.5] == 0.0)
    assert np.array_equal(phi, phi[:, ::-1]) and np.array_equal(phi, phi[::-1])
    assert np.all(phi[0] > 0.999) and np.all(phi[:, 0] > 0.999)
    # the tip trackers see the two ends of the seed
    assert locate_tip(phi, H, 0.0, st.y0).x == pytest.approx(st.x_centre + 7.0, abs=1e-9)
    assert st.left_tip(phi) == pytest.approx(st.x_centre - 7.0, abs=1e-9)
    assert st.left_tip(phi) + locate_tip(phi, H, 0.0, st.y0).x == pytest.approx(2 * st.x_centre, abs=1e-9)
    # mirror columns in relaxation and run; no treadmill
    assert st.boundaries.codes == (1, 1) and st.relax_boundaries.codes == (1, 1)
    assert st.describe()["kind"] == "centered" and st.describe()["treadmill"] is False
    with pytest.raises(ValueError, match="crack_length"):
        setup_of(width=40.0, a=20.0)


def test_default_seed_is_a_tenth_of_the_width_and_build_setup_makes_it():
    cfg = config_from_dict({"grid": {"height": 10.0, "width": 50.0}, "setup": {"kind": "centered"},
                            "model": {"energy": "linear"}})
    st = build_setup(cfg)
    assert isinstance(st, CenteredSetup)
    assert st.crack_length == pytest.approx(5.0)
    assert CenteredSetup(ModelParameters(), 10.0, 50.0, H).crack_length == pytest.approx(5.0)


def test_no_treadmill_and_end_of_box(relaxed):
    st, s0, _ = relaxed["linear"]
    s = s0.copy()
    before = {k: v.copy() for k, v in s.arrays().items()}
    assert st.treadmill_shift(s, st.grid.width - 1.0) == 0
    for k, v in s.arrays().items():
        assert np.array_equal(v, before[k])
    right = st.grid.width
    assert st.end_margin == pytest.approx(st.edge_width + 2.0)
    assert not st.crack_at_end(s, right - st.end_margin - 0.1)
    assert st.crack_at_end(s, right - st.end_margin + 0.1)
    assert not st.crack_at_end(s, float("nan"))


def test_damping_only_at_the_edges_and_never_in_a_j_box():
    st = setup_of(width=60.0, damping=DampingBands(eta=0.3, left_width=6.0, right_width=3.0, behind_tip=20.0))
    assert st.edge_width == 6.0
    x = np.arange(st.grid.nx) * H
    for x_tip in (None, st.x_centre + 16.0, st.x_centre + 20.0):
        prof = st.damping_profile(0.0, x_tip)
        assert np.allclose(prof, prof[::-1])                          # symmetric bands …
        assert prof[0] == pytest.approx(0.3) and prof[-1] == pytest.approx(0.3)
        assert np.all(prof[(x > 6.0) & (x < st.grid.width - 6.0)] == 0.0)  # … nothing behind the tip
    # wherever a box is evaluated, η = 0 on every column it touches
    prof = st.damping_profile(0.0, None)
    n_fit = 0
    for x_tip in np.arange(st.x_centre, st.grid.width, 0.37):
        x_left = 2 * st.x_centre - x_tip
        for b in st.boxes:
            if st.box_fits(x_tip, b, x_left):
                n_fit += 1
                cols = (x >= x_tip - 0.5 * b - H) & (x <= x_tip + 0.5 * b + H)
                assert np.all(prof[cols] == 0.0), (x_tip, b)
    assert n_fit > 20
    # a box reaching into the left tip is refused
    assert st.boxes == pytest.approx((3.0, 4.5, 6.0))
    assert st.box_fits(st.x_centre + 2.0, st.boxes[0], st.x_centre - 2.0)  # 2.5 ξ clear of the left tip
    assert not st.box_fits(st.x_centre + 2.0, st.boxes[2], st.x_centre - 2.0)  # 1 ξ only


@pytest.mark.parametrize("energy", ["linear", "neo-hookean"])
def test_relaxation_converges_symmetric_with_far_field_strain(relaxed, energy):
    st, s, rep = relaxed[energy]
    assert rep.converged and rep.residual <= st.relax_tol and rep.history[0] > 1e-3
    # independent residual ∇·P at interior nodes
    g = DEGRADATIONS[st.params.degradation].fn.py_func(s.phi)[0]
    P = stress_on(ENERGIES[energy], element_F(s.ux, s.uy, H), st.params.j_min)
    fx, fy = divergence(*(corner_mean(g) * p for p in P), H)
    assert max(np.abs(fx).max(), np.abs(fy).max()) * H / abs(st.params_stress_scale()) <= 1.01 * rep.residual
    # mirror columns: ∂_x u = 0
    assert np.array_equal(s.ux[:, 0], s.ux[:, 1]) and np.array_equal(s.uy[:, -1], s.uy[:, -2])
    # symmetric about x = x_c (u_x odd, u_y even) and y = 0 (u_x even, u_y odd)
    scale = st.delta_y
    assert np.abs(s.ux + s.ux[:, ::-1]).max() < 1e-8 * scale
    assert np.abs(s.uy - s.uy[:, ::-1]).max() < 1e-8 * scale
    assert np.abs(s.uy + s.uy[::-1]).max() < 1e-8 * scale
    assert np.abs(s.ux - s.ux[::-1]).max() < 1e-8 * scale
    # grips
    assert np.allclose(s.uy[-1], st.delta_y) and np.allclose(s.uy[0], -st.delta_y) and np.all(s.ux[[0, -1]] == 0)
    # far from the seed (the edges, 1.5 H beyond the tips) the strain is the uniform grip strain
    for col in (0, st.grid.nx - 1):
        eyy = np.diff(s.uy[:, col]) / H
        assert np.allclose(eyy, st.strain, rtol=5e-3)
    assert s.extra["x0"] == 0.0


@pytest.mark.parametrize("energy", ["linear", "neo-hookean"])
def test_static_j_of_a_long_seed_is_the_stored_energy(relaxed, energy):
    """A seed longer than H under fixed grips releases 𝒲 = H e(2δ_y/H) per unit advance at each tip."""
    st, s, _ = relaxed[energy]
    tip = locate_tip(s.phi, H, 0.0, st.y0)
    Js = [static_j_integral(s.ux, s.uy, s.phi, st.params, H, (tip.x, tip.y), b, 0.0, st.y0) for b in st.boxes]
    assert np.allclose(Js, st.W, rtol=5e-3)
    # the left tip is the mirror image: J around it (crack pointing in −x) by reflecting the fields
    lt = st.left_tip(s.phi)
    Jl = static_j_integral(-s.ux[:, ::-1], s.uy[:, ::-1], s.phi[:, ::-1], st.params, H,
                           (st.grid.width - lt, 0.0), st.boxes[1], 0.0, st.y0)
    assert Jl == pytest.approx(Js[1], rel=1e-8)


def test_box_energy_of_a_uniform_field_is_density_times_area():
    """Intact material under uniform strain, at rest or moving uniformly: E = (e + ½|v|²) b² for any centre."""
    st = setup_of(height=10.0, width=20.0, a=2.0)
    ny, nx = st.grid.ny, st.grid.nx
    y = st.y[:, None] * np.ones((1, nx))
    x = np.arange(nx)[None, :] * H * np.ones((ny, 1))
    eps_xy, eps_yy = 0.01, 0.05
    arrs = {"phi": np.ones((ny, nx)), "ux": eps_xy * y, "uy": eps_yy * y + 0.003 * x,
            "vx": np.full((ny, nx), 0.1), "vy": np.full((ny, nx), -0.2)}
    F = (1.0, eps_xy, 0.003, 1.0 + eps_yy)
    e = float(ENERGIES["linear"].energy.py_func(*F, 0.2))
    f = (1.0 + st.params.g_delta) / (1.0 + st.params.g_delta)  # intact: f(1) = 1
    for centre, b in (((10.0, 0.0), 4.0), ((10.037, 0.113), 3.3), ((7.9, -1.05), 5.55)):
        E = box_energy(arrs, st.params, H, centre, b, 0.0, st.y0)
        assert E == pytest.approx((e + 0.5 * f * 0.05) * b * b, rel=1e-12)


# ---------------------------------------------------------------- a short run through Simulation
RUN_DOC = {"model": {"energy": "linear", "degradation": "kkl", "e_c": 0.1, "beta": 0.28},
           "grid": {"height": 10.0, "width": 50.0},
           "loading": {"w_over_gamma0": 1.5},
           "setup": {"kind": "centered", "crack_length": 6.0, "noise": 1e-6, "seed": 1},
           "damping": {"left_width": 4.0, "right_width": 4.0},
           "time": {"dt": 8e-4, "phi_substeps": 1},  # pinned: the test counts steps of the paper's scheme
           "run": {"max_steps": 10000, "progress": False, "threads": 1},
           "output": {"timeseries_every": 100, "checkpoint_every": 10000, "fields_every": 0.0, "figures": False}}


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    from dynfrac.simulation import Simulation

    out = tmp_path_factory.mktemp("centered") / "run"
    sim = Simulation(config_from_dict(RUN_DOC), out, log=lambda m: None)
    summary = sim.run()
    return out, sim, summary


def test_short_centred_run_writes_the_j_columns(short_run):
    out, sim, summary = short_run
    assert summary["status"] == "finished" and summary["step"] == 10000
    assert summary["setup"]["kind"] == "centered"
    ts = read_timeseries(out / "timeseries.csv")
    for c in CenteredSetup.extra_columns:
        assert c in ts
    assert len(ts["step"]) == 10000 // 100 + 1
    st = sim.setup
    v = ts["v"]
    # the two tips grow symmetrically about the centre (only the 1e-6 noise breaks the symmetry; the
    # two tips' lattice stick-slip drifts out of phase by up to 0.02ξ = 0.1Δ in this run): within Δ/4
    assert np.allclose(ts["x_tip"] + ts["x_tip_left"], 2 * st.x_centre, atol=0.25 * st.grid.spacing)
    assert ts["x_tip"][-1] > ts["x_tip"][0] + 5.0
    # Γ columns: NaN while v is not finite or ≤ 0.02, else Γ_J = J_b2 / v
    slow = ~(np.isfinite(v) & (v > 0.02))
    assert slow[0] and np.all(np.isnan(ts["Gamma_J"][slow])) and np.all(np.isnan(ts["Gamma_diss"][slow]))
    fast = ~slow & np.isfinite(ts["J_b2"])
    assert fast.sum() >= 50
    assert np.allclose(ts["Gamma_J"][fast], ts["J_b2"][fast] / v[fast], rtol=1e-12)
    # 𝒥 is affine in the speed: J_bk = 𝒥(0) + v Jc_bk; E_bk with J_bk
    for k in (1, 2, 3):
        assert np.array_equal(np.isfinite(ts[f"J_b{k}"]), np.isfinite(ts[f"E_b{k}"]))
        assert np.array_equal(np.isfinite(ts[f"J_b{k}"]), np.isfinite(ts[f"Jc_b{k}"]))
        assert np.all(ts[f"E_b{k}"][np.isfinite(ts[f"E_b{k}"])] > 0)
    # a running crack draws energy into its tip region through every box
    for c in ("J_b1", "J_b2", "J_b3"):
        assert np.all(ts[c][fast] > 0)
    # the dissipation estimate waits until its window (|x − x_tip| ≤ 0.3H) has left the seed's end
    clear = ~slow & (ts["x_tip"] - st.diss_window >= st.seed_end)
    assert clear.sum() >= 5 and (~clear).sum() >= 5
    assert np.all(np.isfinite(ts["Gamma_diss"][clear])) and np.all(np.isnan(ts["Gamma_diss"][~clear]))
    assert np.all(ts["Gamma_diss"][clear] > st.params.Gamma0)
    # the largest box (6 ξ) fits only once the tips are 2 ξ + 3 ξ apart; it does here
    assert np.isfinite(ts["J_b3"][-1])


def test_last_row_is_reproduced_from_the_final_checkpoint(short_run):
    out, sim, _ = short_run
    st = sim.setup
    ts = read_timeseries(out / "timeseries.csv")
    step, path = list_checkpoints(out / "checkpoints")[-1]
    assert step == ts["step"][-1]
    s, _ = read_checkpoint(path)
    x0 = s.extra["x0"]
    tip = locate_tip(s.phi, H, x0, st.y0)
    assert tip.x == ts["x_tip"][-1]
    v = ts["v"][-1]
    for k, b in enumerate(st.boxes, start=1):
        J = j_integral(s, st.params, H, (tip.x, tip.y), b, v, x0, st.y0)  # on the whole grid, no crop
        assert J == pytest.approx(ts[f"J_b{k}"][-1], rel=1e-10, abs=1e-14)
        # the convective part and the box energy, recomputed on the whole grid
        C = j_integral(s, st.params, H, (tip.x, tip.y), b, 1.0, x0, st.y0) - j_integral(
            s, st.params, H, (tip.x, tip.y), b, 0.0, x0, st.y0)
        assert C == pytest.approx(ts[f"Jc_b{k}"][-1], rel=1e-10, abs=1e-14)
        E = box_energy(s, st.params, H, (tip.x, tip.y), b, x0, st.y0)
        assert E == pytest.approx(ts[f"E_b{k}"][-1], rel=1e-12)
    window = (tip.x - st.diss_window, tip.x + st.diss_window, -math.inf, math.inf)
    assert tip.x - st.diss_window >= st.seed_end  # the dissipation window has left the seed's end
    G = gamma_from_dissipation(s.phi, st.params, H, v, region=window, x0=x0, y0=st.y0)
    assert G == pytest.approx(ts["Gamma_diss"][-1], rel=1e-12)
    assert st.left_tip(s.phi, x0) == ts["x_tip_left"][-1]


# ---------------------------------------------------------------- slow: the validation of Γ(v) (validation/gamma_v.py)
def _validation_module(name):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "validation" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"_validation_{name}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def slow_runs(tmp_path_factory):
    """Validation (a)/(b) at the size of validation/gamma_v.md (H = 20ξ, W = 90ξ, 𝒲/Γ0 = 1.1, β = 0.28,
    linear energy, symmetric start), one run per degradation on first use (~1.5 and ~0.7 min of one core)."""
    gv = _validation_module("gamma_v")
    runs = {}

    def get(degradation):
        if degradation not in runs:
            doc = gv.case_doc(degradation, 0.28, 1.1, 90.0, noise=0.0, threads=1)
            # the validation's scheme (validation/gamma_v.md: Δt = 8e-4): case_doc leaves time.dt to the default,
            # which is now "auto" — 17× longer steps give rows 1.1 ξ/c_s apart (every 250 steps), too coarse for
            # the 1 ξ/c_s centred slopes (no row would be analysed), and book the dissipation 1.5× too high
            # (validation/known_answer/README.md)
            doc["time"] = {"dt": 8e-4, "phi_substeps": 1}
            r = gv.run_case(f"slow_{degradation}", doc, tmp_path_factory.mktemp(degradation), log=lambda m: None)
            assert r["summary"]["status"] == "finished"
            assert r["summary"]["reason"] == "crack reached the end of the box"
            runs[degradation] = r["summary"]["analysis"]["gamma"]
        return runs[degradation]

    return get


@pytest.mark.slow
@pytest.mark.parametrize("degradation", ["kkl", "modified"])
def test_j_integral_is_the_energy_the_crack_consumes(slow_runs, degradation):
    """(𝒥 − dE_box/dt)/v equals the phase-field energy created + energy dissipated per unit growth, and is
    nearly independent of the box."""
    g = slow_runs(degradation)
    bi, ag = g["b_independence"], g["agreement"]
    assert ag["n_E"] >= 50
    assert ag["mean_Gamma_Jc_over_Gamma_E"] == pytest.approx(1.0, abs=0.03)
    tol = 0.02 if degradation == "kkl" else 0.05  # the modified cohesive zone is long: the 6ξ box cuts it
    assert abs(bi["Jc_b1_over_Jc_b2"] - 1) <= tol and abs(bi["Jc_b3_over_Jc_b2"] - 1) <= tol


@pytest.mark.slow
@pytest.mark.parametrize("degradation", ["kkl", "modified"])
def test_slow_crack_j_integral_gives_gamma0(slow_runs, degradation):
    """KKL: (a) the slow crack's J-integral (box term removed) gives Γ0 within 3 % for every box; (b) it agrees
    with the dissipation formula within 5 % at v ≥ 0.3.

    Modified set (g = φ⁴, w = 1 − φ): no slow crack exists at Δ = 0.2ξ and its wake is not fully broken
    (φ_min ≈ 0.15), so 4e_cξ∫√w = Γ0 is the wrong reference (validation/gamma_v.md (a), also at Δ = 0.1ξ).
    The right one is Γ_E, the energy the model consumes per unit growth (phase-field energy created from the
    set's own w and |∇φ|², plus the energy dissipated): the J-integral must equal it within 3 % for every
    box, and Γ_E itself must show the documented deficit (see ``_modified_gamma_is_the_consumed_energy``)."""
    g = slow_runs(degradation)
    ls, ag = g["low_speed"], g["agreement"]
    if degradation == "modified":
        _modified_gamma_is_the_consumed_energy(g)
        return
    assert ls["n_corrected"] >= 5
    for k in ("b1", "b2", "b3"):
        assert ls["mean_Gamma_Jc_over_Gamma0"][k] == pytest.approx(1.0, abs=0.03), k
    assert ls["intercept_Gamma_Jc_over_Gamma0"] == pytest.approx(1.0, abs=0.03)
    assert ag["n_corrected"] >= 20
    assert ag["mean_Gamma_Jc_over_Gamma_diss"] == pytest.approx(1.0, abs=0.05)


def _modified_gamma_is_the_consumed_energy(g):
    """The modified-set expectation (validation/gamma_v.md (a), (b)): 𝒲/Γ0 = 1.1, H = 20ξ, β = 0.28.

    * Γ_Jc/Γ_E = 0.98 (measured): the J-integral equals the consumed energy within 3 %, every box (b-spread of
      Γ_Jc up to 4 %: the modified cohesive zone is long and the 6ξ box cuts it);
    * Γ_E/Γ0 = 0.80–0.88 over v = 0.46–0.9 (measured): the wake holds 0.84–0.85 Γ0 (φ_min ≈ 0.15), so Γ_E sits
      8–22 % *below* Γ0 — a Γ_E at Γ0 would mean a wake that is fully broken, i.e. a changed model;
    * the crack runs fast: no row below v = 0.3 (no low-speed rows exist to test against Γ0).
    """
    ag, bi, ls, bins = g["agreement"], g["b_independence"], g["low_speed"], g["bins"]
    assert ag["n_E"] >= 30
    assert ag["mean_Gamma_Jc_over_Gamma_E"] == pytest.approx(1.0, abs=0.03)
    for k in ("Jc_b1_over_Jc_b2", "Jc_b3_over_Jc_b2"):  # so every box is within 3 % + 5 % of Γ_E
        assert bi[k] == pytest.approx(1.0, abs=0.05), k
    ge = np.asarray(bins["Gamma_E_over_Gamma0"], dtype=float)
    n = np.asarray(bins["n_E"], dtype=float)
    ok = np.isfinite(ge) & (n > 0)
    mean_ge = float(np.sum(ge[ok] * n[ok]) / np.sum(n[ok]))
    assert 0.78 <= mean_ge <= 0.90, mean_ge
    assert np.all(ge[ok] < 0.97), ge[ok]
    assert ls["n_corrected"] == 0
