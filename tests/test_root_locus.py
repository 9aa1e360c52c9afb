"""The root-locus driver (flexgym.scenarios.root_locus): worker processes change nothing beyond
the trim tolerance.

Reference: the same cases analysed one after another in this process (hale_stability), with the
trims the workers cached. Tolerance: 1e-5 relative (atol 1e-9 for the zero heading root). On the
development machine the two were bitwise equal; on a clean CI clone (cold numba cache, workers
with one numba thread, this process with two) they differed by up to 1.6e-6 relative, which is
the size of a trim re-converged from round-off-different residuals. The cause was not pinned
down. A wrong case order or a case analysed at another σ differs by O(1).
Coarse HALE (4 elements per semi-span)."""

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
        # sorted: near-equal roots (the zero heading root and its neighbours) may swap places
        got = np.sort_complex(np.array([m.eigenvalue for m in point.modes]))
        ref = np.sort_complex(np.array([m.eigenvalue for m in modes]))
        assert got.shape == ref.shape and np.allclose(got, ref, rtol=1e-5, atol=1e-9), (sigma, pdih)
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
