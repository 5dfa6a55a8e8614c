"""Test-session setup.

Numba's on-disk cache is redirected to a fresh per-session directory. The kernels
that take the physics as first-class function arguments (kernels.pointwise._map_*,
kernels.cpu._pass_*) are declared ``cache=True``, but their cache key contains the
dispatcher's identity, so a new process never hits it; each process appends an entry
to the shared index in dynfrac/kernels/__pycache__, and once enough stale entries pile
up, saving the index raises ``ReferenceError: underlying object has vanished`` on the
first compile. A per-session cache keeps the test suite independent of that state.
"""
import os
import tempfile

if "DYNFRAC_TEST_KEEP_NUMBA_CACHE" not in os.environ:
    _cache = tempfile.TemporaryDirectory(prefix="dynfrac-numba-cache-")
    os.environ["NUMBA_CACHE_DIR"] = _cache.name
    import numba.core.config

    numba.core.config.reload_config()
