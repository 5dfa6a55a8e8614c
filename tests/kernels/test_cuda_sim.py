"""The CUDA backend under numba-cuda's CPU simulator, against the reference backend.

The simulator has to be chosen (NUMBA_ENABLE_CUDASIM=1) before ``numba.cuda``
is first imported, so every check runs in a fresh interpreter. The simulator
executes each thread in Python: grids are tiny (9×7, 10×7 nodes) and blocks
small (4×2 threads), so that tiles, halos and partial tiles at the right and
top edges are all exercised.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from dynfrac.testing.cudasim import assert_matches_reference, run_script
from dynfrac.testing.cudasim import last_json as _last_json
from dynfrac.testing.cudasim import subprocess_env as _env

ROOT = Path(__file__).resolve().parents[2]

_CASES = [
    # id, energy, degradation, kinetic, (left, right), dtype, nx, ny, steps (one call each), block, tolerance
    ("nh-kkl-fixed", "neo-hookean", "kkl", "g_delta", ("fixed", "fixed"), "float64", 9, 7, [4], (4, 2), 1e-12),
    ("nh-kkl-mirror", "neo-hookean", "kkl", "g_delta", ("mirror", "mirror"), "float64", 9, 7, [4], (4, 2), 1e-12),
    ("lin-mod-fixed", "linear", "modified", "g_delta", ("fixed", "fixed"), "float64", 10, 7, [4], (4, 2), 1e-12),
    ("lin-mod-mirror", "linear", "modified", "g_delta", ("mirror", "mirror"), "float64", 10, 7, [4], (4, 2), 1e-12),
    # mixed columns, a kinetic without rate term, steps split over calls of odd length (buffer parity)
    ("lin-mod-mixed-split", "linear", "modified", "one", ("fixed", "mirror"), "float64", 10, 7, [3, 2], (4, 2),
     1e-12),
    # storage in float32: arithmetic is float64 in both, values rounded where stored
    ("nh-kkl-mixed-f32", "neo-hookean", "kkl", "g_delta", ("mirror", "fixed"), "float32", 9, 7, [3], (2, 2), 1e-5),
    # φ sub-steps (last entry: phi_substeps): on a damaged grid (band = every interior row), and on a band of
    # three rows around an intact-elsewhere crack row; dt is then 0.8 × the mechanical limit
    ("nh-kkl-substeps", "neo-hookean", "kkl", "g_delta", ("mirror", "fixed"), "float64", 9, 9, [2, 1], (4, 2),
     1e-12, 3),
    ("lin-mod-substeps-band", "linear", "modified", "g_delta", ("fixed", "mirror"), "float64", 10, 11, [3], (4, 2),
     1e-12, 4),
]

_SCRIPT = r"""
import json, sys
try:
    from numba import cuda
    from dynfrac.kernels.cuda import CudaStepper, simulator_enabled
except Exception as exc:
    print(json.dumps({"skip": f"CUDA simulator cannot be imported: {type(exc).__name__}: {exc}"}))
    sys.exit(0)
if not simulator_enabled():
    print(json.dumps({"skip": "NUMBA_ENABLE_CUDASIM=1 did not enable the simulator"}))
    sys.exit(0)
import numpy as np
from dynfrac.kernels.common import Boundaries, Grid, State, FIELDS
from dynfrac.kernels.reference import ReferenceStepper
from dynfrac.model import ModelParameters

