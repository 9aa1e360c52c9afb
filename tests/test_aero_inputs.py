"""Bad input, typed solver errors, Biot-Savart kernel checks and multi-surface junctions."""

from __future__ import annotations

import numpy as np
import pytest

from flexgym.aero import (
    UVLM,
    AeroSolverError,
    Surface,
    flat_wing,
    induced_velocity,
    straight_stations,
)

U = lambda p, t: np.broadcast_to([10.0, 0.0, 0.5], p.shape)  # noqa: E731


def _wing():
    surf, R, C = flat_wing("w", 6.0, 1.0, 3, 6)
    return surf, surf.vertices(R, C)


def test_panel_counts_must_be_positive():
    with pytest.raises(ValueError, match="M must be >= 1"):
        Surface.rectangular("w", 1.0, 0, 4)
    with pytest.raises(ValueError, match="N must be >= 1"):
        Surface.rectangular("w", 1.0, 4, 0)
    with pytest.raises(ValueError, match="N must be >= 1"):
        straight_stations([0, 0, 0], [0, 1, 0], [1, 0, 0], 0)


def test_crossed_and_zero_area_panels():
    surf, X = _wing()
    Xc = X.copy()
    Xc[1, 2], Xc[1, 3] = X[1, 3].copy(), X[1, 2].copy()  # swap two vertices: bow-tie
    with pytest.raises(ValueError, match="crossed"):
        UVLM([surf], 1.0).solve_steady([Xc], U)
    Xz = X.copy()
    Xz[:, 3] = Xz[:, 2]  # collapse a spanwise strip
    with pytest.raises(ValueError, match="zero-area"):
        UVLM([surf], 1.0).solve_steady([Xz], U)


def test_time_step_and_nan_inputs():
    surf, X = _wing()
    s = UVLM([surf], 1.0)
    with pytest.raises(ValueError, match="dt must be > 0"):
        s.start([X], U, dt=0.0)
    with pytest.raises(ValueError, match="dt must be > 0"):
        s.start([X], U, dt=-1.0)
    Xn = X.copy()
    Xn[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="vertex positions .* NaN"):
        s.solve_steady([Xn], U)
    V = np.zeros_like(X)
    V[1, 1, 2] = np.nan
    with pytest.raises(ValueError, match="vertex velocities .* NaN"):
        s.solve_steady([X], U, velocities=[V])
    with pytest.raises(ValueError, match="u_ext returned a NaN"):
        s.solve_steady([X], lambda p, t: np.full(p.shape, np.nan))
    s.start([X], U, dt=0.01)
    with pytest.raises(ValueError, match="vertex positions .* NaN"):
        s.step([Xn], U)
    with pytest.raises(ValueError, match="expected shape"):
        s.step([X[:, :-1]], U)


def test_singular_system_raises_typed_error():
    """Two identical, coincident surfaces give a singular influence matrix."""
    surf, X = _wing()
    twin = Surface("w2", surf.offsets)
    with pytest.raises(AeroSolverError):
        UVLM([surf, twin], 1.0).solve_steady([X, X.copy()], U)


def test_biot_savart_against_closed_forms():
    """Straight segment: |q| = Gamma/(4 pi d) (cos b1 - cos b2) (Katz & Plotkin eq. 2.72);
    points on the segment line and zero-length segments give exactly zero (cut-off)."""
    a = np.array([[0.0, -1.0, 0.0]])
    b = np.array([[0.0, 1.0, 0.0]])
    p = np.array([[0.5, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 1.0, 0.0]])
    q = induced_velocity(p, a, b, np.array([2.0]), core_radius=1e-6)
    d = 0.5
    ref = 2.0 / (4 * np.pi * d) * 2 * (1 / np.sqrt(1 + d**2))
    # A -> B along +y, point at +x: velocity along -z (right-hand rule)
    np.testing.assert_allclose(q[0], [0, 0, -ref], rtol=1e-10)
    np.testing.assert_allclose(q[1:], 0.0, atol=1e-14)
    q0 = induced_velocity(p, a, a, np.array([1.0]))
    np.testing.assert_allclose(q0, 0.0, atol=1e-14)


