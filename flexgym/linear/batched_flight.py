"""A batch of N independent Eq. (14) aircraft sharing one flight model.

Every member is the flight of :class:`~flexgym.linear.flight.LinearAeroSimulation`
(modal structure + linear UVLM or its balanced truncation frozen in the body frame + nonlinear
rigid body) with its own controls, thrust, gust field and start; the states are rows of (N, n)
arrays. Per step: one compiled loop over the members does the two monolithic Newton passes of
each (flexgym/linear/flight_kernels.py), then one matrix product of the stacked aerodynamic
matrix with [x; w] for the whole batch gives the aerodynamic state update, the total force and
the next step's known force. Gust fields are Python callables: when members fly in a gust, the
step is split at the two points where the gust is sampled (predicted and corrected frame) and
each gusty member's field is evaluated there.

A member whose Newton step fails or turns non-finite is frozen and flagged (:attr:`diverged`,
reason in :attr:`failures`) and is skipped until it is reset; the others go on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import scipy.sparse as sp

from flexgym.aeroelastic.coupled import _KEEP, FlightOutputs, VelocityField, _still_air
from flexgym.aeroelastic.flight_io import check_controls, check_thrust, start_state
from flexgym.aeroelastic.trim import TrimResult
from flexgym.linear import flight_kernels as fk
from flexgym.rotations import quaternion_to_rotation
from flexgym.structure.errors import ConvergenceError
from flexgym.structure.modal import ModalIntegrator
from flexgym.threads import limit

#: above this many members the aerodynamic product is one BLAS matrix product (below: loops)
BLAS_BATCH = 8
#: the stacked matrix is kept sparse (CSR) below this fraction of non-zeros
SPARSE_DENSITY = 0.35

_FIELDS = (
    ("time", slice(0, 1)), ("position_g", slice(1, 4)), ("euler", slice(4, 7)),
    ("rates", slice(7, 10)), ("airspeed", slice(10, 11)), ("alpha", slice(11, 12)),
    ("beta", slice(12, 13)), ("tip_deflection", slice(13, 15)), ("root_moment", slice(15, 18)),
    ("aero_force_a", slice(18, 21)), ("iterations", slice(21, 22)),
    ("root_bending", slice(22, 24)), ("tip_acceleration", slice(24, 26)),
    ("load_factor", slice(26, 27)), ("coupling_converged", slice(27, 28)),
)  # fmt: skip


def outputs_from_row(row: np.ndarray) -> FlightOutputs:
    """The FlightOutputs of one output row (FlightOutputs.as_row order); its array fields are
    disjoint views of one private copy of the row (one copy instead of eight)."""
    c = row.copy()
    r = c.tolist()
    return FlightOutputs(
        time=r[0], position_g=c[1:4], euler=c[4:7], rates=c[7:10], airspeed=r[10], alpha=r[11],
        sideslip=r[12], tip_deflection=c[13:15], root_moment=c[15:18], aero_force_a=c[18:21],
        iterations=int(r[21]), root_bending=c[22:24], tip_acceleration=c[24:26],
        load_factor=r[26], coupling_converged=bool(r[27]),
    )  # fmt: skip


@dataclass
class BatchOutputs:
    """The FlightOutputs fields of every member with a leading N axis (``rows``: (N, 28) in
    FlightOutputs.as_row order), and which members have diverged (their rows are the last good
    ones)."""

    rows: np.ndarray
    diverged: np.ndarray

    def __getattr__(self, name: str):
        for field_name, cols in _FIELDS:
            if field_name == name:
                v = self.rows[:, cols]
                if cols.stop - cols.start == 1:
                    v = v[:, 0]
                return v.astype(bool) if name == "coupling_converged" else v
        raise AttributeError(name)

    def member(self, i: int) -> FlightOutputs:
        return outputs_from_row(self.rows[i])


def gust_vector(field, station_x: np.ndarray, quat: np.ndarray, position: np.ndarray, t: float):
    """[g_z; g_y]: the gust velocity in A at the chordwise stations on the aircraft's x axis."""
    c_ga = quaternion_to_rotation(quat)
    pts = position[None] + np.outer(station_x, c_ga[:, 0])
    w_a = np.asarray(field(pts, t), float) @ c_ga  # rows: C^{AG} w
    return np.r_[w_a[:, 2], w_a[:, 1]]


