"""Configuration: defaults, every kind of bad input, overrides, TOML round trip, hash, diff."""
from __future__ import annotations

import math
import tomllib

import pytest

from dynfrac.io import (
    HASH_EXCLUDED_KEYS,
    SECTIONS,
    Config,
    ConfigError,
    config_from_dict,
    config_from_toml,
    config_hash,
    config_to_toml,
    describe_config,
    diff_configs,
    load_config,
    parse_override,
    with_overrides,
)


def _write(tmp_path, text, name="run.toml"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


# --------------------------------------------------------------------------- defaults
def test_defaults_are_the_documented_small_strip():
    c = Config()
    assert (c.grid.height, c.grid.width, c.grid.spacing) == (40.0, 80.0, 0.2)
    assert c.grid.shape == (201, 401)
    assert c.model.energy == "neo-hookean" and c.model.degradation == "kkl" and c.model.kinetic == "g_delta"
    assert c.model.e_c == 0.1 and c.model.gamma0 is None and c.model.g_delta == 1e-2
    assert c.loading.w_over_gamma0 == 2.0 and c.loading.delta_y is None
    # time.dt = "auto": 0.44 × the (strained) light-mass limit of g_δ = 1e-2 for the neo-Hookean energy,
    # 3 φ sub-steps of ≤ 2.5e-3 (validation/time_step.md); 9.3 × the paper's 8e-4
    rep = c.time_step_report()
    assert rep["rule"] == "auto" and rep["chosen_by"] == "light_mass" and rep["light_mass"] < rep["elastic"]
    assert rep["fraction_of_mechanical"] == pytest.approx(0.44) and rep["auto_fraction"] == 0.44
    assert c.time.dt == pytest.approx(0.44 * rep["light_mass"], rel=1e-12)
    assert c.time.dt == pytest.approx(7.432e-3, rel=1e-3) and c.time.phi_substeps == 3 and c.time.dt / 3 <= 2.5e-3
    # the element mass, and the nodal mass below g_δ = 1e-2 (whose branches blew up at 0.5 ×), keep 0.4 ×
    # (validation/time_step.md, validation/element_mass.md)
    for extra in (["model.mass=element"], ["model.g_delta=1e-3"]):
        e = config_from_dict({}, extra).time_step_report()
        assert e["auto_fraction"] == 0.4 and e["fraction_of_mechanical"] == pytest.approx(0.4), extra
    # the modified set with the neo-Hookean energy ran away at 0.44 × (validation/time_step.md, session 10);
    # with the linear energy (ℓ = 0) it keeps 0.8 ×
    m = config_from_dict({}, ["model.degradation=modified"]).time_step_report()
    assert m["auto_fraction"] == 0.3 and m["fraction_of_mechanical"] == pytest.approx(0.3)
    m = config_from_dict({}, ["model.degradation=modified", "model.energy=linear"]).time_step_report()
    assert m["auto_fraction"] == 0.8
    assert c.setup.kind == "strip" and c.setup.crack_length == 40.0 and c.setup.treadmill is True
    assert c.run.backend == "cpu" and c.run.dtype == "float64" and c.run.max_steps is None
    assert c.output.fields_every == "auto" and c.output.keep_checkpoints == 2
    # "auto": the expected run (1.5 H at 0.8 c_s = 75 ξ/c_s) / 20, two significant digits
    assert c.expected_run_time() == pytest.approx(75.0) and c.fields_interval() == 3.8
    assert load_config(None, ["run.max_time=40.0"]).fields_interval() == 2.0
    assert load_config(None, ["run.max_time=1e-3"]).fields_interval() == pytest.approx(100 * c.time.dt)  # ≥ a tick
    assert load_config(None, ["output.fields_every=7"]).fields_interval() == 7.0
    assert config_hash(load_config(None, ["run.max_time=40.0"])) == config_hash(c)  # extendable: "auto" is hashed
    p = c.model_params()
    assert math.isclose(p.Gamma0, 0.2866, rel_tol=1e-3)
    p.check_time_step(c.time.dt, c.grid.spacing, phi_substeps=c.time.phi_substeps)  # must not raise
    assert 0.0 < c.delta_y() < 0.5 * c.grid.height


def test_none_empty_file_and_empty_dict_all_give_defaults(tmp_path):
    assert load_config(None) == Config()
    assert load_config(_write(tmp_path, "")) == Config()
    assert Config.model_validate({}) == Config()
    assert config_from_dict({"grid": {}}) == Config()


def test_centered_resolves_its_own_defaults():
    c = config_from_dict({"setup": {"kind": "centered"}})
    assert c.setup.treadmill is False
    assert c.setup.crack_length == pytest.approx(0.1 * c.grid.width)


def test_gamma0_instead_of_e_c_and_delta_y_instead_of_load():
    c = config_from_dict({"model": {"gamma0": 0.5}, "loading": {"delta_y": 0.7}})
    assert c.model.e_c is None and c.model.gamma0 == 0.5
    assert math.isclose(c.model_params().Gamma0, 0.5, rel_tol=1e-12)
    assert c.loading.w_over_gamma0 is None and c.delta_y() == 0.7


def test_int_accepted_for_float_but_stored_as_float():
    c = config_from_dict({"grid": {"height": 40, "width": 80}})
    assert isinstance(c.grid.height, float) and c.grid.height == 40.0


# --------------------------------------------------------------------------- bad input
BAD = [
    # (toml text, key, substring of the problem)
    ("[grid]\nfoo = 1\n", "grid.foo", "unknown key"),
    ("[foo]\na = 1\n", "foo", "unknown section"),
    ("bar = 1\n", "bar", "unknown section"),
    ("model = 3\n", "model", "must be a table"),
    ("[grid]\nspacing = '0.2'\n", "grid.spacing", "must be a number > 0 and ≤ 5, got '0.2'"),
    ("[model]\nbeta = true\n", "model.beta", "must be a number"),
    ("[output]\ntimeseries_every = 5.0\n", "output.timeseries_every", "must be an integer ≥ 1, got 5.0"),
    ("[run]\nthreads = true\n", "run.threads", "must be an integer ≥ 0, got true"),
    ("[run]\nprogress = 1\n", "run.progress", "must be true or false"),
    ("[grid]\nspacing = -1\n", "grid.spacing", "must be > 0 and ≤ 5, got -1"),
    ("[grid]\nspacing = inf\n", "grid.spacing", "must be finite"),
    ("[model]\nbeta = nan\n", "model.beta", "must be finite"),
    ("[model]\nj_min = 1.0\n", "model.j_min", "must be > 0 and < 1, got 1.0"),
    ("[damping]\neta = 21\n", "damping.eta", "≤ 20"),
    ("[model]\nenergy = 'hooke'\n", "model.energy", "one of 'linear', 'neo-hookean'"),
    ("[run]\nbackend = 'gpu'\n", "run.backend", "one of 'cpu', 'reference', 'cuda'"),
    ("[model]\ne_c = 0.1\ngamma0 = 0.3\n", "model.e_c", "not both"),
    ("[loading]\nw_over_gamma0 = 2.0\ndelta_y = 0.5\n", "loading.delta_y", "not both"),
    ("[time]\ndt = 0.05\n", "time.dt", "unstable"),
    ("[time]\ndt = 0.01\nphi_substeps = 1\n", "time.dt", "phi_substeps"),
    ("[model]\nkinetic = 'g'\n", "time.dt", "light-mass"),  # vanishing mass at the default dt
    ("[grid]\nheight = 40.1\n", "grid.height", "whole multiple of grid.spacing"),
    ("[grid]\nwidth = 0.2\n", "grid.width", "at least 3 nodes"),
    ("[setup]\ncrack_length = 80.0\n", "setup.crack_length", "< grid.width"),
    ("[setup]\nkind = 'centered'\ncrack_length = 50.0\n", "setup.crack_length", "< grid.width/2"),
    ("[setup]\nkind = 'centered'\ntreadmill = true\n", "setup.treadmill", "only the strip"),
    ("[setup]\ncrack_width = 20.0\n", "setup.crack_width", "grid.height/2"),
    ("[damping]\nleft_width = 50.0\nright_width = 40.0\n", "damping.right_width", "< grid.width"),
    ("[setup]\nseed = -1\n", "setup.seed", "≥ 0"),
    ("[output]\nkeep_checkpoints = 0\n", "output.keep_checkpoints", "≥ 1"),
    ("[model]\ne_c = [0.1]\n", "model.e_c", "must be a number"),
]


@pytest.mark.parametrize("text,key,needle", BAD)
def test_bad_input_names_the_key_in_one_line(tmp_path, text, key, needle):
    p = _write(tmp_path, text)
    with pytest.raises(ConfigError) as ei:
        load_config(p)
    err = ei.value
    msg = str(err)
    assert err.key == key
    assert msg.startswith(f"{key}: ")
    assert needle in msg
    assert "\n" not in msg and len(msg) < 400


def test_exact_message_for_out_of_range():
    with pytest.raises(ConfigError) as ei:
        config_from_dict({"grid": {"spacing": -1}})
    assert str(ei.value) == "grid.spacing: must be > 0 and ≤ 5, got -1"


def test_unknown_key_message_lists_allowed_keys():
    with pytest.raises(ConfigError) as ei:
        config_from_dict({"grid": {"hieght": 40.0}})
    assert "height, width, spacing" in str(ei.value)


def test_several_errors_are_counted_on_one_line():
    with pytest.raises(ConfigError) as ei:
        config_from_dict({"grid": {"spacing": "x", "height": -1}, "run": {"foo": 1}})
    assert len(ei.value.errors) == 3
    assert "2 more" in str(ei.value) and "\n" not in str(ei.value)


def test_plain_dict_paths_raise_config_error_too():
    with pytest.raises(ConfigError):
        Config.model_validate({"grid": {"spacing": 0}})
    with pytest.raises(ConfigError):
        Config(grid={"spacing": 0})
    with pytest.raises(ConfigError) as ei:
        Config.model_validate([1, 2])
    assert ei.value.key == "config"


def test_unreadable_file_names_the_file(tmp_path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(ConfigError) as ei:
        load_config(missing)
    assert ei.value.key == str(missing) and "cannot read" in str(ei.value)
    with pytest.raises(ConfigError) as ei:
        load_config(tmp_path)  # a directory
    assert ei.value.key == str(tmp_path) and "\n" not in str(ei.value)


def test_non_utf8_file(tmp_path):
    p = tmp_path / "bin.toml"
    p.write_bytes(b"[grid]\nheight = \xff\xfe\n")
    with pytest.raises(ConfigError) as ei:
        load_config(p)
    assert ei.value.key == str(p) and "UTF-8" in str(ei.value)


def test_toml_syntax_error_names_file_and_line(tmp_path):
    p = _write(tmp_path, "[grid]\nheight = 40.0\nwidth = = 3\n")
    with pytest.raises(ConfigError) as ei:
        load_config(p)
    msg = str(ei.value)
    assert ei.value.key == str(p) and "TOML syntax error" in msg and "line 3" in msg and "\n" not in msg


# --------------------------------------------------------------------------- overrides
@pytest.mark.parametrize(
    "text,expected",
    [
        ("model.beta=2.8", ("model", "beta", 2.8)),
        ("model.beta = 2.8", ("model", "beta", 2.8)),
        ("run.max_steps=10", ("run", "max_steps", 10)),
        ("run.backend=cuda", ("run", "backend", "cuda")),
        ('run.backend="cuda"', ("run", "backend", "cuda")),
        ("run.progress=false", ("run", "progress", False)),
        ("time.dt=1e-4", ("time", "dt", 1e-4)),
        ("setup.kind=centered", ("setup", "kind", "centered")),
        ("grid.spacing=0.1=x", ("grid", "spacing", "0.1=x")),
        ("model.beta=1\nx = 2", ("model", "beta", "1\nx = 2")),  # no key injection
    ],
)
def test_parse_override(text, expected):
    got = parse_override(text)
    assert got == expected and type(got[2]) is type(expected[2])


@pytest.mark.parametrize(
    "override,key",
    [
        ("grid.spacing", "override"),
        ("spacing=1", "spacing"),
        ("a.b.c=1", "a.b.c"),
        ("foo.bar=1", "foo"),
        ("grid.foo=1", "grid.foo"),
        ("grid.spacing=abc", "grid.spacing"),
        ("grid.spacing=.5", "grid.spacing"),  # not TOML: a string, rejected as such
        ("run.max_steps=1.5", "run.max_steps"),
        ("model.beta=1\nx = 2", "model.beta"),
    ],
)
def test_bad_override(override, key):
    with pytest.raises(ConfigError) as ei:
        load_config(None, [override])
    assert ei.value.key == key and "\n" not in str(ei.value)


def test_overrides_win_over_file_and_replace_exclusive_partner(tmp_path):
    p = _write(tmp_path, "[model]\ne_c = 0.2\nbeta = 1.0\n[loading]\ndelta_y = 0.5\n")
    c = load_config(p, ["model.beta=2.8", "model.gamma0=0.4", "loading.w_over_gamma0=1.5", "run.backend=reference"])
    assert c.model.beta == 2.8 and c.model.gamma0 == 0.4 and c.model.e_c is None
    assert c.loading.w_over_gamma0 == 1.5 and c.loading.delta_y is None
    assert c.run.backend == "reference"
    # a later override wins over an earlier one
    assert load_config(None, ["model.beta=1.0", "model.beta=2.0"]).model.beta == 2.0


def test_with_overrides_re_resolves_dependent_defaults():
    c = with_overrides(Config(), ["grid.width=100.0"])
    assert c.setup.crack_length == 50.0
    c2 = with_overrides(c, {"run.max_steps": 7, "model.gamma0": 0.3})
    assert c2.run.max_steps == 7 and c2.model.gamma0 == 0.3 and c2.model.e_c is None
    assert c2.grid.width == 100.0
    with pytest.raises(ConfigError):
        with_overrides(c, {"run.max_steps": 0})


# --------------------------------------------------------------------------- round trip, hash, diff
ROUND_TRIP = [
    {},
    {"model": {"gamma0": 0.3, "degradation": "modified", "energy": "linear"}, "loading": {"delta_y": 0.61}},
    {"setup": {"kind": "centered", "noise": 0.0, "seed": 12345678901234}, "run": {"dtype": "float32"}},
    {"run": {"max_steps": 1000, "max_time": 12.5, "wall_clock_limit": 3.5, "backend": "cuda"},
     "time": {"dt": 1.0 / 3.0 * 1e-3}, "model": {"beta": 0.1 + 0.2}},
]


@pytest.mark.parametrize("doc", ROUND_TRIP)
def test_toml_round_trip(tmp_path, doc):
    c = config_from_dict(doc)
    text = config_to_toml(c)
    tomllib.loads(text)  # valid TOML
    p = _write(tmp_path, text)
    c2 = load_config(p)
    assert c2 == c
    assert config_hash(c2) == config_hash(c)
    assert diff_configs(c, c2) == []
    assert config_to_toml(c2) == text


def test_hash_is_stable_and_ignores_only_the_excluded_keys():
    h = config_hash(Config())
    assert h == config_hash(Config()) == config_hash(load_config(None))
    assert len(h) == 64 and int(h, 16) >= 0
    # explicit defaults hash like implicit ones
    assert config_hash(config_from_dict({"setup": {"crack_length": 40.0}, "model": {"e_c": 0.1}})) == h
    for ov in ("run.progress=false", "run.threads=3", "run.wall_clock_limit=10.0", "output.figures=false",
               "run.max_steps=5", "run.max_distance=3.0", "output.keep_checkpoints=5"):
        assert config_hash(load_config(None, [ov])) == h, ov
    for ov in ("model.beta=2.8", "run.dtype=float32", "run.backend=reference", "setup.seed=1",
               "output.timeseries_every=10", "time.dt=4e-4", "setup.noise=0.0"):
        assert config_hash(load_config(None, [ov])) != h, ov
    assert {"run.progress", "run.wall_clock_limit", "run.threads", "output.figures"} <= HASH_EXCLUDED_KEYS


def test_diff_configs_lists_dotted_keys():
    a = Config()
    b = load_config(None, ["model.beta=2.8", "run.threads=2", "grid.width=100.0"])
    assert diff_configs(a, b) == ["model.beta", "grid.width", "setup.crack_length", "run.threads"]
    assert diff_configs(a, b, hashed_only=True) == ["model.beta", "grid.width", "setup.crack_length"]
    assert diff_configs(a, a) == []


def test_describe_config_covers_every_key():
    text = describe_config()
    for section, model in SECTIONS.items():
        for key in model.model_fields:
            assert f"`{section}.{key}`" in text
    assert text.startswith("| key | type | default | allowed | units | meaning |")
    assert "| `grid.spacing` | float | 0.2 | > 0 and ≤ 5 | ξ |" in text


def test_config_is_frozen():
    c = Config()
    with pytest.raises(Exception):
        c.grid.spacing = 0.1  # type: ignore[misc]
    assert c.grid.spacing == 0.2


def test_config_from_toml_string():
    c = config_from_toml("[model]\nbeta = 2.8\n", ["run.threads=2"])
    assert c.model.beta == 2.8 and c.run.threads == 2
    with pytest.raises(ConfigError) as ei:
        config_from_toml("[model\n", source="inline")
    assert ei.value.key == "inline"


def test_errors_and_configs_survive_pickling():
    """Sweeps ship configurations and their errors between processes."""
    import pickle

    c = load_config(None, ["model.beta=2.8", "grid.width=100.0"])
    c2 = pickle.loads(pickle.dumps(c))
    assert c2 == c and config_hash(c2) == config_hash(c)
    assert with_overrides(c2, ["run.threads=1"]).setup.crack_length == 50.0
    try:
        config_from_dict({"grid": {"spacing": "x", "height": -1}})
    except ConfigError as e:
        e2 = pickle.loads(pickle.dumps(e))
        assert str(e2) == str(e) and e2.key == e.key and e2.errors == e.errors
    else:  # pragma: no cover
        raise AssertionError("expected ConfigError")


def test_the_documented_reference_table_is_the_generated_one():
    """README (or docs/) carries `dynfrac config`'s table: every generated row, verbatim, and no stale row."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    docs = [root / "README.md", *sorted((root / "docs").glob("*.md"))]
    header = "| key | type | default | allowed | units | meaning |"
    holders = [p for p in docs if p.is_file() and header in p.read_text(encoding="utf-8")]
    assert holders, "no configuration reference table in README.md or docs/*.md"
    text = holders[0].read_text(encoding="utf-8")
    generated = [ln for ln in describe_config().splitlines() if ln.startswith("| `")]
    documented = [ln for ln in text.splitlines() if ln.startswith("| `") and ln.split("|")[1].strip(" `").count(".") == 1
                  and ln.split("|")[1].strip(" `").split(".")[0] in SECTIONS]
    missing = [ln[:60] for ln in generated if ln not in text]
    stale = [ln[:60] for ln in documented if ln not in generated]
    assert not missing and not stale, f"regenerate the table with `dynfrac config`: missing {missing}, stale {stale}"
