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

from flexgym.deprecation import renamed
from flexgym.rotations import quaternion_step, quaternion_to_rotation
from flexgym.structure import kernels
from flexgym.structure.assembly import Assembler, gather, scatter
from flexgym.structure.errors import BeamInputError, ConvergenceError
from flexgym.structure.loads import LoadSpec, evaluate_loads
from flexgym.structure.model import BeamModel
from flexgym.structure.state import BeamState
from flexgym.threads import limited

PrescribedMotion = Callable[[float], tuple[np.ndarray, np.ndarray]]

#: SuperLU column order of the Newton matrix: the beam's node-by-node numbering is nearly banded
#: (bordered by the six rigid-body rows), and COLAMD's reordering costs more than it saves (HALE,
#: 390 DoF: 0.64 against 1.2 ms per factorization; same solution to round-off)
NEWTON_COLUMN_ORDER = "NATURAL"
#: the Newton matrix's direct solver: "banded" (LAPACK's banded LU of the structural block
#: bordered by the rigid-body rows, flexgym.structure.banded; SuperLU where the pattern is not
#: banded) or "superlu". Same solution to round-off; HALE: 0.37 against 0.83 ms per
#: factorization and solve in free flight, 0.11 against 0.99 ms clamped
NEWTON_SOLVER = "banded"
#: Newton iterations an attempt gets while it can still be retried as two half steps (the last,
#: Δt/8, gets ``max_iterations``): an attempt that has not converged by then rarely does, and
#: the two half steps cost less than its remaining iterations. HALE under RL-like random
#: commands (RollRecovery-v1, nonlinear beam and UVLM): of 1,100 converged attempts 6 % took more
#: than 10 iterations, and 194 attempts failed after all 25; 10 cut the Newton iterations per
#: step by 14 % (benchmarks/bench_truth_levers.py)
SPLIT_AFTER = 10


@dataclass
class StepReport:
    iterations: int
    residual: float
    increment: float


