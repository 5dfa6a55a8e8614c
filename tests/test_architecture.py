"""The package's structure: no import cycles (function-level imports included), and the configuration package
standing on its own (``dynfrac.io`` re-exports it for users' scripts)."""
from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _import_graph():
    spec = importlib.util.spec_from_file_location("import_graph", ROOT / "benchmarks" / "import_graph.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_no_import_cycles():
    ig = _import_graph()
    g = ig.graph()
    assert "dynfrac.simulation" in g and "dynfrac.config" in g  # the graph really is the package's
    assert ig.cycles(g) == []


def test_the_cycle_detector_finds_a_hidden_cycle():
    ig = _import_graph()
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert ig.cycles(g) == [["a", "b", "c"]]


def test_config_does_not_load_io_and_io_reexports_the_same_objects():
    code = ("import sys, dynfrac.config as c; assert 'dynfrac.io' not in sys.modules, 'config loaded io'; "
            "import dynfrac.io as io; "
            "assert all(getattr(io, n) is getattr(c, n) for n in ('Config', 'ConfigError', 'load_config', "
            "'config_from_dict', 'config_hash', 'config_to_toml', 'with_overrides'))")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=str(ROOT.parent))
