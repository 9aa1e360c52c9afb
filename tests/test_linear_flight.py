"""The Eq. 14 flight model (modal structure + linear UVLM in the body frame + nonlinear rigid body).

Verification: the monolithic implementation against a partitioned one built directly from the
pieces it linearizes (the linear UVLM with the full vertex input, the modal integrator with the
nonlinear load map evaluated on the current shape every pass): the two differ by the first-order
expansions of the load maps only, so their difference falls as amplitude² (ratio 4 per halving).
Validation against the nonlinear UVLM: the difference falls only as amplitude (ratio 2): the
frozen wake of Eq. 10 does not follow the aircraft's motion, a first-order model difference
(about 7 % of the roll-rate response at σ = 1.5, docs/linear_flight.md); the linear UVLM itself
is second order against the nonlinear solver with the same frozen wake (tests/test_aero_linear).
"""

from __future__ import annotations

import numpy as np
import pytest

from flexgym.aero import UVLM
from flexgym.aero.linear import LinearUVLM
from flexgym.aeroelastic.static import combine_loads
from flexgym.aeroelastic.trim import thrust_loads
from flexgym.rotations import euler_to_quaternion
from flexgym.scenarios.hale import build_simulation
from flexgym.structure.modal import ModalIntegrator

KW = {"sigma": 1.5, "n_elements_semispan": 4}


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("linear_flight")


class Partitioned:
    """Reference: linear UVLM (full vertex input) + modal structure with the nonlinear load map,
    strongly coupled by fixed-point passes (the coupling of CoupledSimulation)."""

    def __init__(self, sim):
        ac, tr = sim.aircraft, sim.trim
        self.amap, self.tr, self.ac = ac.aero_map, tr, ac
        v0 = tr.state.beta[:3].copy()
        self.v0 = v0

        def stream(p, t):
            return np.broadcast_to(-v0, p.shape).copy()

        uv = UVLM(self.amap.surfaces, rho=tr.rho, wake_panels=20)
        res = uv.start(self.amap.vertices(tr.state, tr.controls), stream, sim.dt, from_steady=True)
        self.lin = LinearUVLM(uv, stream)
        self.f0 = np.concatenate([f.reshape(-1, 3) for f in res.forces.vertex])
        self.x0 = self.lin.lattice_vertices
        self.integ = ModalIntegrator(sim.integrator.modal, sim.dt, structure="modal")
        self.integ.gravity_g = np.array([0.0, 0.0, sim.gravity])
        self.integ.loads = self._loads

    def _lattice(self, st, controls):
        x = np.concatenate([v.reshape(-1, 3) for v in self.amap.vertices(st, controls)])
        vr = self.amap.vertex_velocities(st, self.amap.vertices(st, controls))
        vr = np.concatenate([v.reshape(-1, 3) for v in vr])
        v, w = st.beta[:3], st.beta[3:]
        return x, (v - self.v0) + np.cross(w, x) + vr

    def _loads(self, t, st):
        f = self.lin.vertex_forces((self.f0.ravel() + self.force).ravel())
        aero = self.amap.nodal_loads(st, self.amap.vertices(st, self.controls), f)
        return combine_loads(st.pos.shape[0], aero, thrust_loads(self.ac, self.tr.thrust))

    def run(self, pulse, steps):
        self.controls = dict(self.tr.controls)
        st = self.tr.state.copy()
        st.quat = euler_to_quaternion(np.array([0.0, self.tr.alpha, 0.0]))  # level, pitched α
        self.xa = self.lin.zero_state()
        self.force = np.zeros(self.f0.size)
        self.integ.initialize(st)
        out = []
        for n in range(steps):
            prev = dict(self.controls)
            self.controls = {**self.tr.controls, "aileron": pulse(n)}
            rate = (self.controls["aileron"] - prev["aileron"]) / self.integ.dt
            cp = self.integ.checkpoint()
            for _ in range(6):
                self.integ.restore(cp)
                self.integ.step()
                st = self.integ.state
                x, vel = self._lattice(st, self.controls)
                j_rate = self._flap_velocity(st, rate)
                u = self.lin.input_vector(x - self.x0, vel + j_rate)
                x_next, y = self.lin.step(self.xa, u)
                done = np.abs(y - self.force).max() < 1e-9 * np.abs(self.f0).max()
                self.force = y
                if done:
                    break
            self.xa = x_next
            out.append(np.r_[st.beta[3:], st.beta[:3]])
        return np.array(out)

    def _flap_velocity(self, st, rate):
        h = 1e-7
        a = np.concatenate([v.reshape(-1, 3) for v in self.amap.vertices(st, self.controls)])
        c = {**self.controls, "aileron": self.controls["aileron"] + h}
        b = np.concatenate([v.reshape(-1, 3) for v in self.amap.vertices(st, c)])
        return (b - a) / h * rate


