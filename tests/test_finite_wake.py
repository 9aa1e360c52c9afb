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
    its deficit 1 - Γ/Γ_∞ within 3 % of the 2-D deficit (measured 0.5-2.5 % for L = 0.5-4 c;
    the rest is the finite span: at AR = 1600, 160 panels, 0.1-0.8 %)."""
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


# ---- the HALE: trim, flight and monolithic system with the same finite wake ----------------
HALE_DT, HALE_ROWS = 0.05, 10  # a 15 m wake (15 chords) at 30 m/s


@pytest.fixture(scope="module")
def hale():
    from flexgym.aeroelastic.coupled import CoupledSimulation
    from flexgym.aeroelastic.trim import trim_level_flight
    from flexgym.aircraft.hale import AIR_DENSITY, FLIGHT_SPEED, build_hale
    from flexgym.linear import monolithic as mono

    aircraft = build_hale(25.0, 0.25, 4, 4)
    uv = UVLM(aircraft.aero_map.surfaces, rho=AIR_DENSITY, wake_panels=HALE_ROWS,
              wake_end="finite", dt=HALE_DT)  # fmt: skip
    finite = trim_level_flight(aircraft, FLIGHT_SPEED, AIR_DENSITY, tol=1e-9, uvlm=uv)
    semi = trim_level_flight(aircraft, FLIGHT_SPEED, AIR_DENSITY, tol=1e-9)
    sim = CoupledSimulation(aircraft, finite, dt=HALE_DT, wake_panels=HALE_ROWS,
                            wake_end="finite", max_coupling_iterations=12,
                            coupling_tol=1e-9)  # fmt: skip
    return sim, semi, mono.build_monolithic(sim)


def _drift(sim, steps: int = 10) -> float:
    o0 = sim.reset()
    for _ in range(steps):
        o = sim.step()
    return abs(o.alpha - o0.alpha)


def test_hale_trim_flight_and_linearization_share_the_finite_wake(hale):
    """The HALE (σ = 25, 4 elements per semi-span, M = 4) trimmed with a 10-row finite wake
    (15 m at 30 m/s): the trim records the wake (15 m) and needs a larger angle of attack than
    with the semi-infinite wake (the finite wake's lift deficit; measured 5.522 against
    5.456 deg); the nonlinear flight started from it stays in level flight (angle of attack
    within 1e-8 rad over 10 steps; measured 2.5e-11, against 1.1e-3 rad when it starts from
    the semi-infinite trim); the monolithic system accepts the trim as an equilibrium
    (residual < 1e-6) and LinearUVLM the wake as steady."""
    sim, semi, system = hale
    assert sim.trim.wake_length == pytest.approx(HALE_ROWS * HALE_DT * 30.0, rel=1e-12)
    assert semi.wake_length is None
    assert sim.trim.alpha > semi.alpha
    assert _drift(sim) < 1e-8
    assert max(system.info["equilibrium"].values()) < 1e-6
    assert system.info["n_w"] == HALE_ROWS * sum(s.N for s in sim.aircraft.aero_map.surfaces)
    # the check below is what keeps a trim of another wake out; bypassed, the flight drifts
    import copy

    other = copy.copy(sim)
    other.trim = semi
    assert _drift(other) > 1e-4


def test_a_trim_of_another_wake_is_refused(hale):
    """A flight or linearization with a finite wake about a trim of the semi-infinite wake (or
    the other way round, or another length) is no equilibrium: ValueError naming both."""
    from flexgym.aeroelastic.coupled import CoupledSimulation
    from flexgym.linear.flight import build_flight_model

    sim, semi, _ = hale
    with pytest.raises(ValueError, match="semi-infinite wake, the simulation uses a finite"):
        CoupledSimulation(sim.aircraft, semi, dt=HALE_DT, wake_panels=HALE_ROWS,
                          wake_end="finite")  # fmt: skip
    with pytest.raises(ValueError, match="finite .15 m. wake, the simulation uses a semi"):
        CoupledSimulation(sim.aircraft, sim.trim, dt=HALE_DT, wake_panels=HALE_ROWS)
    with pytest.raises(ValueError, match="finite .15 m. wake, the simulation uses a finite .30"):
        CoupledSimulation(sim.aircraft, sim.trim, dt=HALE_DT, wake_panels=2 * HALE_ROWS,
                          wake_end="finite")  # fmt: skip
    with pytest.raises(ValueError, match="semi-infinite wake, the simulation uses a finite"):
        build_flight_model(sim.aircraft, semi, None, HALE_DT, HALE_ROWS, wake_end="finite")


def test_hale_linear_finite_wake_matches_nonlinear(hale):
    """Aileron pulse 0.01 / 0.005 rad for 0.5 s with the finite wake in both models: the
    monolithic system against the nonlinear flight, with test_monolithic.py's reference and
    tolerances (O(a) frozen-wake part < 5 % of the response, error ratio per halving > 1.8)."""
    from test_monolithic import ANTISYMMETRIC, _compare

    sim, _, system = hale
    _compare(sim, system, "aileron", 0.01, ANTISYMMETRIC)


def test_build_simulation_trims_with_the_finite_wake_and_caches_it(tmp_path):
    """The scenario builder solves the trim with the simulation's finite wake, keys the cache
    on it and restores the wake length from the cache; the semi-infinite trim is another
    file."""
    from flexgym.scenarios.hale import build_simulation

    kw = dict(sigma=25.0, n_elements_semispan=4, chordwise_panels=4, dt=HALE_DT,
              wake_panels=HALE_ROWS, cache_dir=tmp_path)  # fmt: skip
    first = build_simulation(wake_end="finite", **kw)
    again = build_simulation(wake_end="finite", **kw)
    assert first.trim.wake_length == again.trim.wake_length == pytest.approx(15.0)
    assert again.trim.alpha == first.trim.alpha and again.wake_end == "finite"
    semi = build_simulation(**kw)
    assert semi.trim.wake_length is None and semi.trim.alpha < first.trim.alpha
    assert len(list(tmp_path.glob("trim_*.npz"))) == 2
    with pytest.raises(ValueError, match="wake_end must be one of"):
        build_simulation(wake_end="none", **kw)


def test_banked_start_resolves_the_shape_with_the_trim_wake(hale):
    """The banked start's static re-solve (perturbed_equilibrium) uses the trim's wake: at zero
    bank it returns the trimmed shape (tip within 1e-6 m; with the semi-infinite wake's lift
    the finite-wake trim's shape would move by the lift difference)."""
    from flexgym.aeroelastic.trim import perturbed_equilibrium

    sim, _, _ = hale
    st = perturbed_equilibrium(sim.aircraft, sim.trim, 0.0)
    np.testing.assert_allclose(st.pos, sim.trim.state.pos, rtol=0, atol=1e-6)


def test_finite_wake_results_replay(tmp_path):
    """validation/results/finite_wake.json (quoted in docs/stability.md) against its script:
    the σ = 25, 10-row finite case re-run through run_case, trim and flight modes within the
    replay tolerance of tests/test_replay.py (1e-5 of each value's scale); and the file's own
    trend: every finite wake trims at a larger angle of attack than the semi-infinite one, and
    the excess falls with the wake length."""
    import json
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root / "validation"))
    from finite_wake import run_case

    stored = json.loads((root / "validation" / "results" / "finite_wake.json").read_text())
    cases = stored["cases"]
    ref = next(c for c in cases if c["sigma"] == 25.0 and c["wake_rows"] == 10
               and c["wake_end"] == "finite")  # fmt: skip
    new = run_case(25.0, "finite", 10, stored["settings"]["elements"], str(tmp_path))
    for key in ("alpha_deg", "thrust_n", "elevator_deg", "wake_length_m"):
        assert new[key] == pytest.approx(ref[key], rel=1e-5), key
    for name in ("phugoid", "Dutch roll", "spiral"):
        lam, lam0 = (complex(c["modes"][name]["re"], c["modes"][name]["im"]) for c in (new, ref))
        assert abs(lam - lam0) < 1e-5 * abs(lam0), name
    for sigma in {c["sigma"] for c in cases}:
        semi = next(c for c in cases if c["sigma"] == sigma and c["wake_end"] == "semi-infinite")
        finite = sorted((c for c in cases if c["sigma"] == sigma and c["wake_end"] == "finite"),
                        key=lambda c: c["wake_rows"])  # fmt: skip
        excess = np.array([c["alpha_deg"] - semi["alpha_deg"] for c in finite])
        assert np.all(excess > 0) and np.all(np.diff(excess) < 0), (sigma, excess)


def test_linear_aero_flight_with_the_finite_wake(tmp_path):
    """The Eq. 14 flight (modal structure, linear UVLM) built by the scenario builder with a
    finite wake: its trim is the finite wake's (larger angle of attack than the semi-infinite
    one) and the flight started from it stays level (angle of attack within 1e-6 rad over 10
    steps; measured 3e-9), i.e. the linear model is about the same wake as the trim."""
    from flexgym.scenarios.hale import build_simulation

    kw = dict(sigma=25.0, n_elements_semispan=4, chordwise_panels=4, dt=HALE_DT,
              wake_panels=HALE_ROWS, n_modes=6, cache_dir=tmp_path)  # fmt: skip
    finite = build_simulation("modal", aero="linear", wake_end="finite", **kw)
    semi = build_simulation("modal", aero="linear", **kw)
    assert finite.trim.wake_length == pytest.approx(15.0) and semi.trim.wake_length is None
    assert finite.trim.alpha > semi.trim.alpha
    assert _drift(finite) < 1e-6
