"""docs/tutorial.ipynb runs top to bottom (its code cells, in order, in a fresh interpreter) on a tiny grid."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

NB = Path(__file__).parents[1] / "docs" / "tutorial.ipynb"


def test_tutorial_notebook_runs(tmp_path):
    nb = json.loads(NB.read_text(encoding="utf-8"))
    code = [("".join(c["source"])) for c in nb["cells"] if c["cell_type"] == "code"]
    assert len(code) >= 6
    script = tmp_path / "tutorial.py"
    script.write_text("\n\n".join(code) + "\nprint('TUTORIAL-DONE')\n", encoding="utf-8")
    env = dict(os.environ, DYNFRAC_TUTORIAL_SIZE="0.25", DYNFRAC_TUTORIAL_DIR=str(tmp_path / "work"),
               DYNFRAC_TUTORIAL_STEPS="300")
    out = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True, timeout=900,
                         cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "TUTORIAL-DONE" in out.stdout
    assert (tmp_path / "work" / "tutorial.png").stat().st_size > 1000
    assert (tmp_path / "work" / "strip" / "summary.json").is_file()
    assert "finished" in out.stdout
