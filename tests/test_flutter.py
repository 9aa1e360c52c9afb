"""Flutter and divergence of the clamped Patil wing by the monolithic clamped system.

Reference: Patil, Hodges & Cesnik 2001 (docs/references.md PHC01, G1): flutter 32.21 m/s at
22.61 rad/s, divergence 37.29 m/s, ρ = 0.0889 kg/m³, with 2-D (strip) finite-state
aerodynamics. The 3-D UVLM has lift loss towards the tip (and, with the default free root, a
little at the root), which raises both speeds: strip lift slopes weighted by the torsion
mode's twist are 0.85 · 2π on this lattice (docs/stability.md). The test uses a coarse model
(8 elements, M = 4, a wake of 10 chords) whose values are within a few percent of the
converged ones (docs/stability.md). Tolerances: flutter speed 6 %, frequency 3 %, divergence
12 % above the strip-theory values, and never below them by more than 2 % (tip loss can only
raise them).
"""

from __future__ import annotations

import numpy as np
import pytest

from flexgym.aircraft.patil_wing import build_patil_wing
from flexgym.linear.stability import continuous, discrete_eigenvalues
from flexgym.scenarios.flutter import PATIL_2001, clamped_wing_system, flutter_sweep
from flexgym.structure.linear import clamped_modes


def test_in_plane_mode_is_the_in_vacuo_one():
    """At 30 m/s the edgewise (in-plane) mode feels no aerodynamics at zero lift: its
    eigenvalue is the beam's own frequency up to Newmark's period error (ω Δt)²/12 (reference:
    clamped_modes, the structure alone)."""
    system = clamped_wing_system(30.0, 4, 10.0, 8, max_dt=0.2 / 32.0)
    omega = clamped_modes(build_patil_wing(1.0, 8).model, 4).frequencies[3]
    z, _ = discrete_eigenvalues(system, 6, shift=complex(np.exp(1j * omega * system.dt)))
    lam = continuous(z, system.dt)
    near = lam[np.argmin(np.abs(lam - 1j * omega))]
    assert abs(abs(near.imag) - omega) <= (omega * system.dt) ** 2 / 12 * omega + 1e-3 * omega
    assert -0.05 * omega < near.real < 0.0  # only the scheme's numerical damping (α = 0.01)


def test_patil_wing_flutter_and_divergence():
    speeds = np.r_[5.0:30.0:5.0, 30.0:45.0:2.5]
    res = flutter_sweep(speeds, chordwise_panels=4, wake_chords=10.0, n_elements=8)
    v_f, w_f = res.crossing("flutter")
    v_d, _ = res.crossing("divergence")
    ref_v, ref_w, ref_d = (PATIL_2001[k] for k in
                           ("flutter_speed", "flutter_frequency", "divergence_speed"))  # fmt: skip
    assert -0.02 < v_f / ref_v - 1 < 0.06, v_f
    assert abs(w_f / ref_w - 1) < 0.03, w_f
    assert -0.02 < v_d / ref_d - 1 < 0.12, v_d


def test_a_lost_branch_warns_instead_of_reporting_no_flutter():
    """With no time-step cap, Δt = c/(M V) = 0.1 s at 5 m/s puts the torsion mode at ω Δt = 3.1,
    on the edge of the principal branch of ln z: its eigenvector is no longer found next to the
    in-vacuo shape (MAC 0.16), and the sweep must say so (reference: the capped sweep, whose
    branches keep MAC >= 0.95 from speed to speed on this coarse wing and warn of nothing)."""
    import warnings

    from flexgym.scenarios.flutter import MIN_CORRELATION, LostBranchWarning

    speeds = np.arange(5.0, 41.0, 5.0)
    kw = {"chordwise_panels": 2, "wake_chords": 5.0, "n_elements": 4}
    with warnings.catch_warnings():
        warnings.simplefilter("error", LostBranchWarning)
        capped = flutter_sweep(speeds, **kw)
    assert capped.correlation.min() > 0.9
    with pytest.warns(LostBranchWarning, match=r"branch 2 .* at 5 m/s .* ω Δt = 3\.10"):
        lost = flutter_sweep(speeds, max_phase=1000.0, **kw)
    assert lost.correlation[0, 2] < MIN_CORRELATION


def test_the_issue_case_warns_where_it_reported_no_flutter():
    """Issue 22 item 5 as filed: the Patil wing (M = 4, 8 elements, wake 10 chords) swept from
    5 m/s with no time-step cap (max_phase = 1000: Δt = c/(M V) = 0.05 s at 5 m/s) reports
    "flutter: none in 5-40 m/s" (the capped sweep at these settings: 32.67 m/s, 23.02 rad/s).
    It must now warn: the torsion branch (31.7 rad/s in vacuo) is followed with MAC 0.00 < 0.5
    at 5 m/s (measured; the capped sweep's branches keep MAC >= 0.95)."""
    from flexgym.scenarios.flutter import MIN_CORRELATION, LostBranchWarning

    speeds = np.arange(5.0, 41.0, 5.0)
    with pytest.warns(LostBranchWarning, match=r"branch 3 \(in-vacuo 31.68 rad/s\) .* at 5 m/s "
                      r"\(Δt = 0.05 s"):  # fmt: skip
        res = flutter_sweep(speeds, chordwise_panels=4, wake_chords=10.0, n_elements=8,
                            max_phase=1000.0)  # fmt: skip
    assert res.describe("flutter") == "none in 5-40 m/s"
    assert res.correlation[0, 3] < MIN_CORRELATION


def test_finite_wake_flutter_converges_to_the_semi_infinite_wake():
    """``wake_end="finite"`` reaches the clamped system: on the coarse Patil wing (M = 2, 4
    elements) a 2-chord finite wake moves the flutter speed by several % from the semi-infinite
    wake of the same rows (measured 30.40 against 32.27 m/s with 2 m/s steps), a 20-chord one by
    less than 1 % (31.21 against 31.25 m/s); reference: the semi-infinite wake, which a finite
    wake must approach as it grows. The finite wake lacks steady lift, so divergence comes
    later (the semi-infinite wake diverges at 39.98 m/s; the finite ones not below 40 m/s)."""
    speeds = np.arange(20.0, 41.0, 2.0)
    res = {(wc, end): flutter_sweep(speeds, chordwise_panels=2, n_elements=4, wake_chords=wc,
                                    wake_end=end)
           for wc in (2.0, 20.0) for end in ("semi-infinite", "finite")}  # fmt: skip
    speed = {key: r.crossing("flutter")[0] for key, r in res.items()}
    gap = {wc: abs(speed[wc, "finite"] / speed[wc, "semi-infinite"] - 1) for wc in (2.0, 20.0)}
    assert gap[2.0] > 0.03 and gap[20.0] < 0.01, gap
    for wc in (2.0, 20.0):
        assert res[wc, "finite"].settings["wake_end"] == "finite"
        assert res[wc, "semi-infinite"].crossing("divergence") is not None
        assert res[wc, "finite"].crossing("divergence") is None
    with pytest.raises(ValueError, match="wake_end must be one of"):
        flutter_sweep(speeds, wake_end="open")
