"""The scalable static relaxation: the AMG–Krylov path agrees with the direct one.

Physics checked: both linear solvers drive the same discrete force balance
∇·P = 0 (computed here independently, from the reference kernels) to the
tolerance, and reach the same u; the block Jacobian is the derivative of that
force balance; the AMG near-null space holds the scheme's hourglass modes.
"""
import json

import numpy as np
import pytest

from dynfrac.kernels.common import Boundaries, Grid
from dynfrac.kernels.pointwise import stress_on
from dynfrac.kernels.operators import corner_mean, divergence, element_F
from dynfrac.model import DEGRADATIONS, ENERGIES, ModelParameters
from dynfrac.setups import relax as relax_mod
from dynfrac.setups.relax import ForceBalance, relax
from dynfrac.setups.strip import StripSetup

H, W, DX = 8.0, 16.0, 0.2


def strip(energy):
    return StripSetup(ModelParameters(energy=energy), H, W, DX, w_over_gamma0=2.0, noise=0.0)


def start(st):
    """The inputs StripSetup.initial_state passes to relax: φ with the edge crack, u linear in y."""
    phi = st.initial_phi()
    ux = np.zeros(st.grid.shape)
    uy = np.repeat((st.strain * st.y)[:, None], st.grid.nx, axis=1)
    return phi, ux, uy


def force_residual(st, phi, ux, uy):
    """max|∇·P|·Δ / |P_yy(far field)| at the interior nodes, straight from the reference kernels."""
    p = st.params
    g = DEGRADATIONS[p.degradation].fn.py_func(phi)[0]
    P = stress_on(ENERGIES[p.energy], element_F(ux, uy, DX), p.j_min)
    fx, fy = divergence(*(corner_mean(g) * q for q in P), DX)
    return max(np.abs(fx).max(), np.abs(fy).max()) * DX / abs(st.params_stress_scale())


@pytest.fixture(scope="module", params=["linear", "neo-hookean"])
def both(request):
    st = strip(request.param)
    out = {}
    for solver in ("direct", "krylov"):
        phi, ux, uy = start(st)
        rep = relax(st.params, st.grid, phi, ux, uy, st.relax_boundaries, tol=1e-10,
                    stress_scale=abs(st.params_stress_scale()), solver=solver)
        out[solver] = (rep, ux, uy)
    return st, phi, out


def test_krylov_and_direct_reach_the_same_relaxed_state(both):
    st, phi, out = both
    (rd, uxd, uyd), (rk, uxk, uyk) = out["direct"], out["krylov"]
    assert rd.solver == "direct" and rk.solver == "krylov"
    assert rd.converged and rk.converged
    assert rd.history[0] > 1e-3  # there was work to do: the crack faces open
    scale = max(np.abs(uxd).max(), np.abs(uyd).max())
    assert max(np.abs(uxk - uxd).max(), np.abs(uyk - uyd).max()) <= 1e-8 * scale
    # the crack did open: the relaxed state is far from the initial one
    _, ux0, uy0 = start(st)
    assert max(np.abs(uxd - ux0).max(), np.abs(uyd - uy0).max()) > 1e-2 * scale


def test_both_meet_the_tolerance_on_an_independent_residual(both):
    st, phi, out = both
    for solver, (rep, ux, uy) in out.items():
        r = force_residual(st, phi, ux, uy)
        assert r <= 1e-10, solver
        assert r == pytest.approx(rep.residual, rel=1e-6, abs=1e-14), solver
        # the held rows and the mirrored columns are as the scheme wants them
        _, ux0, uy0 = start(st)
        assert np.array_equal(ux[[0, -1]], ux0[[0, -1]]) and np.array_equal(uy[[0, -1]], uy0[[0, -1]])
        assert np.array_equal(ux[:, 0], ux[:, 1]) and np.array_equal(uy[:, -1], uy[:, -2])


def test_krylov_at_the_default_tolerance_and_the_report():
    st = strip("neo-hookean")
    phi, ux, uy = start(st)
    rep = relax(st.params, st.grid, phi, ux, uy, st.relax_boundaries, tol=1e-8,
                stress_scale=abs(st.params_stress_scale()), solver="krylov")
    assert rep.converged and force_residual(st, phi, ux, uy) <= 1e-8
    assert len(rep.linear_iterations) == rep.iterations and all(k > 0 for k in rep.linear_iterations)
    d = rep.as_dict()
    assert d["solver"] == "krylov" and d["preconditioner_setups"] >= 1
    assert json.loads(json.dumps(d)) == d
    assert "wall_s" not in d  # measurements stay out of the stored (bitwise reproducible) report
    assert rep.wall_s > 0 and rep.peak_rss_bytes > 0


def test_auto_is_direct_on_small_grids_and_bad_solver_is_refused():
    st = strip("linear")
    phi, ux, uy = start(st)
    rep = relax(st.params, st.grid, phi, ux, uy, st.relax_boundaries, stress_scale=abs(st.params_stress_scale()))
    assert rep.solver == "direct" and rep.converged
    with pytest.raises(ValueError, match="solver"):
        relax(st.params, st.grid, phi, ux, uy, st.relax_boundaries, solver="lu")


