"""Backend-neutral array operators of the scheme (§A.1): F at element centres, corner and node means, the
5-point Laplacian, the divergence at nodes and the discrete energies — used by the reference backend, the
static relaxation, the setups, the diagnostics and the tests.

Arrays are (ny, nx) node arrays or (ny−1, nx−1) element arrays (see ``dynfrac.kernels.common``). The point
arithmetic is that of ``dynfrac.kernels.stencil`` (through ``py_func``), i.e. the kernels' own.
"""
from __future__ import annotations

import numpy as np

from ..model import ModelParameters
from .common import Grid, State
from .pointwise import energy_on
from .stencil import corner_F

_corner_F = corner_F.py_func


def element_F(ux: np.ndarray, uy: np.ndarray, h: float):
    """Deformation gradient at element centres, Eq. (A.5): corner differences averaged (``stencil.corner_F``);
    (Fxx, Fxy, Fyx, Fyy), each (ny−1, nx−1)."""
    return _corner_F(ux[:-1, :-1], ux[:-1, 1:], ux[1:, :-1], ux[1:, 1:],
                     uy[:-1, :-1], uy[:-1, 1:], uy[1:, :-1], uy[1:, 1:], 0.5 / h)


def corner_mean(a: np.ndarray) -> np.ndarray:
    """Mean of the four corner nodes of every element, Eq. (A.7)."""
    return 0.25 * (a[:-1, :-1] + a[:-1, 1:] + a[1:, :-1] + a[1:, 1:])


def node_mean(E: np.ndarray) -> np.ndarray:
    """Mean of the four elements around every interior node, Eq. (A.8); shape (ny−2, nx−2)."""
    return 0.25 * (E[:-1, :-1] + E[:-1, 1:] + E[1:, :-1] + E[1:, 1:])


def laplacian(a: np.ndarray, h: float) -> np.ndarray:
    """5-point Laplacian at interior nodes, Eq. (A.9); shape (ny−2, nx−2)."""
    return (a[1:-1, 2:] + a[1:-1, :-2] + a[2:, 1:-1] + a[:-2, 1:-1] - 4.0 * a[1:-1, 1:-1]) / (h * h)


def divergence(Pxx, Pxy, Pyx, Pyy, h: float):
    """∇·P at interior nodes from the four surrounding elements, Eq. (A.10)."""
    inv = 0.5 / h

    def div(Px, Py):
        # Px: x-derivative part  (++ − −+ + +− − −−); Py: y-derivative part
        dx = Px[1:, 1:] - Px[1:, :-1] + Px[:-1, 1:] - Px[:-1, :-1]
        dy = Py[1:, 1:] - Py[:-1, 1:] + Py[1:, :-1] - Py[:-1, :-1]
        return (dx + dy) * inv

    return div(Pxx, Pxy), div(Pyx, Pyy)


def mass_factor(phi: np.ndarray, params: ModelParameters) -> np.ndarray:
    """The mass factor f_n at every node, shape of ``phi`` (float64), as ``params.mass`` says:

    'nodal' — f(g(φ_n)) (the paper's); 'element' — f(ḡ_n) at the interior nodes, ḡ_n = node mean of the
    elements' g_e = corner mean of g, i.e. Σ_a w_na g(φ_a) with w = 4, 2, 1 over 16 on the node's 3 × 3 nodes
    (boundary nodes, which carry no equation of motion, keep their nodal f).
    """
    degr = params.physics.degradation.fn.py_func
    kin = params.physics.kinetic.fn.py_func
    p = np.asarray(phi, dtype=np.float64)
    g, dg, _, _ = degr(p)
    f, _ = kin(g, dg, params.g_delta)
    f = np.array(f, dtype=np.float64) * np.ones_like(p)
    if params.mass == "element":
        gbar = node_mean(corner_mean(g))
        f[1:-1, 1:-1] = kin(gbar, np.zeros_like(gbar), params.g_delta)[0]
    return f


def discrete_energies(s: State, params: ModelParameters, grid: Grid) -> dict[str, float]:
    """The discrete energies whose gradient the scheme is (per unit thickness, μξ²).

    T = Σ_nodes ½ f_n|v|² Δ² (f_n: ``mass_factor``); U_strain = Σ_elements g_e e(F_e) Δ²;
    U_grad = Σ_edges ½ κ (φ_a − φ_b)²; U_w = Σ_nodes w(φ) e_c Δ².
    """
    h = grid.spacing
    energy = params.physics.energy
    degr = params.physics.degradation.fn.py_func
    phi = s.phi.astype(np.float64)
    g, dg, w, _ = degr(phi)
    f = mass_factor(phi, params)
    F = element_F(s.ux.astype(np.float64), s.uy.astype(np.float64), h)
    E = energy_on(energy, F, params.j_min)
    T = 0.5 * float(np.sum(f * (s.vx.astype(np.float64) ** 2 + s.vy.astype(np.float64) ** 2))) * h * h
    U_strain = float(np.sum(corner_mean(g) * E)) * h * h
    U_grad = 0.5 * params.kappa * float(np.sum(np.diff(phi, axis=0) ** 2) + np.sum(np.diff(phi, axis=1) ** 2))
    U_w = float(np.sum(w)) * params.ec * h * h
    return {"T": T, "U_strain": U_strain, "U_grad": U_grad, "U_w": U_w, "U": U_strain + U_grad + U_w}
