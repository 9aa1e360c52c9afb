"""Linearized structure -> lattice map: vertex displacements per structural DoF and per control.

The lattice of :class:`~flexgym.coupling.mapping.AeroStructureMap` is a smooth function of the
host nodes' positions and rotation vectors and of the flap deflections,
X = X(R_h, Ψ_h, δ). About a reference (the trimmed shape) its first-order change is

    δX = J_q δq + J_δ δδ,

with δq the structural DoF of the free nodes in the beam's order ([δR; δΨ] per node, as
``structure.assembly.gather``) and δδ the control inputs. Both Jacobians are computed exactly by
complex steps through the same map the nonlinear coupling uses. The vertex velocities relative
to A follow the same map, δV = J_q δq̇ (at zero reference rates), and the vertex forces F map
back to generalized forces by virtual work, Q = J_qᵀ F (the consistent transpose).

Vertex vectors are flattened as the linear UVLM's (flexgym.aero.linear.Layout): surfaces in
order, each (M+1, N+1) C-ordered, index 3 v + k.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexgym.coupling.mapping import AeroStructureMap
from flexgym.structure.model import BeamModel
from flexgym.structure.state import BeamState

_H = 1e-30  # complex step: no subtractive cancellation, any tiny step is exact to round-off


@dataclass
class VertexJacobians:
    """J_q (3 n_v, n_struct) and J_δ per control name (3 n_v,), about ``vertices0``."""

    vertices0: np.ndarray  # (n_v, 3) reference lattice, in A
    structure: np.ndarray  # J_q
    controls: dict[str, np.ndarray]  # J_δ


def _flat(grids: list[np.ndarray]) -> np.ndarray:
    return np.concatenate([g.reshape(-1, 3) for g in grids]).ravel()


def vertex_jacobians(
    amap: AeroStructureMap,
    model: BeamModel,
    state: BeamState,
    controls: dict[str, float] | None = None,
) -> VertexJacobians:
    """Exact first derivatives of the lattice vertices about ``state`` and ``controls``."""
    controls = dict(controls or {})
    x0 = _flat(amap.vertices(state, controls))
    fn = model.free_nodes
    # only the host nodes move the lattice: differentiate along their DoF, the rest is zero
    hosts = np.unique(np.concatenate([a.hosts for a in amap.attachments]))
    jq = np.zeros((x0.size, 6 * fn.size))
    cst = state.copy()
    cst.pos = state.pos.astype(complex)
    cst.rot = state.rot.astype(complex)
    for i, node in enumerate(fn):
        if node not in hosts:
            continue
        for k in range(6):
            field = cst.pos if k < 3 else cst.rot
            field[node, k % 3] += 1j * _H
            jq[:, 6 * i + k] = _flat(amap.vertices(cst, controls)).imag / _H
            field[node, k % 3] -= 1j * _H
    jc = {}
    for name in amap.controls:
        c = {**controls, name: controls.get(name, 0.0) + 1j * _H}
        jc[name] = _flat(amap.vertices(state, c)).imag / _H
    return VertexJacobians(x0.reshape(-1, 3), jq, jc)
