"""Balanced-truncation ROM of the linear UVLM (flexgym.aero.reduced).

Reference: the full linear UVLM (itself checked against the nonlinear solver in
test_aero_linear.py).  Case: AR = 8 rectangular wing at 3 deg (non-zero reference
circulation), M = 4, N = 8, 25 % flap, dt = c / (M U), wake 40 rows (10 chords).
"""

from __future__ import annotations

import numpy as np
import pytest

from flexgym.aero import UVLM, flat_wing
from flexgym.aero.linear import LinearUVLM
from flexgym.aero.reduced import (
    BalancedRealization,
    ReductionError,
    UnstableSystemError,
    balance,
    balanced_truncation,
    reduce_linear_uvlm,
    vertical_gust_stations,
)

U, B_HALF = 1.0, 0.5
K_MAX = 1.0  # reduced frequency k = omega b / U
OMEGA = np.linspace(0.0, K_MAX * U / B_HALF, 41)


def wing_case(M=4, N=8, K=40):
    surf, R, C = flat_wing("w", 8.0, 1.0, M, N, elastic_axis=0.0, hinge=0.75)
    X0 = surf.vertices(R, C)
    a = np.radians(3.0)

    def u0(p, t):
        return np.broadcast_to([U * np.cos(a), 0.0, U * np.sin(a)], p.shape)

    s = UVLM([surf], rho=1.0, wake_panels=K)
    s.start([X0], u0, dt=1.0 / (M * U), from_steady=True)
    lin = LinearUVLM(s, u0)
    # outputs: lift (Fz), pitching moment about c/4, root bending moment of the right half
    Cy, Du = lin.load_matrices([0.25, 0.0, 0.0])
    y = lin.lattice_vertices[:, 1]
    root = np.zeros(lin.layout.n_y)
    root[2::3] = np.where(y > 0, y, 0.0)
    outputs = np.vstack([Cy[2], Cy[4], root])
    feed = np.vstack([Du[2], Du[4], np.zeros(lin.layout.n_u)])
    # control-like input: flap deflection delta (TE down) and its rate, first-order pattern
    x_h = 0.75
    X = lin.lattice_vertices
    pat = np.zeros_like(X)
    pat[:, 2] = -np.clip(X[:, 0] - x_h, 0.0, None)
    flap = np.zeros((lin.layout.n_u, 2))
    flap[lin.layout.displacement, 0] = pat.ravel()
    flap[lin.layout.velocity, 1] = pat.ravel()
    return lin, outputs, feed, flap


@pytest.fixture(scope="module")
def case():
    return wing_case()


def _gust_inputs(xs, n, dt, H=5.0, w0=0.01):
    """1-cos gust of length H (chords) at each station x, convecting at U."""
    t = dt * np.arange(1, n + 1)[:, None]
    xi = U * t - xs[None, :]
    return np.where((xi > 0) & (xi < H), 0.5 * w0 * (1 - np.cos(2 * np.pi * xi / H)), 0.0)


def test_rom_reproduces_full_linear_model_within_1_percent(case):
    """Order chosen automatically (smallest order with frequency-response error < 1 % of
    each channel's peak for k <= 1).  Checked against the full linear model: gust (9 chordwise
    stations, convection delays e^{-i omega x / U}) -> lift and root moment, and flap
    (delta + i omega delta-dot) -> pitching moment and lift, for k <= 1, 1 % of peak; a 1-cos
    gust (5 chords) lift and root moment, and a flap step moment, 1 % of the peak
    response."""
    lin, outputs, feed, flap = case
    Bg, xs = vertical_gust_stations(lin)
    inputs = np.hstack([Bg, flap])
    rom = reduce_linear_uvlm(lin, inputs, outputs, output_feedthrough=feed, omega=OMEGA)
    assert rom.order <= 20, rom.order
    # frequency domain, physical input combinations
    Hf = np.einsum("pk,wkm->wpm", outputs, lin.frequency_response(OMEGA, inputs))
    Hf = Hf + (feed @ inputs)[None]
    Hr = rom.frequency_response(OMEGA)
    delay = np.exp(-1j * OMEGA[:, None] * xs[None, :] / U)  # (w, stations)
    ng = xs.size

    def physical(Hx):
        gust = np.einsum("wps,ws->wp", Hx[:, :, :ng], delay)
        return gust, Hx[:, :, ng] + 1j * OMEGA[:, None] * Hx[:, :, ng + 1]

    (g_full, f_full), (g_rom, f_rom) = physical(Hf), physical(Hr)
    for full, red, channels in ((g_full, g_rom, (0, 2)), (f_full, f_rom, (1, 0))):
        for p in channels:
            err = np.abs(red[:, p] - full[:, p]).max() / np.abs(full[:, p]).max()
            assert err < 0.01, (p, err)
    # time domain
    n = 160
    ug = _gust_inputs(xs, n, lin.dt)
    y_full = (outputs @ lin.simulate(ug @ Bg.T).T).T + ug @ (feed @ Bg).T
    y_rom = rom.simulate(np.hstack([ug, np.zeros((n, 2))]))
    for p in (0, 2):
        err = np.abs(y_rom[:, p] - y_full[:, p]).max() / np.abs(y_full[:, p]).max()
        assert err < 0.01, ("1-cos gust", p, err)
    uf = np.zeros((n, 2))
    uf[:, 0] = np.radians(1.0)
    y_full = (outputs @ lin.simulate(uf @ flap.T).T).T + uf @ (feed @ flap).T
    y_rom = rom.simulate(np.hstack([np.zeros((n, ng)), uf]))
    err = np.abs(y_rom[:, 1] - y_full[:, 1]).max() / np.abs(y_full[:, 1]).max()
    assert err < 0.01, ("flap step moment", err)


