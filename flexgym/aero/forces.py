"""Aerodynamic loads: Kutta-Joukowski on bound ring segments plus the unsteady term.

Per bound segment s (Katz & Plotkin 2001, Sec. 12.3 and eq. 13.147 in vector form):

    F_s = rho * Gamma_s * (V_rel(x_s) x dl_s),   V_rel = u_ext + u_induced - v_surface

with Gamma_s the net circulation of the segment (difference of the neighbouring rings),
evaluated at the segment midpoint x_s with the velocity induced by all surfaces and wakes,
so induced drag is included.  The trailing-edge row of each surface is shed vorticity
(Kutta condition: no load) and carries no force.  Per panel (i, j) the unsteady term

    F_t = rho * dGamma_ij/dt * A_ij * n_ij

acts at the panel centre.  Segment forces go half to each end (ring) vertex and ring
vertices map onto lattice vertices with the same weights that define them
(P = 0.75 X_i + 0.25 X_{i+1}, P_M = 1.25 X_M - 0.25 X_{M-1}); each panel's unsteady force
goes 1/4 to each corner.  Vertex forces therefore sum exactly to the total force *and*
reproduce the total moment about any point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .grid import BoundLattice, Geometry

__all__ = ["AeroForces", "compute_forces"]


@dataclass
class AeroForces:
    """Loads in the caller's frame (N, N m)."""

    panel: list[np.ndarray]  # per surface (M, N, 3): steady + unsteady, per panel
    vertex: list[np.ndarray]  # per surface (M+1, N+1, 3): nodal forces for the coupling
    total: np.ndarray  # (3,) total force
    unsteady: np.ndarray  # (3,) part of ``total`` from the dGamma/dt term
    vertex_positions: np.ndarray  # (n_v, 3) where the vertex forces act

    def moment(self, point: np.ndarray | None = None) -> np.ndarray:
        """Total moment (3,) about ``point`` (default the origin of the caller's frame)."""
        p = np.zeros(3) if point is None else np.asarray(point, dtype=float)
        fv = np.concatenate([f.reshape(-1, 3) for f in self.vertex])
        return np.cross(self.vertex_positions - p, fv).sum(axis=0)


def compute_forces(
    lat: BoundLattice,
    geo: Geometry,
    gamma: np.ndarray,
    dgamma_dt: np.ndarray,
    v_rel_mid: np.ndarray,
    rho: float,
) -> AeroForces:
    """Loads from bound circulation ``gamma`` (n_r,), its rate (n_r,) and the relative
    velocity at the bound-segment midpoints ``v_rel_mid`` (n_seg, 3)."""
    g_seg = lat.S @ gamma
    g_seg = np.where(lat.force_mask, g_seg, 0.0)
    f_seg = rho * g_seg[:, None] * np.cross(v_rel_mid, geo.dl)
    f_uns = (rho * dgamma_dt * geo.area)[:, None] * geo.normal
    f_panel = lat.Pf @ f_seg + f_uns
    f_vert = lat.Vseg @ f_seg + lat.Vpan @ f_uns
    return AeroForces(
        panel=lat.split_rings(f_panel),
        vertex=lat.split_vertices(f_vert),
        total=f_vert.sum(axis=0),
        unsteady=f_uns.sum(axis=0),
        vertex_positions=geo.X,
    )
