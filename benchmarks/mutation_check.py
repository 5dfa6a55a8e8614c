"""Mutation check: hand-written deliberate bugs in dynfrac/model and dynfrac/kernels/reference.py, each applied
alone to a *temporary copy* of the package, against a chosen fast subset of the default test suite.

    nice -n 5 .venv/bin/python benchmarks/mutation_check.py            # every mutant, writes validation/mutation.*
    nice -n 5 .venv/bin/python benchmarks/mutation_check.py --only M03  # one mutant, prints only
    nice -n 5 .venv/bin/python benchmarks/mutation_check.py --baseline  # the unmutated copy must pass first

Nothing in the checkout is edited: ``dynfrac/`` as committed at HEAD (``git archive``; the working tree may
hold other engineers' half-done edits) is extracted to a temporary directory and one worker process (``python -P``, PYTHONPATH = the copy, so
``import dynfrac`` finds the copy and not the checkout — checked) runs every mutant in turn: it writes the
mutated file into the copy, forgets every dynfrac module that depends on it and every test module
(``_purge``), runs the mutant's tests with ``pytest.main(["-x", ...])``, then restores the original file (same
bytes and mtime) and forgets the modules again. Modules that cannot depend on the mutated file stay loaded,
so the fused cpu kernels compile once for all mutants outside dynfrac/model (one Numba start-up costs minutes
on the shared 2-core machine). ``--isolated`` instead gives every mutant its own package copy and pytest
process. A mutant is *killed* when pytest reports failures (rc 1) or runs past the time limit ("timeout",
counted as killed); rc ≥ 2 (collection or usage error) is reported as "error" and counted as not killed;
*survived* when every selected test passes (rc 0).

Each mutant lists the tests that are relevant to it (files or node ids, fast ones first; ``-x`` stops at the
first failure, so a killed mutant costs one Numba start-up plus its first failing test). Tests run with
NUMBA_NUM_THREADS=1 (the machine is shared).

Two groups: ``core`` (dynfrac/model/*, dynfrac/kernels/reference.py — the score of issue 15 item 6) and
``diag`` (mostly dynfrac/diagnostics/*, plus a few model/cpu bugs aimed at one replaced test each — the wrong
implementations the replaced tests of item 5 must catch).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# fast, relevant subsets (node ids / files, in the order they run)
T_ENERGIES = "tests/model/test_energies.py"
T_PARAMS = "tests/model/test_parameters.py"
T_GRAD = "tests/kernels/test_gradient_identity.py"
T_ENERGY_ID = "tests/kernels/test_energy_identity.py"
T_AGREE_ONE = ("tests/kernels/test_backend_agreement.py::"
               "test_cpu_matches_reference_float64[linear-kkl-g_delta-mirror-fixed]")
T_AGREE_NH = ("tests/kernels/test_backend_agreement.py::"
              "test_cpu_matches_reference_float64[neo-hookean-kkl-g_delta-mirror-fixed]")
T_AGREE_SUB = ("tests/kernels/test_backend_agreement.py::"
               "test_cpu_matches_reference_with_phi_substeps")
T_AGREE_LAG = ("tests/kernels/test_backend_agreement.py::"
               "test_cpu_substeps_in_the_sweep_match_reference_for_any_blocks")
T_OVERSHOOT = "tests/kernels/test_backend_agreement.py::test_phase_field_never_overshoots_below_zero"
T_AGREE = "tests/kernels/test_backend_agreement.py"
# reference-only (no fused-kernel compile): one step read back against finite differences of the discrete
# Lagrangian, and φ's clamps
G_REF = ("tests/kernels/test_gradient_identity.py::test_stepper_rates_are_gradients_of_the_lagrangian"
         "[linear-reference]")
G_REF_NH = ("tests/kernels/test_gradient_identity.py::test_stepper_rates_are_gradients_of_the_lagrangian"
            "[neo-hookean-reference]")
O_REF = "tests/kernels/test_backend_agreement.py::test_phase_field_never_overshoots_below_zero[reference]"
T_KNOWN = "tests/run/test_known_answer.py"
T_FIELDS = "tests/diagnostics/test_diag_fields.py"
T_JINT = "tests/diagnostics/test_diag_jintegral.py"
T_STRIP = "tests/diagnostics/test_diag_strip.py"


@dataclass
class Mutant:
    id: str
    group: str
    file: str  # relative to the repository root
    old: str  # must occur exactly once in the file
    new: str
    what: str
    tests: list[str] = field(default_factory=list)


MUTANTS: list[Mutant] = [
    # ---------------------------------------------------------------- control: a comment-only change must survive
    Mutant("C00", "control", "dynfrac/kernels/reference.py",
           '    name = "reference"\n',
           '    name = "reference"  # mutation-check control: no change\n',
           "control: comment only (reference.py) — must survive",
           [G_REF, O_REF, T_AGREE_ONE]),
    # ---------------------------------------------------------------- core: dynfrac/kernels/reference.py
    # (the point operators shared by every backend live in stencil.py since session 5: a mutant there changes
    # the cpu kernels too, so backend agreement cannot see it — physics tests must)
    Mutant("M01", "core", "dynfrac/kernels/stencil.py",
           "    return u + v * dt + (4.0 * a_new - a_old) * dt6",
           "    return u + v * dt + (4.0 * a_new + a_old) * dt6",
           "Beeman position update: sign of a_{n-1} (all backends)",
           [f"{T_ENERGY_ID}::test_energy_drift_second_order_with_phase_field_fixed"]),
    Mutant("M02", "core", "dynfrac/kernels/stencil.py",
           "    return v + (5.0 * a_tilde + 8.0 * a_new - a_old) * dt12",
           "    return v + (5.0 * a_tilde + 8.0 * a_new + a_old) * dt12",
           "Beeman velocity update: sign of a_{n-1} (all backends)",
           [f"{T_ENERGY_ID}::test_energy_drift_second_order_with_phase_field_fixed"]),
    Mutant("M03", "core", "dynfrac/kernels/stencil.py",
           "    return kappa * lap - dg * e_node - dw * e_c + 0.5 * df * v2",
           "    return kappa * lap - dg * e_node - dw * e_c + df * v2",
           "φ equation: missing ½ in ½ f′|v|² (all backends)",
           [G_REF]),
    Mutant("M04", "core", "dynfrac/kernels/operators.py",
           "return (a[1:-1, 2:] + a[1:-1, :-2] + a[2:, 1:-1] + a[:-2, 1:-1] - 4.0 * a[1:-1, 1:-1]) / (h * h)",
           "return (a[1:-1, 2:] + a[1:-1, :-2] + a[2:, 1:-1] + a[:-2, 1:-1] - 3.0 * a[1:-1, 1:-1]) / (h * h)",
           "5-point Laplacian: centre weight 3 instead of 4",
           [G_REF, O_REF]),
    Mutant("M05", "core", "dynfrac/kernels/stencil.py",
           "    return np.maximum(np.minimum(p + chidt * G, p), 0.0)",
           "    return np.maximum(p + chidt * G, 0.0)",
           "irreversibility (∂tφ ≤ 0) dropped (all backends)",
           [O_REF, G_REF]),
    Mutant("M06", "core", "dynfrac/kernels/stencil.py",
           "    return np.maximum(np.minimum(p + chidt * G, p), 0.0)",
           "    return np.minimum(p + chidt * G, p)",
           "φ ≥ 0 clamp dropped (all backends)",
           [O_REF]),
    Mutant("M07", "core", "dynfrac/kernels/operators.py",
           "    return div(Pxx, Pxy), div(Pyx, Pyy)",
           "    return div(Pxx, Pyx), div(Pxy, Pyy)",
           "∇·P with P transposed (P_ji,j instead of P_ij,j)",
           [G_REF_NH]),
    Mutant("M08", "core", "dynfrac/kernels/reference.py",
           "rate = (f1 - f0) / dt  # (f(φ_{n+1}) − f(φ_n))/Δt",
           "rate = (f0 - f1) / dt  # (f(φ_{n+1}) − f(φ_n))/Δt",
           "momentum equation: sign of ρ (∂t f) v",
           [G_REF, T_AGREE_ONE]),
    Mutant("M09", "core", "dynfrac/kernels/reference.py",
           "        return float(np.sum(local)) * h * h - 0.5 * c.kappa * grad",
           "        return -(float(np.sum(local)) * h * h - 0.5 * c.kappa * grad)",
           "dissipation booked with the wrong sign",
           [G_REF, T_AGREE_ONE]),
    Mutant("M10", "core", "dynfrac/kernels/operators.py",
           "    U_grad = 0.5 * params.kappa * float(",
           "    U_grad = params.kappa * float(",
           "discrete gradient energy: missing ½",
           [G_REF, T_FIELDS, T_ENERGY_ID]),
    Mutant("M11", "core", "dynfrac/kernels/reference.py",
           "        new[1:-1, 0] = new[1:-1, 1]",
           "        new[1:-1, 0] = old[1:-1, 0]",
           "mirror (no-flux) left column held instead of mirrored",
           [G_REF, T_AGREE_ONE]),
    # ---------------------------------------------------------------- core: dynfrac/model
    Mutant("M12", "core", "dynfrac/model/energies.py",
           "    return Fxx + c * Fyy, Fxy - c * Fyx, Fyx - c * Fxy, Fyy + c * Fxx",
           "    return Fxx + c * Fyy, Fyx - c * Fxy, Fxy - c * Fyx, Fyy + c * Fxx",
           "neo-Hookean stress: P_xy and P_yx transposed",
           [T_ENERGIES, T_GRAD]),
    Mutant("M13", "core", "dynfrac/model/energies.py",
           "        return 8.0 * r2 - 1.0 / (j_min * j_min), -16.0 * r2 * r",
           "        return 8.0 * r2 - 1.0 / (j_min * j_min), -8.0 * r2 * r",
           "J_min branch: wrong derivative of 8/(J+J_min)²",
           [T_ENERGIES, T_GRAD]),
    Mutant("M14", "core", "dynfrac/model/energies.py",
           "    r = 1.0 / (J if J >= j_min else (J + j_min if J >= 0.0 else 1.0))\n    r2 = r * r\n    if J >= j_min:",
           "    r = 1.0 / (J if J >= 0.5 * j_min else (J + j_min if J >= 0.0 else 1.0))\n    r2 = r * r\n"
           "    if J >= 0.5 * j_min:",
           "J_min branch switched at J_min/2 (not C¹ at the switch)",
           [T_ENERGIES, T_GRAD]),
    Mutant("M15", "core", "dynfrac/model/energies.py",
           "    return 7.0 * jm2 + slope * J, slope",
           "    return 8.0 * jm2 + slope * J, slope",
           "inverted-element (J < 0) continuation not continuous at J = 0",
           [T_ENERGIES]),
    Mutant("M16", "core", "dynfrac/model/energies.py",
           "    return tr2 + 2.0 * exx, s, s, tr2 + 2.0 * eyy",
           "    return tr2 + 2.0 * exx, s, s, tr2 + eyy",
           "linear stress: P_yy missing a factor 2 on ε_yy",
           [T_ENERGIES, T_GRAD]),
    Mutant("M17", "core", "dynfrac/model/degradation.py",
           "    dg = 12.0 * p2 - 12.0 * p2 * phi",
           "    dg = 12.0 * p2 - 9.0 * p2 * phi",
           "KKL degradation: wrong g′",
           [T_ENERGIES, T_GRAD]),
    Mutant("M18", "core", "dynfrac/model/degradation.py",
           "    return p2 * p2, 4.0 * p2 * phi, 1.0 - phi, -1.0 + 0.0 * phi",
           "    return p2 * p2, 4.0 * p2 * phi, 1.0 - phi, 1.0 + 0.0 * phi",
           "modified degradation: wrong sign of w′",
           [T_ENERGIES, T_GRAD]),
    Mutant("M19", "core", "dynfrac/model/degradation.py",
           "    return (g + g_delta) * s, dg * s",
           "    return (g + g_delta) * s, dg",
           "kinetic g_δ: f′ not divided by 1 + g_δ",
           [T_ENERGIES, T_GRAD]),
    Mutant("M20", "core", "dynfrac/model/parameters.py",
           "        return 1.0 / (2.0 * self.tau * self._ec)",
           "        return 1.0 / (self.tau * self._ec)",
           "χ = 1/(τ e_c) instead of 1/(2τ e_c)",
           [T_PARAMS]),
    Mutant("M21", "core", "dynfrac/model/parameters.py",
           "        return 4.0 * self._ec * sqrt_w_integral(self.degradation)",
           "        return 2.0 * self._ec * sqrt_w_integral(self.degradation)",
           "Γ0 = 2 e_c ∫√w (factor 2 lost)",
           [f"{T_JINT}::test_gamma_from_dissipation_analytic_profile", f"{T_PARAMS}::test_gamma0_kkl"]),
    Mutant("M22", "core", "dynfrac/model/stability.py",
           "        lam = _lam_max(0.75 * (ax + ay))",
           "        lam = _lam_max(0.5 * (ax + ay))",
           "light-mass limit from ½ instead of ¾ of the stiffness (limit 22 % too large)",
           [f"{T_PARAMS}::test_light_mass_limit_binds_for_small_g_delta",
            f"{T_PARAMS}::test_light_mass_limit_is_sharp_on_a_broken_node", T_PARAMS]),
    Mutant("M23", "core", "dynfrac/model/parameters.py",
           "        if dt > bound:",
           "        if dt > 2.0 * bound:",
           "an unstable dt accepted (check at 2 × the limit)",
           [T_PARAMS]),
    Mutant("M24", "core", "dynfrac/kernels/operators.py",
           "uy[:-1, :-1], uy[:-1, 1:], uy[1:, :-1], uy[1:, 1:], 0.5 / h)",
           "uy[:-1, :-1], uy[:-1, 1:], uy[1:, :-1], uy[1:, 1:], 1.0 / h)",
           "element F: corner differences not averaged (∇u doubled)",
           [G_REF]),
    Mutant("M25", "core", "dynfrac/kernels/stencil.py",
           "    return -(g1 - g0) * e_node - (w1 - w0) * e_c + 0.5 * v2 * f0 * (f1 - f0) * f1_inv",
           "    return -(g1 - g0) * e_node - (w1 - w0) * e_c + v2 * f0 * (f1 - f0) * f1_inv",
           "booked dissipation: kinetic term ½|v|² f0 Δf/f1 doubled (all backends)",
           [G_REF]),
    Mutant("M26", "core", "dynfrac/kernels/stencil.py",
           "    return interior if mirror else held",
           "    return held if mirror else interior",
           "mirror and fixed column rules swapped (all backends)",
           [T_AGREE_ONE, f"{T_ENERGY_ID}::test_phase_field_never_increases"]),
    Mutant("M27", "core", "dynfrac/kernels/cpu_kernels.py",
           "                if r >= ja and r < jb and (k0 <= ja or r >= k0 + s - 1):",
           "                if r >= ja and r < jb and r >= k0 + s - 1:",
           "cpu sweep: the band's sub-steps skip rows a block starting at the band needs (lag ≥ 3)",
           [T_AGREE_LAG]),
    Mutant("M28", "core", "dynfrac/kernels/cpu_kernels.py",
           "            k0 = max(ja, j0 - 1 - lag)",
           "            k0 = max(ja, j0 - lag)",
           "cpu sweep: a block starts one row too late where the band crosses its lower edge",
           [T_AGREE_LAG]),
    # ---------------------------------------------------------------- known: the known-answer test alone
    Mutant("K01", "known", "dynfrac/model/parameters.py",
           "        return 1.0 / (2.0 * self.tau * self._ec)",
           "        return 1.0 / (2.0 * self.tau * self._ec) * 0.8",
           "χ 20 % low (φ relaxes 20 % slower)",
           [T_KNOWN]),
    Mutant("K02", "known", "dynfrac/model/energies.py",
           "    return tr * tr + exx * exx + eyy * eyy + 2.0 * exy * exy",
           "    return 0.95 * tr * tr + exx * exx + eyy * eyy + 2.0 * exy * exy",
           "linear energy: λ 5 % low in e (stress unchanged: e and P inconsistent)",
           [T_KNOWN]),
    # ---------------------------------------------------------------- diag: the replaced tests of item 5
    Mutant("D01", "diag", "dynfrac/diagnostics/jintegral.py",
           "        return (U[j, i] + T[j, i]) * (Vx * nx_ + Vy * ny_) + tx * ve_x[j, i] + ty * ve_y[j, i]",
           "        return U[j, i] * (Vx * nx_ + Vy * ny_) + tx * ve_x[j, i] + ty * ve_y[j, i]",
           "dynamic J-integral: kinetic energy left out",
           [f"{T_STRIP}::test_dynamic_j_of_a_plane_wave_is_the_rate_of_box_energy"]),
    Mutant("D02", "diag", "dynfrac/diagnostics/jintegral.py",
           "        return (U[j, i] + T[j, i]) * (Vx * nx_ + Vy * ny_) + tx * ve_x[j, i] + ty * ve_y[j, i]",
           "        return (U[j, i] + T[j, i]) * (Vx * nx_ + Vy * ny_) - tx * ve_x[j, i] - ty * ve_y[j, i]",
           "dynamic J-integral: sign of the traction power P_ij ∂t u_i n_j",
           [f"{T_STRIP}::test_dynamic_j_of_the_translated_strip"]),
    Mutant("D03", "diag", "dynfrac/diagnostics/jintegral.py",
           "        return (U[j, i] + T[j, i]) * (Vx * nx_ + Vy * ny_) + tx * ve_x[j, i] + ty * ve_y[j, i]",
           "        return (U[j, i] + T[j, i]) * (Vx * nx_) + tx * ve_x[j, i] + ty * ve_y[j, i]",
           "dynamic J-integral: V_y of the contour ignored",
           [f"{T_STRIP}::test_dynamic_j_of_a_plane_wave_is_the_rate_of_box_energy"]),
    Mutant("D04", "diag", "dynfrac/diagnostics/fields.py",
           "    nl = np.sqrt(sum((a - b) ** 2 for a, b in zip(P, Pl)))",
           "    nl = np.sqrt(sum((a - 0.9 * b) ** 2 for a, b in zip(P, Pl)))",
           "nonlinear ratio: e^nl against a wrong linearisation (0.9 P_le)",
           [f"{T_FIELDS}::test_linear_energy_has_zero_nonlinear_length",
            f"{T_STRIP}::test_nonlinear_length_on_relaxed_strips"]),
    Mutant("D05", "diag", "dynfrac/diagnostics/fields.py",
           "    intact = corner_mean(np.asarray(phi, dtype=np.float64)) > phi_min",
           "    intact = corner_mean(np.asarray(phi, dtype=np.float64)) >= 0.0",
           "nonlinear length: broken elements counted",
           [f"{T_STRIP}::test_nonlinear_length_on_relaxed_strips",
            "tests/test_analysis.py::test_analyze_strip_run"]),
    Mutant("D06", "diag", "dynfrac/diagnostics/jintegral.py",
           "    return float(params.Gamma0 + abs(v) / params.chi * integrand.sum() * h * h)",
           "    return float(params.Gamma0 + abs(v) * params.tau * params.ec * integrand.sum() * h * h)",
           "Γ_diss: χ⁻¹ replaced by τ e_c (factor 2)",
           [f"{T_JINT}::test_gamma_from_dissipation_analytic_profile"]),
    Mutant("D07", "diag", "dynfrac/model/parameters.py",
           "        return 1.0 / (2.0 * self.tau * self._ec)",
           "        return 1.0 / (2.0 * self.tau * self._ec) * 1.02",
           "χ 2 % high (Γ_diss's χ⁻¹ 2 % low)",
           [f"{T_JINT}::test_gamma_from_dissipation_analytic_profile"]),
    Mutant("D08", "diag", "dynfrac/model/stability.py",
           "        best = min(best, c_b * spacing * math.sqrt(f_min / lam))",
           "        best = min(best, 1.1 * c_b * spacing * math.sqrt(f_min / lam))",
           "light-mass limit 10 % too large",
           [f"{T_PARAMS}::test_light_mass_limit_binds_for_small_g_delta"]),
    Mutant("D09", "diag", "dynfrac/kernels/cpu_kernels.py",
           "        dst[rd, i] = phi_euler(p, chidt, phi_rate(kap, lap, dgs, e_node, dws, e_c, dfs, v2))",
           "        dst[rd, i] = p + chidt * phi_rate(kap, lap, dgs, e_node, dws, e_c, dfs, v2)",
           "cpu backend: irreversibility and φ ≥ 0 clamps dropped (the sweep's φ step)",
           [f"{T_OVERSHOOT}[cpu]"]),
]


def _apply(pkg_root: Path, m: Mutant) -> None:
    path = pkg_root / m.file
    src = path.read_text()
    n = src.count(m.old)
    if n != 1:
        raise RuntimeError(f"{m.id}: the pattern occurs {n} times in {m.file} (expected once): {m.old!r}")
    path.write_text(src.replace(m.old, m.new))


def _copy_package(dest: Path) -> None:
    """The package as committed at HEAD (``git archive``), not the working tree: other engineers edit the checkout
    while this runs, and a half-done edit must not decide a mutant. (No Numba caches come with it: the model's
    functions compile once per worker.)"""
    archive = subprocess.run(["git", "archive", "--format=tar", "HEAD", "dynfrac"], cwd=ROOT, check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)


def _source(m: Mutant) -> str:
    """The committed (HEAD) text of the mutant's file — what the mutated copy is made from."""
    return subprocess.run(["git", "show", f"HEAD:{m.file}"], cwd=ROOT, check=True, capture_output=True,
                          text=True).stdout


