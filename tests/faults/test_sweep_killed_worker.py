"""``dynfrac sweep`` with a worker process killed (SIGKILL) in the middle of a point.

The sweep runs one point of the fault-test strip (setup.seed = 3: exactly the reference run's
configuration) on one local worker. Once the point has checkpointed a few times its worker is
killed; the pool breaks, is rebuilt, and the point resumes from its newest checkpoint. The sweep
must end with exit 0, the point finished and bit for bit equal to the uninterrupted ``dynfrac run``
of the same configuration. (Kept to one point and one worker: each worker process costs seconds.)
"""
import os
import re
import signal
import subprocess
import sys
import time

import pytest
from faultkit import STRIP, assert_same_results, count, env

from dynfrac.io import list_checkpoints

studies = pytest.importorskip("dynfrac.studies", reason="dynfrac.studies (dynfrac sweep) is not installed")


def test_sweep_survives_a_killed_worker(reference_run, tmp_path):
    f = tmp_path / "killed.toml"
    f.write_text(f'[sweep]\nname = "killed"\nbase = "{STRIP.as_posix()}"\n\n[axes]\n"setup.seed" = [3]\n')
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "dynfrac", "sweep", str(f), "--out", str(out), "--workers", "1"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env())
    t0, pid, victim = time.time(), None, None
    while pid is None:
        assert p.poll() is None, p.stderr.read()
        assert time.time() - t0 < 180, "point 0 never checkpointed"
        for d in (out / "points").glob("000-*") if (out / "points").is_dir() else ():
            ck = list_checkpoints(d / "checkpoints")
            pids = re.findall(r"\(pid (\d+),", (d / "log.txt").read_text()) if (d / "log.txt").exists() else []
            if pids and ck and ck[-1][0] >= 500:
                pid, victim = int(pids[-1]), d
        time.sleep(0.02)
    killed_at = list_checkpoints(victim / "checkpoints")[-1][0]
    os.kill(pid, signal.SIGKILL)
    err = p.communicate(timeout=240)[1]
    assert p.returncode == 0, err
    assert "Traceback" not in err
    assert "a worker process died; restarting the pool" in err, err
    assert killed_at < 2000, "the point finished before its worker was killed"
    log = (victim / "log.txt").read_text()
    assert re.search(r"resuming from ckpt_\d+\.npz", log), log  # continued, not restarted
    rows = studies.read_results_csv(out / "results.csv")
    assert [(r["status"], r["steps"]) for r in rows] == [("finished", "2000")]
    assert_same_results(reference_run, victim)
    count("kills survived", 1)
    count("kills survived: sweep worker", 1)
