"""Structure <-> UVLM coupling, static aeroelasticity, trim and coupled time marching.

References: exact statics of the load transfer (force and moment resultants, virtual work), the
UVLM alone for a rigid wing (the coupled solution must reduce to it), the paper's Fig. 8 ranges
for the HALE trim (Hesse, Murua & Palacios: AoA ~4-6 deg, |δe| ~2.5-5.5 deg, thrust 2.6-3.2 N per
propeller, tip deflection ~0.28 B at σ = 1.5), and Newton's first law for the trimmed state.
"""

import numpy as np
import pytest

from flexgym.aero import UVLM
from flexgym.aeroelastic.coupled import CoupledSimulation
from flexgym.aeroelastic.static import solve_static_aeroelastic
from flexgym.aeroelastic.trim import TrimError
from flexgym.aircraft.hale import build_hale
from flexgym.aircraft.patil_wing import build_patil_wing, patil_aero_map
from flexgym.rotations import rotation_matrix
from flexgym.scenarios.hale import trim_hale
from flexgym.structure import BeamState


@pytest.fixture(scope="module")
def hale_trim():
    ac = build_hale(1.5, 0.25, n_elements_semispan=8)
    return ac, trim_hale(ac)


def test_mapping_preserves_resultants_and_virtual_work():
    ac = build_hale(1.5, 0.25, n_elements_semispan=4)
    rng = np.random.default_rng(0)
    st = BeamState.undeformed(ac.model.nodes0)
    fn = ac.model.free_nodes
    st.pos[fn] += 0.1 * rng.normal(size=(len(fn), 3))
    st.rot[fn] += 0.2 * rng.normal(size=(len(fn), 3))
    amap = ac.aero_map
    x = amap.vertices(st, {"aileron": 0.1, "elevator": -0.05, "rudder": 0.02})
    f = [rng.normal(size=v.shape) for v in x]
    loads = amap.nodal_loads(st, x, f)
    point = np.array([1.0, -2.0, 0.5])
    f_tot = sum(fi.reshape(-1, 3).sum(0) for fi in f)
    m_tot = sum(np.cross(xi.reshape(-1, 3) - point, fi.reshape(-1, 3)).sum(0) for xi, fi in
                zip(x, f))  # fmt: skip
    assert np.allclose(loads.body_force.sum(0), f_tot, rtol=1e-12, atol=1e-12)
    m_nodes = np.cross(st.pos - point, loads.body_force).sum(0) + loads.body_moment.sum(0)
    assert np.allclose(m_nodes, m_tot, rtol=1e-12, atol=1e-11)
    # virtual work: a small rigid rotation δθ of one host node about itself moves its vertices by
    # δθ × (X − R_h); the nodal moment must do the same work
    host = ac.wing_stations[5]
    dth = np.array([1e-7, -2e-7, 3e-7])
    st2 = st.copy()
    st2.rot[host] = _compose(st.rot[host], dth)
    x2 = amap.vertices(st2, {"aileron": 0.1, "elevator": -0.05, "rudder": 0.02})
    work_vertices = sum(np.sum((b - a) * fi) for a, b, fi in zip(x, x2, f))
    assert np.isclose(work_vertices, loads.body_moment[host] @ dth, rtol=1e-5)


@pytest.mark.filterwarnings("ignore::numpy.exceptions.ComplexWarning")  # general path, real sums
def test_mapping_fast_path_matches_the_general_one():
    """Reference: the general (complex-capable, per-node) path of the structure -> aero map, run
    on the same state cast to complex. The compiled real path of the time march (host frames in
    one call, flap offsets cached per deflection, one sparse vertex -> node sum) must give the
    same vertices, vertex velocities and nodal loads to round-off (1e-12 relative), also after
    a control change (the offset cache must follow it)."""
    ac = build_hale(1.5, 0.25, n_elements_semispan=4)
    rng = np.random.default_rng(1)
    st = BeamState.undeformed(ac.model.nodes0)
    fn = ac.model.free_nodes
    for name, size in (("pos", 0.1), ("rot", 0.2), ("vel", 1.0), ("rotvel", 1.0)):
        getattr(st, name)[fn] += size * rng.normal(size=(len(fn), 3))
    stc = st.copy()
    for name in ("pos", "rot", "vel", "rotvel"):
        setattr(stc, name, getattr(st, name).astype(complex))
    amap = ac.aero_map

    def close(a, b):
        return np.abs(a - b).max() <= 1e-12 * np.abs(b).max()

    for controls in ({"aileron": 0.1, "elevator": -0.05, "rudder": 0.02}, {"aileron": -0.2}):
        x, xc = amap.vertices(st, controls), amap.vertices(stc, controls)
        assert all(not np.iscomplexobj(a) for a in x)  # the real path was taken
        assert all(close(a, b) for a, b in zip(x, xc, strict=True))
        v, vc = amap.vertex_velocities(st, x), amap.vertex_velocities(stc, xc)
        assert all(close(a, b) for a, b in zip(v, vc, strict=True))
        f = [rng.normal(size=a.shape) for a in x]
        loads = amap.nodal_loads(st, x, f)
        ref = amap.nodal_loads(stc, xc, [a.astype(complex) for a in f])
        assert close(loads.body_force, ref.body_force.real)
        assert close(loads.body_moment, ref.body_moment.real)


def _compose(psi, dth):
    from flexgym.rotations import rotation_to_crv

    return rotation_to_crv(rotation_matrix(dth) @ rotation_matrix(psi))


