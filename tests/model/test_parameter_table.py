"""One table for the model parameters: the configuration's [model] section and ModelParameters take their
defaults and bounds from ``dynfrac.model.parameters.MODEL_PARAMETERS``, a configuration becomes
ModelParameters through ``ModelParameters.from_config`` only, and the registry entries are resolved once."""
from __future__ import annotations

import dataclasses
import math
import pickle
import typing
from types import SimpleNamespace

import annotated_types
import pytest

from dynfrac.config import EXCLUSIVE_KEYS, Config, ConfigError, ModelSection
from dynfrac.config.sections import _registry
from dynfrac.model import DEGRADATIONS, ENERGIES, KINETICS, MODEL_PARAMETERS, ModelParameters, ParameterError
from dynfrac.model.parameters import DEFAULT_E_C, Physics

NUMERIC = [s for s in MODEL_PARAMETERS.values() if s.choices is None]
CHOICES = [s for s in MODEL_PARAMETERS.values() if s.choices is not None]


def _bounds(info) -> dict[str, float]:
    kinds = {annotated_types.Gt: "gt", annotated_types.Ge: "ge", annotated_types.Lt: "lt", annotated_types.Le: "le"}
    return {kinds[type(m)]: getattr(m, kinds[type(m)]) for m in info.metadata if type(m) in kinds}


def test_every_model_section_field_is_the_tables_entry():
    fields = ModelSection.model_fields
    assert tuple(fields) == tuple(MODEL_PARAMETERS)  # same keys, in the table's (document) order
    for name, spec in MODEL_PARAMETERS.items():
        info = fields[name]
        assert info.default == spec.default and type(info.default) is type(spec.default), name
        assert info.description == spec.doc, name
        extra = info.json_schema_extra or {}
        assert extra.get("units") == spec.unit and extra.get("default_text") == spec.default_text, name
        assert _bounds(info) == spec.constraints(), name
        optional = type(None) in typing.get_args(info.annotation)
        assert optional == (spec.default is None), name
        if spec.choices is not None:
            assert _registry(name) == sorted(spec.choices), name
    assert {k: v for k, v in EXCLUSIVE_KEYS.items() if k[0] == "model"} == {
        ("model", s.name): s.exclusive_with for s in MODEL_PARAMETERS.values() if s.exclusive_with}


def test_model_parameters_defaults_are_the_tables():
    init = {f.name: f for f in dataclasses.fields(ModelParameters) if f.init}
    assert set(init) == set(MODEL_PARAMETERS)
    for name, spec in MODEL_PARAMETERS.items():
        assert init[name].default == spec.default, name
    # both resolve a missing e_c/gamma0 the same way, so the default configuration is the default parameters
    assert Config().model.e_c == ModelParameters().e_c == DEFAULT_E_C
    assert Config().model_params() == ModelParameters()


def test_from_config_is_the_door_and_reads_the_tables_keys():
    for doc in ({}, {"model": {"gamma0": 0.3, "degradation": "modified"}},
                {"model": {"energy": "linear", "kinetic": "one", "beta": 2.8, "j_min": 0.3, "g_delta": 0.05}}):
        cfg = Config.model_validate(doc)
        assert cfg.model_params() == ModelParameters.from_config(cfg.model)
        kwargs = {name: getattr(cfg.model, name) for name in MODEL_PARAMETERS}
        assert ModelParameters.from_config(SimpleNamespace(**kwargs)) == ModelParameters(**kwargs)


def _outside(spec) -> list[float]:
    lo = spec.lo if spec.lo_open else spec.lo - 1.0
    hi = spec.hi if spec.hi_open else spec.hi + 1.0
    return [lo, hi, float("nan")]


def _config_range(spec) -> str:
    lo = f"> {spec.lo:g}" if spec.lo_open else f"≥ {spec.lo:g}"
    hi = f"< {spec.hi:g}" if spec.hi_open else f"≤ {spec.hi:g}"
    return f"{lo} and {hi}"


@pytest.mark.parametrize("spec", NUMERIC, ids=lambda s: s.name)
def test_an_out_of_range_value_is_refused_by_both_doors_with_the_tables_range(spec):
    """The configuration and ModelParameters refuse the same values, each in its own (unchanged) wording,
    both naming the key and quoting the table's bounds."""
    optional = " (or omitted)" if spec.default is None else ""
    for v in _outside(spec):
        with pytest.raises(ConfigError) as cfg_err:
            Config.model_validate({"model": {spec.name: v}})
        with pytest.raises(ParameterError) as par_err:
            ModelParameters(**{spec.name: v})
        assert cfg_err.value.key == par_err.value.field == spec.key
        if math.isnan(v):
            expected = f"must be finite, a number {_config_range(spec)}{optional}, got nan"
            assert str(cfg_err.value) == f"{spec.key}: {expected}"
        else:
            assert str(cfg_err.value) == f"{spec.key}: must be {_config_range(spec)}, got {v!r}"
        assert str(par_err.value) == f"{spec.key}: must be in {spec.interval()}, got {v}"
    inside = spec.default if spec.default is not None else 0.5 * (spec.lo + spec.hi)
    assert spec.contains(inside)
    Config.model_validate({"model": {spec.name: inside}})
    ModelParameters(**{spec.name: inside})


def test_the_messages_are_the_documented_ones():
    e_c = MODEL_PARAMETERS["e_c"]
    with pytest.raises(ConfigError) as info:
        Config.model_validate({"model": {"e_c": -1}})
    assert str(info.value) == "model.e_c: must be > 0 and ≤ 10, got -1"
    with pytest.raises(ParameterError) as info:
        ModelParameters(e_c=-1)
    assert str(info.value) == "model.e_c: must be in (0, 10], got -1"
    assert e_c.interval() == "(0, 10]" and MODEL_PARAMETERS["g_delta"].interval() == "[0, 1000]"
    assert MODEL_PARAMETERS["j_min"].interval() == "(0, 1)" and MODEL_PARAMETERS["beta"].interval() == "(0, 1000]"


@pytest.mark.parametrize("spec", CHOICES, ids=lambda s: s.name)
def test_an_unknown_name_is_refused_by_both_doors_listing_the_tables_choices(spec):
    names = sorted(spec.choices)
    with pytest.raises(ConfigError) as cfg_err:
        Config.model_validate({"model": {spec.name: "no-such"}})
    assert str(cfg_err.value) == f"{spec.key}: must be one of {', '.join(repr(n) for n in names)}, got 'no-such'"
    with pytest.raises(ParameterError) as par_err:
        ModelParameters(**{spec.name: "no-such"})
    assert str(par_err.value) == f"{spec.key}: must be one of {names}, got 'no-such'"


def test_registry_entries_are_resolved_once_and_are_not_parameters():
    p = ModelParameters(energy="linear", degradation="modified", kinetic="one")
    assert p.physics == Physics(ENERGIES["linear"], DEGRADATIONS["modified"], KINETICS["one"])
    assert p.physics.energy is ENERGIES[p.energy] and p.physics.kinetic is KINETICS[p.kinetic]
    assert "physics" not in repr(p) and "physics" not in {f.name for f in dataclasses.fields(p)}
    assert "physics" not in p.as_dict() and p.c_d == ENERGIES["linear"].c_d and p.mass_floor == 1.0
    q = pickle.loads(pickle.dumps(p))  # the entries hold lambdas: resolved again, not pickled
    assert q == p and hash(q) == hash(p) and q.physics == p.physics
    r = dataclasses.replace(p, energy="neo-hookean")
    assert r.physics.energy is ENERGIES["neo-hookean"] and r.physics.degradation is DEGRADATIONS["modified"]