def _pulse(e):
    return lambda n: e if n < 6 else 0.0


def _monolithic(sim, pulse, steps):
    sim.reset()
    out = []
    for n in range(steps):
        o = sim.step(controls={"aileron": pulse(n)})
        out.append(np.r_[o.rates, sim.integrator.frame.beta[:3]])
    return np.array(out)


def test_monolithic_step_matches_the_partitioned_reference_to_second_order(cache):
    sim = build_simulation("modal", aero="linear", cache_dir=cache, **KW)
    ref = Partitioned(sim)
    steps = 16
    base_m, base_p = _monolithic(sim, _pulse(0.0), steps), ref.run(_pulse(0.0), steps)
    errs, sig = [], []
    for e in (0.04, 0.02, 0.01):
        dm = _monolithic(sim, _pulse(e), steps) - base_m
        dp = ref.run(_pulse(e), steps) - base_p
        errs.append(np.abs(dm - dp).max())
        sig.append(np.abs(dp).max())
    # reference: the partitioned model; tolerance: ratio 4 ± 0.6 per halving (second order)
    # and the first-order parts agree to 1 % of the response
    assert errs[0] < 0.01 * sig[0], (errs, sig)
    assert 3.4 < errs[0] / errs[1] < 4.6 and 3.4 < errs[1] / errs[2] < 4.6, errs


def test_against_the_nonlinear_uvlm_the_difference_is_the_frozen_wake(cache):
    lin = build_simulation("modal", aero="linear", cache_dir=cache, **KW)
    nl = build_simulation("modal", aero="nonlinear", cache_dir=cache, **KW)
    steps = 30

    def run(sim, e):
        sim.reset()
        return np.array([sim.step(controls={"aileron": _pulse(e)(n)}).rates for n in range(steps)])

    b_l, b_n = run(lin, 0.0), run(nl, 0.0)
    d = [(run(lin, e) - b_l, run(nl, e) - b_n) for e in (0.02, 0.01)]
    err = [np.abs(a - b).max() for a, b in d]
    sig = np.abs(d[0][1]).max()
    # the responses agree within 15 % (measured 7-8 %: docs/linear_flight.md) and the difference
    # is first order (ratio 2 ± 0.3 per halving): a model difference, not a coding error
    assert err[0] < 0.15 * sig, (err, sig)
    assert 1.7 < err[0] / err[1] < 2.3, err


def test_linear_aero_holds_the_trim(cache):
    sim = build_simulation("mean-axes", aero="linear", cache_dir=cache, **KW)
    o0 = sim.reset()
    for _ in range(20):
        o = sim.step()
    assert np.allclose(o.euler, o0.euler, atol=np.radians(0.01))
    assert o.root_bending == pytest.approx(o0.root_bending, rel=1e-3)


def test_reduced_aero_reproduces_the_linear_one(cache):
    # reference: the full linear model; tolerance 1 % of the response, the reduction's criterion
    lin = build_simulation("modal", aero="linear", cache_dir=cache, **KW)
    red = build_simulation("modal", aero="reduced", cache_dir=cache, **KW)
    assert red.model.plant.order < lin.model.plant.order / 2
    rows = []
    for sim in (lin, red):
        sim.reset(roll=np.radians(10.0))
        rows.append(np.array([np.r_[sim.step(controls={"aileron": -0.03}).rates,
                                    sim.outputs().root_bending] for _ in range(40)]))  # fmt: skip
    scale = np.abs(rows[0] - rows[0][0]).max(axis=0)
    assert np.all(np.abs(rows[1] - rows[0]).max(axis=0) < 0.01 * scale + 1e-12)


