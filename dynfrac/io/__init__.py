"""Input and output: configuration, run directory, checkpoints, time series, field snapshots.

Everything written goes through atomic writes (``dynfrac.io.atomic``) or
append-and-fsync (time series), so a killed or out-of-disk run never leaves a
half-written file under a final name.
"""
from .atomic import OutputError, atomic_write_bytes, atomic_write_json, atomic_write_text, atomic_writer
from .checkpoint import (
    CheckpointError,
    CheckpointMismatch,
    CheckpointWarning,
    LoadedCheckpoint,
    array_checksum,
    checkpoint_path,
    list_checkpoints,
    load_latest_checkpoint,
    read_checkpoint,
    save_checkpoint,
)
# The configuration lives in dynfrac.config; these re-exports keep `from dynfrac.io import load_config,
# config_from_dict, Config, …` working (users' scripts, validation/, tests and the rest of the package use them).
from ..config import (
    HASH_EXCLUDED_KEYS,
    SECTIONS,
    Config,
    ConfigError,
    config_from_dict,
    config_from_toml,
    config_hash,
    config_to_dict,
    config_to_toml,
    describe_config,
    diff_configs,
    load_config,
    parse_override,
    with_overrides,
)
from .fields import SNAPSHOT_FIELDS, FieldWriter, open_fields
from .rundir import ConfigMismatch, RunDirectory, environment_info
from .timeseries import TimeseriesWriter, read_timeseries, truncate_timeseries

__all__ = [
    "OutputError",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "atomic_writer",
    "CheckpointError",
    "CheckpointMismatch",
    "CheckpointWarning",
    "LoadedCheckpoint",
    "array_checksum",
    "checkpoint_path",
    "list_checkpoints",
    "load_latest_checkpoint",
    "read_checkpoint",
    "save_checkpoint",
    "HASH_EXCLUDED_KEYS",
    "SECTIONS",
    "Config",
    "ConfigError",
    "config_from_dict",
    "config_from_toml",
    "config_hash",
    "config_to_dict",
    "config_to_toml",
    "describe_config",
    "diff_configs",
    "load_config",
    "parse_override",
    "with_overrides",
    "SNAPSHOT_FIELDS",
    "FieldWriter",
    "open_fields",
    "ConfigMismatch",
    "RunDirectory",
    "environment_info",
    "TimeseriesWriter",
    "read_timeseries",
    "truncate_timeseries",
]
