"""The root-locus driver (flexgym.scenarios.root_locus): worker processes change nothing beyond
round-off.

Reference: the same cases analysed one after another in this process (hale_stability), with the
trims the workers cached. The two runs differ in round-off (worker processes with one thread,
this one with two; alignment-dependent BLAS kernels), and the heavily damped aerodynamic-lag
modes (λ ≈ −6 to −10 /s, the wake's near-defective modes) are ill-conditioned: at σ = 5000, a
random relative perturbation of 1e-15 in the entries of A moves them by up to 7.5e-6 relative
while ARPACK's eigenpairs keep a backward error of 5e-14 (condition ≈ 1.5e8; the dense QZ of
the scaled pencil moves them likewise), and the flight-dynamics and elastic modes by 1.5e-8 at
most (spiral; 1e-9 short period, 1e-11 Dutch roll). Measured between the processes: 9e-6 on
the lag modes. Tolerances: 1e-6 relative on the well-conditioned modes, 1e-4 on the lag modes
(about 10x the measured spread), atol 1e-9 for the zero heading root. A wrong case order or a
case analysed at another σ differs by O(1). Coarse HALE (4 elements per semi-span)."""

from __future__ import annotations

import numpy as np
import pytest

from flexgym.scenarios.hale import hale_stability
from flexgym.scenarios.root_locus import root_locus

KW = {"n_elements_semispan": 4, "k": 20}
CASES = [(5000.0, 0.25), (1.5, 0.0)]


def test_workers_reproduce_the_serial_analysis_in_case_order(tmp_path):
    points = root_locus(CASES, workers=2, cache_dir=tmp_path, **KW)
    assert [(p.sigma, p.pdih) for p in points] == CASES
    for point, (sigma, pdih) in zip(points, CASES, strict=True):
        system, modes = hale_stability(sigma, pdih, cache_dir=tmp_path, **KW)
        assert point.n_states == system.n_states
        got = np.array([m.eigenvalue for m in point.modes])
        assert got.shape == (len(modes),), (sigma, pdih)
        for m in modes:  # each reference mode against the nearest computed one
            rtol = 1e-4 if m.name.startswith("aerodynamic lag") else 1e-6
            near = got[np.argmin(np.abs(got - m.eigenvalue))]
            err = abs(near - m.eigenvalue)
            assert err <= 1e-9 + rtol * abs(m.eigenvalue), (sigma, pdih, m.name)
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
