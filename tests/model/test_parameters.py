"""Model parameters: validation messages, derived quantities, stability limits."""
from __future__ import annotations

import math

import numpy as np
import pytest

from dynfrac.model import (
    DEGRADATIONS,
    ENERGIES,
    KINETICS,
    ModelParameters,
    ParameterError,
    beeman_stability_constant,
    sqrt_w_integral,
)

# --- invalid parameters --------------------------------------------------------

INVALID = [
    # (kwargs, field, a fragment of the allowed range / choices that the message must show)
    (dict(e_c=0.0), "model.e_c", "(0, 10]"),
    (dict(e_c=-0.1), "model.e_c", "(0, 10]"),
    (dict(e_c=float("nan")), "model.e_c", "(0, 10]"),
    (dict(e_c=0.1, gamma0=0.28), "model.e_c", "not both"),
    (dict(gamma0=0.0), "model.gamma0", "(0, 40]"),
    (dict(g_delta=-1e-3), "model.g_delta", "[0, 1000]"),
    (dict(g_delta=1e-4), "model.g_delta", "≥ 0.001"),  # G_DELTA_MIN, on construction (kinetic 'g_delta')
    (dict(g_delta=0.0), "model.g_delta", "≥ 0.001"),
    (dict(beta=0.0), "model.beta", "(0, 1000]"),
    (dict(beta=-0.28), "model.beta", "(0, 1000]"),
    (dict(j_min=0.0), "model.j_min", "(0, 1)"),
    (dict(j_min=1.0), "model.j_min", "(0, 1)"),
    (dict(j_min=1.5), "model.j_min", "(0, 1)"),
    (dict(energy="mooney"), "model.energy", "neo-hookean"),
    (dict(degradation="quadratic"), "model.degradation", "kkl"),
    (dict(kinetic="two"), "model.kinetic", "g_delta"),
]


@pytest.mark.parametrize("kwargs,field,fragment", INVALID)
def test_invalid_parameter_names_field_and_range(kwargs, field, fragment):
    with pytest.raises(ParameterError) as info:
        ModelParameters(**kwargs)
    err = info.value
    assert isinstance(err, ValueError)
    assert err.field == field
    msg = str(err)
    assert msg.startswith(field), msg
    assert fragment in msg, msg


@pytest.mark.parametrize("kind", ["energy", "degradation", "kinetic"])
def test_unknown_name_lists_every_registered_choice(kind):
    registry = {"energy": ENERGIES, "degradation": DEGRADATIONS, "kinetic": KINETICS}[kind]
    with pytest.raises(ParameterError) as info:
        ModelParameters(**{kind: "no-such-thing"})
    msg = str(info.value)
    assert "no-such-thing" in msg
    for name in registry:
        assert repr(name) in msg or name in msg


@pytest.mark.parametrize("spacing", [-0.2, 0.0, float("inf")])
def test_invalid_spacing(spacing):
    with pytest.raises(ParameterError) as info:
        ModelParameters().check_time_step(8e-4, spacing)
    assert info.value.field == "grid.spacing"
    assert "(0, 5]" in str(info.value)


@pytest.mark.parametrize("dt", [0.0, -1e-4, float("nan")])
def test_nonpositive_dt(dt):
    with pytest.raises(ParameterError) as info:
        ModelParameters().check_time_step(dt, 0.2)
    assert info.value.field == "time.dt"


def test_unstable_dt_message_contains_computed_limit():
    p = ModelParameters(e_c=0.1, beta=0.28, g_delta=1e-3)
    lim = p.stability_limits(0.2)
    # diffusion limit Δ²/(4χκ) = β Δ²/4 (χκ = 1/β) binds for the defaults
    assert lim.diffusion == pytest.approx(0.28 * 0.04 / 4.0, rel=1e-12)
    assert lim.binding() == "diffusion"
    with pytest.raises(ParameterError) as info:
        p.check_time_step(1e-2, 0.2)
    msg = str(info.value)
    assert info.value.field == "time.dt"
    assert f"{lim.dt_max:.3g}" in msg  # the limit itself: 0.0028
    assert f"{0.9 * lim.dt_max:.3g}" in msg  # the allowed range (safety 0.9): 0.00252
    assert "0.0028" in msg and "0.00252" in msg
    # the default dt is accepted, and the accepted bound is sharp
    p.check_time_step(8e-4, 0.2)
    p.check_time_step(0.9 * lim.dt_max * (1 - 1e-12), 0.2)
    with pytest.raises(ParameterError):
        p.check_time_step(0.9 * lim.dt_max * (1 + 1e-9), 0.2)


