"""Helpers for tests that run a check in a fresh interpreter, with or without numba-cuda's CPU simulator (the
simulator must be chosen by NUMBA_ENABLE_CUDASIM=1 before ``numba.cuda`` is first imported). Test machinery only:
nothing in the package's run path imports this module."""
from __future__ import annotations

import json
import os


def subprocess_env(sim: bool) -> dict:
    """The current environment with NUMBA_ENABLE_CUDASIM set to 1 (``sim``) or removed."""
    env = dict(os.environ)
    env.pop("NUMBA_ENABLE_CUDASIM", None)
    if sim:
        env["NUMBA_ENABLE_CUDASIM"] = "1"
    env.setdefault("PYTHONWARNINGS", "ignore::DeprecationWarning")
    return env


def last_json(stdout: str):
    """The last line of ``stdout`` that starts with '{', parsed; AssertionError when there is none."""
    for line in reversed(stdout.strip().splitlines()):
        if line.startswith("{"):
            return json.loads(line)
    raise AssertionError(f"no JSON in output:\n{stdout}")


def run_script(script: str, arg: str, root, sim: bool = True, timeout: float = 600) -> dict:
    """Run ``python -c script arg`` in ``root`` (with the simulator when ``sim``) and return its last JSON line;
    ``pytest.skip`` with the script's reason when it reports {"skip": ...}."""
    import subprocess
    import sys

    import pytest

    proc = subprocess.run([sys.executable, "-c", script, arg], check=False, env=subprocess_env(sim), cwd=root,
                          capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stderr[-4000:]
    res = last_json(proc.stdout)
    if "skip" in res:
        pytest.skip(res["skip"])
    return res


def assert_matches_reference(r: dict, cid: str, tol: float, steps: int, dtype: str) -> None:
    """The checks of one simulator case against the reference backend, as reported by the scripts of
    ``tests/kernels/test_cuda_sim.py`` and ``test_cuda_element_sim.py`` (``r``: that case's result)."""
    assert r["step"][0] == r["step"][1] == 7 + steps
    assert r["in_place"], "step() must write into the state's own arrays"
    assert set(r["dtype"]) == {dtype}
    for k, (rel, moved) in r["fields"].items():
        assert rel <= tol, f"{cid}: {k} differs by {rel:.3e} (relative to max |reference|)"
    assert max(moved for _, moved in r["fields"].values()) > 1e-6, "the state did not evolve"
    got, ref = r["dissipated"]
    assert ref > 0.125, "no dissipation accumulated"
    assert abs(got - ref) <= max(tol, 1e-12) * abs(ref)
