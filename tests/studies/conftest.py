"""Fixtures of the sweep tests (helpers in studykit.py)."""
from pathlib import Path

import pytest

from studykit import write_sweep


@pytest.fixture
def sweep_file(tmp_path):
    """make(axes, filename=…, **write_sweep options) → a tiny sweep file in tmp_path."""

    def make(axes: str, **kw) -> Path:
        return write_sweep(tmp_path / kw.pop("filename", "tiny.toml"), axes, **kw)

    return make
