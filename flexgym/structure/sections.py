"""Beam cross-section properties: 6x6 stiffness 𝕊 and mass 𝕄 matrices in the local B frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexgym.rotations import skew
from flexgym.structure.errors import BeamInputError


@dataclass(frozen=True)
class Section:
    """Cross-section: 𝕊 (strains [γ; κ] -> resultants [F; M]) and 𝕄 (velocities [V; Ω] -> momenta).

    Both are 6x6 in the local frame B (x_B along the reference line). 𝕊 must be symmetric positive
    definite; 𝕄 symmetric positive semi-definite (a massless section is allowed for statics).
    """

    stiffness: np.ndarray
    mass: np.ndarray

    def __post_init__(self) -> None:
        s = np.asarray(self.stiffness, dtype=float)
        m = np.asarray(self.mass, dtype=float)
        for name, a in (("stiffness", s), ("mass", m)):
            if a.shape != (6, 6):
                raise BeamInputError(f"section {name} matrix must be 6x6, got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise BeamInputError(f"section {name} matrix has non-finite entries")
            if not np.allclose(a, a.T, rtol=1e-10, atol=1e-12 * np.abs(a).max(initial=1.0)):
                raise BeamInputError(f"section {name} matrix is not symmetric")
        if np.linalg.eigvalsh(s).min() <= 0.0:
            raise BeamInputError("section stiffness matrix is not positive definite")
        ev = np.linalg.eigvalsh(m)
        if ev.min() < -1e-12 * max(ev.max(), 1.0):
            raise BeamInputError("section mass matrix is indefinite (negative eigenvalue)")
        object.__setattr__(self, "stiffness", s)
        object.__setattr__(self, "mass", m)

    @classmethod
    def from_properties(
        cls,
        ea: float,
        ga_y: float,
        ga_z: float,
        gj: float,
        ei_y: float,
        ei_z: float,
        mass_per_length: float,
        inertia: np.ndarray | tuple | float = 0.0,
        cg: tuple[float, float] | np.ndarray = (0.0, 0.0),
    ) -> Section:
        """Uncoupled section: 𝕊 = diag(EA, GA_y, GA_z, GJ, EI_y, EI_z).

        ``inertia`` is the sectional inertia per unit length about the CG, in B: a 3x3 matrix, a
        3-vector (diagonal), or a scalar polar value J split as diag(J, J/2, J/2). ``cg`` = (y, z)
        offset ξ_cg of the CG from the reference line in B. The mass matrix about the reference
        line is 𝕄 = [[m I, −m ξ̃], [m ξ̃, J_cg − m ξ̃ ξ̃]].
        """
        s = np.diag([ea, ga_y, ga_z, gj, ei_y, ei_z]).astype(float)
        j = np.asarray(inertia, dtype=float)
        if j.ndim == 0:
            j = np.diag([float(j), 0.5 * float(j), 0.5 * float(j)])
        elif j.shape == (3,):
            j = np.diag(j)
        elif j.shape != (3, 3):
            raise BeamInputError(f"section inertia must be scalar, (3,) or (3,3), got {j.shape}")
        xi = np.array([0.0, cg[0], cg[1]], dtype=float)
        return cls(s, rigid_body_mass_matrix(mass_per_length, j, xi))


def rigid_body_mass_matrix(mass: float, inertia_cg: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """6x6 mass matrix about a reference point of a body with CG at ``offset`` from it.

    [[m I, −m d̃], [m d̃, J_cg − m d̃ d̃]] (momentum [P; H] about the point from [V; Ω] of the point).
    """
    if mass < 0.0:
        raise BeamInputError(f"mass must be non-negative, got {mass}")
    d = skew(np.asarray(offset, dtype=float))
    out = np.zeros((6, 6))
    out[:3, :3] = mass * np.eye(3)
    out[:3, 3:] = -mass * d
    out[3:, :3] = mass * d
    out[3:, 3:] = np.asarray(inertia_cg, dtype=float) - mass * d @ d
    return out
