"""Bad input at the command line: ``dynfrac run FILE --out D`` either accepts the configuration or
exits 2 with exactly one stderr line naming the key — never a traceback, and D is never created.

In-process, through ``dynfrac.cli.main`` itself (argument handling, loading, overrides, the error
line), with the step that would create D and run (``cli._execute``) replaced by a recorder:

- hypothesis: arbitrary TOML documents (random nesting, unicode keys, huge integers, NaN/inf,
  dates, arrays, tables where values belong), arbitrary text and bytes as the file, and arbitrary
  ``--set`` overrides;
- exhaustively: every known key given each value of a wrong type, and each extreme number.

Then a handful of the same through a real ``python -m dynfrac`` subprocess.
"""
from __future__ import annotations

import atexit
import contextlib
import datetime as dt
import io
import math
import os
import shutil
import tempfile
import typing
from pathlib import Path
from unittest import mock

import pytest
import tomli_w
from faultkit import STRIP, count, dynfrac, env, finish, start
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dynfrac.cli as cli
from dynfrac.io import SECTIONS, Config, load_config

EXAMPLES = int(os.environ.get("DYNFRAC_FAULT_EXAMPLES", "300"))
KNOWN = [(s, k) for s, m in SECTIONS.items() for k in m.model_fields]
TMP = Path(tempfile.mkdtemp(prefix="dynfrac-fault-inputs-"))
atexit.register(shutil.rmtree, TMP, True)


def key_text(key) -> str:
    """How a key is printed in the error line: as is if printable, else its repr."""
    key = str(key)
    return key if key and key.isprintable() and key == key.strip() else repr(key)


def run_cli(content: bytes | None, overrides=()) -> tuple[int, str, object, Path, Path]:
    """``dynfrac run FILE --set ... --out D`` in-process: (exit status, stderr, the Config passed on
    to the run or None, D, FILE)."""
    fd, name = tempfile.mkstemp(suffix=".toml", dir=TMP)
    os.close(fd)
    cfg_file = Path(name)
    cfg_file.write_bytes(content if content is not None else b"")
    out = TMP / (cfg_file.stem + "-out")
    argv = ["run", str(cfg_file), "--out", str(out)]
    for o in overrides:
        argv += ["--set", o]
    seen = []

    def execute(cfg, out_, resume=False, force=False):
        seen.append(cfg)
        return 0

    err = io.StringIO()
    with mock.patch.object(cli, "_execute", execute), contextlib.redirect_stderr(err):
        rc = cli.main(argv)
    cfg_file.unlink()
    count("bad inputs tried", 1)
    return rc, err.getvalue(), (seen[0] if seen else None), out, cfg_file


def check(rc, err, cfg, out, cfg_file, names: set[str]) -> None:
    """Accepted (a Config went on) or exit 2 with one line ``dynfrac: error: NAME: …``, NAME in names."""
    assert not out.exists(), "the run directory was created"
    assert "Traceback" not in err
    if rc == 0:
        assert isinstance(cfg, Config) and err == ""
        count("bad inputs tried: of them valid", 1)
        return
    assert rc == 2 and cfg is None, (rc, err)
    lines = err.splitlines()
    assert len(lines) == 1 and err.endswith("\n"), err
    assert any(lines[0].startswith(f"dynfrac: error: {n}: ") for n in names | {str(cfg_file)}), (lines[0], names)


def names_in(doc) -> set[str]:
    """What an error line may name: every known section and key, plus what the document holds."""
    names = {"config", *SECTIONS, *(f"{s}.{k}" for s, k in KNOWN)}
    if isinstance(doc, dict):
        for s, t in doc.items():
            names.add(key_text(s))
            if isinstance(t, dict):
                names.update(key_text(f"{s}.{k}") for k in t)
    return names


# --------------------------------------------------------------------------- strategies
WORDS = ["neo-hookean", "linear", "kkl", "modified", "g", "one", "g_delta", "strip", "centered", "cpu",
         "reference", "cuda", "float64", "float32", "", "true", "0.2", "NaN", "1e999"]
keys = st.one_of(st.sampled_from(sorted({k for _, k in KNOWN})), st.text(min_size=1, max_size=12),
                 st.text(alphabet=st.characters(codec="utf-8", categories=["L", "M", "S", "Z", "C"]), min_size=1,
                         max_size=6))
