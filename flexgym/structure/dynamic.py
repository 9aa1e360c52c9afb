"""Nonlinear structural dynamics, Eq. (3), by implicit Newmark-β with numerical damping.

Two settings:

* prescribed frame motion (``free_flying=False``): β(t), β̇(t) are given (default: A at rest, i.e.
  a clamped structure); only the structural unknowns are solved, and the rigid rows are the
  reactions on the clamp;
* free flight (``free_flying=True``): β = [v_A; ω_A] are unknowns, with M(η) coupling the elastic
  and rigid-body accelerations; the orientation ζ of A is propagated with ω_A.

Newmark (Géradin & Rixen): γ = ½ + α, β_N = (1 + α)²/4, with α = 0.01 in the paper. The rigid-body
velocities β take the role of q̇ (their "displacement" ν = ∫β dt does not enter the equations). The
quaternion is advanced with the midpoint body rate, ζ_{n+1} = ζ_n ⊗ exp(½ Δt ω_{n+½}), which keeps
|ζ| = 1 exactly; gravity enters in A through ζ_{n+1} (lagged in the Newton tangent).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as spla

from flexgym.rotations import quaternion_step, quaternion_to_rotation
from flexgym.structure.assembly import Assembler, gather, scatter
from flexgym.structure.errors import BeamInputError, ConvergenceError
from flexgym.structure.loads import LoadSpec, evaluate_loads
from flexgym.structure.model import BeamModel
from flexgym.structure.state import BeamState

PrescribedMotion = Callable[[float], tuple[np.ndarray, np.ndarray]]


@dataclass
class StepReport:
    iterations: int
    residual: float
    increment: float


def advance_frame(old: BeamState, st: BeamState, dt: float) -> None:
    """Quaternion and inertial position of A at t + Δt from the midpoint rates (in place on st)."""
    w_mid = 0.5 * (old.beta[3:] + st.beta[3:])
    v_mid = 0.5 * (old.beta[:3] + st.beta[:3])
    st.quat = quaternion_step(old.quat, w_mid, dt)
    q_half = quaternion_step(old.quat, w_mid, 0.5 * dt)
    st.position_g = old.position_g + dt * quaternion_to_rotation(q_half) @ v_mid


def run_steps(integrator, n_steps: int, callback=None, progress: bool = False):
    """Shared driver: ``n_steps`` calls of ``integrator.step()`` with an optional progress bar."""
    if callback is not None:
        callback(integrator.state)
    it = range(n_steps)
    if progress:
        from tqdm.auto import tqdm

        it = tqdm(it, desc=type(integrator).__name__, unit="step")
    for _ in it:
        integrator.step()
        if callback is not None:
            callback(integrator.state)
    return integrator.state


class NewmarkIntegrator:
    """Time marching of the beam in a moving frame.

    Parameters
    ----------
    model: the structure.
    dt: time step Δt > 0.
    loads: constant :class:`NodalLoads`, or a callable ``loads(t, state)`` evaluated at every
        Newton iterate (its own dependence on the state is not linearized).
    gravity: acceleration of gravity in G (m/s²), e.g. (0, 0, 9.81) for a z-down G.
    free_flying: solve for β (True) or take it from ``prescribed_motion`` (False).
    prescribed_motion: ``t -> (β, β̇)`` for the clamped setting (default: A at rest).
    alpha: Newmark numerical damping α (γ = ½ + α, β_N = (1 + α)²/4).
    tol: relative tolerance on the Newton increment and residual.
    """

    def __init__(
        self,
        model: BeamModel,
        dt: float,
        loads: LoadSpec = None,
        gravity: np.ndarray | None = None,
        free_flying: bool = False,
        prescribed_motion: PrescribedMotion | None = None,
        alpha: float = 0.01,
        tol: float = 1e-9,
        max_iterations: int = 25,
    ) -> None:
        if not dt > 0.0:
            raise BeamInputError(f"time step must be positive, got dt = {dt}")
        if alpha < 0.0:
            raise BeamInputError(f"Newmark damping alpha must be >= 0, got {alpha}")
        self.model = model
        self.dt = float(dt)
        self.loads = loads
        self.gravity_g = np.zeros(3) if gravity is None else np.asarray(gravity, float)
        self.free_flying = free_flying
        self.prescribed = prescribed_motion
        self.gamma = 0.5 + alpha
        self.beta_n = 0.25 * (1.0 + alpha) ** 2
        self.tol = tol
        self.max_iterations = max_iterations
        self.asm = Assembler(model)
        self.state = BeamState.undeformed(model.nodes0)
        self.last_report: StepReport | None = None

    # ---- set-up -------------------------------------------------------------------------------
    def _motion(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        if self.prescribed is None:
            return np.zeros(6), np.zeros(6)
        beta, betad = self.prescribed(t)
        return np.asarray(beta, float), np.asarray(betad, float)

    def _gravity_a(self, state: BeamState) -> np.ndarray:
        return quaternion_to_rotation(state.quat).T @ self.gravity_g

    def initialize(self, state: BeamState) -> BeamState:
        """Set the initial state and solve M [q̈; β̇] = −r(q̈ = 0, β̇ = 0) for its accelerations."""
        st = state.copy()
        m = self.model
        if not self.free_flying:
            st.beta, st.beta_dot = self._motion(st.time)
        st.acc[:] = 0.0
        st.rotacc[:] = 0.0
        if self.free_flying:
            st.beta_dot[:] = 0.0
        loads = evaluate_loads(self.loads, m.n_nodes, st.time, st)
        r = self.asm.evaluate(st, loads, self._gravity_a(st), factors=(0.0, 0.0, 1.0))
        n = m.n_dof if self.free_flying else m.n_struct
        mass = self.asm.matrix(with_rigid=self.free_flying)
        x = spla.splu(mass).solve(-r[:n])
        scatter(m, st, x[: m.n_struct], ("acc", "rotacc"))
        if self.free_flying:
            st.beta_dot = x[m.n_struct :].copy()
        self.state = st
        return st

    # ---- one step -----------------------------------------------------------------------------
    def step(self) -> BeamState:
        """Advance the state by Δt (raises :class:`ConvergenceError` on failure)."""
        m = self.model
        h, gam, bn = self.dt, self.gamma, self.beta_n
        old = self.state
        st = old.copy()
        st.time = old.time + h
        # predictor: q̈ = 0
        q = gather(m, old, ("pos", "rot"))
        qd = gather(m, old, ("vel", "rotvel"))
        qdd = gather(m, old, ("acc", "rotacc"))
        dq = h * qd + (0.5 - bn) * h * h * qdd
        scatter(m, st, dq, ("pos", "rot"))
        scatter(m, st, (1.0 - gam) * h * qdd, ("vel", "rotvel"))
        st.acc[:] = 0.0
        st.rotacc[:] = 0.0
        if self.free_flying:
            st.beta = old.beta + (1.0 - gam) * h * old.beta_dot
            st.beta_dot = np.zeros(6)
        else:
            st.beta, st.beta_dot = self._motion(st.time)
        c1, c2 = gam / (bn * h), 1.0 / (bn * h * h)
        n = m.n_dof if self.free_flying else m.n_struct
        history: list[float] = []
        ref = None
        for it in range(1, self.max_iterations + 1):
            self._advance_frame(old, st)
            loads = evaluate_loads(self.loads, m.n_nodes, st.time, st)
            r = self.asm.evaluate(st, loads, self._gravity_a(st), factors=(1.0, c1, c2))[:n]
            res = float(np.abs(r).max())
            if not np.isfinite(res):
                raise ConvergenceError(
                    f"non-finite residual at t = {st.time:.6g}", st, r.copy(), history
                )
            ref = max(res, 1e-300) if ref is None else ref
            history.append(res)
            try:
                dx = spla.splu(self.asm.matrix(with_rigid=self.free_flying)).solve(-r)
            except RuntimeError as exc:
                raise ConvergenceError(
                    f"singular iteration matrix at t = {st.time:.6g}", st, r.copy(), history
                ) from exc
            ds = dx[: m.n_struct]
            scatter(m, st, ds, ("pos", "rot"))
            scatter(m, st, c1 * ds, ("vel", "rotvel"))
            scatter(m, st, c2 * ds, ("acc", "rotacc"))
            if self.free_flying:
                dnu = dx[m.n_struct :]
                st.beta = st.beta + c1 * dnu
                st.beta_dot = st.beta_dot + c2 * dnu
            inc = float(np.abs(dx).max())
            scale = 1.0 + float(np.abs(q).max())
            # as in statics: the increment test gives the accuracy; the residual test guards
            # against false convergence, above the round-off floor of stiff members
            floor = 64.0 * np.finfo(float).eps * m.stiffness_scale * scale
            if inc <= self.tol * scale and res <= max(1e-6 * ref, floor, 1e-12):
                self._advance_frame(old, st)
                self.state = st
                self.last_report = StepReport(it, res, inc)
                return st
        raise ConvergenceError(
            f"Newmark step did not converge at t = {st.time:.6g} in {self.max_iterations} "
            f"iterations (last |r| = {history[-1]:.3e})",
            st,
            r.copy(),
            history,
        )

    def _advance_frame(self, old: BeamState, st: BeamState) -> None:
        advance_frame(old, st, self.dt)

    def checkpoint(self) -> BeamState:
        """Everything needed to redo a step (for coupling iterations): the current state."""
        return self.state

    def restore(self, checkpoint: BeamState) -> None:
        self.state = checkpoint

    def run(
        self,
        n_steps: int,
        callback: Callable[[BeamState], None] | None = None,
        progress: bool = False,
    ) -> BeamState:
        """Take ``n_steps`` steps; ``callback(state)`` runs once at the start and after each."""
        return run_steps(self, n_steps, callback, progress)
