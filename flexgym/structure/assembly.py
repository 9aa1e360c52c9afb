"""Python face of the compiled kernels: residual and tangent of a model at a state."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from flexgym.structure import kernels
from flexgym.structure.loads import NodalLoads
from flexgym.structure.model import BeamModel
from flexgym.structure.state import BeamState


class Assembler:
    """Evaluates r(q, q̇, q̈, β, β̇) and ∂r/∂(q, β) combined with Newmark factors.

    The residual has n_struct structural rows and 6 rigid-body rows (total force and moment on the
    structure about A's origin, in A: inertial minus applied).
    """

    def __init__(self, model: BeamModel) -> None:
        self.model = model
        self.residual = np.zeros(model.n_dof)
        self.blocks = np.zeros((model.n_blocks, 6, 6))

    def evaluate(
        self,
        state: BeamState,
        loads: NodalLoads,
        gravity_a: np.ndarray,
        factors: tuple[float, float, float] = (1.0, 0.0, 0.0),
        with_inertia: bool = True,
        jacobian: bool = True,
    ) -> np.ndarray:
        """Fill ``self.residual`` (returned) and, if asked, ``self.blocks``."""
        m = self.model
        c_ag = state.c_ga.T
        ld = loads.kernel_arrays(c_ag)
        blk_node, blk_rig = m.load_blocks(ld[0])
        betad_app = state.beta_dot.copy()
        betad_app[:3] -= gravity_a
        kernels.assemble(
            state.pos, state.rot, state.vel, state.rotvel, state.acc, state.rotacc,
            state.beta, betad_app, m.node_dof,
            m.sp_nodes, m.sp_nn, m.sp_n, m.sp_dn, m.sp_wj, m.sp_c0, m.sp_e0, m.sp_s,
            m.mp_nodes, m.mp_nn, m.mp_n, m.mp_wj, m.mp_c0, m.mp_m,
            *ld,
            m.blk_pair_sp, m.blk_pair_mp, m.blk_rig_row_mp, m.blk_rig_col_mp, m.blk_rr,
            blk_node, blk_rig,
            np.asarray(factors, dtype=float), with_inertia, jacobian,
            self.residual, self.blocks,
        )  # fmt: skip
        return self.residual

    def matrix(self, with_rigid: bool) -> sp.csc_matrix:
        return self.model.sparse_matrix(self.blocks, with_rigid)


def scatter(model: BeamModel, state: BeamState, dq: np.ndarray, field_pair: tuple[str, str]):
    """Add a structural increment dq (n_struct) to two nodal fields of ``state`` in place."""
    d = dq.reshape(-1, 6)
    fn = model.free_nodes
    getattr(state, field_pair[0])[fn] += d[:, :3]
    getattr(state, field_pair[1])[fn] += d[:, 3:]


def gather(model: BeamModel, state: BeamState, field_pair: tuple[str, str]) -> np.ndarray:
    fn = model.free_nodes
    a = getattr(state, field_pair[0])[fn]
    b = getattr(state, field_pair[1])[fn]
    return np.hstack([a, b]).ravel()
