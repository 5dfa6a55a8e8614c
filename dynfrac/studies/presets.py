"""The paper's studies as sweep presets, each at a "cpu" size and at the "paper" size (their figures:
``dynfrac.studies.figures``).

==========================  ==========  =====================================================================
preset                      paper fig.  what is swept
==========================  ==========  =====================================================================
phase-diagram-{cpu,paper}   7a          𝒲/Γ0 × Γ0/μξ, KKL degradation, neo-Hookean: crack-state map
phase-diagram-modified-…    7b          the same with the modified degradation (g = φ⁴, w = 1 − φ)
vc-gdelta-{cpu,paper}       8a          g_δ × β (β = 0.28 at 𝒲/Γ0 = 2.0, β = 2.8 at 3.8): v_c against g_δ
lambda-ell-{cpu,paper}      5a          e_c/μ (box growing with it): λ against ℓ
amplitude-load-{cpu,paper}  5d          𝒲/Γ0 near onset, modified degradation, linear energy (ℓ = 0): A
gamma-v-{cpu,paper}         4a          β × degradation, centred crack, linear energy, e_c = 0.5: Γ(v)/Γ0
==========================  ==========  =====================================================================

Each preset is a sweep file in ``dynfrac/studies/presets/<name>.toml`` (see ``dynfrac.studies.spec``)
with a ``[preset]`` table (study, size, figure, summary). "cpu" presets run on a laptop (minutes per
point; they exercise the whole pipeline at small H, where the instabilities of the large strips do
not develop); "paper" presets are the paper's box sizes (hours per point on a CPU: run them on GPUs,
e.g. through Dask). Run one with ``dynfrac sweep --preset NAME``; the figure is drawn into the sweep
directory as figure.png, or later with ``dynfrac.studies.figures.STUDIES[study].plot(open_results(dir),
"fig.png")``.
"""
from __future__ import annotations

from pathlib import Path

from .spec import SweepError, SweepSpec, load_sweep

__all__ = ["PRESET_DIR", "list_presets", "preset_path", "load_preset"]

PRESET_DIR = Path(__file__).parent / "presets"


def list_presets() -> list[str]:
    """Names of the built-in presets."""
    return sorted(p.stem for p in PRESET_DIR.glob("*.toml"))


def preset_path(name: str) -> Path:
    """The TOML file of preset ``name`` (SweepError listing the presets if unknown)."""
    p = PRESET_DIR / f"{name}.toml"
    if not isinstance(name, str) or "/" in name or not p.is_file():
        raise SweepError("preset", f"unknown preset {name!r}; available: {', '.join(list_presets())}")
    return p


def load_preset(name: str) -> SweepSpec:
    """The validated SweepSpec of preset ``name``."""
    return load_sweep(preset_path(name))


def _describe_presets() -> str:  # pragma: no cover - documentation helper
    lines = []
    for n in list_presets():
        s = load_sweep(preset_path(n))
        lines.append(f"{n}: {s.n_points} points, {s.preset.get('summary', '')}")
    return "\n".join(lines)

