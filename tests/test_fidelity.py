"""The fidelity factory: every structure model flies the same trimmed HALE; caches reload."""

import numpy as np
import pytest

from flexgym import fidelity
from flexgym.fidelity import STRUCTURES
from flexgym.scenarios import hale
from flexgym.scenarios.hale import build_simulation


def test_cached_trim_and_modes_reload(tmp_path, monkeypatch):
    a = build_simulation("modal", sigma=10.0, n_elements_semispan=4, cache_dir=tmp_path)

    def no_second_trim(*args, **kwargs):
        raise AssertionError("the cached trim was computed again")

    monkeypatch.setattr(hale, "trim_level_flight", no_second_trim)
    hits = {k: v["hit"] for k, v in fidelity.cache_stats.items()}
    b = build_simulation("modal", sigma=10.0, n_elements_semispan=4, cache_dir=tmp_path)
    assert len(list(tmp_path.glob("trim_*.npz"))) == 1
    assert len(list(tmp_path.glob("modes_*.npz"))) == 1
    for kind in ("trim", "modes"):  # each read from its file
        assert fidelity.cache_stats[kind]["hit"] == hits.get(kind, 0) + 1, kind
    assert b.trim.alpha == a.trim.alpha and b.trim.thrust == a.trim.thrust
    assert np.array_equal(b.integrator.modal.phi, a.integrator.modal.phi)


@pytest.mark.parametrize("structure", STRUCTURES)
def test_every_fidelity_holds_the_trim(structure, tmp_path_factory):
    # Newton's first law for each fidelity: 0.5 s from the trim keeps the attitude (0.02 deg)
    cache = tmp_path_factory.getbasetemp() / "fidelity_cache"
    sim = build_simulation(structure, sigma=10.0, n_elements_semispan=4, cache_dir=cache)
    o0 = sim.reset()
    for _ in range(10):
        o = sim.step()
    assert np.allclose(o.euler, o0.euler, atol=np.deg2rad(0.02)), (structure, o.euler)


def test_unknown_structure():
    with pytest.raises(ValueError, match="structure must be one of"):
        build_simulation("flexible")


def test_a_cold_build_says_what_it_builds_and_a_warm_one_is_quiet(tmp_path):
    """The first build of a configuration logs each slow piece before and after (trim, modes,
    the Eq. 14 model), so a first gym.make does not look hung; a cached rebuild logs none."""
    import logging

    from flexgym import progress

    class Keep(logging.Handler):
        def __init__(self):
            super().__init__()
            self.lines: list[str] = []

        def emit(self, record):
            self.lines.append(record.getMessage())

    keep = Keep()
    progress.logger.addHandler(keep)
    level = progress.logger.level
    progress.logger.setLevel(logging.INFO)  # the default where logging is not configured
    try:
        kw = dict(sigma=10.0, n_elements_semispan=4, n_modes=4, aero="linear",
                  cache_dir=tmp_path, wake_panels=6)  # fmt: skip
        build_simulation("modal", **kw)
        cold = list(keep.lines)
        keep.lines.clear()
        build_simulation("modal", **kw)
    finally:
        progress.logger.removeHandler(keep)
        progress.logger.setLevel(level)
    for piece in ("trimming the aircraft", "computing the modes", "building the Eq. 14"):
        assert any(line.startswith(piece) and "not cached" in line for line in cold), cold
        assert any(line.startswith(piece) and "done in" in line for line in cold), cold
    assert not [line for line in keep.lines if "not cached" in line], keep.lines


def test_mean_axes_under_the_nonlinear_uvlm_fly_the_drift_consistent_geometry(tmp_path):
    """The envs' mean-axes + nonlinear-UVLM fidelity adds each mode's frame motion to the lattice
    (frame_drift, docs/hale.md "Mean-axes geometry"); the validation scripts' integrator keeps
    the paper-FMB reading unless asked."""
    from flexgym.fidelity import structure_integrator

    kw = dict(sigma=10.0, n_elements_semispan=4, n_modes=4, cache_dir=tmp_path)
    assert build_simulation("mean-axes", aero="nonlinear", **kw).integrator.frame_drift
    assert not build_simulation("modal", aero="nonlinear", **kw).integrator.frame_drift
    sim = build_simulation("mean-axes", aero="linear", wake_panels=6, **kw)
    assert not structure_integrator("mean-axes", sim.integrator.modal, 0.05).frame_drift