def newmark_parameters(dt: float, damping: float) -> tuple[float, float]:
    """(γ, β_N) = (½ + α_N, (1 + α_N)²/4) of the damped Newmark scheme for the numerical damping
    α_N = ``damping``, with the inputs checked."""
    if not dt > 0.0:
        raise BeamInputError(f"time step must be positive, got dt = {dt}")
    if not damping >= 0.0:
        raise BeamInputError(f"Newmark damping must be >= 0, got {damping}")
    return 0.5 + damping, 0.25 * (1.0 + damping) ** 2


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
    newmark_damping: Newmark numerical damping α_N (γ = ½ + α_N, β_N = (1 + α_N)²/4; the
    attributes ``gamma``, ``beta_n``); ``alpha`` is its old name (deprecated).
    tol: relative tolerance on the Newton increment and residual.
    conserve_momentum: in free flight, project each converged step onto the discrete momentum
        balance in G, (Π^{n+1} − Π^n)/Δt = ½(Φ^{n+1} + Φ^n) (Π: linear and angular momentum about
        a point fixed in G, Φ: resultant external force and moment incl. gravity), by correcting
        β_{n+1}. Momentum is then conserved to round-off when Φ = 0, whatever Δt and α; the
        correction is the O(Δt²) drift of the plain scheme, so the order is unchanged. Default
        False: the paper's plain Newmark on Eq. (3), whose momentum drift is O(Δt²) but which was
        the more accurate of the two for forced motion in our tests (the FMB's pitch/roll rates:
        plain 9e-7 at any Δt, projected 8e-5 at Δt = 0.1 falling as Δt²).
    """

    def __init__(
        self,
        model: BeamModel,
        dt: float,
        loads: LoadSpec = None,
        gravity: np.ndarray | None = None,
        free_flying: bool = False,
        prescribed_motion: PrescribedMotion | None = None,
        newmark_damping: float = 0.01,
        tol: float = 1e-9,
        max_iterations: int = 25,
        conserve_momentum: bool = False,
        alpha: float | None = None,
    ) -> None:
        damping = renamed("NewmarkIntegrator", "alpha", "newmark_damping", alpha, newmark_damping)
        self.gamma, self.beta_n = newmark_parameters(dt, damping)
        self.model = model
        self.dt = float(dt)
        self.loads = loads
        self.gravity_g = np.zeros(3) if gravity is None else np.asarray(gravity, float)
        self.free_flying = free_flying
        self.prescribed = prescribed_motion
        self.tol = tol
        self.max_iterations = max_iterations
        self.asm = Assembler(model)
        self._aux = Assembler(model)
        self.conserve_momentum = conserve_momentum and free_flying
        # (state, loads) at the end of the last step and at the start of this one: Φ^n of the
        # momentum balance, kept over the repeated passes of a coupled step
        self._end_loads: tuple[BeamState, object] | None = None
        self._start_loads: tuple[BeamState, object] | None = None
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

    def _project_momentum(self, old, st, pivot, pi_old, phi_old) -> None:
        """Correct β_{n+1} (and β̇_{n+1} through the Newmark relation) so that the discrete
        momentum balance (Π^{n+1} − Π^n)/Δt = ½(Φ^{n+1} + Φ^n) holds exactly (6x6 Newton with a
        finite-difference Jacobian; the correction is the O(Δt²) drift of the plain scheme)."""
        h, gam = self.dt, self.gamma
        m = self.model
        beta_n, betad_n = old.beta, old.beta_dot

        def balance(beta: np.ndarray) -> np.ndarray:
            st.beta = beta
            st.beta_dot = (beta - beta_n - h * (1.0 - gam) * betad_n) / (gam * h)
            advance_frame(old, st, h)
            loads = evaluate_loads(self.loads, m.n_nodes, st.time, st)
            pi, phi = self._momentum_balance_terms(st, loads, pivot)
            return (pi - pi_old) / h - 0.5 * (phi + phi_old)

        beta = st.beta.copy()
        scale = 1.0 + float(np.abs(beta).max())
        for _ in range(6):
            b0 = balance(beta)
            jac = np.empty((6, 6))
            for k in range(6):
                e = np.zeros(6)
                e[k] = 1e-7 * scale
                jac[:, k] = (balance(beta + e) - b0) / e[k]
            d = np.linalg.solve(jac, -b0)
            beta = beta + d
            if np.abs(d).max() <= 1e-14 * scale:
                break
        balance(beta)
        self._end_loads = (st, evaluate_loads(self.loads, m.n_nodes, st.time, st))

    def _momentum_balance_terms(
        self, st: BeamState, loads, point: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Π (momentum about the fixed ``point``) and Φ (external resultant about it), in G.

        The point is A's origin at the start of the step: any point fixed in G gives the same
        balance, and this one keeps the reused tangent of the plain rows a good approximation.
        """
        m = self.model
        _, lin, ang = kernels.point_momenta(
            st.pos, st.rot, st.vel, st.rotvel, st.beta,
            m.mp_nodes, m.mp_nn, m.mp_n, m.mp_wj, m.mp_c0, m.mp_m,
        )  # fmt: skip
        c = quaternion_to_rotation(st.quat)
        p_g = c @ lin
        arm = st.position_g - point
        pi = np.r_[p_g, c @ ang + np.cross(arm, p_g)]
        # at rest and unaccelerated the rigid rows are −(applied + gravity) about A's origin
        rest = st.copy()
        for f in ("vel", "rotvel", "acc", "rotacc"):
            getattr(rest, f)[:] = 0.0
        rest.beta, rest.beta_dot = np.zeros(6), np.zeros(6)
        r = self._aux.evaluate(rest, loads, self._gravity_a(st), jacobian=False)[m.n_struct :]
        f_g = -(c @ r[:3])
        phi = np.r_[f_g, -(c @ r[3:]) + np.cross(arm, f_g)]
        return pi, phi

    @limited
    def initialize(self, state: BeamState) -> BeamState:
        """Set the initial state and solve for its accelerations [q̈; β̇].

        They solve (M + γΔt C + β_N Δt² K) [q̈; β̇] = −r(q̈ = 0, β̇ = 0): the Newmark step's own
        effective mass. For the flight-dynamics and low elastic modes (ω² β_N Δt² ≪ 1) this is
        M [q̈; β̇] = −r; for the stiff shear/axial DoF of a start that is not an exact equilibrium
        it caps the acceleration at the O(offset/Δt²) the scheme itself would produce, instead of
        ω² × offset, which the predictor would extrapolate far outside Newton's basin.
        """
        st = state.copy()
        m = self.model
        if not self.free_flying:
            st.beta, st.beta_dot = self._motion(st.time)
        st.acc[:] = 0.0
        st.rotacc[:] = 0.0
        if self.free_flying:
            st.beta_dot[:] = 0.0
        loads = evaluate_loads(self.loads, m.n_nodes, st.time, st)
        c1 = self.gamma / (self.beta_n * self.dt)
        c2 = 1.0 / (self.beta_n * self.dt**2)
        r = self.asm.evaluate(st, loads, self._gravity_a(st), factors=(1.0, c1, c2))
        n = m.n_dof if self.free_flying else m.n_struct
        effective = self.asm.matrix(with_rigid=self.free_flying)
        x = spla.splu(effective).solve(-c2 * r[:n])
        scatter(m, st, x[: m.n_struct], ("acc", "rotacc"))
        if self.free_flying:
            st.beta_dot = x[m.n_struct :].copy()
        self.state = st
        return st

    # ---- one step -----------------------------------------------------------------------------
    @limited
    def step(self, guess: BeamState | None = None) -> BeamState:
        """Advance the state by Δt (raises :class:`ConvergenceError` on failure).

        ``guess``: a state at t + Δt from an earlier solve of this same step (e.g. the previous
        pass of an aeroelastic coupling iteration) to start Newton from instead of the predictor.
        A step whose Newton iteration fails (within :data:`SPLIT_AFTER` iterations while it can
        still be split) is retried as two half steps (recursively, down to Δt/8, which gets
        ``max_iterations``): Newton's basin shrinks with Δt on very stiff members, and two
        Newmark half steps are as valid an integration of the same interval.
        """
        if guess is not None:
            try:
                return self._step_once(guess, SPLIT_AFTER)
            except ConvergenceError:
                pass  # fall back to the predictor
        return self._step_split(self.dt, 0)

    def _step_split(self, dt: float, depth: int) -> BeamState:
        saved = self.dt
        try:
            self.dt = dt
            return self._step_once(None, SPLIT_AFTER if depth < 3 else None)
        except ConvergenceError:
            if depth >= 3:
                raise
        finally:
            self.dt = saved
        self._step_split(0.5 * dt, depth + 1)
        return self._step_split(0.5 * dt, depth + 1)

    def _step_once(
        self, guess: BeamState | None = None, max_iterations: int | None = None
    ) -> BeamState:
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
        if guess is not None:  # same step, same Newmark relations: any of its iterates will do
            for f in ("pos", "rot", "vel", "rotvel", "acc", "rotacc"):
                getattr(st, f)[:] = getattr(guess, f)
            if self.free_flying:
                st.beta, st.beta_dot = guess.beta.copy(), guess.beta_dot.copy()
        n = m.n_dof if self.free_flying else m.n_struct
        if self.conserve_momentum:
            pivot = old.position_g.copy()
            # Φ^n is the Φ^{n+1} the previous step balanced with: a coupled caller's load
            # callback returns its current force guess (t_{n+1} forces after the first pass)
            if self._start_loads is None or self._start_loads[0] is not old:
                end = self._end_loads
                if end is not None and end[0] is old:
                    self._start_loads = end
                else:
                    self._start_loads = (old, evaluate_loads(self.loads, m.n_nodes, old.time, old))
            pi_old, phi_old = self._momentum_balance_terms(old, self._start_loads[1], pivot)
        history: list[float] = []
        ref = None
        limit = self.max_iterations if max_iterations is None else min(max_iterations,
                                                                        self.max_iterations)
        for it in range(1, limit + 1):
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
                dx = self._newton_factorization().solve(-r)
            except RuntimeError as exc:
                raise ConvergenceError(
                    f"singular iteration matrix at t = {st.time:.6g}", st, r.copy(), history
                ) from exc
            # safeguard: cap a Newton step at 0.1 rad of nodal rotation (a full step from a poor
            # iterate can leave Newton's basin on stiff members); the converged state is the same
            dpsi = np.abs(dx[: m.n_struct].reshape(-1, 6)[:, 3:]).max(initial=0.0)
            if dpsi > 0.1:
                dx *= 0.1 / dpsi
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
                if self.conserve_momentum:
                    self._project_momentum(old, st, pivot, pi_old, phi_old)
                self.state = st
                self.last_report = StepReport(it, res, inc)
                return st
        raise ConvergenceError(
            f"Newmark step did not converge at t = {st.time:.6g} in {limit} "
            f"iterations (last |r| = {history[-1]:.3e})",
            st,
            r.copy(),
            history,
        )

    def _newton_factorization(self):
        """LU of the Newton matrix just assembled (raises RuntimeError if it is singular)."""
        rigid = self.free_flying
        if NEWTON_SOLVER == "banded":
            layout = self.model.banded_layout(self.asm.blocks, rigid)
            if layout is not None:
                return layout.factorize(self.asm.blocks)
        return spla.splu(self.asm.matrix(with_rigid=rigid), permc_spec=NEWTON_COLUMN_ORDER)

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
