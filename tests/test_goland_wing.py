"""The clean Goland wing: in-vacuo frequencies against the exact coupled bending-torsion
solution, and the flutter speed of the 3-D model (docs/references.md#G2, #G3).

Reference for the frequencies (G2, computed): Goland's own beam (Goland 1945), a uniform
Euler-Bernoulli beam in bending and St Venant rod in torsion, coupled by the CG offset x_θ
(0.1 c aft of the elastic axis), clamped-free. Harmonic motion w = W e^{iωt}, θ = Θ e^{iωt}:
    EI W'''' − m ω² W + m x_θ ω² Θ = 0,   −GJ Θ'' − I_ea ω² Θ + m x_θ ω² W = 0,
with solutions e^{ky}, k² = s a root of the cubic
    (EI s² − m ω²)(−GJ s − I_ea ω²) − (m x_θ ω²)² = 0,
and the six boundary conditions W = W' = Θ = 0 at the root, W'' = W''' = Θ' = 0 at the tip; the
natural frequencies are the zeros of the 6×6 determinant (bracketed on a grid, refined by
Brent's method, spurious sign changes at poles rejected by the smallest singular value).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from flexgym.aircraft.cantilever_wing import build_cantilever_wing, uniform_section
from flexgym.aircraft.goland_wing import GOLAND, build_goland_wing
from flexgym.linear.monolithic import mirror_map
from flexgym.scenarios.flutter import GOLAND_1945, flutter_sweep, followed_modes
from flexgym.structure.linear import clamped_modes

G = GOLAND
X_CG = (G["cg"] - G["elastic_axis"]) * G["chord"]
#: 3-D UVLM flutter speed of the clean Goland wing, ρ = 1.02 (SHARPy's test suite,
#: tests/linear/goland_wing/test_goland_flutter.py: 166 m/s, M = 16, 32 spanwise panels on the
#: full span, a 10-chord wake; docs/references.md#G3)
SHARPY_FLUTTER_SPEED = 166.0


def _basis(s: float, which: int, y: float, d: int) -> float:
    """d-th derivative at y of the solution pair of k² = s: cosh/sinh(ky) for s > 0,
    cos/sin(ky) for s < 0."""
    k = np.sqrt(abs(s))
    if s > 0:
        even = (d + which) % 2 == 0
        return k**d * (np.cosh(k * y) if even else np.sinh(k * y))
    return k**d * (np.cos if which == 0 else np.sin)(k * y + d * np.pi / 2)


def _boundary_matrix(omega: float) -> np.ndarray:
    ei, gj, m, i_ea = G["ei"], G["gj"], G["mass"], G["torsional_inertia"]
    x, span, w2 = X_CG, G["semi_span"], omega**2
    cubic = [-ei * gj, -ei * i_ea * w2, m * w2 * gj, m * i_ea * w2**2 - (m * x * w2) ** 2]
    s_roots = np.roots(cubic)
    assert np.all(np.abs(s_roots.imag) <= 1e-8 * np.abs(s_roots).max())
    cols = []
    for s in s_roots.real:
        ratio = -(ei * s**2 - m * w2) / (m * x * w2)  # Θ / W of this solution
        for f in (0, 1):
            root = [_basis(s, f, 0.0, d) for d in (0, 1)]
            tip = [_basis(s, f, span, d) for d in (1, 2, 3)]
            # W, dW/dy, Θ at the root; the second and third derivatives of W, dΘ/dy at the tip
            col = np.array([root[0], root[1], ratio * root[0], tip[1], tip[2], ratio * tip[0]])
            cols.append(col / np.linalg.norm(col))
    return np.array(cols).T


def exact_frequencies(omega_max: float = 300.0) -> np.ndarray:
    grid = np.linspace(1.0, omega_max, 1500)
    det = [np.linalg.det(_boundary_matrix(w)) for w in grid]
    out = []
    for a, b, da, db in zip(grid[:-1], grid[1:], det[:-1], det[1:]):
        if da * db < 0.0:
            w = brentq(lambda w: np.linalg.det(_boundary_matrix(w)), a, b, xtol=1e-12)
            sv = np.linalg.svd(_boundary_matrix(w), compute_uv=False)
            if sv[-1] < 1e-8 * sv[0]:
                out.append(w)
    return np.array(out)


def test_exact_solution_reduces_to_the_uncoupled_formulas():
    """Check of the reference itself: the three lowest roots (48.15, 95.70, 243.73 rad/s) bracket
    the uncoupled values as inertial coupling does (the first bending frequency falls below
    (1.8751)² √(EI/mL⁴) = 49.49, torsion rises above π/2L √(GJ/I) = 87.09)."""
    w = exact_frequencies()
    span = G["semi_span"]
    bend = 1.87510407**2 * np.sqrt(G["ei"] / (G["mass"] * span**4))
    tors = np.pi / (2 * span) * np.sqrt(G["gj"] / G["torsional_inertia"])
    assert w.size >= 3
    assert w[0] < bend and w[1] > tors
    np.testing.assert_allclose(w[:3], [48.1523, 95.7026, 243.7345], rtol=1e-5)


def test_goland_beam_matches_the_exact_coupled_frequencies():
    """Goland's beam (no rotary inertia in bending, shear-rigid: GA = EA = 1e11 N) with 16
    three-noded elements: the first three frequencies within 1e-4 of the exact solution."""
    sec = uniform_section(gj=G["gj"], ei_flap=G["ei"], ei_chord=100 * G["ei"], mass=G["mass"],
                          inertia_ea=(G["torsional_inertia"], 1e-4 * G["torsional_inertia"],
                                      G["torsional_inertia"]),
                          cg_aft_of_ea=X_CG, ea=1e11, ga=1e11)  # fmt: skip
    wing = build_cantilever_wing(sec, G["semi_span"], G["chord"], G["elastic_axis"], 16)
    w = clamped_modes(wing.model, 3).frequencies
    np.testing.assert_allclose(w, exact_frequencies()[:3], rtol=1e-4)


def test_package_goland_wing_frequencies(record):
    """The package model (GA = 1e9 N, inertia 0.864 kg m about the chord line) differs from
    Goland's beam by shear flexibility and rotary inertia, ≈ ½ (EI/GA + J_chord/m) β² ≈ 0.2 %
    on the first bending mode: tolerance 0.5 % on the three lowest; the mirrored wing has each
    frequency twice (its clamped halves are independent in vacuo)."""
    exact = exact_frequencies()[:3]
    half = clamped_modes(build_goland_wing(8, mirrored=False).model, 3).frequencies
    for name, w, ref in zip(("1st bending", "1st torsion", "2nd bending"), half, exact):
        record(f"G2 Goland wing {name} (8 elements)", w, ref, 5e-3,
               "exact coupled bending-torsion beam (docs/references.md#G2)", unit="rad/s",
               kind="validation")  # fmt: skip
    assert np.all(np.abs(half / exact - 1) < 5e-3), half
    full = clamped_modes(build_goland_wing(8).model, 6).frequencies
    np.testing.assert_allclose(full[0::2], half, rtol=1e-9)
    np.testing.assert_allclose(full[1::2], half, rtol=1e-9)


def test_mirrored_wing_follows_its_symmetric_modes():
    """The mirrored wing's followed modes are the symmetric members of its in-vacuo pairs
    (reference: the reflection y -> −y leaves them unchanged, S q = q, to round-off) at the
    half wing's frequencies (reference: clamped_modes of the half wing, 1e-9)."""
    wing = build_goland_wing(4)
    freqs, shapes = followed_modes(wing, 2)
    perm, sign = mirror_map(wing.model)
    np.testing.assert_allclose(sign[:, None] * shapes[perm, :], shapes, atol=1e-9)
    half = clamped_modes(build_goland_wing(4, mirrored=False).model, 2).frequencies
    np.testing.assert_allclose(freqs, half, rtol=1e-9)


