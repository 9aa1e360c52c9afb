"""Nonlinear 3-D Unsteady Vortex-Lattice Method (Katz & Plotkin 2001, Sec. 13.12).

Frames
------
The solver works in ONE inertial frame chosen by the caller.  Per call it takes the lattice
vertex positions X (per surface (M+1, N+1, 3)), their velocities V (motion of the surface
in that frame; None = at rest) and an external air velocity ``u_ext(points (n, 3), t) ->
(n, 3)`` (free stream plus gusts; e.g. ``gust.velocity``).  Impermeability at every
collocation point i:

    (u_ext + u_bound + u_wake - v_surface)_i . n_i = 0,   A Gamma_b = -(u_ext + u_wake - v).n

Wake
----
Each surface sheds one row of wake rings per step from its (quarter-panel offset)
trailing-edge ring row.  Step t_n -> t_{n+1}: (1) wake vertices are convected with u_ext
(prescribed wake) or u_ext + induced velocity (free wake, first-order explicit Euler), both
evaluated at t_n; (2) the new trailing-edge row is prepended, so the newest wake panel has
length |u_rel| dt and takes the trailing-edge circulation Gamma_TE(t_n) (Kutta condition);
the vorticity shed during the step, Gamma_TE(t_{n+1}) - Gamma_TE(t_n), sits on the bound
trailing-edge segment and is solved for implicitly; (3) when a surface has more than
``wake_panels`` rows, its two oldest rows are merged into one: the far end keeps its
(convected) position and the merged panel keeps the newer circulation, so the truncated
vorticity Gamma_{K-2} - Gamma_{K-1} is absorbed by the far closing vortex instead of the
wake end jumping toward the wing.  The oldest row thus becomes a long closing row; with a
steady start it is a semi-infinite-like horseshoe closing row from the beginning.  This is
the default, ``wake_end="semi-infinite"``.  ``wake_end="finite"`` instead drops the oldest
row (position and circulation): the wake is ``wake_panels`` rows of length |u_rel| dt and
ends there, as codes that truncate their wake do.

Steady solutions use a horseshoe wake: one ring row per surface along the local relative
velocity at the trailing edge, carrying the trailing-edge circulation (included implicitly
in the influence matrix).  It is long (``steady_wake_length``) for the semi-infinite wake,
and ``wake_panels`` |u_rel| dt long for the finite one: the same wake as the march, so a
steady start is steady under the step either way.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.linalg import lapack

from flexgym.threads import limited

from .biot_savart import normalwash_soa, velocity_soa
from .errors import AeroSolverError
from .forces import AeroForces, compute_forces
from .grid import BoundLattice, Geometry, grid_topology
from .lattice import Surface

__all__ = ["UVLM", "AeroResult", "VelocityField", "WAKE_ENDS"]

#: how a wake ends: a long closing row (the default) or after ``wake_panels`` rows
WAKE_ENDS = ("semi-infinite", "finite")

VelocityField = Callable[[np.ndarray, float], np.ndarray]
_EMPTY3 = np.zeros((3, 0))
#: iterative refinement of a reused AIC factorization: sweeps, and the backward error it must
#: reach to be accepted (a direct LU solve reaches ~ n eps; 1e-12 leaves Γ within ~1e-10
#: relative of the direct solution at the lattices' condition numbers, ~1e2)
_REFINE_SWEEPS = 4
_REFINE_TOL = 1e-12


@dataclass
class AeroResult:
    """Solution at one instant (caller's frame, SI units)."""

    t: float
    gamma: list[np.ndarray]  # per surface (M, N) bound ring circulation
    dgamma_dt: list[np.ndarray]  # per surface (M, N)
    forces: AeroForces
    wake_vertices: list[np.ndarray]  # per surface (K+1, N+1, 3) (copies)
    wake_gamma: list[np.ndarray]  # per surface (K, N)
    collocation: np.ndarray  # (n_r, 3)
    normals: np.ndarray  # (n_r, 3)
    areas: np.ndarray  # (n_r,)

    @property
    def total_force(self) -> np.ndarray:
        """Total aerodynamic force (3,) in N."""
        return self.forces.total

    def moment(self, point: np.ndarray | None = None) -> np.ndarray:
        """Total aerodynamic moment (3,) about ``point``."""
        return self.forces.moment(point)


class UVLM:
    """Vortex-ring UVLM for any number of lifting surfaces and their wakes.

    Parameters
    ----------
    surfaces : lifting surfaces (their M, N define the lattice topology).
    rho : air density (kg/m^3).
    core_radius : vortex core cut-off r_c (m, absolute) of the Biot-Savart kernel.
    wake_panels : maximum wake rows per surface (with the semi-infinite wake, the last one is
        the long closing row).
    free_wake : convect the wake with the induced velocity as well (else prescribed).
    steady_wake_length : horseshoe length for steady solutions (m; default 100 x the
        lattice extent, min 1000 x the largest chord).
    normalwash_samples : chordwise points per ring at which ``u_ext`` enters the boundary
        condition.  1 (default): the collocation point (classical VLM).  n > 1: the mean of
        (u_ext - v) . n over n points evenly spaced (midpoint rule) along the ring's chordwise
        centre line, from its front to its rear bound segment.  The collocation point is the
        ring centre, so the mean equals the point value for fields linear in x (free stream,
        plunge, pitch, ramps) and differs by O(h^2) for smooth ones; for discontinuous gusts
        (sharp-edged fronts) it replaces the one-panel-per-collocation-point staircase by the
        covered fraction of the ring (docs/aero.md, Kussner).
    wake_end : :data:`WAKE_ENDS`: ``"semi-infinite"`` (default: the oldest row is a long
        closing row) or ``"finite"`` (``wake_panels`` rows of |u_rel| dt, nothing beyond).
    dt : time step; :meth:`start` sets it too.  A steady solve with a finite wake needs it
        (its horseshoe is ``wake_panels`` |u_rel| dt long).
    """

    def __init__(
        self,
        surfaces: Sequence[Surface],
        rho: float,
        core_radius: float = 1e-4,
        wake_panels: int = 100,
        free_wake: bool = False,
        steady_wake_length: float | None = None,
        normalwash_samples: int = 1,
        wake_end: str = "semi-infinite",
        dt: float | None = None,
    ) -> None:
        if wake_end not in WAKE_ENDS:
            raise ValueError(f"wake_end must be one of {WAKE_ENDS}, got {wake_end!r}")
        if not (np.isfinite(rho) and rho > 0.0):
            raise ValueError(f"air density rho must be > 0, got {rho}")
        if not (np.isfinite(core_radius) and core_radius >= 0.0):
            raise ValueError(f"core_radius must be >= 0, got {core_radius}")
        if int(wake_panels) < 1:
            raise ValueError(f"wake_panels must be >= 1, got {wake_panels}")
        if int(normalwash_samples) != normalwash_samples or int(normalwash_samples) < 1:
            raise ValueError(
                f"normalwash_samples must be an integer >= 1, got {normalwash_samples}"
            )
        self.normalwash_samples = int(normalwash_samples)
        self.lattice = BoundLattice(list(surfaces))
        self.surfaces = self.lattice.surfaces
        self.rho = float(rho)
        self.core_radius = float(core_radius)
        self.wake_panels = int(wake_panels)
        self.free_wake = bool(free_wake)
        self.steady_wake_length = steady_wake_length
        self.wake_end = wake_end
        self._lu: tuple | None = None
        self._lu_key: np.ndarray | None = None
        self.n_factorizations = 0  # how often the bound AIC was (re)factorized
        self.n_refined = 0  # unsteady solves refined from an older factorization instead
        self._wake_cache: tuple | None = None  # (t_n wake, its circulations, dt, velocity)
        self._geo: Geometry | None = None
        self._gamma: np.ndarray | None = None
        self._wx: list[np.ndarray] = []
        self._wg: list[np.ndarray] = []
        self._t = 0.0
        self._dt: float | None = None if dt is None else self._check_dt(dt)
        # horseshoe wake incidence: wake ring j of surface k carries Gamma_TE(k, j)
        rows, cols, vals = [], [], []
        off = 0
        for k, n in enumerate(self.lattice.N):
            topo = grid_topology(1, n)
            coo = topo.S.tocoo()
            rows.append(coo.row + off)
            cols.append(self.lattice.te_ring[k][coo.col])
            vals.append(coo.data)
            off += topo.n_seg
        self._S_hs = sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(off, self.lattice.n_r),
        )

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _u(u_ext: VelocityField, pts: np.ndarray, t: float) -> np.ndarray:
        u = np.asarray(u_ext(pts, t), dtype=float)
        if u.shape != pts.shape:
            raise ValueError(f"u_ext must return shape {pts.shape}, got {u.shape}")
        if not np.all(np.isfinite(u)):
            raise ValueError("u_ext returned a NaN/inf air velocity")
        return u

    def _ind(self, pts: np.ndarray, a: np.ndarray, b: np.ndarray, g: np.ndarray) -> np.ndarray:
        """Induced velocity (n, 3) at pts (n, 3) from SoA segments."""
        if a.shape[1] == 0 or pts.shape[0] == 0:
            return np.zeros_like(pts)
        return velocity_soa(np.ascontiguousarray(pts.T), a, b, g, self.core_radius).T

    @staticmethod
    def _check_dt(dt: float) -> float:
        if not (np.isfinite(dt) and dt > 0.0):
            raise ValueError(f"time step dt must be > 0, got {dt}")
        return float(dt)

    def _ext_normalwash(
        self, geo: Geometry, u_ext: VelocityField, t: float, u_c: np.ndarray
    ) -> np.ndarray:
        """(u_ext - v_surface) . n per ring (n_r,): at the collocation point (``u_c``) or
        averaged along the ring's chordwise centre line (``normalwash_samples`` > 1)."""
        ns = self.normalwash_samples
        if ns > 1:
            q = self.lattice.quad  # corners 00, 10, 11, 01: front = 00-01, rear = 10-11
            front = 0.5 * (geo.P[q[:, 0]] + geo.P[q[:, 3]])
            rear = 0.5 * (geo.P[q[:, 1]] + geo.P[q[:, 2]])
            frac = (np.arange(ns) + 0.5) / ns
            pts = (front[None] + frac[:, None, None] * (rear - front)[None]).reshape(-1, 3)
            u_c = self._u(u_ext, pts, t).reshape(ns, -1, 3).mean(axis=0)
        # surface velocities are linear across a ring: the centre value is the mean
        return np.einsum("ij,ij->i", u_c - geo.v_colloc, geo.normal)

    def _wake_segments(
        self, wx: list[np.ndarray], wg: list[np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pts, ia, ib, gs = [], [], [], []
        base = 0
        for x, g in zip(wx, wg, strict=True):
            K = g.shape[0]
            if K == 0:
                continue
            topo = grid_topology(K, g.shape[1])
            pts.append(x.reshape(-1, 3))
            ia.append(topo.ia + base)
            ib.append(topo.ib + base)
            gs.append(topo.S @ g.ravel())
            base += x.shape[0] * x.shape[1]
        if not pts:
            return _EMPTY3, _EMPTY3, np.zeros(0)
        PT = np.ascontiguousarray(np.concatenate(pts).T)
        a = np.ascontiguousarray(PT[:, np.concatenate(ia)])
        b = np.ascontiguousarray(PT[:, np.concatenate(ib)])
        return a, b, np.concatenate(gs)

    def _factor(self, A: np.ndarray) -> tuple:
        if not np.all(np.isfinite(A)):
            raise AeroSolverError("influence matrix contains NaN/inf")
        # Fortran order: a C-ordered array makes f2py take a ~100x slower path here
        lu, piv, info = lapack.dgetrf(np.asfortranarray(A))
        if info != 0:
            raise AeroSolverError(f"influence matrix is singular (dgetrf info={info})")
        rcond, _ = lapack.dgecon(lu, np.abs(A).sum(axis=0).max(), norm="1")
        if not rcond > 1e-14:
            raise AeroSolverError(
                f"influence matrix is numerically singular (rcond={rcond:.2e}); "
                "coincident or overlapping panels?"
            )
        self.n_factorizations += 1
        return lu, piv

    @staticmethod
    def _solve(lu: tuple, rhs: np.ndarray) -> np.ndarray:
        g = sla.lu_solve(lu, rhs, check_finite=False)
        if not np.all(np.isfinite(g)):
            raise AeroSolverError("non-finite bound circulation")
        return g

    def _bound_aic(self, geo: Geometry) -> np.ndarray:
        kn = normalwash_soa(
            np.ascontiguousarray(geo.colloc.T),
            np.ascontiguousarray(geo.normal.T),
            geo.seg_a,
            geo.seg_b,
            self.core_radius,
        )
        return np.asarray(kn @ self.lattice.S)

    def _unsteady_solve(self, geo: Geometry, rhs: np.ndarray) -> np.ndarray:
        """Bound circulation of the unsteady AIC system A Γ = rhs at ``geo``.

        The bound-bound AIC is invariant under translation: the factorization is reused as it
        is while X - X_0 is unchanged. A lattice that moved a little (the next coupling pass or
        time step of a flexible aircraft) solves with the last factorization as the
        preconditioner of an iterative refinement, accepted once the residual reaches the
        round-off level of a direct solve; a larger change refactors."""
        key = geo.X - geo.X[0]
        if self._lu is not None and self._lu_key is not None and np.array_equal(key, self._lu_key):
            return self._solve(self._lu, rhs)
        A = self._bound_aic(geo)
        if self._lu is not None:
            gamma = self._refined(A, rhs)
            if gamma is not None:
                return gamma
        self._lu = self._factor(A)
        self._lu_key = key
        return self._solve(self._lu, rhs)

    def _refined(self, A: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
        """Γ from the last factorization refined against ``A`` (None if it does not reach
        :data:`_REFINE_TOL` in :data:`_REFINE_SWEEPS` sweeps)."""
        g = sla.lu_solve(self._lu, rhs, check_finite=False)
        scale = np.abs(A).sum(axis=1).max()
        for _ in range(_REFINE_SWEEPS):
            r = rhs - A @ g
            # backward error relative to |A| |Γ| + |rhs|, what a direct LU solve reaches
            if np.abs(r).max() <= _REFINE_TOL * (scale * np.abs(g).max() + np.abs(rhs).max()):
                if not np.all(np.isfinite(g)):
                    return None
                self.n_refined += 1
                return g
            g = g + sla.lu_solve(self._lu, r, check_finite=False)
        return None

    def _result(
        self, t: float, geo: Geometry, gamma: np.ndarray, dgdt: np.ndarray, forces: AeroForces
    ) -> AeroResult:
        lat = self.lattice
        return AeroResult(
            t=t,
            gamma=lat.split_rings(gamma),
            dgamma_dt=lat.split_rings(dgdt),
            forces=forces,
            wake_vertices=[x.copy() for x in self._wx],
            wake_gamma=[g.copy() for g in self._wg],
            collocation=geo.colloc,
            normals=geo.normal,
            areas=geo.area,
        )

    def _loads(
        self,
        geo: Geometry,
        gamma: np.ndarray,
        dgdt: np.ndarray,
        u_mid: np.ndarray,
        uw_mid: np.ndarray,
    ) -> AeroForces:
        g_seg = self.lattice.S @ gamma
        ub = self._ind(geo.mid, geo.seg_a, geo.seg_b, g_seg)
        v_rel = u_mid + uw_mid + ub - geo.v_mid
        return compute_forces(self.lattice, geo, gamma, dgdt, v_rel, self.rho)

    def _te_rows(self, geo: Geometry, u_ext: VelocityField, t: float):
        lat = self.lattice
        te = np.concatenate(lat.te_rv)
        p_te = geo.P[te]
        u_rel = self._u(u_ext, p_te, t) - geo.VP[te]
        spd = np.linalg.norm(u_rel, axis=1)
        if np.any(spd <= 0.0):
            raise ValueError("zero relative air speed at the trailing edge: no wake direction")
        splits = np.cumsum([n + 1 for n in lat.N])[:-1]
        return np.split(p_te, splits), np.split(u_rel, splits), np.split(spd, splits)

    @property
    def dt(self) -> float | None:
        """The time step (of :meth:`start`, or the constructor's), None before either."""
        return self._dt

    @property
    def finite_wake(self) -> bool:
        """Whether the wake ends after ``wake_panels`` rows (no closing row)."""
        return self.wake_end == "finite"

    def _wake_length(self, geo: Geometry) -> float:
        """Length of the semi-infinite wake's closing row (and of its steady horseshoe)."""
        if self.steady_wake_length is not None:
            return float(self.steady_wake_length)
        ext = float(np.linalg.norm(geo.X.max(axis=0) - geo.X.min(axis=0)))
        chord = float(
            np.max(
                np.linalg.norm(
                    geo.X[self.lattice.quad[:, 1]] - geo.X[self.lattice.quad[:, 0]], axis=1
                )
            )
        )
        return max(100.0 * ext, 1000.0 * chord)

    # ------------------------------------------------------------------ steady
    @limited
    def solve_steady(
        self,
        vertices: Sequence[np.ndarray],
        u_ext: VelocityField,
        t: float = 0.0,
        velocities: Sequence[np.ndarray] | None = None,
    ) -> AeroResult:
        """Steady solution with a horseshoe wake along the trailing-edge relative velocity.

        Also sets the solver state (an unsteady march may follow via :meth:`start`)."""
        lat = self.lattice
        geo = lat.geometry(list(vertices), None if velocities is None else list(velocities))
        p_te, u_rel, spd = self._te_rows(geo, u_ext, t)
        if self.finite_wake:  # the march's wake_panels rows of u_rel dt, as one ring
            if self._dt is None:
                raise ValueError("a finite wake's steady length is wake_panels |u_rel| dt: "
                                 "give the UVLM a time step (dt=...) or call start()")  # fmt: skip
            h = self.wake_panels * self._dt
            wx = [np.stack([p, p + h * u]) for p, u in zip(p_te, u_rel, strict=True)]
        else:
            L = self._wake_length(geo)
            wx = [np.stack([p, p + L * u / s[:, None]])
                  for p, u, s in zip(p_te, u_rel, spd, strict=True)]  # fmt: skip
        a_w, b_w, _ = self._wake_segments(wx, [np.zeros((1, n)) for n in lat.N])
        c_soa = np.ascontiguousarray(geo.colloc.T)
        n_soa = np.ascontiguousarray(geo.normal.T)
        A = self._bound_aic(geo) + np.asarray(
            normalwash_soa(c_soa, n_soa, a_w, b_w, self.core_radius) @ self._S_hs
        )
        u_all = self._u(u_ext, np.concatenate([geo.colloc, geo.mid]), t)
        u_c, u_mid = u_all[: lat.n_r], u_all[lat.n_r :]
        rhs = -self._ext_normalwash(geo, u_ext, t, u_c)
        gamma = self._solve(self._factor(A), rhs)
        self._wx = wx
        self._wg = [gamma[r][None, :].copy() for r in lat.te_ring]
        a_w, b_w, g_w = self._wake_segments(self._wx, self._wg)
        uw_mid = self._ind(geo.mid, a_w, b_w, g_w)
        dgdt = np.zeros_like(gamma)
        forces = self._loads(geo, gamma, dgdt, u_mid, uw_mid)
        self._geo, self._gamma, self._t = geo, gamma, float(t)
        return self._result(float(t), geo, gamma, dgdt, forces)

    # ------------------------------------------------------------------ unsteady
    @limited
    def start(
        self,
        vertices: Sequence[np.ndarray],
        u_ext: VelocityField,
        dt: float,
        t0: float = 0.0,
        velocities: Sequence[np.ndarray] | None = None,
        from_steady: bool = False,
    ) -> AeroResult:
        """Initialize a time march at t0.

        from_steady=False: impulsive start, no wake yet; the bound solution at t0 has its
        starting vortex on the trailing-edge segment (the added-mass impulse is not
        reported: dGamma/dt = 0 at t0).
        from_steady=True: steady solution, with the wake pre-filled by ``wake_panels - 1``
        rows of length |u_rel| dt carrying the steady trailing-edge circulation plus the
        long closing row (a finite wake: ``wake_panels`` such rows and nothing beyond), so
        the march starts without a starting vortex.
        """
        self._dt = self._check_dt(dt)
        # a new march forgets the last one: its factorization would only change Γ by round-off
        # through the refinement, but a reset must repeat a flight exactly
        self._lu = self._lu_key = self._wake_cache = None
        lat = self.lattice
        if from_steady:
            res = self.solve_steady(vertices, u_ext, t0, velocities)
            geo = self._geo
            p_te, u_rel, spd = self._te_rows(geo, u_ext, t0)
            L = self._wake_length(geo)
            nreg = self.wake_panels - (0 if self.finite_wake else 1)
            k = np.arange(nreg + 1)[:, None, None]
            self._wx, self._wg = [], []
            for r, p, u, s in zip(lat.te_ring, p_te, u_rel, spd, strict=True):
                rows = p[None] + k * self._dt * u[None]
                if not self.finite_wake:
                    rows = np.concatenate([rows, (rows[-1] + L * u / s[:, None])[None]])
                self._wx.append(rows)
                self._wg.append(np.repeat(self._gamma[r][None, :], self.wake_panels, axis=0))
            res.wake_vertices = [x.copy() for x in self._wx]
            res.wake_gamma = [g.copy() for g in self._wg]
            return res
        geo = lat.geometry(list(vertices), None if velocities is None else list(velocities))
        u_all = self._u(u_ext, np.concatenate([geo.colloc, geo.mid]), t0)
        u_c, u_mid = u_all[: lat.n_r], u_all[lat.n_r :]
        rhs = -self._ext_normalwash(geo, u_ext, t0, u_c)
        gamma = self._unsteady_solve(geo, rhs)
        self._wx = [geo.P[te][None].copy() for te in lat.te_rv]
        self._wg = [np.zeros((0, n)) for n in lat.N]
        dgdt = np.zeros_like(gamma)
        forces = self._loads(geo, gamma, dgdt, u_mid, np.zeros_like(u_mid))
        self._geo, self._gamma, self._t = geo, gamma, float(t0)
        return self._result(float(t0), geo, gamma, dgdt, forces)

    # solver state that a time step replaces (never mutates in place), for coupling iterations
    _STATE = ("_geo", "_gamma", "_wx", "_wg", "_t", "_dt", "_lu", "_lu_key")

    def checkpoint(self) -> dict:
        """The solution state at the current time (wake, circulation, geometry, factorization).

        :meth:`step` rebinds these fields instead of mutating them, so references suffice; a
        strongly coupled aeroelastic step restores it to redo the same time step.
        """
        return {name: getattr(self, name) for name in self._STATE}

    def restore(self, checkpoint: dict) -> None:
        """Return to a state saved by :meth:`checkpoint`."""
        for name, value in checkpoint.items():
            setattr(self, name, value)

    @property
    def time(self) -> float:
        """Time of the current solution."""
        return self._t

    def _wake_velocity_reused(
        self, tg: np.ndarray, wx: list[np.ndarray], wg: list[np.ndarray], dt: float
    ) -> np.ndarray:
        """Wake-induced velocity at ``tg``: the rings shed before t_n from the first pass of
        this step (see :meth:`step`), plus the newest ring row. Ring superposition: the two
        parts' segments sum to the wake's."""
        c = self._wake_cache
        # identity: a step redone from a checkpoint starts from the same t_n wake objects
        if c is None or c[0] is not self._wx or c[1] is not self._wg or c[2] != dt:
            older = self._ind(tg, *self._wake_segments([x[1:] for x in wx], [g[1:] for g in wg]))
            self._wake_cache = c = (self._wx, self._wg, dt, older)
        newest = self._ind(tg, *self._wake_segments([x[:2] for x in wx], [g[:1] for g in wg]))
        return c[3] + newest

    @limited
    def step(
        self,
        vertices: Sequence[np.ndarray],
        u_ext: VelocityField,
        velocities: Sequence[np.ndarray] | None = None,
        dt: float | None = None,
        reuse_wake: bool = False,
    ) -> AeroResult:
        """Advance from t_n to t_{n+1} = t_n + dt with the lattice at t_{n+1}.

        ``vertices``/``velocities`` describe the surfaces at t_{n+1} (e.g. built from beam
        nodes with :meth:`Surface.vertices`, control deflections included).

        ``reuse_wake``: when this step is redone from a :meth:`checkpoint` (a coupling pass),
        the velocity induced by the wake rings shed before t_n (which do not move between
        passes) is reused from the first pass at that pass's collocation and segment points;
        the newest ring row, attached to the moving trailing edge, is recomputed. The targets
        move only by the change of the structure between passes (sub-millimetre on the HALE),
        so the forces differ by ~1e-5 relative (5e-5 for a 1 mm move one quarter chord ahead
        of the older wake), below a coupling tolerance."""
        if self._gamma is None or self._geo is None:
            raise RuntimeError("call start() (or solve_steady()) before step()")
        if dt is None:
            if self._dt is None:
                raise ValueError("time step dt is not set: pass dt or call start()")
            dt = self._dt
        dt = self._check_dt(dt)
        lat = self.lattice
        t_old, t_new = self._t, self._t + dt
        geo = lat.geometry(list(vertices), None if velocities is None else list(velocities))
        geo_old, gamma_old = self._geo, self._gamma

        # (1) convect the wake with the velocities at t_n
        sizes = [x.shape[0] * x.shape[1] for x in self._wx]
        xw = np.concatenate([x.reshape(-1, 3) for x in self._wx])
        uw = self._u(u_ext, xw, t_old)
        if self.free_wake:
            a_w, b_w, g_w = self._wake_segments(self._wx, self._wg)
            a = np.concatenate([geo_old.seg_a, a_w], axis=1)
            b = np.concatenate([geo_old.seg_b, b_w], axis=1)
            g = np.concatenate([lat.S @ gamma_old, g_w])
            uw = uw + self._ind(xw, np.ascontiguousarray(a), np.ascontiguousarray(b), g)
        xw = xw + dt * uw
        if not np.all(np.isfinite(xw)):
            raise AeroSolverError("wake positions became non-finite")
        # (2) shed: prepend the new trailing-edge row; newest panel gets Gamma_TE(t_n)
        wx, wg = [], []
        for k, (x_old, n) in enumerate(
            zip(np.split(xw, np.cumsum(sizes)[:-1]), lat.N, strict=True)
        ):
            x = np.concatenate([geo.P[lat.te_rv[k]][None], x_old.reshape(-1, n + 1, 3)])
            g = np.concatenate([gamma_old[lat.te_ring[k]][None], self._wg[k]])
            # (3) truncation: merge the two oldest rows (far end absorbs the vorticity), or
            # for a finite wake drop the oldest row with its far end
            if g.shape[0] > self.wake_panels:
                K = g.shape[0]
                x = np.delete(x, K if self.finite_wake else K - 1, axis=0)
                g = np.delete(g, K - 1, axis=0)
            wx.append(x)
            wg.append(g)

        # (4) solve the bound circulation at t_{n+1}
        n_r = lat.n_r
        tg = np.concatenate([geo.colloc, geo.mid])
        u_all = self._u(u_ext, tg, t_new)
        if reuse_wake:
            uw_all = self._wake_velocity_reused(tg, wx, wg, dt)
        else:
            uw_all = self._ind(tg, *self._wake_segments(wx, wg))
        rhs = -(
            self._ext_normalwash(geo, u_ext, t_new, u_all[:n_r])
            + np.einsum("ij,ij->i", uw_all[:n_r], geo.normal)
        )
        gamma = self._unsteady_solve(geo, rhs)
        dgdt = (gamma - gamma_old) / dt
        forces = self._loads(geo, gamma, dgdt, u_all[n_r:], uw_all[n_r:])
        self._wx, self._wg = wx, wg
        self._geo, self._gamma, self._t = geo, gamma, t_new
        return self._result(t_new, geo, gamma, dgdt, forces)
