"""The CUDA backend's element-consistent mass (``model.mass = "element"``) under numba-cuda's CPU simulator,
against the reference backend with the same parameters.

As in ``test_cuda_sim.py`` each check runs in a fresh interpreter with NUMBA_ENABLE_CUDASIM=1, on tiny grids
(9 × 7 to 10 × 11 nodes) and small blocks (4 × 2 threads: partial blocks at the right and top edges), covering
both energies and degradations, the column rules both ways, float32 storage, φ sub-steps on a damaged grid and
on a three-row band, and steps split over calls.
"""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from dynfrac.testing.cudasim import assert_matches_reference, run_script

ROOT = Path(__file__).resolve().parents[2]

_CASES = [
    # id, energy, degradation, (left, right), dtype, nx, ny, calls, block, tolerance, phi_substeps, g_delta
    ("nh-kkl-fixed", "neo-hookean", "kkl", ("fixed", "fixed"), "float64", 9, 7, [4], (4, 2), 1e-12, 1, 1e-3),
    ("lin-mod-mirror", "linear", "modified", ("mirror", "mirror"), "float64", 10, 7, [4], (4, 2), 1e-12, 1, 1e-4),
    ("nh-mod-mixed-split", "neo-hookean", "modified", ("fixed", "mirror"), "float64", 10, 7, [3, 2], (4, 2), 1e-12,
     1, 1e-3),
    ("lin-kkl-f32", "linear", "kkl", ("mirror", "fixed"), "float32", 9, 7, [3], (2, 2), 1e-5, 1, 1e-3),
    ("nh-kkl-substeps", "neo-hookean", "kkl", ("mirror", "fixed"), "float64", 9, 9, [2, 1], (4, 2), 1e-12, 3, 1e-3),
    ("lin-mod-substeps-band", "linear", "modified", ("fixed", "mirror"), "float64", 10, 11, [3], (4, 2), 1e-12, 4,
     1e-4),
]

_SCRIPT = r"""
import json, sys
try:
    from numba import cuda
    from dynfrac.kernels.cuda import simulator_enabled
    from dynfrac.kernels.cuda_element import CudaElementStepper
except Exception as exc:
    print(json.dumps({"skip": f"CUDA simulator cannot be imported: {type(exc).__name__}: {exc}"}))
    sys.exit(0)
if not simulator_enabled():
    print(json.dumps({"skip": "NUMBA_ENABLE_CUDASIM=1 did not enable the simulator"}))
    sys.exit(0)
import numpy as np
from dynfrac.kernels import make_stepper
from dynfrac.kernels.common import Boundaries, Grid, State, FIELDS
from dynfrac.kernels.reference import ReferenceStepper
from dynfrac.model import ModelParameters

def state(grid, dtype, band):
    rng = np.random.default_rng(4321)
    s = State.zeros(grid, np.float64)
    s.phi[...] = np.clip(1.0 - 0.5 * rng.random(grid.shape), 0.0, 1.0)
    if band:  # intact but for the crack row: the sub-stepped band is rows ny//2 − 1 … ny//2 + 1; elsewhere φ is
        # within PHI_BAND_TOL of 1 but not 1, so that the rule "no κ∇²φ off the band" is exercised
        s.phi[...] = 1.0 - 5e-5 * rng.random(grid.shape)
    s.phi[grid.ny // 2, : grid.nx // 2] = 0.0          # a broken seed crack: the element mass's light nodes
    for k in ("ux", "uy"):
        getattr(s, k)[...] = 0.04 * rng.standard_normal(grid.shape)
    for k in ("vx", "vy", "ax", "ay"):
        getattr(s, k)[...] = 0.02 * rng.standard_normal(grid.shape)
    s.dissipated = 0.125
    s.step = 7
    return State(*(getattr(s, k).astype(dtype) for k in FIELDS), step=s.step, dissipated=s.dissipated)

out = {}
for (cid, energy, degr, bcs, dtype, nx, ny, calls, block, tol, k, gd) in json.loads(sys.argv[1]):
    p = ModelParameters(energy=energy, degradation=degr, kinetic="g_delta", mass="element", e_c=0.1, g_delta=gd)
    g = Grid(nx, ny, 0.2)
    lim = p.stability_limits(g.spacing, phi_substeps=k)
    dt = 0.5 * min(lim.elastic, lim.diffusion_substepped)
    eta = np.linspace(0.05, 0.3, nx)
    b = Boundaries(*bcs)
    s0 = state(g, np.dtype(dtype), "band" in cid)
    ref = ReferenceStepper(p, g, dt, b, eta, phi_substeps=k).step(s0.copy(), sum(calls))
    st = make_stepper("cuda", p, g, dt, b, eta, block=tuple(block), phi_substeps=k)
    got = s0.copy()
    ids = {f: id(getattr(got, f)) for f in FIELDS}
    for n in calls:
        st.step(got, n)
    res = {"type": type(st).__name__, "step": [got.step, ref.step],
           "in_place": all(id(getattr(got, f)) == ids[f] for f in FIELDS),
           "dtype": [str(getattr(got, f).dtype) for f in FIELDS], "fields": {}}
    for f in FIELDS:
        r = getattr(ref, f).astype(np.float64)
        c = getattr(got, f).astype(np.float64)
        moved = float(np.max(np.abs(r - getattr(s0, f).astype(np.float64))))
        res["fields"][f] = [float(np.max(np.abs(r - c)) / np.max(np.abs(r))), moved]
    res["dissipated"] = [got.dissipated, ref.dissipated]
    out[cid] = res
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def sim_results():
    return run_script(_SCRIPT, json.dumps(_CASES), ROOT, timeout=600)


@pytest.mark.parametrize("case", _CASES, ids=[c[0] for c in _CASES])
def test_cuda_element_mass_matches_reference(sim_results, case):
    cid, calls, tol = case[0], case[7], case[9]
    r = sim_results[cid]
    assert r["type"] == "CudaElementStepper", "run.backend = 'cuda' with mass 'element' must use its own kernels"
    assert_matches_reference(r, cid, tol, sum(calls), case[4])
