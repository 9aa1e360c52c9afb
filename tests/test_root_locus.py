"""The root-locus driver (flexgym.scenarios.root_locus): worker processes change nothing beyond
round-off.

Reference: the same cases analysed one after another in this process (hale_stability), with the
trims the workers cached. The two runs differ in round-off (worker processes with one thread,
this one with two; alignment-dependent BLAS kernels), and the heavily damped modes that mix with
the wake (λ ≈ −6 to −10 /s: the aerodynamic-lag modes, and at σ = 1.5 the short period) are
ill-conditioned. A random relative perturbation of 1e-15 in the entries of A moves them by up to
7.5e-6 relative at σ = 5000 (ARPACK's eigenpairs keep a backward error of 5e-14: condition ≈
1.5e8) and 1.5e-6 at σ = 1.5, while the phugoid, Dutch roll, spiral and bending modes move by
5e-13 to 1.5e-8. Between the processes the largest difference measured was 9e-6 (σ = 5000, lag
mode) and 3.1e-6 (σ = 1.5, short period), 1.2x and 2x those shifts. So each mode's tolerance
is set by its own conditioning, measured in the test by the same 1e-15 perturbation: 30x the
shift it causes, at least 1e-6 relative (atol 1e-9 for the zero heading root). A wrong case
order or a case analysed at a σ 0.1 % off fails (the spiral root moves 23x its tolerance).
Coarse HALE (4 elements per semi-span)."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import scipy.sparse as sp

from flexgym.linear.stability import modes as stability_modes
from flexgym.scenarios.hale import hale_stability
from flexgym.scenarios.root_locus import root_locus

KW = {"n_elements_semispan": 4, "k": 20}
CASES = [(5000.0, 0.25), (1.5, 0.0)]


def roundoff_shifts(system, eigenvalues: np.ndarray) -> np.ndarray:
    """How far each eigenvalue moves when A's entries are perturbed by 1e-15 relative (random,
    seeded): the size round-off differences can give it (module docstring)."""
    a = system.A.tocoo()
    rng = np.random.default_rng(0)
    noisy = copy.copy(system)
    noisy.A = sp.csc_matrix((a.data * (1.0 + 1e-15 * rng.standard_normal(a.data.size)),
                             (a.row, a.col)), shape=a.shape)  # fmt: skip
    moved = np.array([m.eigenvalue for m in stability_modes(noisy, k=KW["k"])])
    return np.array([np.min(np.abs(moved - lam)) for lam in eigenvalues])


def test_workers_reproduce_the_serial_analysis_in_case_order(tmp_path):
    points = root_locus(CASES, workers=2, cache_dir=tmp_path, **KW)
    assert [(p.sigma, p.pdih) for p in points] == CASES
    for point, (sigma, pdih) in zip(points, CASES, strict=True):
        system, modes = hale_stability(sigma, pdih, cache_dir=tmp_path, **KW)
        assert point.n_states == system.n_states
        got = np.array([m.eigenvalue for m in point.modes])
        assert got.shape == (len(modes),), (sigma, pdih)
        ref = np.array([m.eigenvalue for m in modes])
        shift = roundoff_shifts(system, ref)
        for m, s in zip(modes, shift, strict=True):  # each mode against the nearest computed one
            err = np.min(np.abs(got - m.eigenvalue))
            assert err <= 1e-9 + max(1e-6 * abs(m.eigenvalue), 30.0 * s), (sigma, pdih, m.name)
        assert sorted(m.name for m in point.modes) == sorted(m.name for m in modes)
        assert all(m.vector.size == 0 for m in point.modes)  # dropped unless asked for


@pytest.mark.parametrize(
    "cases,kwargs,match",
    [
        ([], {}, "at least one"),
        ([(0.0, 0.25)], {}, "sigma > 0"),
        ([(1.5, float("nan"))], {}, "finite pdih"),
        ([(1.5, 0.25)], {"workers": 0}, "workers must be an integer"),
    ],
)
def test_bad_cases_are_refused_by_name(cases, kwargs, match):
    with pytest.raises(ValueError, match=match):
        root_locus(cases, **kwargs)


@pytest.mark.slow
def test_committed_root_locus_replays(tmp_path):
    """validation/results/root_locus.json against a rerun of the σ sweep's seed case (σ = 5000,
    pdih = 1/4, named without a reference, as the script does) at the JSON's own settings: the
    same flight-mode names, their eigenvalues to 1e-5 relative (atol 1e-8 for the spiral near
    0; reference: the committed file; tolerance: the round-off spread between processes of the
    module docstring, 9e-6 for the worst-conditioned roots)."""
    import json
    from pathlib import Path

    data = json.loads(
        (Path(__file__).resolve().parents[1] / "validation/results/root_locus.json").read_text()
    )
    st = data["settings"]
    case = next(c for c in data["sigma_sweep"] if c["sigma"] == 5000.0)
    _, found = hale_stability(5000.0, 0.25, n_elements_semispan=st["elements_per_semispan"],
                              chordwise_panels=st["chordwise_panels"], dt=st["dt"],
                              wake_panels=st["wake_panels"], k=st["eigenvalues"],
                              cache_dir=tmp_path)  # fmt: skip
    flight = ("phugoid", "short period", "Dutch roll", "spiral", "roll oscillation",
              "roll subsidence", "heading")  # fmt: skip
    stored = {m["name"]: complex(m["re"], m["im"]) for m in case["modes"] if m["name"] in flight}
    got = {m.name: m.eigenvalue for m in found if m.name in flight}
    assert set(got) == set(stored)
    for name, lam in stored.items():
        assert abs(got[name] - lam) <= 1e-8 + 1e-5 * abs(lam), (name, got[name], lam)


@pytest.mark.slow
def test_names_carried_along_a_sigma_locus_match_the_standalone_names(tmp_path):
    """Continuity along a locus (σ = 5000 -> 25 -> 5 -> 1.5, each case named from the previous
    one by rigid-motion correlation, as validation/root_locus.py does) against each case's
    standalone names (seeded on its own frozen-shape system: another route to the same names).
    Reference: the standalone names; tolerance: the same roots exactly (the same eigenpairs).
    The short period must follow one branch: from −3.1 ± 1.9i to −1.8 ± 1.2i (4 elements)."""
    from flexgym.linear.stability import modes

    flight = ("phugoid", "short period", "Dutch roll", "spiral", "roll oscillation",
              "roll subsidence")  # fmt: skip
    previous = None
    for sigma in (5000.0, 25.0, 5.0, 1.5):
        system, alone = hale_stability(sigma, 0.25, cache_dir=tmp_path, n_elements_semispan=4,
                                       k=50)  # fmt: skip
        carried = alone if previous is None else modes(system, k=50, reference=previous)
        a = {m.name: m.eigenvalue for m in alone if m.name in flight}
        c = {m.name: m.eigenvalue for m in carried if m.name in flight}
        assert a == c, (sigma, a, c)
        previous = carried
    short = c["short period"]
    assert -2.5 < short.real < -1.2 and 0.8 < short.imag < 1.6, short