def test_slycot_and_scipy_balancing_agree(case):
    """SLICOT AB09AD and the scipy square-root method (independent Lyapunov solvers) give the
    same Hankel singular values (1e-8 relative, first 10) and the same order-6 ROM transfer
    function (1e-6 of its peak)."""
    pytest.importorskip("slycot")
    lin, outputs, feed, flap = case
    B, C, D = lin.B @ flap, outputs @ lin.C, outputs @ lin.D @ flap + feed @ flap
    b1 = balance(lin.A, B, C, D, lin.dt, "slycot")
    b2 = balance(lin.A, B, C, D, lin.dt, "scipy")
    np.testing.assert_allclose(b1.hsv[:10], b2.hsv[:10], rtol=1e-8)
    H1 = b1.truncate(6).frequency_response(OMEGA)
    H2 = b2.truncate(6).frequency_response(OMEGA)
    assert np.abs(H1 - H2).max() < 1e-6 * np.abs(H1).max()


def test_bad_reduction_requests_raise(case):
    """Orders out of range, wrong shapes, unstable full or reduced systems: typed errors."""
    lin, outputs, feed, flap = case
    n = lin.layout.n_x
    with pytest.raises(ReductionError, match=r"order must be an integer in 1\.\."):
        reduce_linear_uvlm(lin, flap, outputs, order=n + 1)
    with pytest.raises(ReductionError, match="order must be"):
        reduce_linear_uvlm(lin, flap, outputs, order=0)
    with pytest.raises(ReductionError, match="inputs must be"):
        reduce_linear_uvlm(lin, flap[:-1], outputs, order=4)
    with pytest.raises(ReductionError, match="needs the frequencies"):
        reduce_linear_uvlm(lin, flap, outputs)
    A = np.diag([0.5, 1.2])
    Bm, Cm, Dm = np.ones((2, 1)), np.ones((1, 2)), np.zeros((1, 1))
    with pytest.raises(UnstableSystemError, match="spectral radius of A = 1.2"):
        balanced_truncation(A, Bm, Cm, Dm, 1, 0.1)
    bad = BalancedRealization(np.diag([1.01, 0.5]), Bm, Cm, Dm, 0.1, np.ones(2), "scipy")
    with pytest.raises(UnstableSystemError, match="reduced system of order 1 is unstable"):
        bad.truncate(1)


def test_snapshot_balancing_matches_dense(case):
    """Matrix-free snapshot Gramians (impulse responses to 1e-12 decay) vs the dense
    Lyapunov solution: same Hankel singular values (1e-9 relative, first 10) and the same
    order-8 transfer function (1e-9 of its peak).  The matrix-free A, A^T and B products
    equal the dense matrices to round-off."""
    lin, outputs, feed, flap = case
    rng = np.random.default_rng(0)
    X = rng.normal(size=(lin.layout.n_x, 3))
    np.testing.assert_allclose(lin.apply_A(X), lin.A @ X, rtol=0, atol=1e-12)
    np.testing.assert_allclose(lin.apply_AT(X), lin.A.T @ X, rtol=0, atol=1e-12)
    np.testing.assert_allclose(lin.input_matrix(flap), lin.B @ flap, rtol=0, atol=1e-12)
    Bg, _ = vertical_gust_stations(lin)
    inputs = np.hstack([Bg, flap])
    roms = [
        reduce_linear_uvlm(lin, inputs, outputs, order=8, output_feedthrough=feed, method=m)
        for m in ("scipy", "snapshots")
    ]
    np.testing.assert_allclose(roms[1].hsv[:10], roms[0].hsv[:10], rtol=1e-9)
    H0, H1 = (r.frequency_response(OMEGA) for r in roms)
    assert np.abs(H1 - H0).max() < 1e-9 * np.abs(H0).max()


def test_error_bound_is_twice_the_discarded_hankel_singular_values(record):
    """Enns/Glover: ‖G − G_r‖∞ ≤ 2 Σ_{i>r} σ_i, and ≥ σ_{r+1}. Reference: the Hankel singular
    values from the two Gramians solved here (scipy's discrete Lyapunov solver), σ_i =
    sqrt(eig(W_c W_o)), and the H∞ error measured on a dense unit-circle grid."""
    import scipy.linalg as sla

    rng = np.random.default_rng(3)
    n, r = 12, 4
    A = rng.standard_normal((n, n))
    A *= 0.9 / np.max(np.abs(np.linalg.eigvals(A)))
    B, C, D = rng.standard_normal((n, 2)), rng.standard_normal((3, n)), np.zeros((3, 2))
    wc = sla.solve_discrete_lyapunov(A, B @ B.T)
    wo = sla.solve_discrete_lyapunov(A.T, C.T @ C)
    hsv = np.sort(np.sqrt(np.abs(np.linalg.eigvals(wc @ wo))))[::-1]
    rom = balanced_truncation(A, B, C, D, r, dt=1.0)
    record("balanced truncation: H-infinity error bound 2 sum of discarded HSVs (r = 4 of 12)",
           rom.error_bound, 2.0 * hsv[r:].sum(), 1e-8, "Enns / Glover bound, Gramians by "
           "scipy's discrete Lyapunov solver", kind="validation")  # fmt: skip
    assert rom.error_bound == pytest.approx(2.0 * hsv[r:].sum(), rel=1e-8)
    w = np.linspace(0.0, np.pi, 4001)
    full = np.array([C @ np.linalg.solve(np.exp(1j * x) * np.eye(n) - A, B) for x in w])
    err = max(np.linalg.norm(h - g, 2) for h, g in zip(full, rom.frequency_response(w)))
    assert hsv[r] * (1 - 1e-3) <= err <= rom.error_bound
