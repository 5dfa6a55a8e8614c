"""A static relaxation that does not converge stops the run: exit 3, one line, nothing half-written."""
import subprocess
import sys
from pathlib import Path

import pytest

from dynfrac.io import load_config
from dynfrac.setups.relax import RelaxationNotConverged
from dynfrac.simulation import Simulation

TINY = Path(__file__).parents[1] / "run" / "tiny.toml"


def test_unconverged_relaxation_exits_3_with_one_line(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "dynfrac", "run", str(TINY), "--out", str(out),
                        "--set", "setup.relax_max_iter=1"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 3, r.stderr
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("dynfrac: error:")]
    assert len(errors) == 1, r.stderr
    line = errors[0]
    assert "residual" in line and "tolerance" in line and "1e-08" in line
    assert "setup.relax_max_iter" in line and "setup.relax_tol" in line
    # nothing beyond what the run directory held before the relaxation: its configuration and versions
    written = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    assert written == ["config.toml", "version.json"], written
    assert not (out / "summary.json").exists() and not (out / "timeseries.csv").exists()


def test_unconverged_relaxation_raises_from_the_simulation():
    cfg = load_config(TINY, ["setup.relax_max_iter=1"])
    with pytest.raises(RelaxationNotConverged) as ei:
        Simulation(cfg, None, log=lambda m: None).run()
    rep = ei.value.report
    assert not rep.converged and rep.iterations == 1 and rep.residual > cfg.setup.relax_tol
    assert f"{rep.residual:.3e}" in str(ei.value) and "\n" not in str(ei.value)


def test_converged_relaxation_runs():
    cfg = load_config(TINY, ["run.max_steps=100"])
    summ = Simulation(cfg, None, log=lambda m: None).run()
    assert summ["relaxation"]["converged"] and summ["step"] == 100
    # the far field of this strip is stretched 18 %: c_R of that state (0.982), not the unstrained 0.9325
    from dynfrac.model.waves import far_field_speeds

    ref = far_field_speeds(cfg.model.energy, cfg.far_field_strain(), cfg.model.j_min)
    assert summ["c_R_prestretched"] == pytest.approx(ref["c_R_prestretched"], rel=1e-9)
    assert summ["c_R_prestretched"] > 0.975
    assert summ["c_s_prestretched"] == pytest.approx(1.0) and summ["wave_speeds"]["strain"] == pytest.approx(0.1835, abs=1e-3)
    assert summ["events"] == [] and summ["treadmill_capped"] == 0
