"""State of the beam in its moving frame: nodal positions/rotations, rates, frame motion."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flexgym.rotations import quaternion_to_rotation


@dataclass
class BeamState:
    """Nodal R_A, Ψ (n_nodes, 3) with rates and accelerations; β = [v_A; ω_A], β̇; ζ; r_G.

    ``quat`` is the orientation ζ of A in G (C^{GA}), ``position_g`` the origin of A in G.
    """

    pos: np.ndarray
    rot: np.ndarray
    vel: np.ndarray
    rotvel: np.ndarray
    acc: np.ndarray
    rotacc: np.ndarray
    beta: np.ndarray = field(default_factory=lambda: np.zeros(6))
    beta_dot: np.ndarray = field(default_factory=lambda: np.zeros(6))
    quat: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    position_g: np.ndarray = field(default_factory=lambda: np.zeros(3))
    time: float = 0.0

    @classmethod
    def undeformed(cls, nodes0: np.ndarray) -> BeamState:
        z = np.zeros_like(nodes0)
        return cls(nodes0.copy(), z.copy(), z.copy(), z.copy(), z.copy(), z.copy())

    def copy(self) -> BeamState:
        return BeamState(
            *(np.array(getattr(self, f), copy=True) for f in _ARRAY_FIELDS), time=self.time
        )

    @property
    def c_ga(self) -> np.ndarray:
        """C^{GA}: A components -> G components."""
        return quaternion_to_rotation(self.quat)

    def positions_g(self) -> np.ndarray:
        """Nodal positions in the inertial frame G."""
        return self.position_g + self.pos @ self.c_ga.T


_ARRAY_FIELDS = (
    "pos",
    "rot",
    "vel",
    "rotvel",
    "acc",
    "rotacc",
    "beta",
    "beta_dot",
    "quat",
    "position_g",
)