def state(grid, dtype):
    rng = np.random.default_rng(1234)
    s = State.zeros(grid, np.float64)
    s.phi[...] = np.clip(1.0 - 0.4 * rng.random(grid.shape), 0.0, 1.0)
    s.phi[grid.ny // 2, : grid.nx // 2] = 0.02          # a seed crack
    for k in ("ux", "uy"):
        getattr(s, k)[...] = 0.04 * rng.standard_normal(grid.shape)
    for k in ("vx", "vy", "ax", "ay"):
        getattr(s, k)[...] = 0.02 * rng.standard_normal(grid.shape)
    s.dissipated = 0.125
    s.step = 7
    return State(*(getattr(s, k).astype(dtype) for k in FIELDS), step=s.step, dissipated=s.dissipated)

out = {}
for (cid, energy, degr, kin, bcs, dtype, nx, ny, calls, block, tol, *sub) in json.loads(sys.argv[1]):
    k = sub[0] if sub else 1
    p = ModelParameters(energy=energy, degradation=degr, kinetic=kin, e_c=0.1, g_delta=0.05)
    g = Grid(nx, ny, 0.2)
    dt = 0.8 * p.stability_limits(g.spacing, phi_substeps=k).dt_max
    eta = np.linspace(0.05, 0.3, nx)
    b = Boundaries(*bcs)
    s0 = state(g, np.dtype(dtype))
    if "band" in cid:  # intact but for the crack row: the sub-stepped band is rows ny//2 − 1 … ny//2 + 1
        s0.phi[...] = 1.0
        s0.phi[ny // 2, : nx // 2] = 0.02
    ref = ReferenceStepper(p, g, dt, b, eta, phi_substeps=k).step(s0.copy(), sum(calls))
    st = CudaStepper(p, g, dt, b, eta, block=tuple(block), phi_substeps=k)
    got = s0.copy()
    ids = {k: id(getattr(got, k)) for k in FIELDS}
    for n in calls:
        st.step(got, n)
    res = {"step": [got.step, ref.step], "in_place": all(id(getattr(got, k)) == ids[k] for k in FIELDS),
           "dtype": [str(getattr(got, k).dtype) for k in FIELDS], "fields": {}}
    for k in FIELDS:
        r = getattr(ref, k).astype(np.float64)
        c = getattr(got, k).astype(np.float64)
        moved = float(np.max(np.abs(r - getattr(s0, k).astype(np.float64))))
        res["fields"][k] = [float(np.max(np.abs(r - c)) / np.max(np.abs(r))), moved]
    res["dissipated"] = [got.dissipated, ref.dissipated]
    out[cid] = res
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def sim_results():
    return run_script(_SCRIPT, json.dumps(_CASES), ROOT, timeout=300)


@pytest.mark.parametrize("case", _CASES, ids=[c[0] for c in _CASES])
def test_cuda_matches_reference(sim_results, case):
    cid, calls, tol = case[0], case[8], case[10]  # (case[11], where present, is phi_substeps)
    assert_matches_reference(sim_results[cid], cid, tol, sum(calls), case[5])


_NO_GPU = r"""
import json, sys
from numba import cuda
if cuda.is_available():
    print(json.dumps({"gpu": True})); sys.exit(0)
from dynfrac.kernels import BackendUnavailable, make_stepper
from dynfrac.kernels.common import Grid
from dynfrac.model import ModelParameters
from dynfrac.kernels.cuda import CudaStepper
p, g = ModelParameters(), Grid(9, 7, 0.2)
msgs = []
for make in (lambda: CudaStepper(p, g, 1e-3), lambda: make_stepper("cuda", p, g, 1e-3)):
    try:
        make()
        msgs.append(None)
    except BackendUnavailable as exc:
        msgs.append([str(exc), exc.__cause__ is None, exc.__suppress_context__ or exc.__context__ is None])
print(json.dumps({"gpu": False, "msgs": msgs}))
"""


def test_without_gpu_raises_backend_unavailable():
    proc = subprocess.run([sys.executable, "-c", _NO_GPU], env=_env(False), cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-4000:]
    res = _last_json(proc.stdout)
    if res["gpu"]:
        pytest.skip("a CUDA GPU is present: the no-GPU path cannot be exercised")
    for m in res["msgs"]:
        assert m is not None, "constructing the CUDA stepper without a GPU must raise BackendUnavailable"
        msg, no_cause, no_context = m
        assert "\n" not in msg and msg.startswith("backend 'cuda' is unavailable")
        assert no_cause and no_context, "no chained traceback"
    assert "Traceback" not in proc.stderr and "Warning" not in proc.stderr, proc.stderr


def test_gpu_check_tiny_under_simulator(tmp_path):
    out = tmp_path / "RESULTS_GPU.md"
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "gpu_check.py"), "--tiny", "--out", str(out)],
                          env=_env(True), cwd=ROOT, capture_output=True, text=True, timeout=300)
    if proc.returncode == 2 and "unavailable" in proc.stdout:
        pytest.skip(f"CUDA simulator unavailable: {proc.stdout.strip()}")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "card: CUDA simulator" in proc.stdout
    text = out.read_text()
    assert text.startswith("# CUDA backend")
    assert "| verdict | PASS | PASS |" in text
    assert "| nodes (nx×ny) | dtype | node-steps/s |" in text
    assert text.count("| float64 |") == 2 and text.count("| float32 |") == 2
    assert "copy bandwidth" in text


_PTX = r"""
import json, re, sys
import numpy as np
from numba import cuda, types
from dynfrac.kernels import cuda as kc
try:
    cuda.compile_ptx(lambda a: None, (types.float64[::1],), cc=(9, 0))
except Exception as exc:  # no NVVM/NVRTC libraries on this machine
    print(json.dumps({"skip": f"cannot compile PTX here ({type(exc).__name__}: {str(exc)[:160]})"}))
    sys.exit(0)
out = {}
for energy, degr, kin, dtype in (("neo-hookean", "kkl", "g_delta", "float64"), ("linear", "modified", "one", "float32")):
    en = kc.ENERGIES[energy]
    k1, k2, _ = kc._build(en.energy, en.stress, kc.DEGRADATIONS[degr].fn, kc.KINETICS[kin].fn, np.dtype(dtype),
                          kc.DEFAULT_BLOCK)
    st = types.float32 if dtype == "float32" else types.float64
    A3, A1 = types.Array(st, 3, "C"), types.Array(types.float64, 1, "C")
    I1, A2 = types.Array(types.int64, 1, "C"), types.Array(st, 2, "C")
    p1, _ = cuda.compile_ptx(k1.py_func, (A3, A3, A3, A1, A1, A1, I1, A2), cc=(9, 0))
    p2, _ = cuda.compile_ptx(k2.py_func, (A3, A1), cc=(9, 0))
    ncall = lambda ptx: len(re.findall(r"^\s*call\b", ptx, re.M))  # noqa: E731
    out[f"{energy}-{dtype}"] = [ncall(p1), ncall(p2), len(p1), len(p2)]
print(json.dumps(out))
"""


def test_kernels_compile_for_the_cuda_target():
    """Type inference and lowering for the real CUDA target (PTX only; needs libNVVM, not a GPU)."""
    proc = subprocess.run([sys.executable, "-c", _PTX], env=_env(False), cwd=ROOT, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-4000:]
    res = _last_json(proc.stdout)
    if "skip" in res:
        pytest.skip(res["skip"])
    for name, (calls1, calls2, n1, n2) in res.items():
        assert n1 > 0 and n2 > 0
        assert calls1 == 0 and calls2 == 0, f"{name}: the model's njit functions should be inlined into the kernels"