def _env(pkg_root: Path) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(pkg_root)
    env["NUMBA_NUM_THREADS"] = "1"
    # generated kernel modules (dynfrac.kernels.cache) go into the throw-away copy, not the shared ~/.cache
    env["DYNFRAC_CACHE_DIR"] = str(pkg_root / "kernel-cache")
    env.pop("NUMBA_CACHE_DIR", None)
    return env


def run_one(m: Mutant | None, tests: list[str], timeout: float) -> dict:
    with tempfile.TemporaryDirectory(prefix="dynfrac-mut-") as tmp:
        pkg_root = Path(tmp)
        _copy_package(pkg_root)
        if m is not None:
            _apply(pkg_root, m)
        env = _env(pkg_root)
        where = subprocess.run([sys.executable, "-P", "-c", "import dynfrac, sys; print(dynfrac.__file__)"],
                               cwd=ROOT, env=env, capture_output=True, text=True, check=True).stdout.strip()
        if not where.startswith(str(pkg_root)):
            raise RuntimeError(f"the mutated copy is not the one imported: {where}")
        cmd = [sys.executable, "-P", "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *tests]
        t0 = time.time()
        try:
            r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout)
            rc, out = r.returncode, r.stdout + r.stderr
        except subprocess.TimeoutExpired as exc:
            rc, out = None, (exc.stdout or b"").decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        wall = time.time() - t0
    if rc is None:
        outcome = "timeout"
    elif rc == 0:
        outcome = "survived"
    elif rc == 1:
        outcome = "killed"
    else:
        outcome = "error"
    failed = [ln.split(" - ")[0].replace("FAILED ", "") for ln in out.splitlines() if ln.startswith("FAILED ")]
    tail = [ln for ln in out.strip().splitlines() if ln.strip()][-1:] if out.strip() else []
    return {"outcome": outcome, "rc": rc, "wall_s": round(wall, 1), "killed_by": failed[:3],
            "summary": tail[0] if tail else ""}


