"""kill -9 at random moments and inside every write window, resume each time: nothing is lost or changed.

Two run directories, side by side, are each driven through 5 SIGKILLs (a seeded plan:
$DYNFRAC_FAULT_SEED overrides the seed), each followed by ``dynfrac run --resume``:

- during start-up (import, relaxation, first outputs), at a random time;
- at random moments of the stepping loop (after a random number of rows plus a random delay),
  which land anywhere, writes included;
- inside the write windows, via the DYNFRAC_FAULT hook (dynfrac/testing/faults.py): a checkpoint
  complete under its temporary name but not renamed; the row of a tick written but its checkpoint
  not; a field snapshot written but not committed; half a time-series row; summary.json not renamed.

After every kill what is on disk must be a correct prefix of the uninterrupted run (every complete
row and committed snapshot equal to it, the newest checkpoint loadable), and the hook's window must
really have been hit. At the end the resumed run must equal the uninterrupted one bit for bit.
"""
import os
import random
import signal
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from faultkit import (STRIP, assert_no_traceback, assert_prefix_of, assert_same_results, complete_lines, count,
                     dynfrac, start)

from dynfrac.io import list_checkpoints

SEED = int(os.environ.get("DYNFRAC_FAULT_SEED", "20250614"))
ROW_EVERY = 100  # output.timeseries_every of strip.toml


def kill_plans(rng: random.Random) -> list[list[tuple[str, object]]]:
    """Two chains of 5 kills: ('startup', delay s), ('random', (rows, delay s)) or ('hook', DYNFRAC_FAULT)."""
    def mixed(hooks):
        events = [("hook", h) for h in hooks] + [("random", (rng.randint(1, 3), rng.uniform(0.0, 0.1)))]
        rng.shuffle(events)
        return events

    a = mixed([f"kill-during-checkpoint:{rng.randint(2, 3)}", f"kill-before-checkpoint:{rng.randint(2, 3)}",
               "kill-during-fields:1"])
    b = mixed([f"kill-during-checkpoint:{rng.randint(1, 3)}", "kill-during-fields:1",
               f"kill-during-timeseries:{rng.randint(2, 5)}"])
    return [[("startup", rng.uniform(0.3, 2.5))] + a, b + [("hook", "kill-during-summary:1")]]


def rows(run: Path) -> int:
    return max(0, len(complete_lines(run / "timeseries.csv")) - 1)


def newest_checkpoint_step(run: Path) -> int:
    ck = list_checkpoints(run / "checkpoints")
    return ck[-1][0] if ck else -1


def check_window(kind: str, spec, run: Path) -> None:
    """The hook's window was really hit (the files are in the state that window leaves)."""
    if kind != "hook":
        return
    name = spec.split(":")[0]
    if name == "kill-during-checkpoint":
        assert list((run / "checkpoints").glob(".ckpt_*.tmp")), "no checkpoint left under its temporary name"
    elif name == "kill-before-checkpoint":
        last_row = int(complete_lines(run / "timeseries.csv")[-1].split(b",")[0])
        assert last_row > newest_checkpoint_step(run), "the tick's checkpoint was written"
    elif name == "kill-during-fields":
        import zarr

        g = zarr.open_group(str(run / "fields.zarr"), mode="r", use_consolidated=False)
        assert g["phi"].shape[0] == g.attrs["dynfrac_snapshots"] + 1, "no uncommitted snapshot"
    elif name == "kill-during-timeseries":
        assert not (run / "timeseries.csv").read_bytes().endswith(b"\n"), "no partial row"
    elif name == "kill-during-summary":
        assert list(run.glob(".summary.json.*.tmp")) and not (run / "summary.json").exists()


def kill_chain(plan, run: Path, reference_run: Path) -> list[str]:
    """Start, kill as planned and resume, kill after kill; then resume to the end and compare."""
    survived = []
    for n, (kind, arg) in enumerate(plan):
        args = ("run", "--resume", run) if (run / "config.toml").exists() else ("run", STRIP, "--out", run)
        base = newest_checkpoint_step(run)
        p = start(*args, fault=arg if kind == "hook" else None)
        if kind == "startup":
            time.sleep(arg)
            p.send_signal(signal.SIGKILL)
        elif kind == "random":
            want, delay = base // ROW_EVERY + 1 + arg[0], arg[1]
            t0 = time.time()
            while rows(run) < want and p.poll() is None and time.time() - t0 < 120:
                time.sleep(0.01)
            time.sleep(delay)
            p.send_signal(signal.SIGKILL)
        _, err = p.communicate(timeout=180)
        assert p.returncode == -signal.SIGKILL, f"{run.name}: kill {n} ({kind} {arg}) did not happen: " \
                                                f"exit {p.returncode}\n{err}"
        assert "Traceback" not in err, err
        check_window(kind, arg, run)
        progress = assert_prefix_of(reference_run, run)
        assert progress >= base, "a kill lost a checkpoint that had been written"
        survived.append(arg.split(":")[0] if kind == "hook" else f"{kind} moment")
    r = dynfrac("run", "--resume", run)
    assert r.returncode == 0, r.stderr
    assert_no_traceback(r.stderr)
    assert_same_results(reference_run, run)
    assert not [p for p in run.rglob("*.tmp")], "temporary files left behind"
    return survived


def test_ten_kills_then_resume_is_bitwise_identical(reference_run, tmp_path):
    """Two independent chains of 5 kills, run side by side (they share nothing but the reference)."""
    plans = kill_plans(random.Random(SEED))
    with ThreadPoolExecutor(2) as pool:
        chains = [pool.submit(kill_chain, plan, tmp_path / f"run{n}", reference_run) for n, plan in enumerate(plans)]
        survived = [s for c in chains for s in c.result()]
    assert len(survived) == 10
    count("kills survived", len(survived))
    for s in survived:
        count(f"kills survived: {s}", 1)
