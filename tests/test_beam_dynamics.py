"""Beam tangents, modes and time marching against exact and published references.

References:
* consistent tangents: central finite differences of the residual (truncation ~1e-10 relative);
* A3 (docs/references.md#A3): clamped-free Euler-Bernoulli ω_n = (β_n L)² √(EI/m L⁴),
  β_n L = 1.87510407, 4.69409113, 7.85475744;
* A4: Patil wing 2.2428, 14.0555, 31.0456 (torsion), 31.7183 (edge), 39.3559 rad/s. These are
  Euler-Bernoulli / St Venant values: the sections below carry the torsional inertia only (no
  rotary inertia of bending), as those theories assume;
* free vibration period of the nonlinear integrator at small amplitude = 2π/ω_1 of the modes;
* rigid-body dynamics of the same inertia (Euler's equations integrated by scipy's RK45);
* free flight: exact conservation of linear/angular momentum and energy in continuous time;
  Newmark conserves them to O(Δt²), which the tests check as a convergence order.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexgym.structure import (
    BeamState,
    NewmarkIntegrator,
    NodalLoads,
    Section,
    StructureBuilder,
    clamped_modes,
    solve_static,
)
from flexgym.structure.assembly import Assembler, scatter
from flexgym.structure.outputs import momenta, strain_energy


def random_structure(seed=0):
    rng = np.random.default_rng(seed)
    s = rng.normal(size=(6, 6))
    mm = rng.normal(size=(6, 6))
    sec = Section(s @ s.T + 6 * np.eye(6), mm @ mm.T + np.eye(6))
    b = StructureBuilder()
    n0 = b.add_node([0, 0, 0])
    i1 = b.add_straight_beam(n0, [2, 0.3, 0], 2, sec, [0, 1, 0])
    i2 = b.add_straight_beam(i1[-1], [2.5, 1.5, 0.4], 2, sec, [0, 0, 1], order=2)
    b.add_lumped_mass(i2[-1], 2.0, [0.1, 0.2, 0.3], [0.1, 0.2, -0.1])
    b.clamp(n0)
    return b.build(), i1, i2, rng


def test_tangents_match_finite_differences():
    model, i1, i2, rng = random_structure()
    st = BeamState.undeformed(model.nodes0)
    fn = model.free_nodes
    for f in ("pos", "rot", "vel", "rotvel", "acc", "rotacc"):
        getattr(st, f)[fn] += 0.3 * rng.normal(size=(len(fn), 3))
    st.beta = rng.normal(size=6)
    st.beta_dot = rng.normal(size=6)
    ld = NodalLoads(model.n_nodes)
    ld.follower_force[i2[-1]] = [1, 2, 3]
    ld.follower_moment[i1[2]] = [0.5, -1, 2]
    ld.dead_force[i1[-1]] = [3, 1, -1]
    ld.offset[i2[-1]] = [0.2, 0.1, 0.3]
    ld.body_moment[i2[1]] = [1, 1, 1]
    g = np.array([0.3, -0.2, 9.8])
    asm = Assembler(model)
    c = (0.7, 1.3, 2.1)  # arbitrary Newmark-like weights of (q, q̇, q̈)
    asm.evaluate(st, ld, g, factors=c)
    jac = asm.matrix(True).toarray()
    n, ns, h = model.n_dof, model.n_struct, 1e-6
    fd = np.zeros((n, n))
    for j in range(n):
        cols = []
        for sgn in (1, -1):
            s2 = st.copy()
            e = np.zeros(n)
            e[j] = sgn * h
            if j < ns:
                scatter(model, s2, c[0] * e[:ns], ("pos", "rot"))
                scatter(model, s2, c[1] * e[:ns], ("vel", "rotvel"))
                scatter(model, s2, c[2] * e[:ns], ("acc", "rotacc"))
            else:
                s2.beta = s2.beta + c[1] * e[ns:]
                s2.beta_dot = s2.beta_dot + c[2] * e[ns:]
            cols.append(asm.evaluate(s2, ld, g, factors=c, jacobian=False).copy())
        fd[:, j] = (cols[0] - cols[1]) / (2 * h)
    assert np.abs(jac - fd).max() < 1e-8 * np.abs(fd).max()


def wing(n_elements, sigma=1.0, rotary=1e-6, order=3):
    sec = Section.from_properties(
        1e9, 1e9, 1e9, 1e4 * sigma, 2e4 * sigma, 4e6 * sigma, 0.75, [0.1, rotary, rotary]
    )
    b = StructureBuilder()
    root = b.add_node([0.0, 0.0, 0.0])
    ids = b.add_straight_beam(root, [0, 16, 0], n_elements, sec, [1, 0, 0], order=order)
    b.clamp(root)
    return b.build(), ids


def test_cantilever_euler_bernoulli_frequencies(record):
    # A3 with EI = m = L = 1: tolerances 0.1% (1st), 0.5% (2nd, 3rd), 8 quadratic elements
    sec = Section.from_properties(1e7, 1e7, 1e7, 1.0, 1.0, 1.0, 1.0, [1e-8, 1e-8, 1e-8])
    b = StructureBuilder()
    root = b.add_node([0, 0, 0])
    b.add_straight_beam(root, [1, 0, 0], 8, sec, [0, 1, 0])
    b.clamp(root)
    w = clamped_modes(b.build(), 6).frequencies
    flap = w[::2][:3]  # y and z bending coincide (EI_y = EI_z): take one of each pair
    exact = np.array([1.87510407, 4.69409113, 7.85475744]) ** 2
    for i, tol in enumerate((1e-3, 5e-3, 5e-3)):
        record(
            f"A3 cantilever bending mode {i + 1}",
            flap[i],
            exact[i],
            tol,
            "Euler-Bernoulli (beta_n L)^2",
            unit="rad/s",
            kind="validation",
        )
    assert abs(flap[0] / exact[0] - 1) < 1e-3
    assert np.all(np.abs(flap[1:] / exact[1:] - 1) < 5e-3)


def test_patil_wing_frequencies(record):
    # A4: 16 three-noded elements; tolerances 0.2%, 0.5%, 0.5%, 0.5%, 1% (docs/references.md#A4)
    model, _ = wing(16)
    w = clamped_modes(model, 5).frequencies
    exact = np.array([2.2428, 14.0555, 31.0456, 31.7183, 39.3559])
    tol = np.array([2e-3, 5e-3, 5e-3, 5e-3, 1e-2])
    names = ["1st flap", "2nd flap", "1st torsion", "1st edge", "3rd flap"]
    for i, name in enumerate(names):
        record(
            f"A4 Patil wing {name}",
            w[i],
            exact[i],
            tol[i],
            "EB / St Venant (docs/references.md#A4)",
            unit="rad/s",
            kind="validation",
        )
    assert np.all(np.abs(w / exact - 1) < tol), w


def test_free_vibration_period_matches_first_mode(record):
    # small tip-load release of the Patil wing; period from zero crossings vs 2π/ω1 (0.5%),
    # with α = 0 (no numerical damping) and Δt = T/100 (Newmark period error ~ (ωΔt)²/12 = 3e-4)
    model, ids = wing(8)
    w1 = clamped_modes(model, 1).frequencies[0]
    loads = NodalLoads(model.n_nodes)
    loads.dead_force[ids[-1]] = [0, 0, 0.01]
    st0 = solve_static(model, loads).state
    period = 2 * np.pi / w1
    integ = NewmarkIntegrator(model, period / 100, newmark_damping=0.0)
    integ.initialize(st0)
    z = [st0.pos[ids[-1], 2]]
    integ.run(250, callback=lambda s: z.append(s.pos[ids[-1], 2]))
    z = np.array(z[1:])
    t = integ.dt * np.arange(1, len(z) + 1)
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    tc = t[up] - z[up] * integ.dt / (z[up + 1] - z[up])
    measured = np.diff(tc).mean()
    record(
        "Newmark free-vibration period (Patil wing)",
        measured,
        period,
        5e-3,
        "2 pi / omega_1 of the linearized modes",
        unit="s",
        kind="verification",
    )
    assert abs(measured / period - 1) < 5e-3


def test_numerical_damping_decays_free_vibration():
    # α > 0 must dissipate (Géradin & Rixen): the amplitude after 3 periods is smaller with α = 0.05
    model, ids = wing(4)
    loads = NodalLoads(model.n_nodes)
    loads.dead_force[ids[-1]] = [0, 0, 0.01]
    st0 = solve_static(model, loads).state
    amp = {}
    for alpha in (0.0, 0.05):
        integ = NewmarkIntegrator(model, 0.1, newmark_damping=alpha)
        integ.initialize(st0)
        integ.run(int(3 * 2.8 / 0.1))
        zs = []
        integ.run(30, callback=lambda s, zs=zs: zs.append(abs(s.pos[ids[-1], 2])))
        amp[alpha] = max(zs)
    assert amp[0.05] < 0.9 * amp[0.0]


def flying_frame(stiffness=1.0):
    # Simo & Vu-Quoc-type free beam: two members at a right angle (6 and 8 long)
    sec = Section.from_properties(
        1e4 * stiffness,
        1e4 * stiffness,
        1e4 * stiffness,
        5e2 * stiffness,
        5e2 * stiffness,
        5e2 * stiffness,
        1.0,
        [20, 10, 10],
    )
    b = StructureBuilder()
    n0 = b.add_node([0, 0, 0])
    ids1 = b.add_straight_beam(n0, [6, 0, 0], 3, sec, [0, 1, 0])
    ids2 = b.add_straight_beam(ids1[-1], [6, 8, 0], 4, sec, [0, 0, 1])
    b.clamp(n0)
    return b.build(), ids2[-1]


def _pulse(t):
    # hat: 0 -> 1 at t = 2.5 -> 0 at t = 5 (Simo & Vu-Quoc's flying beams)
    return t / 2.5 if t <= 2.5 else ((5 - t) / 2.5 if t <= 5 else 0.0)


def _pulse_loads(model, tip):
    def loads(t, st):
        ld = NodalLoads(model.n_nodes)
        f = 80 * _pulse(t)
        ld.dead_force[tip] = [0, 0, f / 10]
        ld.dead_moment[tip] = [0, f, f / 2]
        return ld

    return loads


def _conservation_drift(model, loads, dt, conserve, t_end=10.0):
    integ = NewmarkIntegrator(model, dt, loads=loads, free_flying=True, newmark_damping=0.0,
                              conserve_momentum=conserve)  # fmt: skip
    integ.initialize(BeamState.undeformed(model.nodes0))
    integ.run(int(round(5 / dt)))
    m0 = momenta(model, integ.state)
    e0 = m0.kinetic_energy + strain_energy(model, integ.state)
    integ.run(int(round((t_end - 5) / dt)))
    m1 = momenta(model, integ.state)
    e1 = m1.kinetic_energy + strain_energy(model, integ.state)
    return (
        np.linalg.norm(m1.linear_g - m0.linear_g) / np.linalg.norm(m0.linear_g),
        np.linalg.norm(m1.angular_g - m0.angular_g) / np.linalg.norm(m0.angular_g),
        abs(e1 - e0) / e0,
        m0,
    )


def test_momentum_projection_over_repeated_coupling_passes():
    # A strongly coupled caller (CoupledSimulation) redoes each step from the same state with an
    # updated load guess; the projection's Φ^n must stay the loads the previous step ended with,
    # not the current guess. Reference: the trapezoidal impulse of the hat pulse sampled at the
    # steps, ∫_0^2.5 F_z dt = 8 · 2.5 / 2 = 10 exactly; taking Φ^n from the second pass's guess
    # (the bug that made the first committed HALE roll results O(Δt) wrong) gives
    # 10 + Δt/2 · 8 = 10.2 at Δt = 0.05.
    model, tip = flying_frame()
    guess = {"f": 0.0}

    def loads(t, st):
        ld = NodalLoads(model.n_nodes)
        ld.dead_force[tip] = [0.0, 0.0, guess["f"]]
        return ld

    dt = 0.05
    integ = NewmarkIntegrator(model, dt, loads=loads, free_flying=True, newmark_damping=0.0,
                              conserve_momentum=True)  # fmt: skip
    integ.initialize(BeamState.undeformed(model.nodes0))
    for n in range(int(round(2.5 / dt))):
        start = integ.checkpoint()
        for f in (8.0 * _pulse(n * dt), 8.0 * _pulse((n + 1) * dt)):  # old force, then new
            integ.restore(start)
            guess["f"] = f
            integ.step()
    assert momenta(model, integ.state).linear_g[2] == pytest.approx(10.0, abs=1e-9)


def test_free_flight_conserves_momentum_to_round_off(record):
    # Simo & Vu-Quoc-type right-angle frame after a hat-shaped load pulse (t <= 5): with the
    # momentum projection, linear and angular momentum stay constant to round-off (1e-12) for
    # any Δt; energy (α = 0) is bounded and its drift falls as O(Δt²) (ratio > 3 per halving)
    model, tip = flying_frame()

    loads = _pulse_loads(model, tip)
    energy = []
    for dt in (0.1, 0.05):
        lin, ang, en, m0 = _conservation_drift(model, loads, dt, conserve=True)
        assert lin < 1e-12 and ang < 1e-12, (lin, ang)
        energy.append(en)
        # the impulse of the pulse, ∫F_z dt = 8 · 5 / 2 = 20, is exact for the trapezoidal
        # momentum balance on a piecewise-linear load sampled at its corners
        assert abs(m0.linear_g[2] - 20.0) < 1e-9
    record(
        "free flight: linear momentum drift after the pulse (dt 0.05)",
        lin,
        0.0,
        "1e-12 abs",
        "exact conservation",
        passed=lin < 1e-12,
        kind="verification",
    )
    assert energy[0] / energy[1] > 3.0 and energy[1] < 2e-3, energy


def test_plain_newmark_momentum_drift_is_second_order():
    # the paper's plain Newmark on Eq. (3): drift O(Δt²) (halving Δt cuts it > 3x)
    model, tip = flying_frame()

    loads = _pulse_loads(model, tip)
    d = [_conservation_drift(model, loads, dt, conserve=False)[:3] for dt in (0.1, 0.05)]
    assert np.all(np.array(d[0]) / np.array(d[1]) > 3.0), d


def test_flying_spaghetti_3d(record):
    # Simo & Vu-Quoc (1988) 3-D flying spaghetti (references A5): L = 10 from (6, 0) to (0, 8),
    # EA = GA = 1e4, GJ = EI = 5e2, ρA = 1, ρI = (20, 10, 10); dead loads at the (6, 0) end:
    # M2 = 200·hat(t), M3 = M2/2, F1 = M2/10. Published results are figures only, so the checks
    # are the invariants: after t = 5 momentum is constant to round-off and the energy (α = 0)
    # to the O(Δt²) drift (< 0.5% over 5 s at Δt = 0.05)
    sec = Section.from_properties(1e4, 1e4, 1e4, 5e2, 5e2, 5e2, 1.0, [20.0, 10.0, 10.0])
    b = StructureBuilder()
    end = b.add_node([6.0, 0.0, 0.0])
    b.add_straight_beam(end, [0.0, 8.0, 0.0], 10, sec, [0, 0, 1])
    b.clamp(end)
    model = b.build()

    def loads(t, st):
        ld = NodalLoads(model.n_nodes)
        m2 = 200.0 * _pulse(t)
        ld.dead_force[end] = [m2 / 10.0, 0.0, 0.0]
        ld.dead_moment[end] = [0.0, m2, m2 / 2.0]
        return ld

    lin, ang, en, _ = _conservation_drift(model, loads, 0.05, conserve=True)
    record(
        "flying spaghetti: energy drift t = 5..10 s (dt 0.05, alpha 0)",
        en,
        0.0,
        "0.5% abs",
        "exact conservation (continuous)",
        passed=en < 5e-3,
        kind="verification",
    )
    assert lin < 1e-12 and ang < 1e-12
    assert en < 5e-3


def test_stiff_free_beam_follows_rigid_body_euler_equations():
    # rigid limit: a very stiff L-frame spinning about a non-principal axis, no loads, CG at rest;
    # ω_A(t) vs Euler's equations J ω̇ + ω × J ω = 0 with J the frame's inertia about its CG
    # (computed from the same model's mass matrix); tolerance 1% of |ω| over 4 s with Δt = 0.01
    model, _ = flying_frame(stiffness=1e4)
    from flexgym.structure.linear import tangent_matrices

    mrr = tangent_matrices(model, with_rigid=True).mass.toarray()[-6:, -6:]
    mass = mrr[0, 0]
    blk = mrr[:3, 3:]  # = −m r̃_cg (M_RR = [[m I, −m r̃], [m r̃, J_A]])
    r_cg = np.array([blk[1, 2], blk[2, 0], blk[0, 1]]) / mass
    rc = np.array([[0, -r_cg[2], r_cg[1]], [r_cg[2], 0, -r_cg[0]], [-r_cg[1], r_cg[0], 0]])
    j_cg = mrr[3:, 3:] + mass * rc @ rc
    w0 = np.array([0.3, -0.2, 0.5])
    st = BeamState.undeformed(model.nodes0)
    st.beta[3:] = w0
    st.beta[:3] = -np.cross(w0, r_cg)  # v_A = v_cg + ω × (r_A − r_cg) with v_cg = 0
    integ = NewmarkIntegrator(model, 0.01, free_flying=True, newmark_damping=0.0)
    integ.initialize(st)
    ws = []
    integ.run(400, callback=lambda s: ws.append(s.beta[3:].copy()))
    jinv = np.linalg.inv(j_cg)
    sol = solve_ivp(
        lambda t, w: -jinv @ np.cross(w, j_cg @ w), (0, 4), w0, rtol=1e-10, atol=1e-12,
        t_eval=0.01 * np.arange(401),
    )  # fmt: skip
    err = np.abs(np.array(ws) - sol.y.T).max()
    assert err < 1e-2 * np.linalg.norm(w0), err


@pytest.mark.parametrize("bad", ["nan_load", "dt"])
def test_bad_dynamic_input(bad):
    model, tip = flying_frame()
    from flexgym.structure import BeamInputError

    if bad == "dt":
        with pytest.raises(BeamInputError, match="time step"):
            NewmarkIntegrator(model, 0.0)
    else:
        ld = NodalLoads(model.n_nodes)
        ld.dead_force[tip] = [np.nan, 0, 0]
        integ = NewmarkIntegrator(model, 0.1, loads=ld, free_flying=True)
        with pytest.raises(BeamInputError, match="not finite"):
            integ.initialize(BeamState.undeformed(model.nodes0))


def test_failed_step_is_retried_as_half_steps(monkeypatch):
    # a Newton failure at the full Δt falls back to two half steps that end at t + Δt and
    # reproduce a run made with Δt/2 from the start
    model, ids = wing(4)
    loads = NodalLoads(model.n_nodes)
    loads.dead_force[ids[-1]] = [0, 0, 0.01]
    st0 = solve_static(model, loads).state
    ref = NewmarkIntegrator(model, 0.05)
    ref.initialize(st0)
    integ = NewmarkIntegrator(model, 0.1)
    integ.initialize(st0)
    integ.state = ref.state.copy()  # the same start (initial accelerations depend on Δt)
    ref.run(2)
    real = integ._step_once

    def flaky(*args):
        if integ.dt > 0.075:
            from flexgym.structure import ConvergenceError

            raise ConvergenceError("forced")
        return real(*args)

    monkeypatch.setattr(integ, "_step_once", flaky)
    integ.step()
    assert np.isclose(integ.state.time, 0.1) and integ.dt == 0.1
    assert np.allclose(integ.state.pos, ref.state.pos, atol=1e-12)


def test_an_attempt_that_can_still_be_halved_stops_after_split_after(monkeypatch):
    """While a step can still be split, its Newton gets SPLIT_AFTER iterations; the last level
    (Δt/8) gets max_iterations, and a failure there is raised with its full history."""
    import flexgym.structure.dynamic as dynamic
    from flexgym.structure import ConvergenceError

    model, ids = wing(4)
    loads = NodalLoads(model.n_nodes)
    loads.dead_force[ids[-1]] = [0, 0, 0.01]
    integ = NewmarkIntegrator(model, 0.1, loads=loads, max_iterations=7)
    integ.initialize(BeamState.undeformed(model.nodes0))
    integ.tol = 0.0  # never converges: every attempt runs to its limit
    monkeypatch.setattr(dynamic, "SPLIT_AFTER", 3)
    lengths = []
    real = integ._step_once

    def counted(*args):
        try:
            return real(*args)
        except ConvergenceError as exc:
            lengths.append((round(integ.dt, 4), len(exc.history)))
            raise

    monkeypatch.setattr(integ, "_step_once", counted)
    with pytest.raises(ConvergenceError) as info:
        integ.step()
    assert lengths == [(0.1, 3), (0.05, 3), (0.025, 3), (0.0125, 7)]
    assert len(info.value.history) == 7 and "in 7 iterations" in str(info.value)


def test_gathered_newton_matrix_is_the_bsr_conversion():
    """Reference: scipy's BSR -> CSC conversion of the 6x6 blocks. The cached gather layout of
    BeamModel.sparse_matrix must give the same matrix entry by entry (pattern and values),
    with and without the rigid-body rows, for blocks other than the ones it was built from."""
    model, _ = flying_frame()
    rng = np.random.default_rng(3)
    for with_rigid in (True, False, True):
        blocks = rng.normal(size=(model.n_blocks, 6, 6))
        a = model.sparse_matrix(blocks, with_rigid)
        b = model._sparse_matrix(blocks, with_rigid)
        assert model._csc_layout[with_rigid] is not None  # the gather was taken
        assert np.array_equal(a.indptr, b.indptr) and np.array_equal(a.indices, b.indices)
        assert np.array_equal(a.data, b.data)


def test_load_blocks_are_the_block_pattern_lookups():
    """BeamModel.load_blocks (per-node tables built once) must give, for any loaded nodes, the
    (node, node) and (rigid, node) block numbers of the block pattern, -1 for clamped nodes."""
    model, _ = flying_frame()
    rng = np.random.default_rng(0)
    for _ in range(3):
        nodes = np.sort(rng.choice(model.n_nodes, size=5, replace=False))
        nb, rb = model.load_blocks(nodes)
        b = model._bindex
        assert nb.tolist() == [model._ids.get((b[n], b[n]), -1) for n in nodes]
        assert rb.tolist() == [model._ids.get((model._rig, b[n]), -1) for n in nodes]
    nb, rb = model.load_blocks(np.array([model.clamped[0]]))
    assert nb.tolist() == [-1] and rb.tolist() == [-1]
    assert model.load_blocks(np.zeros(0, np.int64))[0].shape == (0,)


def _assert_same_flight(a: BeamState, b: BeamState, rtol: float = 1e-9) -> None:
    """Two free-flight end states equal to ``rtol`` of each field's scale (Newton's tolerance)."""
    for f in ("pos", "rot", "vel", "rotvel", "beta"):
        ref = getattr(a, f)
        assert np.abs(getattr(b, f) - ref).max() <= rtol * (1.0 + np.abs(ref).max()), f


def test_natural_column_order_gives_the_same_flight(monkeypatch):
    """Reference: the flying frame's pulse response with SuperLU's default column order
    (COLAMD). The natural order of the Newton factorizations must give the same states to
    1e-9 relative after 5 s (Newton tolerance 1e-9)."""
    import flexgym.structure.dynamic as dynamic

    model, tip = flying_frame()
    out = []
    monkeypatch.setattr(dynamic, "NEWTON_SOLVER", "superlu")
    for order in ("COLAMD", "NATURAL"):
        monkeypatch.setattr(dynamic, "NEWTON_COLUMN_ORDER", order)
        integ = NewmarkIntegrator(model, 0.1, loads=_pulse_loads(model, tip), free_flying=True)
        integ.initialize(BeamState.undeformed(model.nodes0))
        integ.run(50)
        out.append(integ.state)
    _assert_same_flight(*out)


def _hale_newton_matrix(with_rigid):
    """The HALE's Newmark Newton matrix (blocks) at its undeformed shape, Δt = 0.05 s."""
    from flexgym.aircraft.hale import build_hale

    model = build_hale().model
    integ = NewmarkIntegrator(model, 0.05, free_flying=with_rigid)
    h, bn = integ.dt, integ.beta_n
    st = BeamState.undeformed(model.nodes0)
    st.beta = np.array([30.0, 0.0, 1.0, 0.1, 0.05, 0.02])  # flying and turning
    integ.asm.evaluate(st, NodalLoads(model.n_nodes), np.array([0.0, 0.0, 9.81]),
                       factors=(1.0, integ.gamma / (bn * h), 1.0 / (bn * h * h)))  # fmt: skip
    return model, integ