def _member_values(name: str, value, n: int) -> np.ndarray | float:
    """A scalar (returned as a float) or an (n,) array of finite floats."""
    if isinstance(value, (float, int)) and not isinstance(value, bool):
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite; members {list(range(n))} are not: {value}")
        return float(value)
    try:
        a = np.broadcast_to(np.asarray(value, dtype=float), (n,))
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or one value per member ({n}), got "
                         f"shape {np.shape(value)}") from None  # fmt: skip
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise ValueError(f"{name} must be finite; members {bad.tolist()} are not: {a[bad]}")
    return a


class BatchedFlight:
    """N Eq. (14) aircraft (see module docstring); build with :meth:`from_simulation`."""

    def __init__(
        self,
        aircraft,
        trim: TrimResult,
        integrator: ModalIntegrator,
        model,
        n: int,
        dt: float,
        gravity: float,
        controls: dict | None = None,
        thrust: float | None = None,
        gust: VelocityField | None = None,
    ) -> None:
        if isinstance(n, bool) or int(n) != n or n < 1:
            raise ValueError(f"the batch size must be an integer >= 1, got {n!r}")
        if not isinstance(integrator, ModalIntegrator):
            raise ValueError("the batched Eq. 14 flight needs a modal structure integrator")
        self.aircraft, self.trim, self.model, self.n = aircraft, trim, model, int(n)
        self.dt, self.gravity = float(dt), float(gravity)
        self._integ = integrator
        integrator.loads, integrator.gravity_g = None, np.zeros(3)
        fm, m = model, integrator.modal.n_modes
        self.n_modes = m
        self._P = fk.step_constants(fm, integrator, dt, gravity)
        integrator.load_damping = self._P.load_damping
        self._ctrl_index = {c: i for i, c in enumerate(fm.controls)}
        self._trim_ctrl = np.array([trim.controls.get(c, 0.0) for c in fm.controls])
        self._initial_controls = check_controls(controls, self._ctrl_index)
        self._initial_thrust = check_thrust(thrust)
        mat = fk.stacked_product_matrix(fm, m)
        self._r = fm.plant.order
        if np.count_nonzero(mat) < SPARSE_DENSITY * mat.size:
            self._csr = sp.csr_matrix(mat)  # for the BLAS-size batches
            self._mat = None
        else:
            self._csr, self._mat = None, mat
        n, nc, nw = self.n, len(fm.controls), fm.plant.B.shape[1]
        self._n_gust = 2 * fm.station_x.size
        z = np.zeros
        self.y, self.u, self.a = z((n, m)), z((n, m)), z((n, m))
        self.x, self.cx = z((n, self._r)), z((n, m))
        self.quat, self.position, self.time = z((n, 4)), z((n, 3)), z(n)
        self.delta, self.thrust = z((n, nc)), z(n)
        self._w, self._force = z((n, nw)), z((n, 3))
        self._rates, self._zero_gust = z((n, nc)), z((n, self._n_gust))
        self._d_ctrl = z((n, nc))  # δ − δ_trim of the step
        self._euler_prev, self._has_prev = z((n, 3)), np.zeros(n, bool)
        self._iterations = np.ones(n, np.int64)
        self.rows = z((n, fk.N_OUT))
        self.diverged = np.zeros(n, bool)
        self.failures: dict[int, str] = {}
        self.gusts: list[VelocityField | None] = [gust] * n
        self._zero_wind = z((n, 3))
        self._split = fk.SplitMatrix(mat).arrays()  # for single aircraft and small batches
        self._all = np.ones(n, bool)
        self.reset()

    @classmethod
    def from_simulation(cls, sim, n: int) -> BatchedFlight:
        """N copies of a :class:`LinearAeroSimulation`'s aircraft (its model, not its state)."""
        b = sim._batch
        return cls(b.aircraft, b.trim, b._integ, b.model, n, b.dt, b.gravity,
                   b._initial_controls, b._initial_thrust, sim.gust)  # fmt: skip

    # ---- inputs ---------------------------------------------------------------------------------
    def _members(self, indices) -> np.ndarray:
        if indices is None:
            return np.arange(self.n)
        idx = np.asarray(indices)
        if idx.dtype == bool:
            if idx.shape != (self.n,):
                raise ValueError(f"a member mask must have shape ({self.n},), got {idx.shape}")
            return np.flatnonzero(idx)
        idx = np.atleast_1d(idx)
        if idx.ndim != 1 or not np.issubdtype(idx.dtype, np.integer):
            raise ValueError(f"members must be integer indices or a boolean mask, got {indices!r}")
        if idx.size and (idx.min() < 0 or idx.max() >= self.n):
            raise ValueError(f"member indices must lie in 0..{self.n - 1}, got {idx.tolist()}")
        return idx

    def _active(self, active) -> np.ndarray:
        if active is None:
            return ~self.diverged if self.diverged.any() else self._all
        a = np.asarray(active)
        if a.dtype != bool or a.shape != (self.n,):
            raise ValueError(f"active must be a boolean array of shape ({self.n},), got "
                             f"{a.dtype} {a.shape}")  # fmt: skip
        return a & ~self.diverged

    # ---- reset ----------------------------------------------------------------------------------
    def reset(
        self,
        members=None,
        roll=0.0,
        *,
        sideslip=0.0,
        rates=(0.0, 0.0, 0.0),
        gust=_KEEP,
        controls: dict | None = None,
        thrust: float | None = None,
        initial=None,
    ) -> BatchOutputs:
        """Restart ``members`` (indices, a boolean mask, or None: all) from the trim banked by
        ``roll`` with ``sideslip`` and body ``rates`` (scalars / a 3-vector, or one per member),
        as LinearAeroSimulation.reset; ``gust``: a field or None for all of them, or a list
        with one per member (default: keep each member's); ``initial``: a BeamState to start
        from instead of the trim shape (projected on the modes)."""
        idx = self._members(members)
        k = idx.size
        roll_k = np.broadcast_to(_member_values("roll", roll, k), (k,))
        side_k = np.broadcast_to(_member_values("sideslip", sideslip, k), (k,))
        r = np.asarray(rates, dtype=float)
        if r.shape == (3,):
            r = np.broadcast_to(r, (k, 3))
        if r.shape != (k, 3) or not np.all(np.isfinite(r)):
            raise ValueError(f"rates must be 3 finite values or one (p, q, r) per member "
                             f"({k}, 3), got shape {np.shape(rates)}")  # fmt: skip
        if gust is not _KEEP and isinstance(gust, (list, tuple)):
            if len(gust) != k:
                raise ValueError(f"gust list must have one field per reset member ({k}), "
                                 f"got {len(gust)}")  # fmt: skip
            fields = list(gust)
        else:
            fields = None if gust is _KEEP else [gust] * k
        ctrl = check_controls(controls, self._ctrl_index)
        thr = check_thrust(thrust)
        starts = [start_state(self.trim, initial, roll_k[j], side_k[j], r[j]) for j in range(k)]
        for j, i in enumerate(idx):
            if fields is not None:
                self.gusts[i] = fields[j]
            self._reset_member(i, starts[j], ctrl, thr)
        return self.outputs()

    def _reset_member(self, i: int, st, ctrl: dict, thr: float | None) -> None:
        fm, P, integ, m = self.model, self._P, self._integ, self.n_modes
        delta = {**self.trim.controls, **self._initial_controls, **ctrl}
        self.delta[i] = [delta.get(c, 0.0) for c in fm.controls]
        self.thrust[i] = (thr if thr is not None else self._initial_thrust
                          if self._initial_thrust is not None else self.trim.thrust)  # fmt: skip
        field = self.gusts[i]
        g0 = (gust_vector(field, fm.station_x, st.quat, st.position_g, 0.0) if field is not None
              else self._zero_gust[0])  # fmt: skip
        d_ctrl = self.delta[i] - self._trim_ctrl
        zero_rates = np.zeros(len(d_ctrl))
        w = np.zeros(self._w.shape[1])
        # steady aerodynamic state for the initial motion (structure at the trim shape)
        fk.aero_input(P, np.zeros(m), np.zeros(m), st.beta, d_ctrl, zero_rates, g0, w)
        x = fm.plant.steady_state(w) if np.any(w) else np.zeros(self._r)
        cx = fm.plant.C[:m] @ x
        integ.generalized_forces, integ.load_stiffness = fk.modal_loads(
            P, st.quat, cx, d_ctrl, zero_rates, self.thrust[i], g0
        )
        integ.initialize(st)
        fk.aero_input(P, integ.y, integ.u, st.beta, d_ctrl, zero_rates, g0, w)
        self.y[i], self.u[i], self.a[i] = integ.y, integ.u, integ.a
        self.quat[i], self.position[i], self.time[i] = st.quat, st.position_g, 0.0
        self.x[i], self._w[i] = x, w
        self._product(np.array([i]))
        self._iterations[i] = 1
        self._has_prev[i] = False
        self.diverged[i] = False
        self.failures.pop(int(i), None)
        self._outputs(np.array([i]))

    # ---- the step -------------------------------------------------------------------------------
    def step(
        self, controls: dict | None = None, thrust=None, active=None, outputs: bool = True
    ) -> BatchOutputs | None:
        """One Δt for the ``active`` members (boolean (N,), default: all not diverged);
        ``controls``: {name: rad, a scalar or one per member}; ``thrust``: N per propeller, a
        scalar or one per member (None: keep). Inputs are checked before anything changes.
        ``outputs`` False: return None (the rows are in :attr:`rows`)."""
        act = self._active(active)
        new = self.delta.copy()
        for name, value in (controls or {}).items():
            if name not in self._ctrl_index:
                raise ValueError(f"unknown control input {name!r}; the aircraft has "
                                 f"{list(self._ctrl_index)}")  # fmt: skip
            new[:, self._ctrl_index[name]] = _member_values(f"control input {name!r}", value,
                                                            self.n)  # fmt: skip
        thr = None if thrust is None else _member_values("thrust", thrust, self.n)
        if thr is not None:
            self.thrust[act] = thr if np.isscalar(thr) else thr[act]
        gusty = [i for i, g in enumerate(self.gusts) if g is not None and act[i]]
        if not gusty and self.n <= BLAS_BATCH:  # the whole step in one compiled call
            bad = fk.batch_calm_full(self._P, act, self._split, new, self._trim_ctrl, self.delta,
                                     self.y, self.u, self.a, self.quat, self.position, self.time,
                                     self.x, self.cx, self._force, self._d_ctrl, self._rates,
                                     self.thrust, self._zero_gust, self._w, self._iterations,
                                     self._zero_wind, self._euler_prev, self._has_prev,
                                     self.rows)  # fmt: skip
            if bad:
                failed = act & (self._iterations < 0)
                for i in np.flatnonzero(act & ~failed & ~np.isfinite(self.rows).all(axis=1)):
                    self._fail(i, f"non-finite flight outputs at t = {self.time[i]:.6g}")
                for i in np.flatnonzero(failed):
                    self._fail(i, f"modal Newmark step did not converge at t = "
                                  f"{self.time[i] + self.dt:.6g}")  # fmt: skip
            return self.outputs() if outputs else None
        fk.set_controls(self.dt, act, new, self._trim_ctrl, self.delta, self._d_ctrl, self._rates)
        d_ctrl = self._d_ctrl
        if not gusty:
            with limit():  # numba threads as flexgym.threads sets them
                fk.batch_calm_step_parallel(
                    self._P, act, self.y, self.u, self.a, self.quat, self.position, self.cx,
                    d_ctrl, self._rates, self.thrust, self._zero_gust, self._w, self._iterations,
                )  # fmt: skip
        else:
            self._gust_step(act, d_ctrl, gusty)
        failed = act & (self._iterations < 0)
        ok = act & ~failed
        self.time[ok] += self.dt
        idx = np.flatnonzero(ok)
        if idx.size:
            self._product(idx)
            self._outputs(idx)
            bad = idx[~np.all(np.isfinite(self.rows[idx]), axis=1)]
            for i in bad:
                self._fail(i, f"non-finite flight outputs at t = {self.time[i]:.6g}")
        for i in np.flatnonzero(failed):
            self._fail(i, f"modal Newmark step did not converge at t = "
                          f"{self.time[i] + self.dt:.6g}")  # fmt: skip
        return self.outputs() if outputs else None

    def _fail(self, i: int, message: str) -> None:
        self.diverged[i] = True
        self.failures[int(i)] = message

    def _gust_step(self, act, d_ctrl, gusty) -> None:
        """Steps 1-3 with each gusty member's field sampled at the predicted, the corrected and
        the final frame (flight_kernels docstring)."""
        P, n, fm = self._P, self.n, self.model
        t1 = self.time + self.dt
        q1, p1 = np.zeros((n, 4)), np.zeros((n, 3))
        fk.batch_predict(P, act, self.u, self.quat, self.position, q1, p1)

        def sample(quat, pos):
            g = np.zeros((n, self._n_gust))
            for i in gusty:
                g[i] = gust_vector(self.gusts[i], fm.station_x, quat[i], pos[i], t1[i])
            return g

        y1, u1, a1 = self.y.copy(), self.u.copy(), self.a.copy()
        qa, pa = self.quat.copy(), self.position.copy()
        it = self._iterations
        m = self.n_modes
        lus, pivs = np.empty((n, m, m)), np.empty((n, m), np.int64)  # the first pass's factors
        g = sample(q1, p1)
        fk.batch_pass(P, act, False, self.y, self.u, self.a, self.quat, self.position, q1, self.cx,
                      d_ctrl, self._rates, self.thrust, g, y1, u1, a1, qa, pa, it, lus,
                      pivs)  # fmt: skip
        second = act & (it >= 0)
        g = sample(qa, pa)
        fk.batch_pass(P, second, True, self.y, self.u, self.a, self.quat, self.position, qa.copy(),
                      self.cx, d_ctrl, self._rates, self.thrust, g, y1, u1, a1, qa, pa,
                      it, lus, pivs)  # fmt: skip
        done = second & (it >= 0)
        for arr, new in ((self.y, y1), (self.u, u1), (self.a, a1), (self.quat, qa),
                         (self.position, pa)):  # fmt: skip
            arr[done] = new[done]
        g = sample(self.quat, self.position)
        fk.batch_inputs(P, done, self.y, self.u, d_ctrl, self._rates, g, self._w)

    def _product(self, idx: np.ndarray) -> None:
        """[x; F; C_m x] <- M [x; w] for the members ``idx`` (one product for the batch)."""
        r, m = self._r, self.n_modes
        if idx.size <= BLAS_BATCH:
            out = np.empty((idx.size, r + 3 + m))
            xs, ws = self.x[idx], self._w[idx]
            fk.product_rows(self._split, xs, ws, out)
        else:
            v = np.hstack([self.x[idx], self._w[idx]])
            with limit():  # BLAS threads as flexgym.threads sets them
                out = (self._csr @ v.T).T if self._csr is not None else v @ self._mat.T
        self.x[idx] = out[:, :r]
        self._force[idx] = out[:, r : r + 3]
        self.cx[idx] = out[:, r + 3 :]

    def _outputs(self, idx: np.ndarray) -> None:
        mask = np.zeros(self.n, bool)
        mask[idx] = True
        wind = np.zeros((self.n, 3))
        for i in idx:
            if self.gusts[i] is not None:
                wind[i] = self.gusts[i](self.position[i][None], self.time[i])[0]
        fk.batch_outputs(self._P, mask, self.y, self.u, self.a, self.quat, self.position,
                         self.time, self._force, wind, self._euler_prev, self._has_prev,
                         self._iterations, self.rows)  # fmt: skip

    def outputs(self) -> BatchOutputs:
        return BatchOutputs(self.rows.copy(), self.diverged.copy())

    # ---- one member as a frame object (the integrator interface's ``frame``) ------------------
    def frame(self, i: int) -> SimpleNamespace:
        return SimpleNamespace(
            beta=self._P.phi_r @ self.u[i],
            quat=self.quat[i].copy(),
            position_g=self.position[i].copy(),
            time=float(self.time[i]),
        )

    def controls(self, i: int) -> dict[str, float]:
        return {c: float(v) for c, v in zip(self.model.controls, self.delta[i])}


