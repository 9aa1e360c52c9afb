"""Derived outputs of a beam state: internal loads, energies, momenta, positions in G."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexgym.structure import kernels
from flexgym.structure.model import BeamModel
from flexgym.structure.state import BeamState


@dataclass
class InternalLoads:
    """Strains (γ, κ) and resultants (F, M) in the local B frame at every stiffness point."""

    element: np.ndarray  # element index of each point
    position: np.ndarray  # (n_points, 3) in A, deformed
    strains: np.ndarray  # (n_points, 6)
    forces: np.ndarray  # (n_points, 3) F_B
    moments: np.ndarray  # (n_points, 3) M_B


def internal_loads(model: BeamModel, state: BeamState) -> InternalLoads:
    m = model
    eps, sig = kernels.point_strains(
        state.pos, state.rot, m.sp_nodes, m.sp_nn, m.sp_n, m.sp_dn, m.sp_c0, m.sp_e0, m.sp_s
    )
    pos = np.einsum("pa,pai->pi", m.sp_n, np.where(m.sp_nodes[..., None] >= 0,
                                                   state.pos[m.sp_nodes], 0.0))  # fmt: skip
    return InternalLoads(m.sp_elem, pos, eps, sig[:, :3], sig[:, 3:])


def element_moment_at_node(model: BeamModel, state: BeamState, element: int) -> np.ndarray:
    """Section moment M_B linearly extrapolated to the element's first node (e.g. root bending).

    With reduced integration the resultants are sampled at the Gauss points; for a 3-noded
    element the two samples are extrapolated linearly to ξ = −1.
    """
    il = internal_loads(model, state)
    pts = np.flatnonzero(il.element == element)
    if len(pts) == 1:
        return il.moments[pts[0]]
    xi = np.array([-1.0, 1.0]) / np.sqrt(3.0)
    a, b = il.moments[pts[0]], il.moments[pts[1]]
    return a + (b - a) * (-1.0 - xi[0]) / (xi[1] - xi[0])


@dataclass
class Momenta:
    kinetic_energy: float
    linear_a: np.ndarray  # about A's origin, A components
    angular_a: np.ndarray
    linear_g: np.ndarray  # inertial, G components
    angular_g: np.ndarray  # about G's origin, G components


def momenta(model: BeamModel, state: BeamState) -> Momenta:
    m = model
    ke, lin, ang = kernels.point_momenta(
        state.pos, state.rot, state.vel, state.rotvel, state.beta,
        m.mp_nodes, m.mp_nn, m.mp_n, m.mp_wj, m.mp_c0, m.mp_m,
    )  # fmt: skip
    c = state.c_ga
    pg = c @ lin
    hg = c @ ang + np.cross(state.position_g, pg)
    return Momenta(float(ke), lin, ang, pg, hg)


def strain_energy(model: BeamModel, state: BeamState) -> float:
    il = internal_loads(model, state)
    sig = np.hstack([il.forces, il.moments])
    return float(0.5 * np.sum(model.sp_wj * np.einsum("pi,pi->p", il.strains, sig)))


def gravity_potential(model: BeamModel, state: BeamState, gravity_g: np.ndarray) -> float:
    """−Σ m g·r_cg in G (CG offsets of sections and lumped masses rotate with the nodes)."""
    m = model
    from flexgym.rotations import rotation_matrix

    c = state.c_ga
    total = 0.0
    for p in range(len(m.mp_nodes)):
        nn = m.mp_nn[p]
        nodes = m.mp_nodes[p, :nn]
        n = m.mp_n[p, :nn]
        r = n @ state.pos[nodes]
        psi = n @ state.rot[nodes]
        mass = m.mp_m[p, 0, 0]
        if mass == 0.0:
            continue
        # CG offset from 𝕄: m ξ̃ block -> ξ
        s = m.mp_m[p, 3:, :3] / mass
        xi_b = np.array([s[2, 1], s[0, 2], s[1, 0]])
        cab = rotation_matrix(psi) @ m.mp_c0[p]
        r_g = state.position_g + c @ (r + cab @ xi_b)
        total -= m.mp_wj[p] * mass * float(gravity_g @ r_g)
    return total