def test_goland_wing_flutter_speed(record):
    """Coarse 3-D model (8 elements per semi-span, M = 4, a wake of 10 chords, mirrored root):
    flutter at 172.3 m/s, 68.6 rad/s with these speeds (docs/stability.md: 169.3 m/s at M = 16
    on SHARPy's lattice, ≈ 171 m/s converged). Reference: SHARPy's 166 m/s (3-D UVLM, G3);
    bounds −2 % / +6 % around it (the coarse lattice is ≈ +1.7 % off our converged value, which
    is ≈ 3 % above SHARPy's, docs/stability.md). Frequency: Goland's strip theory
    70.7 rad/s within 5 % (3-D and strip frequencies agree to a few percent). Strip theory
    (137 m/s) must be well below: tip loss raises the 3-D flutter speed."""
    res = flutter_sweep([100.0, 150.0, 165.0, 175.0, 185.0], wing="goland", chordwise_panels=4,
                        wake_chords=10.0, n_elements=8)  # fmt: skip
    crossing = res.crossing("flutter")
    assert crossing is not None, res.branches
    v_f, w_f = crossing
    record("G3 Goland wing flutter speed (M=4, 8 elements, 10 chords)", v_f,
           SHARPY_FLUTTER_SPEED, "-2 % / +6 %", "SHARPy 3-D UVLM (docs/references.md#G3)",
           passed=-0.02 < v_f / SHARPY_FLUTTER_SPEED - 1 < 0.06, unit="m/s",
           kind="validation")  # fmt: skip
    record("G3 Goland wing flutter frequency (M=4, 8 elements, 10 chords)", w_f,
           GOLAND_1945["flutter_frequency"], 0.05, "Goland 1945 strip theory (G3)",
           unit="rad/s", kind="validation")  # fmt: skip
    assert -0.02 < v_f / SHARPY_FLUTTER_SPEED - 1 < 0.06, v_f
    assert abs(w_f / GOLAND_1945["flutter_frequency"] - 1) < 0.05, w_f
    assert v_f > 1.1 * GOLAND_1945["flutter_speed"], v_f