# ------------------------------------------------------------------ one worker process for every mutant
KEEP_FOR = {  # modules kept loaded (compiled) across mutants of a file outside dynfrac/model
    "default": ("dynfrac", "dynfrac.kernels", "dynfrac.kernels.common", "dynfrac.kernels.pointwise",
                "dynfrac.kernels.cpu", "dynfrac.kernels.cache", "dynfrac.kernels.cpu_kernels"),
    # the fused kernels' template: its generated module is named by a hash of the template's source, so the
    # mutated template gives a new module; the loader itself is forgotten too
    "dynfrac/kernels/cpu_kernels.py": ("dynfrac", "dynfrac.kernels", "dynfrac.kernels.common",
                                       "dynfrac.kernels.pointwise"),
    # the shared point operators: every kernel module (and its generated copy, whose name hashes stencil.py)
    # depends on them
    "dynfrac/kernels/stencil.py": ("dynfrac", "dynfrac.kernels", "dynfrac.kernels.common"),
}


def _purge(mutated_file: str) -> None:
    """Forget every dynfrac module that depends on ``mutated_file`` and every test module, so that the next
    pytest session imports the (mutated or restored) source afresh. A mutant in dynfrac/model/* purges all of
    dynfrac (everything, the fused kernels included, depends on the model); otherwise the model, the pointwise
    maps and (unless it is the mutated file) the fused cpu kernels stay compiled — none of them imports
    dynfrac.kernels.reference or dynfrac.diagnostics."""
    keep: tuple[str, ...] = ()
    if not mutated_file.startswith("dynfrac/model/"):
        keep = KEEP_FOR.get(mutated_file, KEEP_FOR["default"])
        keep = keep + tuple(n for n in sys.modules if n.startswith("dynfrac.model"))
    tests_dir = str(ROOT / "tests")
    for name in list(sys.modules):
        mod = sys.modules[name]
        f = getattr(mod, "__file__", None) or ""
        if (name == "dynfrac" or name.startswith("dynfrac.")) and name not in keep:
            del sys.modules[name]
            parent, _, child = name.rpartition(".")
            if parent in sys.modules and hasattr(sys.modules[parent], child):
                delattr(sys.modules[parent], child)
        elif f.startswith(tests_dir) or name in ("conftest",) or name.startswith("_validation_"):
            del sys.modules[name]


