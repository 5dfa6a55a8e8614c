"""Property: any TOML-ish document gives either a valid Config or a one-line ConfigError — nothing else."""
from __future__ import annotations

import datetime as dt
import os

import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dynfrac.io import SECTIONS, Config, ConfigError, config_from_dict, config_from_toml, config_hash, config_to_toml

VALID_KEYS = sorted({k for m in SECTIONS.values() for k in m.model_fields})
WORDS = ["neo-hookean", "linear", "kkl", "modified", "g", "one", "g_delta", "strip", "centered", "cpu",
         "reference", "cuda", "float64", "float32", "", "0.2", "true"]

keys = st.one_of(st.sampled_from(VALID_KEYS), st.text(min_size=1, max_size=8))
section_names = st.one_of(st.sampled_from(list(SECTIONS)), st.text(min_size=1, max_size=8))

toml_scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.integers(min_value=0, max_value=30_000),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=1e-6, max_value=200.0),
    st.sampled_from([0.0, 1e-3, 0.1, 0.2, 0.28, 0.9, 1.0, 2.0, 8e-4, 40.0, 80.0, 1e308, 5e-324]),
    st.sampled_from(WORDS),
    st.text(max_size=10),
    st.datetimes(min_value=dt.datetime(1970, 1, 1), max_value=dt.datetime(2100, 1, 1)),
    st.dates(),
)
toml_values = st.recursive(
    toml_scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=3), st.dictionaries(keys, inner, max_size=3)),
    max_leaves=6,
)
tables = st.dictionaries(keys, toml_values, max_size=6)
documents = st.dictionaries(section_names, st.one_of(tables, toml_values), max_size=8)
py_documents = st.dictionaries(
    st.one_of(section_names, st.integers(), st.none()),
    st.one_of(st.dictionaries(keys, st.one_of(toml_values, st.none(), st.tuples(st.integers())), max_size=6),
              st.none(), toml_values),
    max_size=8,
)

SETTINGS = settings(max_examples=int(os.environ.get("DYNFRAC_HYPOTHESIS_EXAMPLES", "150")), deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _check(make):
    try:
        cfg = make()
    except ConfigError as e:
        msg = str(e)
        assert e.key and msg.startswith(e.key + ": ")
        assert "\n" not in msg and "\r" not in msg
        return None
    assert isinstance(cfg, Config)
    # a valid result is self-consistent: it round-trips and is hashable
    again = config_from_toml(config_to_toml(cfg))
    assert again == cfg and config_hash(again) == config_hash(cfg)
    return cfg


@SETTINGS
@given(documents)
def test_toml_documents_give_config_or_config_error(doc):
    text = tomli_w.dumps(doc)
    _check(lambda: config_from_toml(text))


@SETTINGS
@given(py_documents)
def test_python_dicts_give_config_or_config_error(doc):
    _check(lambda: config_from_dict(doc))
    _check(lambda: Config.model_validate(doc))


@SETTINGS
@given(st.lists(st.tuples(section_names, keys, st.text(max_size=12)), max_size=4))
def test_overrides_give_config_or_config_error(items):
    overrides = [f"{s}.{k}={v}" for s, k, v in items]
    _check(lambda: config_from_dict({}, overrides))


@SETTINGS
@given(st.fixed_dictionaries({
    s: st.fixed_dictionaries({}, optional={k: toml_scalars for k in m.model_fields}) for s, m in SECTIONS.items()
}))
def test_documents_of_valid_keys_only(doc):
    """Only real keys with random values: exercises the cross-field checks much more often."""
    _check(lambda: config_from_dict(doc))


FLAT_KEYS = [(s, k) for s, m in SECTIONS.items() for k in m.model_fields]


def _plausible(section: str, key: str):
    """Values of the key's own type (in and out of range), sometimes anything at all."""
    info = SECTIONS[section].model_fields[key]
    default = info.default
    ann = str(info.annotation)
    if "Literal" in ann or key in ("energy", "degradation", "kinetic"):
        own = st.sampled_from(WORDS)
    elif "bool" in ann:
        own = st.booleans()
    elif "int" in ann:
        own = st.integers(min_value=-2, max_value=50_000)
    else:
        ref = default if isinstance(default, float) and default > 0 else 1.0
        own = st.one_of(st.floats(min_value=ref / 4, max_value=ref * 4), st.floats(min_value=-1.0, max_value=1e4))
    return st.one_of(own, own, own, toml_scalars)


mutation = st.sampled_from(FLAT_KEYS).flatmap(lambda sk: st.tuples(st.just(sk), _plausible(*sk)))


@SETTINGS
@given(st.lists(mutation, max_size=3))
def test_small_mutations_of_the_default(changes):
    """A few keys of the default changed at random: mostly valid configs, plus targeted errors."""
    doc: dict = {}
    for (s, k), v in changes:
        doc.setdefault(s, {})[k] = v
    cfg = _check(lambda: config_from_dict(doc))
    if cfg is not None:
        for (s, k), v in changes:
            got = getattr(getattr(cfg, s), k)
            # what was given survives (unless a later change to the same key replaced it)
            last = [vv for (ss, kk), vv in changes if (ss, kk) == (s, k)][-1]
            assert got == last or (isinstance(last, int) and got == float(last))
