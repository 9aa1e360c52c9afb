"""Behaviour of the coupled HALE simulation: outputs against statics, inputs, resets, caches."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from flexgym import fidelity
from flexgym.aero.gusts import OneMinusCosineGust
from flexgym.aeroelastic.trim import level_flight_kinematics
from flexgym.aircraft.hale import GRAVITY, WING_MASS
from flexgym.scenarios.hale import build_simulation
from flexgym.structure.modal import ModalModel


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("flight_cache")


def test_root_bending_equals_the_moment_of_the_outboard_loads(cache):
    # Reference: statics (Newton's third law). In the trimmed, unaccelerated flight the section
    # moment at the right wing root balances the moment about the root of everything outboard:
    # the UVLM vertex forces on the right half of the wing and the right wing's weight
    # (0.75 kg/m, trapezoidal rule on the deformed nodes; thrust acts along x, no x-moment).
    # Tolerance 1e-3 relative: the quadrature of the weight and the Gauss-point extrapolation.
    sim = build_simulation("nonlinear", sigma=1.5, cache_dir=None)  # keeps the trim's aero
    tr, ac, st = sim.trim, sim.aircraft, sim.trim.state
    out = sim.reset()
    root = st.pos[ac.structure.root]
    x, f = tr.vertices[0], tr.aero.forces.vertex[0]
    right = x[..., 1] > 1e-9
    m_aero = np.cross(x[right] - root, f[right]).sum(axis=0)
    _, g_a = level_flight_kinematics(tr.alpha, tr.speed, GRAVITY)
    nodes = ac.structure.right_wing
    p, p0 = st.pos[nodes], ac.model.nodes0[nodes]
    ds = np.linalg.norm(np.diff(p0, axis=0), axis=1)
    m_grav = np.cross(0.5 * (p[1:] + p[:-1]) - root, (WING_MASS * ds)[:, None] * g_a).sum(axis=0)
    expected = -(m_aero[0] + m_grav[0])  # positive: tip bent up
    assert expected > 1000.0
    assert out.root_bending[0] == pytest.approx(expected, rel=1e-3)
    assert out.root_bending[1] == pytest.approx(expected, rel=1e-3)  # symmetric flight


def test_cache_is_read_not_recomputed(tmp_path, monkeypatch):
    fidelity.cache_stats.clear()
    a = build_simulation("modal", sigma=10.0, n_elements_semispan=4, cache_dir=tmp_path)
    assert fidelity.cache_stats["trim"]["miss"] == 1 and fidelity.cache_stats["modes"]["miss"] == 1
    # a second build must not trim or build modes again: make both fail if called
    import flexgym.scenarios.hale as hale_scenario

    monkeypatch.setattr(hale_scenario, "trim_level_flight",
                        lambda *a, **k: pytest.fail("trimmed again"))  # fmt: skip
    monkeypatch.setattr(ModalModel, "build", lambda *a, **k: pytest.fail("modes again"))
    b = build_simulation("modal", sigma=10.0, n_elements_semispan=4, cache_dir=tmp_path)
    assert fidelity.cache_stats["trim"]["hit"] == 1 and fidelity.cache_stats["modes"]["hit"] == 1
    assert b.trim.alpha == a.trim.alpha
    assert np.array_equal(b.integrator.modal.phi, a.integrator.modal.phi)


def test_cache_key_covers_gravity_and_panels(tmp_path):
    fidelity.cache_stats.clear()
    build_simulation("rigid", sigma=10.0, n_elements_semispan=4, cache_dir=tmp_path)
    build_simulation("rigid", sigma=10.0, n_elements_semispan=4, cache_dir=tmp_path, gravity=9.0)
    build_simulation("rigid", sigma=10.0, n_elements_semispan=4, cache_dir=tmp_path,
                     chordwise_panels=2)  # fmt: skip
    assert fidelity.cache_stats["trim"]["miss"] == 3
    assert len(list(tmp_path.glob("trim_*.npz"))) == 3


def test_corrupt_cache_file_is_recomputed(tmp_path):
    build_simulation("rigid", sigma=10.0, n_elements_semispan=4, cache_dir=tmp_path)
    (trim_file,) = tmp_path.glob("trim_*.npz")
    trim_file.write_bytes(b"PK\x03\x04 truncated")
    fidelity.cache_stats.clear()
    with pytest.warns(UserWarning, match="unreadable"):
        sim = build_simulation("rigid", sigma=10.0, n_elements_semispan=4, cache_dir=tmp_path)
    assert fidelity.cache_stats["trim"]["bad"] == 1 and np.isfinite(sim.trim.alpha)


def test_numpy_scalars_are_accepted(tmp_path):
    sim = build_simulation("rigid", sigma=np.float32(10.0), pdih=np.float64(0.25),
                           n_elements_semispan=np.int64(4), cache_dir=tmp_path)  # fmt: skip
    assert sim.aircraft.structure.sigma == 10.0


def test_reset_restores_trim_controls_thrust_and_disturbance(cache):
    sim = build_simulation("modal", sigma=10.0, n_elements_semispan=4, cache_dir=cache)
    first = [sim.reset(roll=0.1).as_row()] + [sim.step().as_row() for _ in range(3)]
    sim.step(controls={"aileron": 0.2, "elevator": 0.1}, thrust=9.0)
    with pytest.raises(ValueError, match="control input 'rudder' must be finite"):
        sim.step(controls={"rudder": float("nan")})
    with pytest.raises(ValueError, match="unknown control input 'flap'"):
        sim.step(controls={"flap": 0.1})
    again = [sim.reset(roll=0.1).as_row()] + [sim.step().as_row() for _ in range(3)]
    assert sim.controls == sim.trim.controls and sim.thrust == sim.trim.thrust
    assert np.array_equal(np.array(first), np.array(again))
    # the disturbance is part of the reset: a gust changes the flight, None is still air again
    gust = OneMinusCosineGust(2.0, 5.0, (0, 0, -1), front_position=(2.0, 0, 0)).velocity
    sim.reset(roll=0.1, gust=gust)
    gusty = [sim.step().as_row() for _ in range(3)]
    assert not np.allclose(np.array(gusty), np.array(first[1:]))
    calm = [sim.reset(roll=0.1, gust=None).as_row()] + [sim.step().as_row() for _ in range(3)]
    assert np.array_equal(np.array(calm), np.array(first))


def test_thrust_and_elevator_act_through_the_coupled_step(cache):
    # more thrust accelerates the aircraft; elevator trailing edge down pitches the nose down
    sim = build_simulation("rigid", sigma=10.0, n_elements_semispan=4, cache_dir=cache)
    base = [sim.reset()] + [sim.step() for _ in range(20)]
    sim.reset()
    pushed = [sim.step(thrust=sim.trim.thrust + 3.0) for _ in range(20)]
    sim.reset()
    nose = [sim.step(controls={"elevator": sim.trim.elevator + 0.05}) for _ in range(20)]
    assert pushed[-1].airspeed - base[-1].airspeed > 0.05
    assert nose[-1].euler[1] - base[-1].euler[1] < -np.radians(0.2)


@pytest.mark.parametrize("kind", ["noise", "first_mode"])
def test_nonlinear_beam_starts_away_from_equilibrium(kind, cache):
    # 1e-9 m of noise on the nodes, or a 5 mm first-mode tip deflection, used to make the first
    # Newmark step fail (the stiff shear DoF's initial accelerations, extrapolated by the
    # predictor); the start now takes the step's effective mass (NewmarkIntegrator.initialize)
    sim = build_simulation("nonlinear", sigma=1.5, n_elements_semispan=8, cache_dir=cache)
    st = sim.trim.state.copy()
    fn = sim.aircraft.model.free_nodes
    if kind == "noise":
        st.pos[fn] += 1e-9 * np.random.default_rng(0).standard_normal(st.pos[fn].shape)
    else:
        mm = ModalModel.build(sim.aircraft.model, n_elastic=1, equilibrium=st)
        shape = (mm.phi[: sim.aircraft.model.n_struct, 0]).reshape(-1, 6)
        tip = sim.aircraft.structure.right_wing[-1]
        k = int(np.flatnonzero(fn == tip)[0])
        shape *= 0.005 / abs(shape[k, 2])
        st.pos[fn] += shape[:, :3]
        st.rot[fn] += shape[:, 3:]
    sim.reset(initial=st)
    for _ in range(5):
        out = sim.step()
    assert np.all(np.isfinite(out.as_row()))


def test_concurrent_workers_share_one_cache(tmp_path):
    # four processes filling one cache at once: atomic writes, no partial file is ever read
    import subprocess
    import sys

    code = (
        "import sys; from flexgym.scenarios.hale import build_simulation; "
        "s = build_simulation('modal', sigma=7.0, n_elements_semispan=4, cache_dir=sys.argv[1]); "
        "print(repr(s.trim.alpha))"
    )
    procs = [subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(4)]  # fmt: skip
    outs = [p.communicate(timeout=600) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1][-500:] for o in outs]
    assert len({o[0].strip() for o in outs}) == 1  # the same trim, to the last digit
    assert not list(tmp_path.glob(".*"))  # no temporary file left behind
    assert len(list(tmp_path.glob("trim_*.npz"))) == 1


def test_tip_acceleration_and_load_factor_respond_to_a_gust(cache):
    # modal structure: the tips accelerate (positive up) and n_z rises as an up-gust arrives
    gust = OneMinusCosineGust(2.0, 5.0, (0, 0, -1), front_position=(2.0, 0, 0)).velocity
    sim = build_simulation("modal", sigma=1.5, n_elements_semispan=4, cache_dir=cache, gust=gust)
    o0 = sim.reset()
    outs = [sim.step() for _ in range(8)]
    assert max(o.tip_acceleration[0] for o in outs) > 0.5
    assert max(o.load_factor for o in outs) - o0.load_factor > 0.05
    assert all(o.coupling_converged for o in outs)


def test_attitude_has_no_wrap_around_jumps():
    from flexgym.aeroelastic.flight_io import wrap_near

    prev = np.array([3.1, 0.1, -3.1])
    now = np.array([-3.1, 0.1, 3.1])  # the raw Euler angles jumped across ±π
    assert np.allclose(wrap_near(now, prev), [2 * np.pi - 3.1, 0.1, -2 * np.pi + 3.1])


def test_a_computed_and_a_cached_trim_are_the_same_objects(tmp_path):
    # the solved trim and the one read back from the cache: equal values of the same types (a
    # computed np.float64 printed differently from a loaded float across the processes above)
    first = build_simulation("modal", sigma=7.0, n_elements_semispan=4, cache_dir=tmp_path).trim
    again = build_simulation("modal", sigma=7.0, n_elements_semispan=4, cache_dir=tmp_path).trim
    for name in ("alpha", "elevator", "thrust", "speed", "rho"):
        a, b = getattr(first, name), getattr(again, name)
        assert type(a) is type(b) is float and a == b, name


@pytest.mark.parametrize("damage", ["garbage", "truncated", "incomplete"])
def test_a_damaged_modes_file_is_named_recomputed_and_closed(damage, tmp_path):
    """A garbage file is named as no cache file (not numpy's "pickled data"); a truncated one
    (the first half of a valid archive) and an incomplete one (a valid archive without the
    mode shapes) are recomputed without leaving the file open (reference: the ResourceWarning
    an unclosed file gives when collected)."""
    import gc
    import warnings

    build_simulation("modal", sigma=10.0, n_elements_semispan=4, cache_dir=tmp_path)
    (modes_file,) = tmp_path.glob("modes_*.npz")
    data = modes_file.read_bytes()
    if damage == "incomplete":
        with np.load(modes_file) as d:
            kept = {k: d[k] for k in d.files if k != "phi"}
        with open(modes_file, "wb") as f:
            np.savez(f, **kept)
    else:
        modes_file.write_bytes(b"\x80\x04 not an archive" if damage == "garbage"
                               else data[: len(data) // 2])  # fmt: skip
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        sim = build_simulation("modal", sigma=10.0, n_elements_semispan=4, cache_dir=tmp_path)
        gc.collect()
    messages = [str(w.message) for w in seen]
    assert any("modes cache file" in m and "unreadable" in m for m in messages), messages
    if damage == "garbage":
        assert any("not a flexgym cache file" in m for m in messages), messages
    assert not any(issubclass(w.category, ResourceWarning) for w in seen), messages
    assert sim.integrator.modal.n_modes > 0


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="needs /proc to list open files")
def test_a_failed_modes_load_leaves_no_file_open(tmp_path):
    """ModalModel.load on an archive without the mode shapes raises, and the file is closed when
    it does (the traceback, kept here as a caller's handler keeps it, holds no open archive)."""
    from flexgym.structure.modal import ModalModel

    sim = build_simulation("modal", sigma=10.0, n_elements_semispan=4, cache_dir=tmp_path)
    (modes_file,) = tmp_path.glob("modes_*.npz")
    with np.load(modes_file) as d:
        kept = {k: d[k] for k in d.files if k != "phi"}
    with open(modes_file, "wb") as f:
        np.savez(f, **kept)
    with pytest.raises(KeyError) as failure:
        ModalModel.load(modes_file, sim.aircraft.model)
    fds = Path("/proc/self/fd")
    open_files = {os.path.realpath(fds / fd) for fd in os.listdir(fds)}
    assert str(modes_file.resolve()) not in open_files, failure.value


def test_a_wing_too_soft_to_trim_says_which_sigma_trims(tmp_path):
    """σ = 0.2 folds the wing under its weight: the trim's failure names σ and the range that
    trims (measured at 16 elements per semi-span: 0.9 trims, 0.8 does not)."""
    from flexgym.aeroelastic.trim import TrimError

    with pytest.raises(TrimError, match=r"sigma = 0\.2, .* did not trim: .*sigma >= 0\.9"):
        build_simulation("modal", sigma=0.2, n_elements_semispan=4, cache_dir=tmp_path)