def test_nonlinear_beam_on_a_frozen_lattice_is_refused():
    with pytest.raises(ValueError, match="needs a modal structure"):
        build_simulation("nonlinear", aero="linear")


def _response(A, B, C, D, omega, dt):
    """C (zI − A)⁻¹ B + D on the unit circle z = exp(iωΔt) (dense, one LU per frequency)."""
    import scipy.linalg as sla

    eye = np.eye(A.shape[0])
    return np.array([C @ sla.lu_solve(sla.lu_factor(np.exp(1j * w * dt) * eye - A), B) + D
                     for w in omega])  # fmt: skip


def test_reduced_order_is_the_smallest_within_one_percent(cache, record):
    """The documented criterion of the reduced aerodynamics: the smallest balanced-truncation
    order whose frequency response matches the full linear UVLM plant within 1 % of each
    output-input pair's peak (pairs floored at 1e-6 of the largest), reduced frequency ≤ 1 on the
    1 m chord. Reference: both responses computed here from the plants' matrices, and the next
    smaller order, truncated here from a fresh balancing of the full plant, misses the 1 %."""
    import importlib.util

    from flexgym.aero.reduced import UnstableSystemError, balance

    lin = build_simulation("modal", aero="linear", cache_dir=cache, **KW)
    red = build_simulation("modal", aero="reduced", cache_dir=cache, **KW)
    full, rom, dt = lin.model.plant, red.model.plant, lin.dt
    speed = float(np.linalg.norm(lin.trim.state.beta[:3]))
    omega = np.linspace(0.0, 2.0 * speed, 40)  # k = ω c / (2V) up to 1, c = 1 m
    h_full = _response(full.A, full.B, full.C, full.D, omega, dt)
    scale = np.abs(h_full).max(axis=0)
    scale = np.maximum(scale, 1e-6 * scale.max())

    def error(p):
        return (np.abs(_response(p.A, p.B, p.C, p.D, omega, dt) - h_full) / scale).max()

    err = error(rom)
    record(f"reduced aerodynamics (order {rom.order}): response error vs the full linear UVLM",
           err, 0.0, "< 1 % of each pair's peak", "full linear UVLM plant (frequency response)",
           passed=err < 0.01, kind="verification")  # fmt: skip
    assert err < 0.01
    method = "slycot" if importlib.util.find_spec("slycot") else "scipy"  # as the flight's
    try:
        smaller = balance(full.A, full.B, full.C, full.D, dt, method).truncate(rom.order - 1)
    except UnstableSystemError:  # an unstable truncation is no candidate either
        return
    assert error(smaller) >= 0.01, rom.order


def test_gust_response_follows_the_nonlinear_uvlm(cache, record):
    """A uniform up-gust (0.2 m/s, G is z-down) met from trim: the Eq. 14 flight's load factor
    and root bending increments against the nonlinear UVLM's (same modal structure). Reference:
    the nonlinear solver; the two agree within 3 % (measured 0.8-1.0 % over 1-6 steps; the
    difference is first order in the amplitude, as the aileron one above: a model difference),
    and an up-gust raises both (a wrong gust sign gives −100 %)."""
    lin = build_simulation("modal", aero="linear", cache_dir=cache, **KW)
    nl = build_simulation("modal", aero="nonlinear", cache_dir=cache, **KW)

    def up(p, t):
        return np.broadcast_to([0.0, 0.0, -0.2], p.shape).copy()

    def run(sim, gust):
        sim.reset(gust=gust)
        return np.array([np.r_[o.load_factor, o.root_bending]
                         for o in (sim.step() for _ in range(6))])  # fmt: skip

    d_lin = run(lin, up) - run(lin, None)
    d_nl = run(nl, up) - run(nl, None)
    assert np.all(d_nl > 0) and np.all(d_lin > 0)
    record("Eq. 14 up-gust 0.2 m/s: load-factor increment after 6 steps (sigma = 1.5)",
           d_lin[-1, 0], d_nl[-1, 0], 0.03, "nonlinear UVLM, same modal structure",
           kind="verification")  # fmt: skip
    assert np.all(np.abs(d_lin - d_nl) < 0.03 * np.abs(d_nl)), (d_lin, d_nl)
