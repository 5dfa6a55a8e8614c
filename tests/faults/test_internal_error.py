"""A failure after a completed step (a diagnostic or an output stage raising) stops the run with exit 3 and one
line naming the error, the step and the time, checkpoints the state of that step, and ``--resume`` then ends bit
for bit equal to the uninterrupted run: nothing computed before the failure is lost. (Before, such an exception
escaped the run loop as a traceback and the work since the last periodic checkpoint was lost: the session-8
H = 300ξ run lost 6 minutes that way.)"""
import re

import pytest

from faultkit import STRIP, assert_no_traceback, assert_same_results, count, dynfrac

from dynfrac.io import list_checkpoints

LINE = re.compile(r"^run stopped: RuntimeError after step (\d+), t = ([0-9.e+-]+): injected fault after step \1 "
                  r"\(the state of step \1 is checkpointed: --resume continues from it\)$", re.M)


@pytest.mark.parametrize("at,step", [(1250, 1300), (1350, 1400)])  # 1400: a field snapshot is due there too
def test_an_error_after_a_step_keeps_that_step_and_resumes_bitwise(reference_run, tmp_path, at, step):
    run = tmp_path / "run"
    r = dynfrac("run", STRIP, "--out", run, fault=f"raise-after-step:{at}")
    assert r.returncode == 3, r.stderr
    assert_no_traceback(r.stderr)
    m = LINE.search(r.stderr)
    assert m and int(m.group(1)) == step, r.stderr
    assert step in [c[0] for c in list_checkpoints(run / "checkpoints")]  # the failing tick's state, kept
    r = dynfrac("run", "--resume", run)
    assert r.returncode == 0, r.stderr
    assert_no_traceback(r.stderr)
    assert_same_results(reference_run, run)
    count("internal errors survived", 1)
