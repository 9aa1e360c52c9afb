"""Eigenvalues of the monolithic system (flexgym.linear.stability).

References: a dense generalized eigensolve of the same (small) pencil for the shift-invert
solver; the linear system's own free response for the continuous-time mapping; flight-dynamics
knowledge for the names (a conventional aircraft has a lightly damped phugoid, a Dutch roll, a
slow spiral and a neutral heading mode).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from flexgym.aeroelastic.coupled import CoupledSimulation
from flexgym.aircraft.hale import build_hale
from flexgym.linear.equilibration import equilibration
from flexgym.linear.monolithic import build_monolithic
from flexgym.linear.stability import (
    StabilityError,
    _mac,
    continuous,
    discrete_eigenvalues,
    modes,
)
from flexgym.scenarios.hale import hale_stability, trim_hale
from flexgym.structure.free_modes import free_free_modes


@pytest.fixture(scope="module")
def system():
    aircraft = build_hale(25.0, 0.25, 4, 4)
    sim = CoupledSimulation(aircraft, trim_hale(aircraft), dt=0.05, wake_panels=6)
    return build_monolithic(sim)


def test_shift_invert_matches_dense_solve(system):
    """The slow eigenvalues (|z − 1| < 0.1: the flight dynamics) equal a dense QZ solve's
    (LAPACK ggev) to 1e-8 in z, and all 20 are found. The QZ runs on the row- and column-scaled
    pencil: diagonal scaling leaves the eigenvalues unchanged, while on the raw pencil (stiffness
    rows ~EA next to kinematic rows ~1) the QZ's own error ε‖A‖κ is 1e-7 to 1.5e-6 depending on
    the machine's LAPACK (a CI machine measured 1.48e-6); scaled, it is 4e-12 to 1.4e-10 here."""
    z, _ = discrete_eigenvalues(system, 20)
    assert z.size in (20, 21)  # 21: the 20th closest is one of a complex pair (next test)
    rs, cs = equilibration(system.A, system.E)
    scale = (rs[:, None], cs[None, :])
    A = scale[0] * system.A.toarray() * scale[1]
    E = scale[0] * system.E.toarray() * scale[1]
    dense = sla.eigvals(A, E)
    dense = dense[np.isfinite(dense)]
    slow = z[np.abs(z - 1.0) < 0.1]
    assert slow.size >= 5
    for zi in slow:
        assert np.min(np.abs(dense - zi)) < 1e-8


def test_a_complex_pair_split_by_the_count_is_completed(system):
    """The shift is real, so A, E real give eigenvalues in conjugate pairs at equal distance from
    it; when the k-th closest is one of a pair, which member Arnoldi returns is decided by
    round-off (a root-locus worker and the parent process once returned different members, 13
    against 14 modes). The set must come back closed under conjugation, k + 1 values, with the
    added vector the conjugate of its partner's (reference: the pencil's realness; tolerance:
    1e-8 relative, the pairing test's own). k is picked so that the k-th value splits a pair."""
    z30, _ = discrete_eigenvalues(system, 30)
    sigma = np.exp(-0.01 * system.dt)
    order = np.argsort(np.abs(z30 - sigma))
    k = next(
        i + 1
        for i in range(1, 29)
        if abs(z30[order[i]].imag) > 1e-8 and abs(z30[order[i - 1]].imag) <= 1e-8
    )
    z, vec = discrete_eigenvalues(system, k)
    assert z.size == k + 1
    for i, zi in enumerate(z):
        j = np.argmin(np.abs(z - zi.conj()))
        assert abs(z[j] - zi.conj()) <= 1e-8 * max(1.0, abs(zi)), (i, zi)
    partner = np.argmin(np.abs(z[:-1] - z[-1].conj()))
    assert np.array_equal(vec[:, -1], vec[:, partner].conj())