def _tail_and_fin(N_tail=6, M=4):
    """Horizontal tail (span 5, chord 0.5) and a fin (2.5 tall) on its centreline, sharing
    the root chord line (same chordwise spacing, so the fin root vertices coincide with
    tail vertices)."""
    tail, Rt, Ct = flat_wing("tail", 5.0, 0.5, M, N_tail, span_spacing="uniform")
    Rf, Cf = straight_stations([0.0, 0, 0], [0.0, 0, 2.5], [1, 0, 0], 5)
    fin = Surface.rectangular("fin", 0.5, M, 5, elastic_axis=0.25)
    return (tail, tail.vertices(Rt, Ct)), (fin, fin.vertices(Rf, Cf))


def test_fin_tail_junction_no_spurious_force():
    """Fin on the tail centreline at alpha = 4 deg, zero sideslip: the fin side force vanishes
    by symmetry to round-off, every vertex force stays bounded (no singular self-induced
    load where the surfaces share an edge), and the tail lift changes by < 5 % because of
    the fin (end-plate effect only)."""
    (tail, Xt), (fin, Xf) = _tail_and_fin()
    np.testing.assert_allclose(Xf[:, 0], Xt[:, 3], atol=1e-12)  # shared root chord line
    a = np.radians(4.0)
    u = lambda p, t: np.broadcast_to([np.cos(a), 0, np.sin(a)], p.shape)  # noqa: E731
    both = UVLM([tail, fin], 1.0).solve_steady([Xt, Xf], u)
    alone = UVLM([tail], 1.0).solve_steady([Xt], u)
    f_fin = both.forces.vertex[1].reshape(-1, 3).sum(axis=0)
    lift = alone.total_force[2]
    assert abs(f_fin[1]) < 1e-9 * lift
    fmax = max(np.abs(f).max() for f in both.forces.vertex)
    assert fmax < 2.0 * np.abs(alone.forces.vertex[0]).max()
    assert abs(both.forces.vertex[0].reshape(-1, 3).sum(axis=0)[2] / lift - 1) < 0.05
    assert np.all(np.isfinite(both.gamma[1]))


def test_control_deflection_convention_and_lu_reuse():
    """Elevator: delta > 0 moves the trailing edge down (-z) and adds lift; a frozen
    geometry reuses one LU factorization, a changed deflection does not use it as it is."""
    surf, R, C = flat_wing("w", 8.0, 1.0, 4, 8, hinge=0.75)
    X0 = surf.vertices(R, C)
    X1 = surf.vertices(R, C, deflection=np.radians(5.0))
    h = surf.hinge_row + 1
    assert np.all(X1[-1, :, 2] < 0.0) and np.allclose(X1[:h], X0[:h])
    s = UVLM([surf], 1.0)
    s.start([X0], U, dt=0.01)
    for _ in range(3):
        r0 = s.step([X0], U)
    assert s.n_factorizations == 1 and s.n_refined == 0
    r1 = s.step([X1], U)
    # the stale factorization is never used as it is: refined against the new AIC (checked
    # against the direct solve in test_aero_solver_state.py) or refactored
    assert s.n_factorizations + s.n_refined == 2
    assert r1.total_force[2] > r0.total_force[2]


def test_ring_averaged_normalwash_option():
    """normalwash_samples must be an integer >= 1; for an air velocity linear in position
    (uniform stream plus a linear upwash ramp) the ring average equals the collocation value
    (collocation point = ring centre), so the solution is unchanged to round-off."""
    surf, X = _wing()
    for bad in (0, -1, 2.5):
        with pytest.raises(ValueError, match="normalwash_samples"):
            UVLM([surf], rho=1.0, normalwash_samples=bad)

    def ramp(p, t):
        v = np.empty_like(p)
        v[:] = [10.0, 0.0, 0.5]
        v[:, 2] += 0.3 * p[:, 0] - 0.1 * p[:, 1] + 0.2 * t
        return v

    ref = UVLM([surf], rho=1.0).solve_steady([X], ramp)
    avg = UVLM([surf], rho=1.0, normalwash_samples=5).solve_steady([X], ramp)
    np.testing.assert_allclose(avg.gamma[0], ref.gamma[0], rtol=1e-10, atol=1e-12)
    s1, s5 = UVLM([surf], rho=1.0), UVLM([surf], rho=1.0, normalwash_samples=5)
    for s in (s1, s5):
        s.start([X], ramp, dt=0.05)
    for _ in range(3):
        r1, r5 = s1.step([X], ramp), s5.step([X], ramp)
    np.testing.assert_allclose(r5.gamma[0], r1.gamma[0], rtol=1e-10, atol=1e-12)
