"""Fixtures of the fault tests: the uninterrupted reference run everything is compared with."""
import pytest

from faultkit import FIGURES, STRIP, assert_no_traceback, dynfrac


@pytest.fixture(scope="session")
def reference_run(tmp_path_factory):
    """The fault-test strip run once without interruption."""
    out = tmp_path_factory.mktemp("reference") / "run"
    r = dynfrac("run", STRIP, "--out", out)
    assert r.returncode == 0, r.stderr
    assert_no_traceback(r.stderr)
    return out


def pytest_terminal_summary(terminalreporter):
    if FIGURES:
        terminalreporter.section("reliability figures (tests/faults)")
        for k in ("kills survived", "corrupted checkpoints detected", "full disks survived",
                  "non-finite stops", "bad inputs tried", "runs compared bitwise with the uninterrupted run",
                  "results lost"):
            terminalreporter.write_line(f"{k}: {FIGURES.get(k, 0)}")
        for k, v in sorted(FIGURES.items()):
            if ":" in k:
                terminalreporter.write_line(f"  {k}: {v}")