@pytest.mark.parametrize("bcs", [Boundaries("mirror", "mirror"), Boundaries("mirror", "fixed")])
def test_block_jacobian_is_the_derivative_of_the_force_balance(bcs):
    """Column by column against central differences of r(u), on a tiny cracked, strained grid."""
    p = ModelParameters(energy="neo-hookean")
    grid = Grid(9, 7, DX)
    rng = np.random.default_rng(3)
    phi = np.ones(grid.shape)
    phi[3, :5] = 0.0
    phi[2:5, :6] = np.minimum(phi[2:5, :6], 0.3)
    ux = 0.05 * rng.standard_normal(grid.shape)
    uy = 0.1 * np.arange(grid.ny)[:, None] * DX + 0.05 * rng.standard_normal(grid.shape)
    fb = ForceBalance(p, grid, phi, bcs)
    fb.complete(ux, uy)
    J = fb.jacobian_bsr(ux.copy(), uy.copy()).toarray()
    nyi, nxi = fb.ni
    ref = np.zeros_like(J)
    h = 1e-6
    for node in range(nyi * nxi):
        j, i = divmod(node, nxi)
        for comp in range(2):
            cols = []
            for sgn in (1, -1):
                vx, vy = ux.copy(), uy.copy()
                (vx if comp == 0 else vy)[1 + j, 1 + i] += sgn * h
                fb.complete(vx, vy)
                rx, ry = fb.residual(vx, vy)
                cols.append(np.stack([rx, ry], axis=-1).reshape(-1))
            ref[:, 2 * node + comp] = (cols[0] - cols[1]) / (2 * h)
    assert np.abs(J - ref).max() <= 1e-7 * np.abs(ref).max()
    assert np.abs(J).max() > 0
    # the CSR matrix the direct solver factorises is the same
    assert np.abs(fb.jacobian(ux, uy).toarray() - J).max() == 0.0


@pytest.mark.parametrize("energy", ["linear", "neo-hookean"])
def test_fused_force_balance_is_the_reference_bit_for_bit(energy):
    st = strip(energy)
    phi, ux, uy = start(st)
    ux = ux + 0.01 * np.random.default_rng(1).standard_normal(ux.shape)
    ref = ForceBalance(st.params, st.grid, phi, st.relax_boundaries)
    fast = ForceBalance(st.params, st.grid, phi, st.relax_boundaries, fused=True)
    ref.complete(ux, uy)
    for a, b in zip(ref.residual(ux, uy), fast.residual(ux, uy)):
        assert np.array_equal(a, b)
    assert np.array_equal(ref.jacobian_bsr(ux, uy).data, fast.jacobian_bsr(ux, uy).data)


def test_hourglass_modes_are_near_null_in_intact_material():
    """The checkerboard s = (−1)^(i+j) has F = I in every element: s·e_x, s·e_y and s·(x, −y) are, like the
    rigid modes, force-free in intact strained material (J vanishes on them away from the held rows/ends)."""
    st = strip("neo-hookean")
    phi = np.ones(st.grid.shape)
    _, ux, uy = start(st)
    fb = ForceBalance(st.params, st.grid, phi, st.relax_boundaries)
    J = fb.jacobian_bsr(ux, uy)
    B = fb.near_null_space()
    assert B.shape == (fb.unknowns, 6)
    nyi, nxi = fb.ni
    scale = abs(J).max()
    for k in range(6):
        r = (J @ B[:, k]).reshape(nyi, nxi, 2)
        assert np.abs(r[1:-1, 1:-1]).max() <= 1e-8 * scale * np.abs(B[:, k]).max(), k
    # a generic oscillation is not: the checkerboard's zero energy is special to the scheme's F
    rng = np.random.default_rng(0)
    r = (J @ (B[:, 3] * rng.random(B.shape[0]))).reshape(nyi, nxi, 2)
    assert np.abs(r[1:-1, 1:-1]).max() > 1e-2 * scale


def test_gmres_meets_its_infinity_norm_target():
    st = strip("neo-hookean")
    phi, ux, uy = start(st)
    fb = ForceBalance(st.params, st.grid, phi, st.relax_boundaries)
    fb.complete(ux, uy)
    J = fb.jacobian_bsr(ux, uy)
    fb.diagonal_shift(J)
    b = -np.stack(fb.residual(ux, uy), axis=-1).reshape(-1)
    amg = relax_mod._SAHierarchy(J, fb.near_null_space(), theta=0.05)
    for rtol in (1e-2, 1e-6):
        x, its, ok = relax_mod._gmres(J, b, amg.precondition, rtol, restart=10)
        assert ok and its < 60
        assert np.abs(b - J @ x).max() <= rtol * np.abs(b).max()