def worker(pkg_root: Path, ids: list[str], timeout: float) -> None:
    """Run in a ``python -P`` process whose PYTHONPATH is ``pkg_root`` (the package copy): for each mutant, write
    the mutated file, run its tests with ``pytest.main``, restore the original file (same bytes and mtime)."""
    import signal

    import pytest

    import dynfrac
    assert str(Path(dynfrac.__file__).resolve()).startswith(str(pkg_root.resolve())), dynfrac.__file__
    by_id = {m.id: m for m in MUTANTS}

    class _Timeout(Exception):
        pass

    def _alarm(signum, frame):
        raise _Timeout()

    signal.signal(signal.SIGALRM, _alarm)
    saved_path = list(sys.path)  # a test may prepend the checkout (validation scripts do): undone per mutant
    for mid in ids:
        m = by_id[mid]
        sys.path[:] = saved_path
        import importlib.util as _iu
        origin = _iu.find_spec("dynfrac").origin or ""
        if not origin.startswith(str(pkg_root)):
            raise RuntimeError(f"{mid}: dynfrac would be imported from {origin}, not the copy {pkg_root}")
        path = pkg_root / m.file
        orig = pkg_root / (m.file + ".orig")
        shutil.copy2(path, orig)
        _apply(pkg_root, m)
        _purge(m.file)
        t0 = time.time()
        signal.alarm(int(timeout))
        try:
            rc = int(pytest.main(["-q", "-x", "-p", "no:cacheprovider", "-W", "ignore::pytest.PytestAssertRewriteWarning",
                                  *m.tests]))
        except _Timeout:
            rc = None
        finally:
            signal.alarm(0)
            shutil.copy2(orig, path)  # restore: same bytes and mtime, so Numba's cache stamps match again
            orig.unlink()
            _purge(m.file)
        print("MUTANT-RESULT " + json.dumps({"id": mid, "rc": rc, "wall_s": round(time.time() - t0, 1)}), flush=True)