def test_eigenvalue_is_the_free_response_rate(system):
    """Starting the linear system on the Dutch roll's eigenvector, the state after 10 steps is
    z^10 times it: ln(z)/Δt is the continuous-time rate (reference: the system's own march)."""
    dutch = next(m for m in modes(system, 20) if m.name == "Dutch roll")
    v = dutch.vector
    x = v.copy()
    for _ in range(10):  # x_{n+1} = E^-1 A x_n, real and imaginary parts separately
        x = system._solve(system.A @ x.real) + 1j * system._solve(system.A @ x.imag)
    # the flight-mechanics states (β, Θ): 1e-8 relative (measured 7e-10)
    ns = system.n_struct
    bl = system.blocks
    sel = np.r_[bl["v"].start + ns : bl["v"].stop, bl["euler"].start : bl["euler"].stop]
    err = np.abs(x[sel] - dutch.z**10 * v[sel]).max()
    assert err < 1e-8 * np.abs(v[sel]).max()
    assert np.isclose(continuous(np.array([dutch.z]), system.dt)[0], dutch.eigenvalue)


def test_flight_dynamics_modes_are_named(system):
    """Phugoid (slow, lightly damped, longitudinal), Dutch roll (lateral, oscillatory), spiral
    and heading (lateral, real, the heading neutral) each appear once, with the symmetry their
    name says."""
    found = modes(system, 20)
    names = [m.name for m in found]
    for name in ("phugoid", "Dutch roll", "spiral", "heading"):
        assert names.count(name) == 1, names
    by = {m.name: m for m in found}
    assert by["phugoid"].symmetric_fraction > 0.9 and by["phugoid"].frequency < 0.5
    assert by["Dutch roll"].symmetric_fraction < 0.1 and by["Dutch roll"].frequency > 0.5
    assert by["Dutch roll"].damping < 0.5  # lightly damped (the roll oscillation: ζ ≈ 0.65)
    assert abs(by["heading"].eigenvalue) < 1e-6 and by["spiral"].frequency == 0.0


def test_singular_shift_is_a_typed_error(system):
    """A shift exactly on the heading root z = 1 makes A − σE singular: StabilityError."""
    with pytest.raises(StabilityError, match="singular"):
        discrete_eigenvalues(system, 4, shift=1.0)


def test_damping_ratio_is_that_of_the_discrete_pole(system, record):
    """Each mode's damping against its discrete eigenvalue z = exp(λ Δt): a damped oscillator
    ẍ + 2ζω ẋ + ω² x = 0 sampled at Δt has |z| = exp(−ζωΔt) and arg z = ω√(1−ζ²)Δt, so
    ζ = −ln|z| / |ln z| (reference: that closed form; sign included, both ways: |z| < 1 is
    positive damping, and a mode outside the unit circle would be negative)."""
    found = modes(system, 20)
    assert any(m.frequency > 0 for m in found) and any(m.damping > 0.05 for m in found)
    for m in found:
        if abs(m.eigenvalue) < 1e-6:  # the heading root, z = 1: ζ is reported as 0
            assert m.damping == 0.0
            continue
        log_z = np.log(complex(m.z))
        expected = -log_z.real / abs(log_z)
        assert m.damping == pytest.approx(expected, rel=1e-9, abs=1e-12), m.name
        assert (m.damping > 0) == (abs(m.z) < 1.0), m.name
    # the closed form itself, on a sampled oscillator of known ζ (either sign)
    for zeta in (0.2, -0.2):
        w, dt = 3.0, system.dt
        z = np.exp((-zeta * w + 1j * w * np.sqrt(1 - zeta**2)) * dt)
        lam = continuous(np.array([z]), dt)[0]
        record(f"stability: damping ratio of a sampled oscillator, zeta = {zeta:g}",
               -lam.real / abs(lam), zeta, 1e-12, "closed form z = exp(lambda dt) of the "
               "damped oscillator", kind="validation")  # fmt: skip
        assert -lam.real / abs(lam) == pytest.approx(zeta, rel=1e-12)


