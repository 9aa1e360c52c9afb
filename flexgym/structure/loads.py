"""Applied nodal loads: follower (rotate with the node), body-fixed (frame A) and dead (frame G)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Union

import numpy as np

from flexgym.structure.errors import BeamInputError


@dataclass
class NodalLoads:
    """Point loads at nodes, each (n_nodes, 3).

    * ``follower_force``/``follower_moment``: in the node's rotating frame (undeformed
      A-aligned axes rotated by R(Ψ)), so they turn with the structure;
    * ``body_force``/``body_moment``: fixed in frame A;
    * ``dead_force``/``dead_moment``: fixed in the inertial frame G (rotated into A with C^{AG});
    * ``offset``: point of application relative to the node, in the node frame (a rigid link).
    """

    n_nodes: int
    follower_force: np.ndarray = field(default=None)  # type: ignore[assignment]
    follower_moment: np.ndarray = field(default=None)  # type: ignore[assignment]
    body_force: np.ndarray = field(default=None)  # type: ignore[assignment]
    body_moment: np.ndarray = field(default=None)  # type: ignore[assignment]
    dead_force: np.ndarray = field(default=None)  # type: ignore[assignment]
    dead_moment: np.ndarray = field(default=None)  # type: ignore[assignment]
    offset: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        for name in _FIELDS:
            a = getattr(self, name)
            a = np.zeros((self.n_nodes, 3)) if a is None else np.array(a, dtype=float)
            if a.shape != (self.n_nodes, 3):
                raise BeamInputError(f"load '{name}' must have shape ({self.n_nodes}, 3)")
            setattr(self, name, a)

    def check_finite(self) -> None:
        for name in _FIELDS:
            a = getattr(self, name)
            if not np.all(np.isfinite(a)):
                bad = np.flatnonzero(~np.isfinite(a).all(axis=1)).tolist()
                raise BeamInputError(f"load '{name}' is not finite at nodes {bad}")

    def scaled(self, factor: float) -> NodalLoads:
        out = NodalLoads(self.n_nodes, offset=self.offset.copy())
        for name in _FIELDS[:-1]:
            setattr(out, name, factor * getattr(self, name))
        return out

    def kernel_arrays(self, c_ag: np.ndarray) -> tuple[np.ndarray, ...]:
        """(nodes, f_fol, m_fol, f_body, m_body, offset) for the loaded nodes, dead loads in A."""
        fb = self.body_force + self.dead_force @ c_ag.T
        mb = self.body_moment + self.dead_moment @ c_ag.T
        stacked = np.hstack([self.follower_force, self.follower_moment, fb, mb])
        nodes = np.flatnonzero(np.any(stacked != 0.0, axis=1)).astype(np.int64)
        return (
            nodes,
            np.ascontiguousarray(self.follower_force[nodes]),
            np.ascontiguousarray(self.follower_moment[nodes]),
            np.ascontiguousarray(fb[nodes]),
            np.ascontiguousarray(mb[nodes]),
            np.ascontiguousarray(self.offset[nodes]),
        )


_FIELDS = (
    "follower_force",
    "follower_moment",
    "body_force",
    "body_moment",
    "dead_force",
    "dead_moment",
    "offset",
)

#: loads may be constant or a callable of (time, state) evaluated at every Newton iterate
LoadSpec = Union[NodalLoads, Callable[..., NodalLoads], None]  # noqa: UP007


def evaluate_loads(spec: LoadSpec, n_nodes: int, t: float, state) -> NodalLoads:
    if spec is None:
        return NodalLoads(n_nodes)
    loads = spec(t, state) if callable(spec) else spec
    if not isinstance(loads, NodalLoads) or loads.n_nodes != n_nodes:
        raise BeamInputError("a load callable must return NodalLoads for this model")
    loads.check_finite()
    return loads