sections = st.one_of(st.sampled_from(list(SECTIONS)), keys)
scalars = st.one_of(
    st.booleans(),
    st.integers(),  # arbitrary size: huge integers
    st.integers(min_value=-3, max_value=30_000),
    st.floats(),  # NaN, ±inf, subnormals, ±1e308
    st.floats(min_value=1e-6, max_value=200.0),
    st.sampled_from([0.0, -0.0, 8e-4, 0.2, 1.0, 2.0, 40.0, 1e308, -1e308, 5e-324, math.inf, -math.inf, math.nan]),
    st.sampled_from(WORDS),
    st.text(max_size=12),
    st.datetimes(min_value=dt.datetime(1, 1, 1), max_value=dt.datetime(9999, 1, 1)),
    st.dates(),
    st.times(),
)
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                       st.dictionaries(keys, inner, max_size=3)), max_leaves=8)
documents = st.dictionaries(sections, st.one_of(st.dictionaries(keys, values, max_size=6), values), max_size=8)
known_documents = st.fixed_dictionaries(
    {}, optional={s: st.fixed_dictionaries({}, optional={k: scalars for k in m.model_fields})
                  for s, m in SECTIONS.items()})
SETTINGS = settings(max_examples=EXAMPLES, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


@SETTINGS
@given(st.one_of(documents, known_documents))
def test_arbitrary_documents(doc):
    check(*run_cli(tomli_w.dumps(doc).encode()), names_in(doc))


@settings(SETTINGS, max_examples=max(1, EXAMPLES // 3))
@given(st.one_of(st.text(max_size=200), st.binary(max_size=200),
                 st.lists(st.sampled_from(["[model]", "[grid", "beta = ", "= 1", '"', "'''", "[[run]]", "\x00",
                                           "a.b.c = 1", "[model.x.y]", "\ufeff", "é = 1", "inf", "nan", "\n",
                                           "1979-05-27T07:32:00Z", "[run]\nbackend = 3", "spacing = 1e999"]),
                          max_size=12).map("".join)))
def test_arbitrary_text_and_bytes(content):
    data = content.encode("utf-8", "surrogatepass") if isinstance(content, str) else content
    rc, err, cfg, out, cfg_file = run_cli(data)
    try:
        import tomllib

        doc = tomllib.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError):
        doc = None
    check(rc, err, cfg, out, cfg_file, names_in(doc))


@settings(SETTINGS, max_examples=max(1, EXAMPLES // 3))
@given(st.lists(st.tuples(sections, keys, st.one_of(st.text(max_size=16), scalars.map(str))), min_size=1, max_size=4))
def test_arbitrary_overrides(items):
    overrides = [f"{s}.{k}={v}" for s, k, v in items]
    names = names_in({s: {k: 0} for s, k, _ in items})
    for o in overrides:  # the error names the left-hand side, or its section, as written (stripped)
        lhs = o.split("=", 1)[0].strip()
        names |= {key_text(lhs), key_text(lhs.split(".")[0]), "override"}
    check(*run_cli(b"", overrides), names)


# --------------------------------------------------------------------------- every key, every wrong type
DATE = dt.datetime(2020, 1, 1, 12, 0)
WRONG = {
    float: ["0.5", True, [1.0], {"a": 1.0}, DATE, math.nan, math.inf, -math.inf],
    int: ["5", True, 1.5, [1], {"a": 1}, DATE, math.nan, math.inf],
    bool: ["true", 1, 0.0, [True], {"a": True}, DATE],
    str: [1, 1.5, True, ["cpu"], {"a": "b"}, DATE, "no-such-choice"],
}
EXTREME = [1e308, -1e308, 5e-324, 2**63 - 1, -(2**63), 10**30, 0, -1]


def base_type(section, key):
    ann = SECTIONS[section].model_fields[key].annotation
    args = [a for a in typing.get_args(ann) if a is not type(None)]
    if typing.get_origin(ann) is typing.Literal:
        return str
    return args[0] if args and typing.get_origin(ann) is not None else ann


@pytest.mark.parametrize("section,key", KNOWN, ids=[f"{s}.{k}" for s, k in KNOWN])
def test_every_known_key_with_every_wrong_type(section, key):
    """A wrong type is refused naming exactly that key; an extreme number is accepted or refused on
    one line naming a known key (the cross-field checks may name the other key of a pair)."""
    for value in WRONG[base_type(section, key)]:
        rc, err, cfg, out, cfg_file = run_cli(tomli_w.dumps({section: {key: value}}).encode())
        check(rc, err, cfg, out, cfg_file, {f"{section}.{key}"})
        assert rc == 2, (section, key, value)
    if base_type(section, key) in (int, float):
        for value in EXTREME:
            check(*run_cli(tomli_w.dumps({section: {key: value}}).encode()), names_in({}))
    # an unknown key beside it, and an unknown section
    check(*run_cli(tomli_w.dumps({section: {key + "_x": 1}}).encode()), {f"{section}.{key}_x"})


def test_valid_documents_reach_the_run_with_what_was_written():
    rc, err, cfg, out, _ = run_cli(b"[model]\nbeta = 0.5\n[run]\nmax_steps = 7\n", ["grid.width=60.0"])
    assert rc == 0 and cfg.model.beta == 0.5 and cfg.run.max_steps == 7 and cfg.grid.width == 60.0
    assert cfg == load_config(None, ["model.beta=0.5", "run.max_steps=7", "grid.width=60.0"])


# --------------------------------------------------------------------------- real subprocesses
CLI_CASES = [  # (file content, extra arguments, text the one error line must contain)
    (b"[model]\nbeta = nan\n", [], "model.beta: must be finite"),
    ("[grid]\n\"h\u00f6he \u2713\" = 1\n".encode(), [], "grid.h\u00f6he \u2713: unknown key"),
    (b"[grid]\nspacing = -1e308\n", [], "grid.spacing:"),
    (b"\xff\xfe[model]\n", [], "not UTF-8"),
    (b"[model.a.b.c]\nx = 1\n", [], "model.a: unknown key"),
    (b"[run]\n", ["--set", "run.max_steps=1.5"], "run.max_steps: must be an integer"),
    (b"[setup]\nseed = 99999999999999999999999999999\nkind = 'spiral'\n", [], "setup.kind:"),
]


def test_real_cli_bad_inputs(tmp_path):
    import subprocess
    import sys

    procs = []
    for n, (content, extra, _) in enumerate(CLI_CASES):
        f = tmp_path / f"bad{n}.toml"
        f.write_bytes(content)
        procs.append(subprocess.Popen([sys.executable, "-m", "dynfrac", "run", str(f), "--out",
                                       str(tmp_path / f"out{n}"), *extra], stdout=subprocess.PIPE,
                                      stderr=subprocess.PIPE, text=True, env=env()))
    for n, ((_, _, expect), p) in enumerate(zip(CLI_CASES, procs)):
        out, err = p.communicate(timeout=120)
        assert p.returncode == 2, err
        assert "Traceback" not in err and out == ""
        (line,) = err.splitlines()
        assert line.startswith("dynfrac: error: ") and expect in line, line
        assert not (tmp_path / f"out{n}").exists()
    r = dynfrac("run", tmp_path, "--out", tmp_path / "outdir")  # a directory as the configuration
    assert r.returncode == 2 and len(r.stderr.splitlines()) == 1 and str(tmp_path) in r.stderr
    assert not (tmp_path / "outdir").exists()
    count("bad inputs tried", len(CLI_CASES) + 1)
    count("bad inputs tried: real subprocesses", len(CLI_CASES) + 1)


# --------------------------------------------------------------------------- valid but extreme: really run
EXTREME_RUNS = [  # (override, exit status): valid configurations at the edge of their ranges, 200 steps
    ("output.fields_every=5e-324", 0),  # t/fields_every overflowed: OverflowError traceback, fixed
]


def _extreme_run(tmp_path, override, name="run"):
    return start("run", STRIP, "--out", tmp_path / name, "--set", "run.max_steps=200", "--set", override)


def test_valid_extreme_configurations_run_without_a_traceback(tmp_path):
    procs = [_extreme_run(tmp_path, o, f"run{n}") for n, (o, _) in enumerate(EXTREME_RUNS)]
    for (override, status), (rc, err) in zip(EXTREME_RUNS, finish(procs)):
        assert rc == status and "Traceback" not in err, (override, err)
    count("bad inputs tried", len(EXTREME_RUNS))
    count("bad inputs tried: real runs of extreme valid values", len(EXTREME_RUNS))


def test_a_vanishing_load_runs_without_a_traceback(tmp_path):
    ((rc, err),) = finish([_extreme_run(tmp_path, "loading.delta_y=5e-324")])
    assert "Traceback" not in err and rc in (0, 2), err


def test_override_that_starts_with_a_dash():
    """``--set -.backend=`` (found by test_arbitrary_overrides): argparse took the value for an option and
    printed its usage; now the configuration's one-line error names the override, exit 2."""
    rc, err, cfg, out, cfg_file = run_cli(b"", ["-.backend="])
    assert rc == 2 and cfg is None and err.count("\n") == 1 and "-.backend=" in err, err