@pytest.fixture(scope="module")
def stiff_and_flexible(tmp_path_factory):
    """The coarse HALE (4 elements per semi-span, pdih 1/4, Δt = 0.05 s, 20 wake rows) at
    σ = 5000 and σ = 1.5, 50 eigenvalues each, trimmed separately."""
    cache = tmp_path_factory.mktemp("names")
    return {s: hale_stability(s, 0.25, n_elements_semispan=4, k=50, cache_dir=cache)
            for s in (5000.0, 1.5)}  # fmt: skip


def _in_vacuo(system):
    """The free-free in-vacuo modes of the trimmed beam (flexgym.structure.free_modes: the
    structure alone, no aerodynamics) and each one's symmetric fraction under y -> −y."""
    ns, bl = system.n_struct, system.blocks
    mass = system.E.tocsr()[bl["a"], :][:, bl["a"]].toarray()
    k = system.info["stiffness"].toarray()[:ns, :ns]
    fm = free_free_modes(mass, np.pad(0.5 * (k + k.T), ((0, 6), (0, 6))), 12)
    perm, sign = system.mirror
    phi = fm.shapes[:ns, :12]
    sym = np.array([np.sum((0.5 * (p + sign * p[perm])) ** 2) / np.sum(p**2) for p in phi.T])
    return fm.frequencies, phi, sym, mass[:ns, :ns]


def _structural_mac(q, phi, m_ss):
    num = np.abs(phi.T @ m_ss @ q) ** 2
    den = np.real(q.conj() @ m_ss @ q) * np.einsum("ij,ij->j", phi, m_ss @ phi)
    return num / den


@pytest.mark.slow
def test_stiff_aircraft_has_no_elastic_names_in_the_slow_region(stiff_and_flexible):
    """σ = 5000: the wing's first in-vacuo elastic mode (the independent reference:
    flexgym.structure.free_modes, the trimmed beam alone) lies above 100 rad/s, while every root
    found near z = 1 has |λ| < 20 /s; a structural mode cannot sit 5x below its in-vacuo
    frequency away from divergence, so none may take an elastic name (the former names put
    "bending 1st" to "5th" on wake roots at −12 to −15 /s; their elastic parts are
    quasi-static: kinetic/strain energy 1e-5 to 3e-3)."""
    system, found = stiff_and_flexible[5000.0]
    freqs, *_ = _in_vacuo(system)
    assert freqs[0] > 100.0
    assert max(abs(m.eigenvalue) for m in found) < freqs[0] / 5
    kinds = ("symmetric", "antisymmetric", "overdamped", "elastic")
    elastic = [m.name for m in found if m.name.startswith(kinds)]
    assert not elastic, elastic
    names = [m.name for m in found]
    for name in ("phugoid", "short period", "Dutch roll", "spiral", "heading"):
        assert names.count(name) == 1, names
    assert names.count("roll oscillation") + names.count("roll subsidence") == 1, names


