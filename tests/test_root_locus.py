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
