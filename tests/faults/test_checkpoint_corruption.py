"""Corrupted checkpoints are detected, reported and skipped; a changed configuration is refused.

- In-process, 300 seeded random corruptions (truncation, flipped bytes, zeroed ranges, garbage
  appended) of a real checkpoint: reading either raises CheckpointError or returns exactly the
  original data — never a silently different state.
- End to end, on copies of the finished reference run (checkpoints at steps 1900 and 2000): the
  newest checkpoint with one bit flipped, or both checkpoints damaged (truncated, flipped) →
  ``dynfrac run --resume`` names each damaged file on one stderr line, quarantines it as
  ``*.corrupt``, resumes from the previous good one (or from the beginning) and ends bit for bit
  equal to the uninterrupted run.
- Resuming with changed hashed keys exits 2 listing them, changing nothing; ``--force`` goes on.
"""
import random
import shutil

import pytest
from faultkit import assert_no_traceback, assert_same_results, count, dynfrac, error_lines, finish, start

from dynfrac.io import CheckpointError, list_checkpoints, load_latest_checkpoint, read_checkpoint

SEED = 7


def corrupt(data: bytes, rng: random.Random) -> tuple[str, bytes]:
    kind = rng.choice(["truncate", "flip", "flip3", "zero", "append"])
    n = len(data)
    b = bytearray(data)
    if kind == "truncate":
        return kind, data[: rng.randrange(0, n)]
    if kind in ("flip", "flip3"):
        for _ in range(1 if kind == "flip" else 3):
            i = rng.randrange(n)
            b[i] ^= 1 << rng.randrange(8)
        return kind, bytes(b)
    if kind == "zero":
        i = rng.randrange(n)
        j = min(n, i + rng.randint(1, 4096))
        b[i:j] = bytes(j - i)
        return kind, bytes(b) if b != data else bytes(b[:-1])
    return kind, data + bytes(rng.randrange(256) for _ in range(rng.randint(1, 64)))


def test_random_corruptions_are_detected_or_harmless(reference_run, tmp_path):
    path = list_checkpoints(reference_run / "checkpoints")[-1][1]
    data = path.read_bytes()
    good, good_meta = read_checkpoint(path)
    rng = random.Random(SEED)
    detected = 0
    kinds, harmless = {}, {}
    bad = tmp_path / path.name
    for _ in range(300):
        kind, damaged = corrupt(data, rng)
        assert damaged != data
        bad.write_bytes(damaged)
        try:
            state, meta = read_checkpoint(bad)
        except CheckpointError:
            detected += 1
            kinds[kind] = kinds.get(kind, 0) + 1
            continue
        # not detected: then it must be exactly the same checkpoint (e.g. a byte in zip padding)
        for k, a in good.arrays().items():
            assert a.tobytes() == getattr(state, k).tobytes(), (kind, k)
        assert meta == good_meta and state.step == good.step and state.dissipated == good.dissipated
        harmless[kind] = harmless.get(kind, 0) + 1
    # every byte of the file but a few zip header fields matters; trailing garbage is ignored by zip
    assert sum(v for k, v in harmless.items() if k != "append") <= 3, harmless
    assert kinds.get("truncate", 0) > 40 and kinds.get("flip", 0) > 40, kinds
    count("corrupted checkpoints detected", detected)
    count("corrupted checkpoints detected: in-process random corruptions", detected)
    count("corruptions that changed nothing (read back bit-exact)", sum(harmless.values()))


def test_load_latest_skips_and_quarantines_a_damaged_newest(reference_run, tmp_path):
    ck = shutil.copytree(reference_run / "checkpoints", tmp_path / "ck")
    newest = list_checkpoints(ck)[-1][1]
    newest.write_bytes(newest.read_bytes()[:-100])
    with pytest.warns(UserWarning, match="skipped unusable checkpoint"):
        loaded = load_latest_checkpoint(ck)
    assert loaded.state.step == 1900 and newest.with_name(newest.name + ".corrupt").exists()
    assert any("ckpt_000000002000.npz: skipped unusable checkpoint" in m for m in loaded.report)
    count("corrupted checkpoints detected", 1)


def _damage(path, how):
    data = bytearray(path.read_bytes())
    if how == "truncate":
        path.write_bytes(bytes(data[: len(data) // 2]))
    else:  # one bit in the middle of the array payload
        data[len(data) // 2] ^= 0x10
        path.write_bytes(bytes(data))


def test_resume_skips_damaged_checkpoints_and_ends_bitwise_identical(reference_run, tmp_path):
    # (truncation alone is the same path as a flipped bit; both kinds are in the in-process test)
    cases = {"newest bit flipped": ["flip"], "both damaged": ["truncate", "flip"]}
    runs, procs = {}, []
    for name, hows in cases.items():
        run = shutil.copytree(reference_run, tmp_path / name.replace(" ", "_"))
        ck = [p for _, p in reversed(list_checkpoints(run / "checkpoints"))]
        for p, how in zip(ck, hows):
            _damage(p, how)
        runs[name] = run
        procs.append(start("run", "--resume", run))
    for (name, hows), (rc, err) in zip(cases.items(), finish(procs)):
        run = runs[name]
        assert rc == 0, err
        assert_no_traceback(err)
        skipped = [ln for ln in err.splitlines() if "skipped unusable checkpoint" in ln]
        assert len(skipped) == len(hows), err
        assert all(ln.startswith("checkpoint: ckpt_") and "renamed to" in ln for ln in skipped), err
        if len(hows) == 1:
            assert "resuming from ckpt_000000001900.npz (step 1900)" in err, err
        else:
            assert "no usable checkpoint: starting from the beginning" in err, err
        assert len(list((run / "checkpoints").glob("*.corrupt"))) == len(hows)
        assert_same_results(reference_run, run)
        count("corrupted checkpoints detected", len(hows))
        count("corrupted checkpoints detected: end to end (resume)", len(hows))


def test_resume_with_a_changed_configuration_is_refused_unless_forced(reference_run, tmp_path):
    run = shutil.copytree(reference_run, tmp_path / "run")
    before = {p.name: p.read_bytes() for p in (run / "checkpoints").iterdir()}
    ts_before = (run / "timeseries.csv").read_bytes()
    # 1. --set on the command line: the run directory's config.toml differs
    r = dynfrac("run", "--resume", run, "--set", "model.beta=0.3", "--set", "damping.eta=0.1")
    assert r.returncode == 2, r.stderr
    assert_no_traceback(r.stderr)
    (line,) = error_lines(r.stderr)
    assert "model.beta" in line and "damping.eta" in line and "--force" in line
    # 2. config.toml edited by hand: the checkpoint's stored configuration differs
    cfg = run / "config.toml"
    cfg.write_text(cfg.read_text().replace("beta = 0.28", "beta = 0.3"))
    r = dynfrac("run", "--resume", run)
    assert r.returncode == 2, r.stderr
    assert_no_traceback(r.stderr)
    (line,) = error_lines(r.stderr)
    assert "differs in: model.beta" in line and "--force" in line
    # nothing of the run was touched by the refusals
    assert {p.name: p.read_bytes() for p in (run / "checkpoints").iterdir()} == before
    assert (run / "timeseries.csv").read_bytes() == ts_before
    # 3. --force resumes anyway and says so
    r = dynfrac("run", "--resume", run, "--force", "--set", "run.max_steps=2100")
    assert r.returncode == 0, r.stderr
    assert "configuration differs (model.beta); resuming anyway (force)" in r.stderr
    assert list_checkpoints(run / "checkpoints")[-1][0] == 2100
    count("changed configurations refused", 2)