@pytest.mark.slow
def test_flexible_aircraft_names_match_the_stiff_aircraft_and_the_in_vacuo_modes(
    stiff_and_flexible,
):
    """σ = 1.5 against two independent classifications.

    Flight modes: the σ = 5000 aircraft (trimmed on its own, nearly rigid) has the rigid
    aircraft's flight modes; each flight name at σ = 1.5 must sit on the root whose rigid motion
    (mean-axes velocities, angular ones × semi-span) correlates best with that mode's (MAC), and
    the correlation must be at least 0.7 (measured: phugoid 1.00, Dutch roll 0.90, spiral 0.94,
    roll oscillation 1.00, short period 0.76; the former short-period label sat on
    −6.57 ± 3.87i, MAC 0.13). Exactly one roll mode.

    Elastic modes: the trimmed beam's in-vacuo free-free modes; every root named symmetric /
    antisymmetric must correlate (mass-weighted MAC of the nodal displacements) at least 0.5
    with an in-vacuo mode of that symmetry, and "symmetric bending 1st" with the first
    symmetric in-vacuo mode (the first bending) at least 0.9."""
    stiff = {m.name: m for m in stiff_and_flexible[5000.0][1]}
    system, found = stiff_and_flexible[1.5]
    names = [m.name for m in found]
    assert names.count("roll oscillation") + names.count("roll subsidence") == 1, names
    for name in ("phugoid", "short period", "Dutch roll", "spiral", "roll oscillation"):
        ref = stiff[name].rigid_motion
        macs = [_mac(m.rigid_motion, ref) if m.name != "heading" else 0.0 for m in found]
        best = found[int(np.argmax(macs))]
        aliases = ("roll oscillation", "roll subsidence") if name.startswith("roll") else (name,)
        got = next(m for m in found if m.name in aliases)
        assert got is best, (name, got.eigenvalue, best.eigenvalue)
        assert max(macs) >= 0.7, (name, max(macs))
    freqs, phi, sym, m_ss = _in_vacuo(system)
    first_sym = int(np.flatnonzero(sym > 0.5)[0])
    q_of = system.blocks["q"]
    for m in found:
        if not m.name.startswith(("symmetric ", "antisymmetric ")):
            continue
        mac = _structural_mac(m.vector[q_of], phi, m_ss)
        same = (sym > 0.5) if m.name.startswith("symmetric") else (sym < 0.5)
        assert mac[same].max() >= 0.5, (m.name, mac)
        if m.name == "symmetric bending 1st":
            assert mac[first_sym] >= 0.9, mac
    assert "symmetric bending 1st" in names


def test_stability_command_defaults_to_the_converged_discretization():
    """``flexgym stability`` without --dt/--wake-panels: Δt = c/(M V) and a 30-chord wake
    (reference: the discretization docs/stability.md finds converged, 1/120 s and 120 rows at
    M = 4, 30 m/s); given values are kept."""
    import argparse

    from flexgym.cli import _stability_discretization

    args = argparse.Namespace(dt=None, wake_panels=None, panels=4, speed=30.0)
    _stability_discretization(args)
    assert args.dt == pytest.approx(1 / 120) and args.wake_panels == 120
    args = argparse.Namespace(dt=0.05, wake_panels=None, panels=8, speed=30.0)
    _stability_discretization(args)
    assert args.dt == 0.05 and args.wake_panels == 20  # 30 chords / (30 m/s × 0.05 s)


@pytest.mark.slow
def test_committed_convergence_study_replays(tmp_path):
    """validation/results/stability_convergence.json against a rerun of its cheapest case
    (σ = 1.5, Δt = 0.05 s, 20 rows, 16 elements): the same named modes, eigenvalues to 1e-5
    relative (reference: the committed file; tolerance: the round-off spread between processes,
    tests/test_root_locus.py's docstring, 9e-6 for the worst-conditioned roots)."""
    import json
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "validation/results/stability_convergence.json"
    data = json.loads(path.read_text())
    run = data["time_step"]["sigma=1.5"]["runs"][0]
    assert (run["dt"], run["wake_rows"], run["lattice"]) == (0.05, 20, {})
    elements = data["settings"]["elements_per_semispan"]
    _, found = hale_stability(1.5, 0.25, n_elements_semispan=elements, dt=run["dt"],
                              wake_panels=run["wake_rows"], k=50, cache_dir=tmp_path)  # fmt: skip
    got = {m.name: m.eigenvalue for m in found if m.name in run["modes"]}
    assert set(got) == set(run["modes"])
    for name, m in run["modes"].items():
        lam = complex(m["re"], m["im"])
        assert abs(got[name] - lam) <= 1e-8 + 1e-5 * abs(lam), (name, got[name], lam)