class MemberFlight:
    """One member of a :class:`BatchedFlight` behind the single flight's interface (``reset``,
    ``step``, ``outputs``, ``controls``, ``thrust``, ``u_ext``, ``integrator``; FlightOutputs).
    ``step`` advances this member alone; batch steps advance it with the others."""

    def __init__(self, batch: BatchedFlight, index: int) -> None:
        self._batch, self._i = batch, int(index)
        self.aircraft, self.trim, self.model = batch.aircraft, batch.trim, batch.model
        self.dt, self.gravity = batch.dt, batch.gravity

    @property
    def gust(self) -> VelocityField | None:
        return self._batch.gusts[self._i]

    @gust.setter
    def gust(self, value: VelocityField | None) -> None:
        self._batch.gusts[self._i] = value

    @property
    def u_ext(self) -> VelocityField:
        return self.gust if self.gust is not None else _still_air

    @property
    def controls(self) -> dict[str, float]:
        return self._batch.controls(self._i)

    @property
    def thrust(self) -> float:
        return float(self._batch.thrust[self._i])

    @property
    def iterations(self) -> int:
        return int(self._batch.rows[self._i, 21])

    @property
    def integrator(self) -> ModalIntegrator:
        """The (shared) modal integrator, holding this member's modal state and frame."""
        b, i, integ = self._batch, self._i, self._batch._integ
        integ.y, integ.u, integ.a = b.y[i].copy(), b.u[i].copy(), b.a[i].copy()
        integ._state, integ._frame = None, b.frame(i)
        return integ

    def reset(
        self,
        initial=None,
        roll: float = 0.0,
        *,
        equilibrium: bool = False,
        sideslip: float = 0.0,
        rates=(0.0, 0.0, 0.0),
        gust: VelocityField | None | object = _KEEP,
        controls: dict | None = None,
        thrust: float | None = None,
    ) -> FlightOutputs:
        """As CoupledSimulation.reset; ``equilibrium`` is accepted and ignored (the elastic
        shape of the banked start differs from the trim's by O(1 − cos φ): the linear model
        starts from the trim shape), the aerodynamic state starts from its steady value."""
        self._batch.reset([self._i], roll, sideslip=sideslip, rates=rates,
                          gust=gust if gust is _KEEP else [gust], controls=controls,
                          thrust=thrust, initial=initial)  # fmt: skip
        return self.outputs()

    def step(self, controls: dict | None = None, thrust: float | None = None) -> FlightOutputs:
        """One monolithic Δt of this member: controls (rad, by name) and thrust (N) checked
        before stored; a failed step raises ConvergenceError and restarts the member."""
        b, i = self._batch, self._i
        ctrl = check_controls(controls, b._ctrl_index)
        thr = check_thrust(thrust)
        active = None
        if b.n > 1:
            active = np.zeros(b.n, bool)
            active[i] = True
        b.step(ctrl, thr, active, outputs=False)
        if b.diverged[i]:
            message = b.failures[i]
            b.reset([i])  # a failed step leaves a fresh start, not a frozen member
            raise ConvergenceError(message)
        return self.outputs()

    def outputs(self) -> FlightOutputs:
        return outputs_from_row(self._batch.rows[self._i])