@pytest.mark.parametrize("with_rigid", [True, False])
def test_banded_newton_solve_matches_dense_lu(with_rigid):
    """Reference: LAPACK's dense LU (numpy.linalg.solve) of the same HALE Newton matrix (cond ~
    3e9 in free flight). The banded solve with the rigid-body border must reach the dense
    solve's backward error: relative residual within 10x of it (and <= 1e-6), the solutions
    within 1e-6 relative (cond x round-off)."""
    model, integ = _hale_newton_matrix(with_rigid)
    layout = model.banded_layout(integ.asm.blocks, with_rigid)
    assert layout is not None and (layout.kl, layout.ku) == (17, 17)
    assert layout.n_border == (6 if with_rigid else 0)
    a = integ.asm.matrix(with_rigid=with_rigid).toarray()
    b = np.random.default_rng(0).normal(size=a.shape[0])
    x = layout.factorize(integ.asm.blocks).solve(b)
    x_ref = np.linalg.solve(a, b)
    res, res_ref = (np.abs(a @ y - b).max() / np.abs(b).max() for y in (x, x_ref))
    assert res <= max(10 * res_ref, 1e-14) and res <= 1e-6
    assert np.abs(x - x_ref).max() <= 1e-6 * np.abs(x_ref).max()


def test_banded_solver_gives_the_same_flight_as_superlu(monkeypatch):
    """Reference: the flying frame's pulse response with SuperLU's Newton solves. The banded
    solves must give the same states to 1e-9 relative after 5 s (Newton tolerance 1e-9)."""
    import flexgym.structure.dynamic as dynamic

    model, tip = flying_frame()
    out = []
    for solver in ("superlu", "banded"):
        monkeypatch.setattr(dynamic, "NEWTON_SOLVER", solver)
        integ = NewmarkIntegrator(model, 0.1, loads=_pulse_loads(model, tip), free_flying=True)
        integ.initialize(BeamState.undeformed(model.nodes0))
        assert (integ._newton_factorization().__class__.__name__ == "BandedFactorization") is (
            solver == "banded")  # fmt: skip
        integ.run(50)
        out.append(integ.state)
    _assert_same_flight(*out)


def test_banded_solver_falls_back_and_reports_singular(monkeypatch):
    """A pattern wider than MAX_BAND_FRACTION of the block is left to SuperLU; a singular
    matrix raises as SuperLU does (RuntimeError), which Newmark reports as ConvergenceError."""
    import flexgym.structure.banded as banded

    model, integ = _hale_newton_matrix(True)
    zero = np.zeros_like(integ.asm.blocks)
    with pytest.raises(RuntimeError, match="singular"):
        model.banded_layout(zero, True).factorize(zero)
    monkeypatch.setattr(banded, "MAX_BAND_FRACTION", 0.01)
    model.__dict__.pop("_banded_layout")
    assert model.banded_layout(integ.asm.blocks, True) is None
    assert integ._newton_factorization().__class__.__name__ == "SuperLU"
