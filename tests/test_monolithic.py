"""Monolithic linear system (flexgym.linear.monolithic) against the nonlinear model.

References: the nonlinear coupled simulation (beam + UVLM in G, strongly coupled) about the
same trim, for responses; the structure's own load kernel for the force transfer; finite
differences of the nonlinear trim for steady-state gains. The HALE is discretized coarsely
(4 elements per semi-span, M = 4, Δt = 0.05 s, wake of 20 rows) to stay fast; the trim is
converged to 1e-9 W so that its residual does not drive the nonlinear reference.

Expected residual error: the linear UVLM freezes the wake geometry (Eq. 10-11), while the
nonlinear wake stays where it was shed in G; the wake's displacement relative to the moving,
deforming aircraft is a first-order effect that the linearization leaves out. The error is
therefore e(a) = c1 a + c2 a², and the tests bound both parts: the O(a) part (from two
amplitudes, 4 e(a/2) − e(a)) is the frozen-wake term, measured 0.5-3 % of the response
(larger for the very flexible σ = 1.5, whose trailing edge moves most), bounded by 5 %; and the
error must shrink at least linearly, e(a)/e(a/2) >= 1.8 (a wrong term would leave an O(1)
relative error and a ratio near 1). docs/stability.md lists the measured ratios.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexgym.aero.gusts import OneMinusCosineGust
from flexgym.aeroelastic.coupled import CoupledSimulation
from flexgym.aircraft.hale import build_hale
from flexgym.linear import monolithic as mono
from flexgym.scenarios.hale import trim_hale
from flexgym.structure import NodalLoads
from flexgym.structure.assembly import Assembler, scatter

N_STEPS = 40
FROZEN_WAKE_BOUND = 0.05
MIN_RATIO = 1.8
ANTISYMMETRIC = ["p", "r", "roll", "yaw", "sideslip", "tip_right", "tip_left",
                 "root_bending_right", "root_bending_left"]  # fmt: skip
SYMMETRIC = ["q", "pitch", "airspeed", "alpha", "load_factor", "tip_right", "tip_left",
             "root_bending_right", "root_bending_left"]  # fmt: skip


@pytest.fixture(scope="module", params=[25.0, 1.5], ids=["sigma25", "sigma1.5"])
def case(request):
    aircraft = build_hale(request.param, 0.25, 4, 4)
    trim = trim_hale(aircraft, tol=1e-9)
    sim = CoupledSimulation(aircraft, trim, dt=0.05, max_coupling_iterations=12,
                            coupling_tol=1e-9)  # fmt: skip
    system = mono.build_monolithic(sim)
    return sim, system


def _nonlinear(sim, amplitude: float, kind: str) -> np.ndarray:
    gust = _gust(amplitude) if kind == "gust" else None
    sim.reset(gust=gust.velocity if gust is not None else None)
    rows = []
    for n in range(N_STEPS):
        controls = {"aileron": amplitude if n < 10 else 0.0} if kind == "aileron" else None
        o = sim.step(controls=controls)
        rows.append(np.r_[o.rates, o.euler, o.airspeed, o.alpha, o.sideslip, o.load_factor,
                          o.tip_deflection, o.root_bending])  # fmt: skip
    return np.array(rows)


def _gust(amplitude: float) -> OneMinusCosineGust:
    # up-gust (−z_G), gradient 10 m, front 5 m ahead of A's origin at t = 0
    return OneMinusCosineGust(amplitude, 10.0, (0.0, 0.0, -1.0), front_position=(5.0, 0.0, 0.0))


def _compare(sim, system, kind: str, amplitude: float, names: list[str]) -> None:
    u = np.zeros((N_STEPS, len(system.inputs)))
    if kind == "aileron":
        u[:10, system.input_index("aileron")] = 1.0
        y_lin = system.simulate(u)
    else:
        y_lin = system.simulate(u, system.gust_inputs(_gust(1.0).velocity, N_STEPS))
    base = _nonlinear(sim, 0.0, kind)
    idx = [system.output_index(n) for n in names]
    errors, scales = [], []
    for a in (amplitude, 0.5 * amplitude):
        dy = _nonlinear(sim, a, kind) - base
        errors.append(np.abs(dy - a * y_lin)[:, idx].max(axis=0))
        scales.append(np.abs(a * y_lin)[:, idx].max(axis=0))
    e1, e2 = errors
    linear_part = np.maximum(4.0 * e2 - e1, 0.0) / scales[0]
    ratio = e1 / np.maximum(e2, 1e-300)
    report = {n: (f"{e / s:.2e}", f"O(a) {lp:.2e}", f"ratio {r:.2f}")
              for n, e, s, lp, r in zip(names, e1, scales[0], linear_part, ratio)}  # fmt: skip
    assert np.all(linear_part < FROZEN_WAKE_BOUND), report
    assert np.all(ratio > MIN_RATIO), report


def test_aileron_pulse_matches_nonlinear(case):
    """Aileron pulse 0.01 / 0.005 rad for 0.5 s: antisymmetric outputs over 2 s (see module
    docstring for the reference and the two tolerances)."""
    sim, system = case
    _compare(sim, system, "aileron", 0.01, ANTISYMMETRIC)


def test_gust_matches_nonlinear(case):
    """1-cos up-gust, 0.3 / 0.15 m/s, H = 10 m, travelling over the aircraft (sampled along
    the reference trajectory): symmetric outputs over 2 s (module docstring)."""
    sim, system = case
    _compare(sim, system, "gust", 0.3, SYMMETRIC)


def test_force_transfer_is_the_structure_load_kernel(case):
    """B_F F (vertex forces -> generalized forces) equals the beam's own generalized forces of
    ``AeroStructureMap.nodal_loads`` for random forces (to round-off, 1e-10 relative), and
    the follower/geometric tangent (moving moment arms, T(Ψ)) equals central differences of
    those generalized forces in q: 1e-6 relative (O(h²) of the differences) plus the round-off
    of the prediction, 4 ε max|K_0[:, j]|: its load stiffness is the difference of two beam
    tangents whose axial entries reach 3e10 at σ = 25, and the measured error is 0.47 ε|K_0|
    there (1.5e-6 on an AVX2 machine, below 1e-6 on AVX-512), flat in h from 1e-7 to 1e-3."""
    sim, _ = case
    ac, st = sim.aircraft, sim.trim.state.copy()
    model, amap = ac.model, ac.aero_map
    controls = sim.trim.controls
    rng = np.random.default_rng(3)
    x_list = amap.vertices(st, controls)
    forces = [rng.normal(size=x.shape) for x in x_list]
    asm = Assembler(model)

    def q_ext(state):
        x = amap.vertices(state, controls)
        loaded = asm.evaluate(state, amap.nodal_loads(state, x, forces), np.zeros(3),
                              with_inertia=False, jacobian=False).copy()  # fmt: skip
        free = asm.evaluate(state, NodalLoads(model.n_nodes), np.zeros(3), with_inertia=False,
                            jacobian=False)  # fmt: skip
        return free - loaded

    hosts = mono._vertex_hosts(amap)
    x0 = np.concatenate([x.reshape(-1, 3) for x in x_list])
    f0 = np.concatenate([f.reshape(-1, 3) for f in forces])
    lf, lm = mono._load_application(model, st, True)
    summ, arm, fx = mono._arm_operators(hosts, st.pos, x0, f0)
    q0 = q_ext(st)
    bf = (lf @ summ + lm @ summ @ arm) @ f0.ravel()
    assert np.abs(bf - q0).max() < 1e-10 * np.abs(q0).max()
    # geometric part: K_fixed (kernel, loads held) + moving arms
    from flexgym.linear.vertex_map import vertex_jacobians
    from flexgym.structure.linear import tangent_matrices

    ns = model.n_struct
    loads = amap.nodal_loads(st, x_list, forces)
    k_l = tangent_matrices(model, st, loads, np.zeros(3), with_rigid=True).stiffness
    k_0 = tangent_matrices(model, st, NodalLoads(model.n_nodes), np.zeros(3), with_rigid=True)
    jq = vertex_jacobians(amap, model, st, controls).structure
    d_arm = np.asarray(lm @ summ @ fx @ (jq - mono._host_selector(model, hosts)))
    dq_pred = -(k_l - k_0.stiffness).toarray()[:, :ns] + d_arm
    h = 1e-6
    for j in rng.choice(ns, 6, replace=False):
        e = np.zeros(ns)
        e[j] = h
        sp_, sm = st.copy(), st.copy()
        scatter(model, sp_, e, ("pos", "rot"))
        scatter(model, sm, -e, ("pos", "rot"))
        fd = (q_ext(sp_) - q_ext(sm)) / (2 * h)
        round_off = 4 * np.finfo(float).eps * np.abs(k_0.stiffness[:, j]).max()
        assert np.abs(fd - dq_pred[:, j]).max() <= 1e-6 * max(np.abs(fd).max(), 1.0) + round_off, j


def test_level_flight_gains_match_trim_differences(case):
    """Steady state of the linear system for constant elevator and thrust, combined for level
    flight (θ = α), against central differences of the nonlinear trim in speed (±0.5 m/s).

    The differences are converged (±0.125 m/s gives the same to 1e-4) and are the frozen
    wake again: the trim's horseshoe wake turns with α, the linear model's does not, which
    changes at first order the small induced drag (thrust) and, with the wing deflected, the
    wing wake's downwash at the tail (elevator). Measured: σ = 25 elevator 0.02 %, α 0.2 %,
    thrust 1.2 %; σ = 1.5 elevator 0.9 %, α 0.02 %, thrust 3.1 %. Bounds: 2 % (elevator, α),
    5 % (thrust)."""
    sim, system = case
    cols = [system.input_index("elevator"), system.input_index("thrust")]
    y = system.dc_gain()[:, cols]

    def out(name):
        return y[system.output_index(name)]

    gains = np.linalg.solve(np.array([out("airspeed"), out("pitch") - out("alpha")]), [1, 0])
    tr = sim.trim
    x0 = (tr.alpha, tr.elevator, tr.thrust)
    up = trim_hale(sim.aircraft, speed=tr.speed + 0.5, tol=1e-9, x0=x0)
    dn = trim_hale(sim.aircraft, speed=tr.speed - 0.5, tol=1e-9, x0=x0)
    fd = np.array([up.elevator - dn.elevator, up.thrust - dn.thrust, up.alpha - dn.alpha]) / 1.0
    lin = np.array([gains[0], gains[1], out("alpha") @ gains])
    rel = np.abs(lin - fd) / np.abs(fd)
    assert rel[0] < 0.02 and rel[2] < 0.02 and rel[1] < 0.05, (lin, fd)


def test_not_an_equilibrium_is_a_typed_error(case):
    """A trim whose angle of attack is off by 1 deg leaves a rigid-body force residual of a
    few % of the weight: NotAnEquilibriumError naming the part, no system built."""
    sim, _ = case
    import copy

    bad = copy.copy(sim.trim)
    bad.alpha = sim.trim.alpha + np.deg2rad(1.0)
    bad.state = sim.trim.state.copy()
    v = np.linalg.norm(bad.state.beta[:3])
    bad.state.beta = np.r_[v * np.cos(bad.alpha), 0.0, v * np.sin(bad.alpha), 0.0, 0.0, 0.0]
    other = CoupledSimulation(sim.aircraft, bad, dt=sim.dt)
    with pytest.raises(mono.NotAnEquilibriumError, match="not an equilibrium") as info:
        mono.build_monolithic(other)
    assert info.value.part.startswith("rigid") or info.value.part == "structure"
    assert info.value.relative > 1e-3


def test_structural_stiffness_includes_the_load_geometry(case):
    """The loads' part of the assembled K (system.info["stiffness"] minus the unloaded beam's
    tangent) is ∂r/∂q of the applied-load residual with the trim's vertex forces held and
    their nodal loads re-mapped on the moved lattice (moment arms, T(Ψ), follower thrust):
    central differences, 1e-5 relative to the largest entry (measured ≤ 1.3e-6, the beam
    kernel's own load tangent; without the moving arms the error is 100 %)."""
    sim, system = case
    ac, model, amap = sim.aircraft, sim.aircraft.model, sim.aircraft.aero_map
    from flexgym.aeroelastic.static import combine_loads
    from flexgym.aeroelastic.trim import thrust_loads
    from flexgym.rotations import euler_to_rotation

    st = sim.trim.state.copy()
    controls = sim.trim.controls
    f0 = system.info["reference_forces"]
    forces = amap.vertices(st, controls)
    sizes = np.cumsum([0] + [f.shape[0] * f.shape[1] for f in forces])
    forces = [f0[a:b].reshape(f.shape) for a, b, f in zip(sizes[:-1], sizes[1:], forces)]
    g_a = euler_to_rotation(np.array([0.0, sim.trim.alpha, 0.0])).T @ [0, 0, sim.gravity]
    asm = Assembler(model)

    def residual(state):
        """The applied loads' part of the residual (the beam's own terms cancel)."""
        x = amap.vertices(state, controls)
        loads = combine_loads(model.n_nodes, amap.nodal_loads(state, x, forces),
                              thrust_loads(ac, sim.trim.thrust))  # fmt: skip
        loaded = asm.evaluate(state, loads, g_a, jacobian=False).copy()
        return loaded - asm.evaluate(state, NodalLoads(model.n_nodes), g_a, jacobian=False)

    from flexgym.structure.linear import tangent_matrices

    k = system.info["stiffness"]
    k = k.toarray() if hasattr(k, "toarray") else np.asarray(k)
    k0 = tangent_matrices(model, st, NodalLoads(model.n_nodes), g_a, with_rigid=True)
    k = k - k0.stiffness.toarray()[:, : model.n_struct]  # the loads' geometric stiffness
    rng = np.random.default_rng(5)
    h = 1e-5  # round-off ε|r|/h of the loaded residual dominates below this
    for j in rng.choice(model.n_struct, 8, replace=False):
        e = np.zeros(model.n_struct)
        e[j] = h
        sp_, sm = st.copy(), st.copy()
        scatter(model, sp_, e, ("pos", "rot"))
        scatter(model, sm, -e, ("pos", "rot"))
        fd = (residual(sp_) - residual(sm)) / (2 * h)
        rel = np.abs(fd - k[:, j]).max() / max(np.abs(fd).max(), 1.0)
        assert rel <= 1e-5, (j, rel)
