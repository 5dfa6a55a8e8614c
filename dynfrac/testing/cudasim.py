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
