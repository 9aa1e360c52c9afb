"""Modal structure fidelities: linear-flexible/nonlinear-rigid (Eq. 8-9) and mean axes (Eq. 15-16).

Coordinates y = [p; ν*] on the modes Φ of Eq. (5) (elastic first, then the six rigid modes
[0; e_r]); velocities u = [ṗ; β*]. The modal equations are

  Φᵀ M Φ ü + c_ilr β_r u + (k^stif + k^gyr_rs β_r β_s) y + Φᵀ[Q_stif(η̄); 0] = Φᵀ Q_ext(η̄ + Φ_S y),

with the physical frame velocity β = Φ_R u (the rigid rows of Φ: elastic modes move the frame).
They are quadratic in u and cubic in (β, y): the rigid body stays fully nonlinear while the elastic
DoF are linear about η̄. The mean-axes model (Sec. IV) keeps only the rigid-rigid gyroscopic block
(Eq. 16, with β = β*) and decouples the elastic modes, p̈ + ω² p = Φᵀ Q_ext (Eq. 15).

Both march with the same Newmark-β as the nonlinear beam and expose the same interface
(``initialize(state)``, ``step()``, ``run()``, ``state``), so a load history or an aeroelastic
coupling runs on any fidelity. The tensors are computed once (:meth:`ModalModel.build`), and saved
and reloaded (:meth:`save`, :meth:`load`) so that a reset does not recompute them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexgym.deprecation import renamed
from flexgym.structure.assembly import Assembler
from flexgym.structure.dynamic import advance_frame, newmark_parameters, run_steps
from flexgym.structure.errors import BeamInputError, ConvergenceError
from flexgym.structure.free_modes import free_free_modes
from flexgym.structure.loads import LoadSpec, NodalLoads, evaluate_loads
from flexgym.structure.modal_kernels import (
    modal_newmark_solve,
    modal_residual_jacobian,
    rate_tensors,
)
from flexgym.structure.model import BeamModel
from flexgym.structure.perturbation import ModalTensors, PerturbedMatrices, modal_tensors
from flexgym.structure.state import BeamState
from flexgym.threads import limited

#: the structure models a ModalIntegrator runs (the ``structure`` argument)
MODAL_STRUCTURES = ("modal", "mean-axes")
_NO_LU, _NO_PIVOTS = np.empty((0, 0)), np.empty(0, np.int64)  # no factors to start from


@dataclass
class ModalModel:
    """Modes, tensors and reference state of one structure about one equilibrium η̄."""

    model: BeamModel
    equilibrium: BeamState
    phi: np.ndarray  # (n_dof, m): elastic modes, then rigid modes
    frequencies: np.ndarray  # elastic, rad/s
    n_elastic: int
    tensors: ModalTensors

    @classmethod
    @limited
    def build(
        cls, model: BeamModel, n_elastic: int = 20, equilibrium: BeamState | None = None
    ) -> ModalModel:
        """Linearize about ``equilibrium`` (default: undeformed); project on 6 + n_elastic modes."""
        eq = equilibrium.copy() if equilibrium is not None else BeamState.undeformed(model.nodes0)
        pm = PerturbedMatrices(model, eq)
        modes = free_free_modes(pm.mass, pm.stiffness0, n_elastic)
        return cls(model, eq, modes.shapes, modes.frequencies, n_elastic,
                   modal_tensors(pm, modes.shapes))  # fmt: skip

    # ---- persistence ---------------------------------------------------------------------------
    def save(self, path: str | Path) -> None:
        t = self.tensors
        np.savez_compressed(
            path, phi=self.phi, frequencies=self.frequencies, n_elastic=self.n_elastic,
            mass=t.mass, c=t.c, k_stif=t.k_stif, k_gyr=t.k_gyr, f0=t.f0,
            eq_pos=self.equilibrium.pos, eq_rot=self.equilibrium.rot, nodes0=self.model.nodes0,
        )  # fmt: skip

    @classmethod
    def load(cls, path: str | Path, model: BeamModel) -> ModalModel:
        """Reload tensors saved for ``model`` (checked against its undeformed nodes and size)."""
        with np.load(path) as d:  # closed even when a truncated file fails half-way
            if d["nodes0"].shape != model.nodes0.shape or not np.allclose(d["nodes0"],
                                                                          model.nodes0):
                raise BeamInputError(f"{path}: saved modal model belongs to a different structure")
            if d["phi"].shape[0] != model.n_dof:
                raise BeamInputError(f"{path}: saved modes have {d['phi'].shape[0]} DoF, model "
                                     f"has {model.n_dof}")  # fmt: skip
            eq = BeamState.undeformed(model.nodes0)
            eq.pos[:], eq.rot[:] = d["eq_pos"], d["eq_rot"]
            t = ModalTensors(*(d[k].copy() for k in ("mass", "c", "k_stif", "k_gyr", "f0")))
            phi, freqs, n_el = d["phi"].copy(), d["frequencies"].copy(), int(d["n_elastic"])
        return cls(model, eq, phi, freqs, n_el, t)

    # ---- maps between modal and nodal coordinates ------------------------------------------------
    @property
    def n_modes(self) -> int:
        return self.phi.shape[1]

    def nodal_state(
        self, y: np.ndarray, u: np.ndarray, a: np.ndarray, st: BeamState, frame_drift: bool = False
    ) -> None:
        """Fill st.pos/rot (η̄ + Φ_S y) and their rates from modal coordinates (in place).

        With ``frame_drift`` (mean axes) the elastic modes' frame motion Φ_R,el y, which the
        mean-axes frame does not follow, is added to every node as the small rigid displacement
        t + θ × R̄ (rotation θ), so that each mode moves the structure as the free-free mode it is.
        """
        m = self.model
        fn = m.free_nodes
        ns = m.n_struct
        ne = self.n_elastic
        base_pos = self.equilibrium.pos
        for vec, (f1, f2), base in (
            (y, ("pos", "rot"), True),
            (u, ("vel", "rotvel"), False),
            (a, ("acc", "rotacc"), False),
        ):
            d = (self.phi[:ns] @ vec).reshape(-1, 6)
            a1, a2 = getattr(st, f1), getattr(st, f2)
            if base:
                a1[:], a2[:] = base_pos, self.equilibrium.rot
            else:
                a1[:] = 0.0
                a2[:] = 0.0
            a1[fn] += d[:, :3]
            a2[fn] += d[:, 3:]
            if frame_drift:
                nu = self.phi[ns:, :ne] @ vec[:ne]
                a1 += nu[:3] + np.cross(nu[3:], base_pos)
                a2 += nu[3:]

    def project(self, nodal: np.ndarray) -> np.ndarray:
        """Mass-orthogonal projection of an (n_dof,) nodal vector on the modes."""
        m = self.tensors.mass
        return np.linalg.solve(m, self.phi.T @ (self.model_mass() @ nodal))

    def model_mass(self) -> np.ndarray:
        if not hasattr(self, "_mass_full"):
            self._mass_full = PerturbedMatrices(self.model, self.equilibrium).mass
        return self._mass_full


class ExternalForces:
    """Generalized external forces Q_ext (n_dof) of nodal loads and gravity at a nodal state."""

    def __init__(self, model: BeamModel) -> None:
        self.model = model
        self.asm = Assembler(model)
        self._none = NodalLoads(model.n_nodes)
        self._clamped = np.zeros(model.n_nodes, bool)
        self._clamped[model.clamped] = True

    def __call__(self, state: BeamState, loads: NodalLoads, gravity_a: np.ndarray) -> np.ndarray:
        active = np.any(np.hstack([loads.follower_force, loads.follower_moment, loads.body_force,
                                   loads.body_moment, loads.dead_force, loads.dead_moment]) != 0,
                        axis=1)  # fmt: skip
        if not np.any(gravity_a) and np.all(self._clamped[active]):
            return self._clamped_loads(state, loads, active)
        rest = state.copy()
        for f in ("vel", "rotvel", "acc", "rotacc"):
            getattr(rest, f)[:] = 0.0
        rest.beta, rest.beta_dot = np.zeros(6), np.zeros(6)
        grav = bool(np.any(gravity_a))
        r0 = self.asm.evaluate(rest, self._none, np.zeros(3), with_inertia=False,
                               jacobian=False).copy()  # fmt: skip
        r1 = self.asm.evaluate(rest, loads, gravity_a, with_inertia=grav, jacobian=False)
        return r0 - r1

    def _clamped_loads(self, state: BeamState, loads: NodalLoads, active: np.ndarray):
        # loads on clamped nodes (Ψ = 0, fixed in A) act on the rigid-body rows only
        q = np.zeros(self.model.n_dof)
        c_ag = state.c_ga.T
        for n in np.flatnonzero(active):
            d = loads.offset[n]
            f = loads.follower_force[n] + loads.body_force[n] + c_ag @ loads.dead_force[n]
            mom = (loads.follower_moment[n] + loads.body_moment[n] + c_ag @ loads.dead_moment[n]
                   + np.cross(d, f))  # fmt: skip
            q[-6:-3] += f
            q[-3:] += np.cross(state.pos[n], f) + mom
        return q


class _FrameOnly:
    """The frame part of a state (β, quaternion, position, time): all a load-free step needs."""

    def __init__(self, st) -> None:
        self.beta = st.beta.copy()
        self.quat = st.quat.copy()
        self.position_g = st.position_g.copy()
        self.time = st.time


class ModalIntegrator:
    """Newmark time marching of the modal (``structure="modal"``) or mean-axes (``"mean-axes"``)
    model, with numerical damping ``newmark_damping`` (α_N; see NewmarkIntegrator). The old
    keywords ``fidelity=`` and ``alpha=`` still work, with a DeprecationWarning.

    Mean axes: the elastic displacement is Φ_S p relative to A, as in the paper (this reproduces
    its FMB error levels, Fig. 6); ``frame_drift=True`` instead measures it from the mean axes,
    adding each free-free mode's rigid part to the geometry (ModalModel.nodal_state).
    """

    def __init__(
        self,
        modal: ModalModel,
        dt: float,
        loads: LoadSpec = None,
        gravity: np.ndarray | None = None,
        structure: str = "modal",
        newmark_damping: float = 0.01,
        tol: float = 1e-10,
        max_iterations: int = 30,
        frame_drift: bool = False,
        fidelity: str | None = None,
        alpha: float | None = None,
    ) -> None:
        structure = renamed("ModalIntegrator", "fidelity", "structure", fidelity, structure)
        damping = renamed("ModalIntegrator", "alpha", "newmark_damping", alpha, newmark_damping)
        if structure not in MODAL_STRUCTURES:
            raise BeamInputError(f"structure must be one of {MODAL_STRUCTURES}, got {structure!r}")
        self.gamma, self.beta_n = newmark_parameters(dt, damping)
        self.modal = modal
        self.dt = float(dt)
        self.loads = loads
        self.gravity_g = np.zeros(3) if gravity is None else np.asarray(gravity, float)
        self.structure = structure
        # mean axes only: add the elastic modes' frame motion to the geometry (see nodal_state)
        self.frame_drift = bool(frame_drift) and structure == "mean-axes"
        self.tol, self.max_iterations = tol, max_iterations
        self.forces = ExternalForces(modal.model)
        t = modal.tensors
        m, ne = modal.n_modes, modal.n_elastic
        if structure == "modal":
            self.phi_r = modal.phi[-6:, :]  # β = Φ_R u
            self.mass, self.c, self.k_stif, self.k_gyr = t.mass, t.c, t.k_stif, t.k_gyr
        else:
            # mean axes: the frame moves with the rigid coordinates only, elastic modes decouple
            self.phi_r = np.zeros((6, m))
            self.phi_r[:, ne:] = np.eye(6)
            self.mass = np.zeros((m, m))
            self.mass[:ne, :ne] = t.mass[:ne, :ne]
            self.mass[ne:, ne:] = t.mass[ne:, ne:]
            self.c = np.zeros_like(t.c)
            self.c[ne:, ne:] = t.c[ne:, ne:]
            self.k_stif = np.zeros_like(t.k_stif)
            self.k_stif[:ne, :ne] = t.k_stif[:ne, :ne]
            self.k_gyr = None
        self.f0 = t.f0
        self.rates = rate_tensors(self.c, self.k_gyr, self.k_stif)  # the kernels' layout
        # loads given directly in modal coordinates (the linear-aerodynamics flight model):
        # q = generalized_forces + ... fixed over a step, plus loads linear in the state,
        # −(load_stiffness y + load_damping u); all zero for the plain structure
        self.generalized_forces = np.zeros(m)
        self.load_stiffness = np.zeros((m, m))
        self.load_damping = np.zeros((m, m))
        self.y = np.zeros(m)
        self.u = np.zeros(m)
        self.a = np.zeros(m)
        self._state: BeamState | None = modal.equilibrium.copy()
        self._frame = None
        self.last_iterations = 0

    # ---- modal residual --------------------------------------------------------------------
    def _generalized_forces(self, st: BeamState) -> np.ndarray:
        """Φᵀ Q_ext at the nodal state ``st`` (zero without loads and gravity)."""
        if self.loads is None and not np.any(self.gravity_g):
            return np.zeros(self.modal.n_modes)
        loads = evaluate_loads(self.loads, self.modal.model.n_nodes, st.time, st)
        g_a = st.c_ga.T @ self.gravity_g
        return self.modal.phi.T @ self.forces(st, loads, g_a)

    def _residual(self, y, u, a, st, factors=(1.0, 0.0, 0.0)):
        q = self.generalized_forces + self._generalized_forces(st)
        return modal_residual_jacobian(
            self.mass, self.rates, self.k_stif, self.phi_r, self.f0, q, y, u, a,
            *factors, self.load_stiffness, self.load_damping,
        )  # fmt: skip

    def _sync(self, st: BeamState) -> None:
        self.modal.nodal_state(self.y, self.u, self.a, st, self.frame_drift)
        st.beta = self.phi_r @ self.u

    # ---- interface shared with NewmarkIntegrator -------------------------------------------
    @limited
    def initialize(self, state: BeamState) -> BeamState:
        """Project ``state`` on the modes (mass-orthogonally) and solve for the accelerations."""
        mm = self.modal
        m = mm.model
        fn = m.free_nodes
        disp = np.zeros(m.n_dof)
        vel = np.zeros(m.n_dof)
        disp[: m.n_struct] = np.hstack(
            [state.pos[fn] - mm.equilibrium.pos[fn], state.rot[fn] - mm.equilibrium.rot[fn]]
        ).ravel()
        vel[: m.n_struct] = np.hstack([state.vel[fn], state.rotvel[fn]]).ravel()
        vel[m.n_struct :] = state.beta
        self.y = mm.project(disp)
        self.u = mm.project(vel)
        if self.structure == "mean-axes":
            self.u[mm.n_elastic :] = state.beta
        self.a = np.zeros_like(self.y)
        st = state.copy()
        self._sync(st)
        r, _, _ = self._residual(self.y, self.u, self.a, st)
        self.a = np.linalg.solve(self.mass, -r)
        self._sync(st)
        self.state = st
        return st

    def newton_guess(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The modal solution (y, u, a) just computed, for :meth:`step`'s ``guess``."""
        return self.y.copy(), self.u.copy(), self.a.copy()

    @limited
    def step(self, guess: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> None:
        """Advance by Δt; the nodal state is then available as :attr:`state` (rebuilt lazily).

        ``guess``: (y, u, a) at t + Δt from an earlier solve of this same step (the previous
        pass of an aeroelastic coupling iteration, :meth:`newton_guess`): Newton starts there
        instead of at the predictor and converges to the same tolerance in fewer iterations
        (with state-dependent loads its Jacobian leaves out the loads' derivative, so each
        iteration only gains a constant factor). A guess that does not converge falls back to
        the predictor."""
        if guess is not None:
            start = (self.y.copy(), self.u.copy(), self.a.copy())
            try:
                return self._step(guess)
            except ConvergenceError:
                self.y, self.u, self.a = start  # back to t_n for the predictor
        return self._step(None)

    def _step(self, guess: tuple | None) -> None:
        h, gam, bn = self.dt, self.gamma, self.beta_n
        old = self.state if self._state is not None else self._frame
        c1, c2 = gam / (bn * h), 1.0 / (bn * h * h)
        # loads that may depend on the nodal state need it at every iterate; otherwise only the
        # frame (quaternion, position) is advanced, and the nodal state is rebuilt on demand
        state_loads = self.loads is not None or self.gravity_g.any()
        if not state_loads:  # generalized forces fixed or linear: the whole Newton loop compiled
            y, u, a, it, _, _ = modal_newmark_solve(
                self.mass, self.rates, self.k_stif, self.phi_r, self.f0, self.generalized_forces,
                self.y, self.u, self.a, h, gam, bn, self.tol, self.max_iterations,
                self.load_stiffness, self.load_damping, np.empty(0), _NO_LU, _NO_PIVOTS,
            )  # fmt: skip
            st = _FrameOnly(old)
            st.time = old.time + h
            if it < 0:
                raise ConvergenceError(f"modal Newmark step did not converge at t = {st.time:.6g}")
            self.y, self.u, self.a = y, u, a
            st.beta = self.phi_r @ u
            advance_frame(old, st, h)
            self._state, self._frame = None, st
            self.last_iterations = it
            return
        y = self.y + h * self.u + (0.5 - bn) * h * h * self.a
        u = self.u + (1.0 - gam) * h * self.a
        a = np.zeros_like(self.a)
        scale = 1.0 + np.abs(y).max()
        if guess is not None:  # same step, same Newmark relations: any of its iterates will do
            y, u, a = (np.array(g, dtype=float) for g in guess)
        st = old.copy()
        st.time = old.time + h
        for it in range(1, self.max_iterations + 1):
            self.y, self.u, self.a = y, u, a
            st.beta = self.phi_r @ u
            if state_loads:
                self._sync(st)
                advance_frame(old, st, h)
            r, jac, _ = self._residual(y, u, a, st, (1.0, c1, c2))
            if not np.all(np.isfinite(r)):
                raise ConvergenceError(f"non-finite modal residual at t = {st.time:.6g}", None, r)
            dx = np.linalg.solve(jac, -r)
            y, u, a = y + dx, u + c1 * dx, a + c2 * dx
            if np.abs(dx).max() <= self.tol * scale:
                self.y, self.u, self.a = y, u, a
                st.beta = self.phi_r @ u
                advance_frame(old, st, h)
                if state_loads:
                    self._sync(st)
                    self._state = st
                else:
                    self._state, self._frame = None, st
                self.last_iterations = it
                return
        raise ConvergenceError(
            f"modal Newmark step did not converge at t = {st.time:.6g}", None, r,
        )  # fmt: skip

    @property
    def state(self) -> BeamState:
        """Nodal state (rebuilt from the modal coordinates when first asked for after a step)."""
        if self._state is None:
            f = self._frame
            st = self.modal.equilibrium.copy()
            st.quat, st.position_g, st.time = f.quat, f.position_g, f.time
            self._sync(st)
            self._state = st
        return self._state

    @property
    def frame(self):
        """Time, quaternion, position and β of the frame A, without rebuilding the nodes."""
        return self._state if self._state is not None else self._frame

    @state.setter
    def state(self, value: BeamState) -> None:
        self._state = value

    def checkpoint(self) -> tuple:
        """Everything needed to redo a step (for coupling iterations; the nodal state is not
        rebuilt for it)."""
        return (self.y.copy(), self.u.copy(), self.a.copy(), self._state, self._frame)

    def restore(self, checkpoint: tuple) -> None:
        y, u, a, st, frame = checkpoint
        self.y, self.u, self.a = y.copy(), u.copy(), a.copy()
        self._state, self._frame = st, frame

    def run(self, n_steps: int, callback=None, progress: bool = False) -> BeamState:
        return run_steps(self, n_steps, callback, progress)
