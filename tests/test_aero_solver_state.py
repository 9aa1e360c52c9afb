"""UVLM checkpoint/restore: redoing a time step from a checkpoint gives the same solution."""

import numpy as np

from flexgym.aero import UVLM, flat_wing


def test_restore_redoes_the_same_step():
    surf, r, c = flat_wing("w", 8.0, 1.0, 4, 8)
    x = [surf.vertices(r, c)]

    def u(p, t):
        out = np.zeros_like(p)
        out[:, 0] = 10.0
        out[:, 2] = 0.5
        return out

    uv = UVLM([surf], 1.2, wake_panels=10)
    uv.start(x, u, 0.025, from_steady=True)
    uv.step(x, u)
    cp = uv.checkpoint()
    moved = [x[0] + np.array([0.0, 0.0, 0.01])]
    a = uv.step(moved, u)
    uv.restore(cp)
    b = uv.step(moved, u)
    assert np.array_equal(a.gamma[0], b.gamma[0])
    assert np.array_equal(a.forces.total, b.forces.total)
    assert uv.time == a.t


def _bending_march(steps: int = 30) -> tuple[UVLM, list]:
    """A wing bending a little more every step (tip 2 mm per step, quadratic in span): the
    lattice changes at every step, as a flexible aircraft's does."""
    surf, r, c = flat_wing("w", 8.0, 1.0, 4, 8)
    x0 = surf.vertices(r, c)
    bend = np.zeros_like(x0)
    bend[..., 2] = (x0[..., 1] / 4.0) ** 2

    def u(p, t):
        out = np.zeros_like(p)
        out[:, 0] = 10.0
        out[:, 2] = 0.5
        return out

    uv = UVLM([surf], 1.2, wake_panels=10)
    uv.start([x0], u, 0.025, from_steady=True)
    out = [uv.step([x0 + 0.002 * k * bend], u) for k in range(1, steps + 1)]
    return uv, out


def test_refined_reuse_of_the_factorization_matches_the_direct_solve(monkeypatch):
    """Reference: the direct LU solve of every step's own AIC (refinement switched off, so each
    changed lattice refactors). Reusing the last factorization with iterative refinement must
    give the same circulations and forces to 1e-9 relative (far below the aeroelastic
    coupling tolerance, 1e-3) while factorizing fewer times."""
    import flexgym.aero.uvlm as uvlm_module

    refined, a = _bending_march()
    monkeypatch.setattr(uvlm_module, "_REFINE_SWEEPS", 0)
    direct, b = _bending_march()
    assert direct.n_refined == 0 and direct.n_factorizations == 31  # steady + every step
    assert refined.n_refined > 0 and refined.n_factorizations < direct.n_factorizations
    for ra, rb in zip(a, b, strict=True):
        scale = np.abs(rb.gamma[0]).max()
        assert np.abs(ra.gamma[0] - rb.gamma[0]).max() <= 1e-9 * scale
        f_scale = np.abs(rb.forces.total).max()
        assert np.abs(ra.forces.total - rb.forces.total).max() <= 1e-9 * f_scale


def test_reused_wake_velocity_of_a_redone_step(monkeypatch):
    """Reference: the step recomputed in full (reuse_wake=False). A coupling pass redoes a step
    from the checkpoint on a lattice moved by the structure's pass-to-pass change; reusing the
    velocity of the wake shed before t_n (at the first pass's points) must leave the first pass
    as it is (1e-12) and a redo on a lattice moved by 1 mm (more than the HALE's structure moves
    between passes) within a tenth of the coupling tolerance (1e-3), so that the reuse cannot
    decide whether a coupled step converges; the older wake is evaluated only once."""
    surf, r, c = flat_wing("w", 8.0, 1.0, 4, 8)
    x = [surf.vertices(r, c)]

    def u(p, t):
        out = np.zeros_like(p)
        out[:, 0] = 10.0
        out[:, 2] = 0.5 + 0.3 * np.sin(4.0 * t)  # an unsteady wake: rows of different Γ
        return out

    uv = UVLM([surf], 1.2, wake_panels=10)
    uv.start(x, u, 0.025, from_steady=True)
    for _ in range(6):
        uv.step(x, u)
    cp = uv.checkpoint()
    calls = []
    ind = uv._ind
    monkeypatch.setattr(uv, "_ind", lambda p, a, b, g: calls.append(a.shape[1]) or ind(p, a, b, g))
    bend = np.zeros_like(x[0])
    bend[..., 2] = 1e-3 * (x[0][..., 1] / 4.0) ** 2  # the tips 1 mm up
    out = {}
    for reuse in (False, True):
        uv.restore(cp)
        first = uv.step(x, u, reuse_wake=reuse)
        uv.restore(cp)
        calls.clear()
        redo = uv.step([x[0] + bend], u, reuse_wake=reuse)
        out[reuse] = (first, redo, list(calls))
    (f0, r0, calls0), (f1, r1, calls1) = out[False], out[True]
    scale = np.abs(f0.forces.total).max()
    assert np.abs(f1.forces.total - f0.forces.total).max() <= 1e-12 * scale
    assert 0.0 < np.abs(r1.forces.total - r0.forces.total).max() <= 1e-4 * scale
    assert np.abs(r1.gamma[0] - r0.gamma[0]).max() <= 1e-4 * np.abs(r0.gamma[0]).max()
    # the redo evaluated the wake's newest ring row only (2 x 8 + 9 segments), besides the
    # bound lattice at the segment midpoints (loads); the full redo evaluated the whole wake
    assert sorted(calls1) == sorted([2 * 8 + 9, uv.lattice.n_seg])
    assert sorted(calls0) == sorted([11 * 8 + 10 * 9, uv.lattice.n_seg])
