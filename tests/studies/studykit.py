"""Shared pieces of the sweep tests: a tiny strip (61 × 31 nodes, NumPy reference backend: no kernel
compilation in the worker processes) and a helper that writes a sweep file around it."""
import subprocess
import sys
from pathlib import Path

TINY_BASE = """
[base]
grid.height = 6.0
grid.width = 12.0
damping.left_width = 2.0
damping.right_width = 1.0
damping.behind_tip = 4.0
run.max_steps = {max_steps}
time.dt = 8e-4
time.phi_substeps = 1
run.backend = "reference"
output.timeseries_every = 100
output.fields_every = 0
output.figures = false
"""


def write_sweep(path: Path, axes: str, *, mode: str = "grid", base_extra: str = "", name: str = "tiny",
                extra: str = "", max_steps: int = 200) -> Path:
    """A sweep file at ``path``: the tiny base (plus ``base_extra`` lines) and the ``axes`` table body."""
    path = Path(path)
    path.write_text(f'[sweep]\nname = "{name}"\nmode = "{mode}"\n{TINY_BASE.format(max_steps=max_steps)}{base_extra}\n{extra}\n[axes]\n{axes}\n',
                    encoding="utf-8")
    return path


def dynfrac_cli(*args, timeout=300, cwd=None):
    return subprocess.run([sys.executable, "-m", "dynfrac", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd)