def run_worker(mutants: list[Mutant], timeout: float, log) -> dict[str, dict]:
    with tempfile.TemporaryDirectory(prefix="dynfrac-mut-") as tmp:
        pkg_root = Path(tmp)
        _copy_package(pkg_root)
        env = _env(pkg_root)
        cmd = [sys.executable, "-P", str(Path(__file__).resolve()), "--worker", str(pkg_root),
               "--timeout", str(timeout), "--only", *[m.id for m in mutants]]
        proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        out: dict[str, dict] = {}
        buf: list[str] = []
        for line in proc.stdout:
            if line.startswith("MUTANT-RESULT "):
                r = json.loads(line[len("MUTANT-RESULT "):])
                text = "".join(buf)
                buf = []
                rc = r["rc"]
                outcome = "timeout" if rc is None else "survived" if rc == 0 else "killed" if rc == 1 else "error"
                failed = [ln.split(" - ")[0].replace("FAILED ", "") for ln in text.splitlines()
                          if ln.startswith("FAILED ")]
                tail = [ln for ln in text.strip().splitlines() if ln.strip()][-1:] if text.strip() else []
                out[r["id"]] = {"outcome": outcome, "rc": rc, "wall_s": r["wall_s"], "killed_by": failed[:3],
                                "summary": tail[0] if tail else ""}
                if outcome == "error":
                    out[r["id"]]["log_tail"] = text[-2500:]
                log(r["id"], out[r["id"]])
            else:
                buf.append(line)
        proc.wait()
        if proc.returncode:
            print("".join(buf)[-3000:], file=sys.stderr)
    return out