def _kick_broken_node(p, dt, steps=2000):
    """One broken node (φ = 0, mass f_min) in a 21² intact lattice, its displacement kicked; returns the largest
    |u_x| seen over ``steps`` steps (inf once non-finite), stopping early past 1."""
    from dynfrac.kernels import Boundaries, Grid, State, make_stepper

    grid = Grid(21, 21, 0.2)
    s = State.zeros(grid)
    s.phi[10, 10] = 0.0
    s.ux[10, 10], s.uy[10, 10] = 1e-3, -0.7e-3
    st = make_stepper("cpu", p, grid, dt, Boundaries("fixed", "fixed"), check_stability=False)
    big = 0.0
    for _ in range(steps // 50):
        st.step(s, 50)
        big = max(big, float(np.nanmax(np.abs(s.ux))), 0.0 if s.is_finite() else np.inf)
        if big > 1.0:
            break
    return big


@pytest.mark.parametrize("factor,stable", [(0.95, True), (1.05, False)])
def test_light_mass_limit_binds_for_small_g_delta(factor, stable):
    """g_δ = 10⁻⁶ (mass floor ≈ 10⁻⁶): the light-mass limit binds, 100 × below the elastic one, and it is
    the true limit of the scheme — a broken node kicked in an intact lattice stays bounded at 0.95 × it and
    blows up at 1.05 × it (not a retyped formula: the run decides). An unstable dt is refused naming it.
    β = 1000 keeps the diffusion limit away."""
    p = ModelParameters(g_delta=1e-6, beta=1000.0, allow_unstable_g_delta=True)  # below G_DELTA_MIN on purpose
    lim = p.stability_limits(0.2)
    assert lim.binding() == "light_mass" and lim.light_mass < 0.01 * lim.elastic
    big = _kick_broken_node(p, factor * lim.light_mass)
    if stable:
        assert big < 1e-2, big
    else:
        assert big > 1.0, big
    with pytest.raises(ParameterError) as info:
        p.check_time_step(8e-4, 0.2)
    msg = str(info.value)
    assert f"{lim.light_mass:.3g}" in msg and "light-mass" in msg and "g_delta" in msg


@pytest.mark.parametrize("energy", ["linear", "neo-hookean"])
@pytest.mark.parametrize("factor,stable", [(0.95, True), (1.05, False), (1.1, False)])
def test_light_mass_limit_is_sharp_on_a_broken_node(energy, factor, stable):
    """One broken node (φ = 0, mass f_min = g_δ/(1+g_δ)) in an intact lattice, its displacement kicked:
    stable at 0.95 × the light-mass limit, blown up within 2000 steps at 1.05× and 1.1×. (The older
    lattice-mode estimate C_B Δ/(2c_d)·√(f_min/¾) was 0.56 × this true limit.) β = 1000 keeps the
    diffusion limit (10 ξ/c_s) far away; the elastic limit is 15 × larger."""
    from dynfrac.kernels import Boundaries, Grid, State, make_stepper

    p = ModelParameters(energy=energy, degradation="kkl", kinetic="g_delta", g_delta=1e-3, beta=1000.0)
    grid = Grid(21, 21, 0.2)
    lim = p.stability_limits(grid.spacing)
    assert lim.binding() == "light_mass" and lim.light_mass < lim.elastic / 10
    s = State.zeros(grid)
    s.phi[10, 10] = 0.0
    s.ux[10, 10], s.uy[10, 10] = 1e-3, -0.7e-3
    st = make_stepper("cpu", p, grid, factor * lim.light_mass, Boundaries("fixed", "fixed"), check_stability=False)
    big = 0.0
    for _ in range(40):
        st.step(s, 50)
        big = max(big, float(np.nanmax(np.abs(s.ux))), 0.0 if s.is_finite() else np.inf)
        if big > 1.0:
            break
    if stable:
        assert big < 1e-2, big
    else:
        assert big > 1.0, big


def test_strained_elastic_limit_uses_the_tangent_stiffness():
    """Neo-Hookean under a uniaxial y-stretch s: at the grips, F = diag(1, 1+s), it is softer
    (C_xxxx = 1 + 3/(1+s)² μ); beside a free surface, F = diag(1/(1+s), 1+s), stiffer along x
    (C_xxxx = 1 + 3(1+s)²). The limit is the smaller one, C_B Δ/(2√(1 + 3(1+s)²)); the linear energy's
    limit does not depend on the strain. (Closed forms of the 2D incompressible neo-Hookean tangent.)"""
    from dynfrac.model.stability import elastic_limit

    cb = math.sqrt(3.0)
    for s in (0.1, 0.5):
        assert elastic_limit("neo-hookean", 0.2, (s,)) == pytest.approx(cb * 0.2 / (2 * math.sqrt(1 + 3 * (1 + s) ** 2)),
                                                                          rel=1e-6)
        assert elastic_limit("linear", 0.2, (s,)) == pytest.approx(cb * 0.2 / 4.0, rel=1e-6)
    assert ModelParameters().stability_limits(0.2, strain=0.0).elastic == pytest.approx(cb * 0.2 / 4.0, rel=1e-6)


@pytest.mark.parametrize("dt", [8e-4, 1e-5, 1e-9])
def test_kinetic_g_is_refused_at_any_dt(dt):
    """f = g has zero mass in broken material: no explicit dt is stable, whatever g_δ says."""
    for gd in (0.0, 1e-3, 1.0):
        p = ModelParameters(kinetic="g", g_delta=gd)
        assert p.mass_floor == 0.0
        assert p.stability_limits(0.2).light_mass == 0.0
        with pytest.raises(ParameterError) as info:
            p.check_time_step(dt, 0.2)
        assert info.value.field == "time.dt"
        assert "light-mass" in str(info.value)


def test_kinetic_one_has_no_light_mass_restriction():
    p = ModelParameters(kinetic="one")
    lim = p.stability_limits(0.2)
    assert lim.light_mass == pytest.approx(lim.elastic, rel=1e-14)


# --- derived quantities ----------------------------------------------------------


def test_gamma0_kkl():
    assert sqrt_w_integral("kkl") == pytest.approx(0.7165753, abs=1e-7)
    p = ModelParameters(degradation="kkl", e_c=0.1)
    assert p.Gamma0 == pytest.approx(0.28663, abs=1e-5)
    assert p.Gamma0 == pytest.approx(4 * 0.1 * sqrt_w_integral("kkl"), rel=1e-14)


def test_gamma0_modified():
    assert sqrt_w_integral("modified") == pytest.approx(2.0 / 3.0, rel=1e-10)
    assert ModelParameters(degradation="modified", e_c=0.1).Gamma0 == pytest.approx(4 * 0.1 * 2 / 3, rel=1e-10)


@pytest.mark.parametrize("degradation", list(DEGRADATIONS))
def test_gamma0_input_round_trips(degradation):
    p = ModelParameters(degradation=degradation, e_c=0.137)
    q = ModelParameters(degradation=degradation, gamma0=p.Gamma0)
    assert q.ec == pytest.approx(0.137, rel=1e-12)


def test_derived_kappa_chi_tau():
    p = ModelParameters(e_c=0.13, beta=2.8)
    assert p.ec == 0.13
    assert p.kappa == pytest.approx(2 * 0.13, rel=1e-15)
    assert p.tau == 2.8
    assert p.chi == pytest.approx(1.0 / (2 * 2.8 * 0.13), rel=1e-15)
    assert ModelParameters().ec == 0.1  # default e_c


# --- time-stepping stability ------------------------------------------------------


def test_beeman_constant_is_sqrt3():
    assert beeman_stability_constant() == pytest.approx(math.sqrt(3.0), abs=1e-8)


def _beeman_oscillator(w_dt, nsteps):
    """The §A.2 formulas on ẍ = −ω² x (units dt = 1); returns max |x| over the run."""
    w2 = w_dt * w_dt
    x, v, a_prev = 1.0, 0.0, -w2
    big = 0.0
    for _ in range(nsteps):
        a = -w2 * x
        x_new = x + v + (4.0 * a - a_prev) / 6.0
        a_t = -w2 * x_new
        v = v + (5.0 * a_t + 8.0 * a - a_prev) / 12.0
        a_prev, x = a, x_new
        big = max(big, abs(x))
        if not math.isfinite(x) or big > 1e6:
            break
    return big


def test_beeman_oscillator_bounded_below_and_blows_up_above_constant():
    C = beeman_stability_constant()
    for f in (0.5, 0.9, 0.99):
        assert _beeman_oscillator(f * C, 20000) < 2.0
    for f in (1.01, 1.05):
        assert _beeman_oscillator(f * C, 20000) > 1e6


@pytest.mark.parametrize("factor,stable", [(0.97, True), (1.04, False)])
def test_elastic_limit_is_sharp_on_the_lattice(factor, stable):
    """The CFL elastic limit C_B Δ/(2 c_d) is the true limit of the scheme on an intact lattice.

    Intact (φ ≡ 1, KKL: g'(1) = w'(1) = f'(1) = 0, so φ cannot move, and f(1) = 1), linear
    energy, all-fixed boundaries; u seeded with noise in every mode. The fastest lattice mode of
    a 41 × 41 grid has ω = 0.9985 · 2 c_d/Δ, so 4 % above the limit is unstable.
    """
    from dynfrac.kernels import Boundaries, Grid, State, make_stepper

    p = ModelParameters(energy="linear", degradation="kkl", kinetic="g_delta")
    grid = Grid(41, 41, 0.2)
    dt = factor * p.stability_limits(grid.spacing).elastic
    s = State.zeros(grid)
    rng = np.random.default_rng(1)
    s.ux[1:-1, 1:-1] = 1e-3 * rng.standard_normal((39, 39))
    s.uy[1:-1, 1:-1] = 1e-3 * rng.standard_normal((39, 39))
    st = make_stepper("cpu", p, grid, dt, Boundaries("fixed", "fixed"), check_stability=False)
    big = 0.0
    for _ in range(20):
        st.step(s, 100)
        big = max(big, float(np.nanmax(np.abs(s.ux))), 0.0 if s.is_finite() else np.inf)
        if big > 1.0:
            break
    if stable:
        assert np.all(s.phi == 1.0)
        assert big < 1e-2, big
    else:
        assert big > 1.0, big


def test_g_delta_min_is_enforced_on_construction_only_for_kinetic_g_delta():
    """G_DELTA_MIN is a property of the parameters, not of a stepper: refused when they are made (one line
    naming the field and the bound), for kinetic 'g_delta' only; the studies of the instability opt out."""
    from dynfrac.model.parameters import G_DELTA_MIN

    with pytest.raises(ParameterError) as info:
        ModelParameters(g_delta=1e-9)
    assert info.value.field == "model.g_delta" and "\n" not in str(info.value)
    assert str(info.value) == ("model.g_delta: 1e-09 is unstable at any time step: must be ≥ 0.001 with kinetic "
                               "'g_delta' and mass 'nodal' (nearly massless broken nodes diverge; see validation/vanishing_mass.md)")
    assert ModelParameters(g_delta=G_DELTA_MIN).g_delta == G_DELTA_MIN
    for kinetic in ("g", "one"):
        assert ModelParameters(kinetic=kinetic, g_delta=1e-9).g_delta == 1e-9
    p = ModelParameters(g_delta=1e-9, allow_unstable_g_delta=True)
    assert p == ModelParameters(g_delta=1e-9, kinetic="g_delta", allow_unstable_g_delta=True)
    assert "allow_unstable" not in repr(p) and "allow_unstable_g_delta" not in p.as_dict()
