"""The cpu kernels are compiled once per machine: a second process loads them from the on-disk cache."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

from dynfrac.kernels.cache import _source, kernel_module

CHILD = textwrap.dedent("""
    import json, time
    t0 = time.perf_counter()
    from dynfrac.kernels import Grid, State, make_stepper
    from dynfrac.kernels.cache import cache_stats
    from dynfrac.model import ModelParameters
    p = ModelParameters(energy="linear", degradation="modified")
    g = Grid(nx=24, ny=20, spacing=0.2)
    s = State.zeros(g)
    st = make_stepper("cpu", p, g, dt=8e-4, phi_substeps=2)
    s.phi[9:11, :8] = 0.0  # a damaged band, so the φ sub-step kernels run too
    st.step(s, 3)
    print(json.dumps({"stats": cache_stats(st.kernels), "wall": time.perf_counter() - t0,
                      "file": st.kernels.__file__}))
""")


def _child(env):
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_second_process_loads_the_kernels_from_the_cache(tmp_path):
    env = dict(os.environ, DYNFRAC_CACHE_DIR=str(tmp_path))
    cold = _child(env)
    warm = _child(env)
    assert cold["file"] == warm["file"] and cold["file"].startswith(str(tmp_path))
    used = [k for k in ("_sweep", "_finish") if k in cold["stats"]]
    assert set(used) == {"_sweep", "_finish"}
    for k in used:
        assert cold["stats"][k][1] >= 1  # compiled (a miss) in the first process
        assert warm["stats"][k] == [1, 0] or warm["stats"][k] == (1, 0), (k, warm["stats"][k])  # loaded, not compiled


def test_generated_module_binds_the_physics_and_changes_with_it(tmp_path, monkeypatch):
    a = _source("cpu_kernels", "linear", "modified", "g_delta")
    b = _source("cpu_kernels", "neo-hookean", "kkl", "g_delta")
    assert "_ENERGIES['linear'].energy" in a and "_DEGRADATIONS['modified'].fn" in a
    assert "_ENERGIES['neo-hookean'].energy" in b and a != b
    assert "_OPTS = dict(cache=True, " in a and "from dynfrac.kernels.common import" in a
    monkeypatch.setenv("DYNFRAC_CACHE_DIR", str(tmp_path))
    m1 = kernel_module("cpu_kernels", energy="linear", degradation="modified", kinetic="g_delta")
    m2 = kernel_module("cpu_kernels", energy="linear", degradation="kkl", kinetic="g_delta")
    assert m1 is not m2 and m1.__file__ != m2.__file__
    assert m1 is kernel_module("cpu_kernels", energy="linear", degradation="modified", kinetic="g_delta")


def test_a_process_never_rereads_a_template_it_has_loaded(monkeypatch):
    """A running process keeps the kernels it loaded: once ``kernel_module`` has returned a module, a later
    call does not read the template again (a package replaced beside a running run once handed it a kernel of
    another signature, and the run died)."""
    from dynfrac.kernels import cache

    m = kernel_module("observe_kernels", energy="linear", degradation="modified", kinetic="g_delta")

    def reread(*a, **k):
        raise AssertionError("template read again")

    monkeypatch.setattr(cache, "_source", reread)
    assert kernel_module("observe_kernels", energy="linear", degradation="modified", kinetic="g_delta") is m