def write_report(results: list[dict], out_json: Path, out_md: Path, meta: dict) -> None:
    core = [r for r in results if r["group"] == "core"]
    diag = [r for r in results if r["group"] == "diag"]
    ctrl = [r for r in results if r["group"] == "control"]
    known = [r for r in results if r["group"] == "known"]

    def score(rs):
        k = sum(r["outcome"] in ("killed", "timeout") for r in rs)
        return {"mutants": len(rs), "killed": k, "survived": sum(r["outcome"] == "survived" for r in rs),
                "error": sum(r["outcome"] == "error" for r in rs)}

    doc = {"meta": meta, "score": {"core": score(core), "diag": score(diag)},
           "control": {r["id"]: r["outcome"] for r in ctrl}, "known": score(known), "mutants": results}
    out_json.write_text(json.dumps(doc, indent=1, ensure_ascii=False) + "\n")
    lines = ["# Mutation check (issue 15 item 6)", "",
             "Script: `benchmarks/mutation_check.py` (hand-written mutants, each applied alone to a temporary copy of",
             "`dynfrac/`; the checkout is never edited). Numbers: `validation/mutation.json`.", "",
             f"- run: {meta['date']}, {meta['machine']}; total wall {meta['total_wall_s']:.0f} s",
             f"- **core** (dynfrac/model/*, dynfrac/kernels/reference.py, stencil.py, operators.py, the cpu sweep's sub-step lag): **{score(core)['killed']}/{len(core)} "
             f"killed**, {score(core)['survived']} survived, {score(core)['error']} errors",
             f"- **diag** (wrong implementations the replaced tests of item 5 must catch): "
             f"{score(diag)['killed']}/{len(diag)} killed, {score(diag)['survived']} survived",
             "- control (a comment-only change run through the same machinery; must survive): "
             + ", ".join(f"{r['id']} {r['outcome']}" for r in ctrl), "",
             "| id | group | file | bug | outcome | killed by (first failure) | wall s |",
             "|---|---|---|---|---|---|---:|"]
    for r in results:
        kb = "<br>".join(x.replace("|", "\\|") for x in r["killed_by"][:1]) or r["summary"].replace("|", "\\|")
        what = r["what"].replace("|", "\\|")
        lines.append(f"| {r['id']} | {r['group']} | `{r['file']}` | {what} | **{r['outcome']}** | {kb} | "
                     f"{r['wall_s']} |")
    if known:
        lines.insert(lines.index("| id | group | file | bug | outcome | killed by (first failure) | wall s |") - 1,
                     f"- **known** (the known-answer test `tests/run/test_known_answer.py` alone): "
                     f"{score(known)['killed']}/{len(known)} killed")
    lines += ["", "Outcomes: *killed* — some selected default-suite test failed (pytest rc 1); *error* — collection",
              "or import failed (rc ≥ 2: counted as not killed); *timeout* — ran past the limit (counted as killed);",
              "*survived* — every selected test passed. The tests run per mutant (fast, relevant ones first, `-x`)",
              "are listed in the JSON; \"killed by\" is the first failing one.", "",
              "Groups: *core* — the hand-written bugs over `dynfrac/model/*` and `dynfrac/kernels/reference.py` (issue",
              "15 item 6); *diag* — wrong implementations aimed at the tests replaced under item 5 (each runs only",
              "that test, to show it fails for them); *known* — model bugs run against the known-answer test alone;",
              "*control* — a comment-only change pushed through the same machinery, which must survive (it shows",
              "that the worker's module purging does not itself fail tests).", ""]
    out_md.write_text("\n".join(lines))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", nargs="*", help="mutant ids to run (default: all); prints, writes nothing")
    ap.add_argument("--group", choices=["core", "diag"], help="run one group only (writes nothing)")
    ap.add_argument("--baseline", action="store_true", help="first run every selected test on the unmutated copy")
    ap.add_argument("--timeout", type=float, default=900.0, help="per-mutant limit, s")
    ap.add_argument("--out", default=str(ROOT / "validation" / "mutation"), help="report stem (.json, .md)")
    ap.add_argument("--isolated", action="store_true",
                    help="one fresh package copy and pytest process per mutant (slower: every process compiles)")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker:
        worker(Path(a.worker), a.only or [], a.timeout)
        return 0
    mutants = list(MUTANTS)
    for m in mutants:
        n = _source(m).count(m.old)
        if n != 1:
            raise SystemExit(f"{m.id}: the pattern occurs {n} times in HEAD:{m.file} (expected once)")
    if a.only:
        mutants = [m for m in mutants if m.id in a.only]
    if a.group:
        mutants = [m for m in mutants if m.group == a.group]
    if a.baseline:
        tests = sorted({t for m in mutants for t in m.tests})
        r = run_one(None, tests, 3 * a.timeout)
        print(f"baseline: {r['outcome']} ({r['summary']}, {r['wall_s']} s)", flush=True)
        if r["outcome"] != "survived":
            print("the unmutated copy fails the selected tests; fix that first", file=sys.stderr)
            return 2
    t0 = time.time()
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    by_id = {m.id: m for m in mutants}

    def log(mid, r):
        m = by_id[mid]
        print(f"{m.id} [{m.group}] {m.what}: {r['outcome']} ({r['wall_s']} s) {r['killed_by'][:1]}", flush=True)

    if a.isolated:
        res = {}
        for m in mutants:
            res[m.id] = run_one(m, m.tests, a.timeout)
            log(m.id, res[m.id])
    else:
        res = run_worker(mutants, a.timeout, log)
    results = []
    for m in mutants:
        r = res.get(m.id, {"outcome": "error", "rc": None, "wall_s": 0.0, "killed_by": [],
                           "summary": "not run (worker died)"})
        results.append({**{k: v for k, v in asdict(m).items() if k not in ("old", "new")}, "old": m.old.strip(),
                        "new": m.new.strip(), **r})
    total = time.time() - t0
    if not a.only and not a.group:
        import platform

        meta = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                "machine": f"{platform.node()}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}",
                "total_wall_s": total, "python": sys.version.split()[0],
                "mode": "isolated" if a.isolated else "one worker process (modules purged per mutant)",
                "package": f"dynfrac/ at HEAD {head} (when the run started)"}
        write_report(results, Path(a.out + ".json"), Path(a.out + ".md"), meta)
    core = [r for r in results if r["group"] == "core"]
    print(f"core: {sum(r['outcome'] in ('killed', 'timeout') for r in core)}/{len(core)} killed; "
          f"total {total:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
