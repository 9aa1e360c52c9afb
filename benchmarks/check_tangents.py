"""Finite-difference check of the complex-step tangent K + c1 C + c2 M (rigid rows included) on a
kinked two-beam model with a lumped mass, follower/body/dead loads, offsets and frame motion.

Prints the max relative error, which must stay < 1e-8.  Run: python benchmarks/check_tangents.py
"""

from __future__ import annotations

import numpy as np

from flexgym.structure.assembly import Assembler, scatter
from flexgym.structure.loads import NodalLoads
from flexgym.structure.model import StructureBuilder
from flexgym.structure.sections import Section
from flexgym.structure.state import BeamState


def main() -> float:
    rng = np.random.default_rng(0)
    s = rng.normal(size=(6, 6))
    s = s @ s.T + 6 * np.eye(6)
    mm = rng.normal(size=(6, 6))
    mm = mm @ mm.T + np.eye(6)
    sec = Section(s, mm)
    b = StructureBuilder()
    n0 = b.add_node([0, 0, 0])
    i1 = b.add_straight_beam(n0, [2, 0.3, 0], 2, sec, [0, 1, 0])
    i2 = b.add_straight_beam(i1[-1], [2.5, 1.5, 0.4], 2, sec, [0, 0, 1], order=2)
    b.add_lumped_mass(i2[-1], 2.0, [0.1, 0.2, 0.3], [0.1, 0.2, -0.1])
    b.clamp(n0)
    m = b.build()
    st = BeamState.undeformed(m.nodes0)
    fn = m.free_nodes
    for f in ("pos", "rot", "vel", "rotvel", "acc", "rotacc"):
        getattr(st, f)[fn] += 0.3 * rng.normal(size=(len(fn), 3))
    st.beta = rng.normal(size=6)
    st.beta_dot = rng.normal(size=6)
    ld = NodalLoads(m.n_nodes)
    ld.follower_force[i2[-1]] = [1, 2, 3]
    ld.follower_moment[i1[2]] = [0.5, -1, 2]
    ld.dead_force[i1[-1]] = [3, 1, -1]
    ld.offset[i2[-1]] = [0.2, 0.1, 0.3]
    ld.body_moment[i2[1]] = [1, 1, 1]
    g = np.array([0.3, -0.2, 9.8])
    asm = Assembler(m)
    c = (0.7, 1.3, 2.1)
    asm.evaluate(st, ld, g, factors=c)
    jac = asm.matrix(True).toarray()
    n, ns = m.n_dof, m.n_struct
    jfd = np.zeros((n, n))
    h = 1e-6
    for j in range(n):
        cols = []
        for sgn in (1, -1):
            s2 = st.copy()
            e = np.zeros(n)
            e[j] = sgn * h
            if j < ns:
                scatter(m, s2, c[0] * e[:ns], ("pos", "rot"))
                scatter(m, s2, c[1] * e[:ns], ("vel", "rotvel"))
                scatter(m, s2, c[2] * e[:ns], ("acc", "rotacc"))
            else:
                s2.beta = s2.beta + c[1] * e[ns:]
                s2.beta_dot = s2.beta_dot + c[2] * e[ns:]
            cols.append(asm.evaluate(s2, ld, g, factors=c, jacobian=False).copy())
        jfd[:, j] = (cols[0] - cols[1]) / (2 * h)
    err = float(np.abs(jac - jfd).max() / np.abs(jfd).max())
    print("max rel err", err, np.abs(jfd).max())
    return err


if __name__ == "__main__":
    assert main() < 1e-8
