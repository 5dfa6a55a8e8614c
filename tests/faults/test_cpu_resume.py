"""The fused CPU backend resumes bit for bit too, also on another thread count.

The other fault tests run the NumPy reference backend (no kernel compilation per process). This
one runs the ``cpu`` backend in-process (one compilation): an uninterrupted run against a run
stopped half-way and resumed by a new Simulation — a new stepper, as after a kill — with a
different number of numba threads (so a different number of row blocks: 3 with 2 threads, 2 with 1
on this 51-row strip). The treadmill shifts the frame and the damping profile follows the tip
between ticks, so state kept inside a stepper across ticks would show here.

Marked slow (not in the default run): compiling the fused kernels costs ~30 s of CPU, more than a
third of the rest of the suite. Run it with ``pytest -m slow tests/faults``.
"""
import numba
import pytest
from faultkit import STRIP, assert_same_results

from dynfrac.io import load_config
from dynfrac.kernels.cpu import default_blocks
from dynfrac.simulation import Simulation

CPU = ["run.backend=cpu", "grid.spacing=0.2"]  # 51 × 101 nodes: enough rows for several blocks


@pytest.mark.slow
def test_cpu_resume_on_another_thread_count_is_bitwise_identical(tmp_path):
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 numba threads to compare thread counts")
    quiet = dict(log=lambda m: None)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(2)
        assert default_blocks(51) == 3
        Simulation(load_config(STRIP, CPU), tmp_path / "ref", **quiet).run()
        Simulation(load_config(STRIP, CPU + ["run.max_steps=1100"]), tmp_path / "run", **quiet).run()
        numba.set_num_threads(1)
        assert default_blocks(51) == 2
        s = Simulation(load_config(STRIP, CPU), tmp_path / "run", resume=True, **quiet).run()
    finally:
        numba.set_num_threads(before)
    assert s["status"] == "finished" and s["steps_this_session"] == 900
    assert_same_results(tmp_path / "ref", tmp_path / "run")
