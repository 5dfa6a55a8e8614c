"""The command line's contracts (docs/cli.md), end to end through ``python -m dynfrac``.

- Run directory: a directory that holds a run is never modified by a command that will not run in it
  (every file hashed before and after); the same configuration without --resume exits 2 with
  "use --resume to continue, --force to start over"; a different one exits 2 naming the differing keys;
  --force moves the old run aside (nothing lost) and the new run is clean and complete; a non-empty
  directory that is not a run is refused, even with --force; --resume where there is no run exits 2.
- Progress: time-left from the stop rule that binds; Δt and the binding stability limit logged once.
- --version; a closed stdout pipe ends quietly; help for every argument; sweep --list-presets;
  analyze prints a ≤ 15-line summary, --json the full measurements.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import types
from pathlib import Path

import pytest

HERE = Path(__file__).parent
TINY = HERE.parent / "run" / "tiny.toml"
SHORT = ["--set", "run.max_steps=600"]  # the tiny strip, 600 steps: 7 rows, checkpoints at 300 and 600
REFRESH = "use --resume to continue, --force to start over"


def dynfrac(*args, timeout=900, **kw):
    """``python -m dynfrac ARGS`` in a subprocess (timeouts generous: the test machine may be loaded)."""
    return subprocess.run([sys.executable, "-m", "dynfrac", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, **kw)


def cli(capsys, *args):
    """``dynfrac ARGS`` in-process through the same entry point (``dynfrac.cli.main``): a refusal needs no
    subprocess. Returns an object with returncode, stdout, stderr."""
    from dynfrac.cli import main

    capsys.readouterr()
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return types.SimpleNamespace(returncode=rc, stdout=out, stderr=err)


def error_lines(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ln.startswith("dynfrac: error:")]


def tree(root: Path) -> dict:
    """Every entry under ``root`` (and ``root`` itself): files by sha256 of their bytes, directories, links."""
    out = {".": "dir"}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            rel = str(p.relative_to(root))
            if p.is_symlink():
                out[rel] = "link:" + os.readlink(p)
            elif p.is_dir():
                out[rel] = "dir"
            else:
                out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def siblings(path: Path) -> list[str]:
    return sorted(p.name for p in path.parent.iterdir() if p.name != path.name)


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("finished") / "run"
    r = dynfrac("run", TINY, "--out", out, *SHORT)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    # the chosen Δt and the binding stability limit: once, at the start
    steps = [ln for ln in r.stderr.splitlines() if ln.startswith("time step:")]
    assert len(steps) == 1, r.stderr
    assert "Δt = 0.0008 ξ/c_s (given)" in steps[0] and "binding stability limit: diffusion" in steps[0]
    return out


@pytest.fixture()
def run_copy(finished_run, tmp_path):
    return Path(shutil.copytree(finished_run, tmp_path / "run", symlinks=True))


# --------------------------------------------------------------------------- run directory
def test_same_configuration_without_resume_exits_2_and_changes_nothing(run_copy, capsys):
    before = tree(run_copy)
    # max_steps differs but is a stopping rule (not in the hash): the same run
    for extra in (SHORT, ["--set", "run.max_steps=900"]):
        r = cli(capsys, "run", TINY, "--out", run_copy, *extra)
        assert r.returncode == 2, r.stderr
        assert "Traceback" not in r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("dynfrac: error:"), r.stderr
        assert REFRESH in lines[0] and str(run_copy) in lines[0]
        assert tree(run_copy) == before
    assert siblings(run_copy) == []  # nothing moved aside, nothing created beside it


def test_different_configuration_exits_2_naming_the_keys(run_copy, capsys):
    before = tree(run_copy)
    r = cli(capsys, "run", TINY, "--out", run_copy, *SHORT, "--set", "model.beta=0.3", "--set", "damping.eta=0.1")
    assert r.returncode == 2, r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert line.startswith("dynfrac: error:") and "model.beta" in line and "damping.eta" in line
    assert "grid" not in line and "--force" in line
    assert tree(run_copy) == before and siblings(run_copy) == []


def test_resume_with_a_different_configuration_is_refused_before_writing(run_copy, capsys):
    """--resume: config.toml or the newest checkpoint differs -> exit 2 and version.json keeps its sessions."""
    before = tree(run_copy)
    r = cli(capsys, "run", "--resume", run_copy, "--set", "model.beta=0.3")
    assert r.returncode == 2 and "model.beta" in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert tree(run_copy) == before
    cfg = run_copy / "config.toml"
    cfg.write_text(cfg.read_text().replace("beta = 0.28", "beta = 0.3"))  # edited by hand
    before = tree(run_copy)
    r = cli(capsys, "run", "--resume", run_copy)
    assert r.returncode == 2, r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert "differs in: model.beta" in line and "--force" in line
    assert tree(run_copy) == before


def test_resume_with_another_time_step_is_refused_even_with_force(run_copy, capsys):
    """t = step · Δt: resuming a run at another Δt would put every later row at the wrong time (seen: a resumed
    run's speed came out −0.01 c_s), so --resume refuses it whatever --force says, before writing anything."""
    before = tree(run_copy)
    for extra in ([], ["--force"]):
        r = cli(capsys, "run", "--resume", run_copy, "--set", "time.dt=0.0004", *extra)
        assert r.returncode == 2, r.stderr
        (line,) = r.stderr.strip().splitlines()
        assert "time.dt" in line and "0.0008" in line and "0.0004" in line and "not even with --force" in line
        assert tree(run_copy) == before


def test_force_moves_the_old_run_aside_and_starts_clean(run_copy):
    (run_copy / "notes.txt").write_text("mine\n")  # something of the user's inside the old run
    before = tree(run_copy)
    old_summary = json.loads((run_copy / "summary.json").read_text())
    r = dynfrac("run", TINY, "--out", run_copy, *SHORT, "--set", "model.beta=0.3", "--force")
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    (aside,) = [p for p in run_copy.parent.iterdir() if p.name.startswith("run.old-")]
    moved = [ln for ln in r.stderr.splitlines() if "moved" in ln]
    assert len(moved) == 1 and str(aside) in moved[0] and "model.beta" in moved[0], r.stderr
    assert tree(aside) == before  # the old run, every byte of it
    # the new run: clean (nothing of the old one) and complete
    names = {p.name for p in run_copy.iterdir()}
    assert {"config.toml", "version.json", "timeseries.csv", "checkpoints", "fields.zarr", "figures",
            "summary.json"} <= names
    assert "notes.txt" not in names and not [n for n in names if n.startswith("config.replaced")]
    assert "beta = 0.3" in (run_copy / "config.toml").read_text()
    assert len(json.loads((run_copy / "version.json").read_text())["sessions"]) == 1
    summ = json.loads((run_copy / "summary.json").read_text())
    assert summ["status"] == "finished" and summ["step"] == 600
    assert summ["config_hash"] != old_summary["config_hash"]
    rows = (run_copy / "timeseries.csv").read_text().splitlines()
    assert len(rows) == 1 + 7 and rows[1].startswith("0,")  # a fresh series from step 0
    ck = sorted(p.name for p in (run_copy / "checkpoints").iterdir())
    assert ck and ck[-1] == "ckpt_000000000600.npz"


def test_a_directory_that_is_not_a_run_is_refused_untouched(tmp_path, capsys):
    d = tmp_path / "thesis"
    (d / "chapters").mkdir(parents=True)
    (d / "main.tex").write_text("\\documentclass{article}\n")
    (d / "chapters" / "one.tex").write_text("x\n")
    before = tree(d)
    for extra in ([], ["--force"]):
        r = cli(capsys, "run", TINY, "--out", d, *SHORT, *extra)
        assert r.returncode == 2, r.stderr
        (line,) = r.stderr.strip().splitlines()
        assert line.startswith("dynfrac: error:") and "not a dynfrac run directory" in line
        assert tree(d) == before and siblings(d) == []
    r = cli(capsys, "run", TINY, "--resume", d)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert tree(d) == before


def test_resume_where_there_is_no_run_exits_2(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    for target, cfg in ((tmp_path / "absent", ()), (empty, ()), (tmp_path / "absent", (TINY,)), (empty, (TINY,))):
        r = cli(capsys, "run", *cfg, "--resume", target)
        assert r.returncode == 2, r.stderr
        (line,) = r.stderr.strip().splitlines()
        assert line.startswith("dynfrac: error:") and "Traceback" not in r.stderr
    assert not (tmp_path / "absent").exists() and list(empty.iterdir()) == []


# --------------------------------------------------------------------------- progress line
class _Clock:
    def __init__(self):
        self.now = 1000.0

    def __call__(self):
        return self.now


def _ticks(monkeypatch, overrides, rows):
    """Drive the progress line of a Simulation (no run directory) through ``rows`` = [(Δwall, step, d/H)];
    returns the log lines and the bar's description after each row."""
    import dynfrac.simulation as simmod
    from dynfrac.io import load_config

    cfg = load_config(TINY, ["run.progress=true", *overrides])
    logged = []
    sim = simmod.Simulation(cfg, None, log=logged.append)
    clock = _Clock()
    monkeypatch.setattr(simmod._time, "perf_counter", clock)
    state = types.SimpleNamespace(step=0, extra={"x_tip": 10.0, "x_tip0": 10.0})
    bar = sim._progress(state)
    descs = []
    try:
        for dwall, step, d in rows:
            clock.now += dwall
            row = {"step": step, "t": sim.clock.at(step), "d_over_H": d, "v": 0.5, "y_tip": 0.0}
            sim._update_progress(bar, row, 100, dwall)
            descs.append((bar.desc, bar.n))
    finally:
        bar.close()
    return logged, descs


def test_progress_time_left_follows_the_binding_stop_rule(monkeypatch):
    # 100 steps per wall second; the crack 0.001 H per second: max_steps (3000) ends the run long before
    # max_distance (1.5): after step 1000, 20 s left by max_steps (not ~1500 s by the distance)
    rows = [(1.0, 100 * k, 0.001 * k) for k in range(1, 11)]
    logged, descs = _ticks(monkeypatch, [], rows)
    desc, n = descs[-1]
    assert "by max_steps" in desc and "<00:20 " in desc and "step 1000/3000" in desc, desc
    assert n == pytest.approx(1000 / 3000)
    (line,) = [ln for ln in logged if ln.startswith("time step:")]
    assert "Δt = 0.0008" in line and "binding stability limit: diffusion" in line and "29% of it" in line
    # a fast crack, no step limit: the distance binds (0.1 H/s, 1.5 - 1.0 left -> 5 s)
    rows = [(1.0, 100 * k, 0.1 * k) for k in range(1, 11)]
    _, descs = _ticks(monkeypatch, ["run.max_steps=1000000"], rows)
    assert "by distance" in descs[-1][0] and "<00:05 " in descs[-1][0], descs[-1][0]
    # max_time: t = 0.08 per second, 1.0 - 0.8 left -> 2.5 s (rounded to 2 or 3) before max_steps' 20 s
    _, descs = _ticks(monkeypatch, ["run.max_time=1.0"], rows[:10])
    assert "by max_time" in descs[-1][0], descs[-1][0]
    # wall-clock limit of 12 s, 10 s used: 2 s left
    rows = [(1.0, 100 * k, 0.001 * k) for k in range(1, 11)]
    _, descs = _ticks(monkeypatch, ["run.wall_clock_limit=12"], rows)
    assert "by wall_clock_limit" in descs[-1][0] and "<00:02 " in descs[-1][0], descs[-1][0]


# --------------------------------------------------------------------------- small commands
def test_version():
    import numba

    from dynfrac import __version__

    r = dynfrac("--version")
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert f"dynfrac {__version__}" in r.stdout and f"numba {numba.__version__}" in r.stdout


@pytest.mark.parametrize("command", ["config", "info"])
def test_a_closed_stdout_pipe_ends_quietly(command):
    # the reader goes away before dynfrac writes: its writes fail with EPIPE every time
    p = subprocess.Popen([sys.executable, "-m", "dynfrac", command], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()
    err = p.stderr.read().decode()
    assert p.wait(timeout=600) == 141, err
    assert err == "", err
    # and as a user types it
    r = subprocess.run(["sh", "-c", f"'{sys.executable}' -m dynfrac {command} | head -1"], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0 and "Traceback" not in r.stderr and r.stderr == "", r.stderr
    assert len(r.stdout.splitlines()) == 1


def test_every_argument_of_every_command_has_help():
    import argparse

    from dynfrac.cli import _parser

    p = _parser()
    missing = [a.dest for a in p._actions if not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction))
               and not a.help]
    (sub,) = [a for a in p._actions if isinstance(a, argparse._SubParsersAction)]
    helps = {c.dest: c.help for c in sub._choices_actions}
    assert {"run", "plot", "analyze", "sweep", "info", "config"} <= set(sub.choices)
    for name, sp in sub.choices.items():
        if not helps.get(name):
            missing.append(name)
        missing += [f"{name} {a.dest}" for a in sp._actions if not isinstance(a, argparse._HelpAction) and not a.help]
    assert not missing, missing


def test_backend_choices_are_the_registry():
    """The backend names are spelled once, in dynfrac.kernels.REGISTRY; --backend of run and sweep offer them."""
    import argparse

    from dynfrac.cli import _parser
    from dynfrac.kernels import BACKENDS, REGISTRY

    assert BACKENDS == tuple(REGISTRY) and set(BACKENDS) == {"cpu", "reference", "cuda"}
    (sub,) = [a for a in _parser()._actions if isinstance(a, argparse._SubParsersAction)]
    for command in ("run", "sweep"):
        (opt,) = [a for a in sub.choices[command]._actions if a.dest == "backend"]
        assert tuple(opt.choices) == BACKENDS


def test_sweep_list_presets():
    from dynfrac.studies.presets import list_presets, load_preset

    r = dynfrac("sweep", "--list-presets")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    names = list_presets()
    assert len(lines) == len(names) >= 1
    for name, line in zip(names, lines):
        spec = load_preset(name)
        assert line.split()[0] == name and f"{spec.n_points} points" in line
        assert " ".join(str(spec.preset["summary"]).split()) in line


def test_analyze_prints_a_short_summary_and_json_on_request(run_copy, capsys):
    r = cli(capsys, "analyze", run_copy)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert 8 <= len(lines) <= 15, r.stdout
    text = r.stdout
    for what in ("state: straight", "v_max = ", "v_split = ", "λ = ", "A = ", "half-angle", "Γ0 = ", "ℓ "):
        assert what in text, (what, text)
    summ = json.loads((run_copy / "summary.json").read_text())
    an = summ["analysis"]
    for label, value in (("v_max", an["tip_series"]["v_max"]), ("v_end", an["tip_series"]["v_end"])):
        assert f"{label} = {'–' if value is None else format(value, '.3f')} c_s" in text, (label, text)
    assert f"at step {summ['step']}," in text and f"ℓ (nonlinear length): {an['ell']:.3g} ξ" in text
    assert "–" in text  # unmeasured values (v_split, λ, A of a straight crack) print as a dash, not None/nan
    assert "None" not in text and "nan" not in text
    r = cli(capsys, "analyze", run_copy, "--json")
    assert r.returncode == 0, r.stderr
    an = json.loads(r.stdout)
    assert an["state"] == "straight" and "path" in an and "eps_yy" in an and len(r.stdout.splitlines()) > 15
