"""The finite wake (``UVLM(wake_end="finite")``): ``wake_panels`` rows of |u| dt and nothing
beyond, the same wake in the steady solve, the march and the linear model.

References: the closed-form 2-D lumped-vortex solution (M = 1) with a starting vortex at the
wake's end; the far-field law of a finite wake (the missing part is a horseshoe at distance L,
whose downwash at the wing falls as 1/L^2); the semi-infinite wake it converges to; and the
nonlinear UVLM with the same finite wake, which the linear model linearizes.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_aero_linear import M, U, _gust, _gust_part, _motion, deformed_wing, u_ref

from flexgym.aero import UVLM, flat_wing
from flexgym.aero.linear import LinearUVLM, ReferenceNotSteadyError

ALPHA = np.radians(5.0)


def _free_stream(p, t):
    return np.broadcast_to([np.cos(ALPHA), 0.0, np.sin(ALPHA)], p.shape)


def test_wake_end_is_checked():
    surf, _, _ = flat_wing("w", 4.0, 1.0, 2, 4)
    with pytest.raises(ValueError, match="wake_end must be one of"):
        UVLM([surf], rho=1.0, wake_end="infinite")
    s = UVLM([surf], rho=1.0, wake_end="finite")  # no time step: no length
    with pytest.raises(ValueError, match="time step"):
        s.solve_steady([surf.vertices(*flat_wing("w", 4.0, 1.0, 2, 4)[1:])], _free_stream)


@pytest.mark.parametrize("length", [0.5, 1.0, 2.0, 4.0])
def test_two_dimensional_lumped_vortex_with_finite_wake(length):
    """M = 1 in 2-D is the lumped-vortex model: bound vortex Γ at c/4, collocation at 3c/4 and,
    with a finite wake of length L behind the ring's trailing segment (at 5c/4), the starting
    vortex -Γ at 5c/4 + L.  The boundary condition at 3c/4 gives
    Γ / Γ_∞ = 1 / (1 + c / (c + 2 L)) (Katz & Plotkin 2001 Sec. 5.2 with the starting vortex
    added).  Mid-span circulation of an AR = 400 wing (uniform spanwise panels, 40 of them):
    its deficit 1 - Γ/Γ_∞ within 3 % of the 2-D deficit (the rest is the finite span)."""
    b, n = 400.0, 40
    surf, R, C = flat_wing("w", b, 1.0, 1, n, elastic_axis=0.0, span_spacing="uniform")
    X = surf.vertices(R, C)
    g_inf = UVLM([surf], rho=1.0).solve_steady([X], _free_stream).gamma[0][0, n // 2]
    rows = 8
    s = UVLM([surf], rho=1.0, wake_panels=rows, wake_end="finite", dt=length / rows)
    g = s.solve_steady([X], _free_stream).gamma[0][0, n // 2]
    exact = 1.0 / (1.0 + 1.0 / (1.0 + 2.0 * length))
    assert (1.0 - g / g_inf) == pytest.approx(1.0 - exact, rel=0.03)


def test_three_dimensional_lift_deficit_falls_as_inverse_square_of_the_wake_length():
    """AR = 6 wing (M = 4, N = 12), 5 deg: the steady lift with a finite wake of length L
    approaches the semi-infinite wake's from below, and for L >> b the deficit falls as 1/L^2
    (the finite wake lacks a horseshoe starting at L: its spanwise leg and its trailing legs
    both induce O(Γ b^2 / L^2) at the wing): deficit ratio per doubling of L within 4 ± 0.25 from
    L = 4 b; a finite wake as long as a semi-infinite wake's closing row (1000 c here) gives
    the same lift (the same vortex system)."""
    surf, R, C = flat_wing("w", 6.0, 1.0, 4, 12, elastic_axis=0.0)
    X = surf.vertices(R, C)
    lift_inf = UVLM([surf], rho=1.0).solve_steady([X], _free_stream).total_force[2]

    def deficit(length: float) -> float:
        s = UVLM([surf], rho=1.0, wake_panels=10, wake_end="finite", dt=length / 10)
        return 1.0 - s.solve_steady([X], _free_stream).total_force[2] / lift_inf

    d = np.array([deficit(L) for L in (6.0, 12.0, 24.0, 48.0, 96.0)])
    assert np.all(d > 0) and np.all(np.diff(d) < 0), d
    ratios = d[:-1] / d[1:]
    assert np.all(ratios[2:] == pytest.approx(4.0, abs=0.25)), ratios
    closing = UVLM([surf], rho=1.0, steady_wake_length=1000.0).solve_steady([X], _free_stream)
    assert 1.0 - deficit(1000.0) == pytest.approx(closing.total_force[2] / lift_inf, rel=1e-12)


def test_finite_wake_is_steady_under_the_march_and_accepted_by_the_linear_model():
    """The issue's case: a semi-infinite wake whose closing row is cut to a finite length is
    not steady under the step (its far end keeps moving away), so LinearUVLM refuses it; the
    finite wake of the same length is steady (a steady start marched 30 steps keeps its lift
    to 1e-12) and LinearUVLM accepts it, with the same number of wake states."""
    surf, X = deformed_wing()
    dt, rows = 1.0 / (M * U), 12
    cut = UVLM([surf], rho=1.2, wake_panels=rows, steady_wake_length=rows * dt * U)
    cut.start([X], u_ref, dt=dt, from_steady=True)
    with pytest.raises(ReferenceNotSteadyError, match="not steady"):
        LinearUVLM(cut, u_ref)
    s = UVLM([surf], rho=1.2, wake_panels=rows, wake_end="finite")
    r0 = s.start([X], u_ref, dt=dt, from_steady=True)
    assert [g.shape[0] for g in r0.wake_gamma] == [rows]
    # the wake ends where the steady horseshoe did: rows x U dt behind the trailing edge
    far = r0.wake_vertices[0][-1] - r0.wake_vertices[0][0]
    np.testing.assert_allclose(np.linalg.norm(far, axis=1), rows * dt * U, rtol=1e-12)
    lin = LinearUVLM(s, u_ref)
    assert lin.n_wake_rows == [rows]
    for _ in range(30):
        r = s.step([X], u_ref)
    assert r.total_force[2] == pytest.approx(r0.total_force[2], rel=1e-12)
    assert r.wake_gamma[0].shape[0] == rows


def _responses(e: float, lin_wake_end: str, n_steps: int = 24):
    """Nonlinear response (finite wake) minus its unperturbed march, and the linear response
    of a model built with ``lin_wake_end``: pitch-plunge of the interior rows + 1-cos gust."""
    surf, X0 = deformed_wing()
    dt, rows = 1.0 / (M * U), 12

    def solver(end):
        s = UVLM([surf], rho=1.2, wake_panels=rows, wake_end=end, steady_wake_length=1e4)
        s.start([X0], u_ref, dt=dt, from_steady=True)
        return s

    s = solver("finite")
    lin = LinearUVLM(solver(lin_wake_end), u_ref)
    start = s.checkpoint()
    out = []
    for amp in (0.0, e):
        s.restore(start)
        g = _gust(amp)
        f = []
        for n in range(1, n_steps + 1):
            X, V = _motion(X0, n, amp, interior_only=True)
            r = s.step([X], lambda p, t, g=g: u_ref(p, t) + g(p, t), velocities=[V])
            f.append(r.forces.vertex[0].ravel())
        out.append(np.array(f))
    g = _gust(e)
    us = []
    for n in range(1, n_steps + 1):
        X, V = _motion(X0, n, e, interior_only=True)
        us.append(lin.input_vector(X - X0, V) + _gust_part(lin, g, lin.t_ref + n * lin.dt))
    return out[1] - out[0], lin.simulate(np.array(us))


def test_linear_finite_wake_minus_nonlinear_is_second_order():
    """Reference: the nonlinear UVLM with the same finite wake (12 rows = 3 chords, so shed
    vorticity leaves it within the 24 steps).  Pitch + plunge (interior rows) + 1-cos gust of
    amplitude e = 0.02, 0.01, 0.005: the error falls by 4 ± 0.6 per halving of e and is < 2 e
    of the response, as for the semi-infinite wake (test_aero_linear.py).  The linear model of
    the semi-infinite wake is a different model: its error is first order in e (ratio at the
    last halving < 2.6; measured 2.80, 1.99), i.e. the test tells the two wakes apart."""
    for end, second_order in (("finite", True), ("semi-infinite", False)):
        errs, rel = [], []
        for e in (0.02, 0.01, 0.005):
            dy_nl, dy_lin = _responses(e, end)
            errs.append(np.abs(dy_lin - dy_nl).max())
            rel.append(errs[-1] / np.abs(dy_nl).max())
        ratios = [errs[0] / errs[1], errs[1] / errs[2]]
        if second_order:
            assert all(3.4 < r < 4.6 for r in ratios), (ratios, errs)
            assert rel[-1] < 2 * 0.005, rel
        else:
            assert ratios[-1] < 2.6, (ratios, errs)
