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