def test_stiff_patil_wing_reduces_to_rigid_uvlm():
    # σ = 1e4: the coupled lift equals the UVLM lift of the undeformed wing (0.1%)
    w = build_patil_wing(1e4, 8)
    amap = patil_aero_map(w, 4)
    u = -25.0 * np.array([np.cos(0.05), 0.0, np.sin(0.05)])
    res = solve_static_aeroelastic(w.model, amap, UVLM(amap.surfaces, 0.0899), u)
    rigid = UVLM(amap.surfaces, 0.0899).solve_steady(
        amap.vertices(BeamState.undeformed(w.model.nodes0)),
        lambda p, t: np.broadcast_to(u, p.shape),
    )
    f0 = rigid.total_force
    assert np.abs(res.aero.total_force - f0).max() < 1e-3 * np.linalg.norm(f0)


def test_flexible_patil_wing_washes_in(record):
    # elastic axis (50%) aft of the aerodynamic centre (25%): bending-torsion increases the lift
    # above the rigid value; 25 m/s, 2 deg, no gravity, σ = 1; the tip rises (−z) by several m
    w = build_patil_wing(1.0, 8)
    amap = patil_aero_map(w, 4)
    u = -25.0 * np.array([np.cos(np.deg2rad(2)), 0.0, np.sin(np.deg2rad(2))])
    res = solve_static_aeroelastic(w.model, amap, UVLM(amap.surfaces, 0.0899), u)
    rigid = UVLM(amap.surfaces, 0.0899).solve_steady(
        amap.vertices(BeamState.undeformed(w.model.nodes0)),
        lambda p, t: np.broadcast_to(u, p.shape),
    )
    lift, lift_rigid = -res.aero.total_force[2], -rigid.total_force[2]
    assert 1.2 * lift_rigid < lift < 1.8 * lift_rigid
    assert -res.state.pos[w.nodes[-1], 2] > 2.0
    assert res.iterations < 40


def test_hale_trim_within_paper_ranges(hale_trim, record):
    # Fig. 8 at σ = 1.5, pdih = 1/4 (read off the axes): AoA 4-6 deg, |δe| 2.5-5.5 deg,
    # thrust 2.6-3.2 N; tip ~0.28 B. Tolerances are the figure's ranges: the levels depend on
    # geometry the paper leaves open (our sign of δe: trailing edge down > 0)
    ac, tr = hale_trim
    record(
        "HALE trim sigma=1.5 pdih=1/4: AoA",
        np.rad2deg(tr.alpha),
        5.0,
        "4-6 deg",
        "paper Fig. 8",
        passed=4.0 <= np.rad2deg(tr.alpha) <= 6.0,
        unit="deg",
        kind="validation",
    )
    record(
        "HALE trim sigma=1.5 pdih=1/4: thrust per propeller",
        tr.thrust,
        2.9,
        "2.6-3.2 N",
        "paper Fig. 8",
        passed=2.6 <= tr.thrust <= 3.2,
        unit="N",
        kind="validation",
    )
    record(
        "HALE trim sigma=1.5 pdih=1/4: tip deflection / B",
        tr.tip_deflection(ac) / 16,
        0.28,
        0.15,
        "paper Sec. IV.B (0.28 B at sigma=1.5)",
        kind="validation",
    )
    assert 4.0 <= np.rad2deg(tr.alpha) <= 6.0
    assert 2.5 <= abs(np.rad2deg(tr.elevator)) <= 5.5
    assert 2.6 <= tr.thrust <= 3.2
    assert abs(tr.tip_deflection(ac) / 16 - 0.28) < 0.15 * 0.28
    assert np.all(np.abs(tr.residual) < 1e-3 * 75.4 * 9.81)


def test_trim_error_when_no_trim_in_bounds():
    # at 12 m/s the HALE needs a lift coefficient beyond any AoA <= 15 deg
    ac = build_hale(1000.0, 0.0, n_elements_semispan=4)
    with pytest.raises(TrimError, match="bounds|converge"):
        trim_hale(ac, speed=12.0)


def test_trimmed_flight_stays_trimmed(hale_trim):
    # Newton's first law: from the trim, 1 s of coupled flight keeps attitude, speed and shape
    ac, tr = hale_trim
    sim = CoupledSimulation(ac, tr, wake_panels=30)
    o0 = sim.reset()
    for _ in range(20):
        o = sim.step()
    assert np.allclose(o.euler, o0.euler, atol=np.deg2rad(0.01))
    assert abs(o.airspeed - 30.0) < 1e-3
    assert np.allclose(o.tip_deflection, o0.tip_deflection, atol=1e-3)
    assert abs(o.position_g[2]) < 1e-2


def test_vertical_gust_raises_lift_and_bends_the_wing(hale_trim):
    # a 1-cos upward gust (G is z-down: direction −z_G) of 1.5 m/s (5% of V), H = 10 m, met 3 m
    # ahead of the nose: the lift (−F_z in A) rises during the encounter and the tips bend up;
    # in still air the same run stays at the trim loads (checked above)
    from flexgym.aero.gusts import OneMinusCosineGust

    ac, tr = hale_trim
    gust = OneMinusCosineGust(1.5, 10.0, direction=(0.0, 0.0, -1.0), front_position=(3.0, 0, 0))
    sim = CoupledSimulation(ac, tr, gust=gust.velocity)
    o0 = sim.reset()
    lift = [-o0.aero_force_a[2]]
    tips = [o0.tip_deflection[0]]
    alpha = [o0.alpha]
    for _ in range(16):  # 0.8 s: 24 m flown, the gust peak (s = H) has reached the wing
        o = sim.step()
        lift.append(-o.aero_force_a[2])
        tips.append(o.tip_deflection[0])
        alpha.append(o.alpha)
    assert max(lift) > 1.05 * lift[0]
    assert max(tips) > tips[0] + 1e-3
    assert max(alpha) > alpha[0] + 0.01  # the upwash raises the incidence (then the light
    # aircraft heaves up and sheds it)
