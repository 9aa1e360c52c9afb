"""Coupled nonlinear aeroelastic flight dynamics: free-flying structure + UVLM, time marching.

The UVLM works in the inertial frame G (air at rest apart from gusts; the aircraft flies through
it, so the wake stays where it was shed, panel length V Δt). Each time step is strongly coupled:

1. the structure (any fidelity: nonlinear beam, modal, mean axes — the same integrator
   interface) advances from t_n with the current guess of the aerodynamic vertex forces (held in
   G and mapped onto the nodes with the *current* geometry at every Newton iterate);
2. the UVLM steps to t_{n+1} on the new lattice (positions and velocities from the structure);
3. steps 1-2 are repeated from the same t_n (both solvers restored) with updated forces until
   the vertex forces change by less than ``coupling_tol`` relative (or
   ``max_coupling_iterations`` is reached; 1 gives a staggered, loosely-coupled scheme).

The update (``coupling``): ``"quasi-newton"`` (default) is IQN-ILS with the secant pairs of
the last ``coupling_reuse`` steps (:mod:`flexgym.aeroelastic.interface_qn`); ``"fixed-point"``
is the plain block Gauss-Seidel iteration, forces under-relaxed by ``relaxation``. Both stop
on the same test and converge to the same solution; under a new aileron command every step the
quasi-Newton update needs 2.9 passes instead of 4.0 and, with the modal structure, leaves 6.6
times less coupling error at the same tolerance (docs/hale.md §3.1).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from flexgym.aero import UVLM, AeroResult
from flexgym.aeroelastic.flight_io import (
    air_data,
    check_controls,
    check_thrust,
    march,
    root_element,
    start_state,
    trim_controls,
    wrap_near,
)
from flexgym.aeroelastic.interface_qn import InterfaceQuasiNewton
from flexgym.aeroelastic.static import combine_loads
from flexgym.aeroelastic.trim import (
    TrimResult,
    check_trim_wake,
    perturbed_equilibrium,
    thrust_loads,
)
from flexgym.constants import GRAVITY
from flexgym.coupling.aircraft import Aircraft, check_aircraft
from flexgym.rotations import quaternion_to_euler
from flexgym.structure import BeamState, ConvergenceError, NewmarkIntegrator
from flexgym.structure.outputs import element_moment_at_node
from flexgym.threads import limited

VelocityField = Callable[[np.ndarray, float], np.ndarray]


def _flat(arrays: list[np.ndarray]) -> np.ndarray:
    return np.concatenate([a.ravel() for a in arrays])


def _unflat(x: np.ndarray, like: list[np.ndarray]) -> list[np.ndarray]:
    """``x`` (from :func:`_flat`) back into arrays shaped as ``like`` (views of ``x``)."""
    splits = np.cumsum([a.size for a in like])[:-1]
    return [p.reshape(a.shape) for p, a in zip(np.split(x, splits), like)]


def _newton_guess(integrator, modal_restart: bool = False) -> object | None:
    """What the structure integrator's ``step(guess=...)`` restarts Newton from (its solution
    of the pass just done), or None when it cannot restart; the modal integrator only with
    ``modal_restart`` (CoupledSimulation.restart_modal_newton)."""
    if isinstance(integrator, NewmarkIntegrator):
        return integrator.state
    if not modal_restart:
        return None
    guess = getattr(integrator, "newton_guess", None)
    return guess() if guess is not None else None


def _still_air(points: np.ndarray, t: float) -> np.ndarray:
    return np.zeros_like(points)


@dataclass
class FlightOutputs:
    """Outputs of one instant (SI, radians).

    * ``euler``: roll φ, pitch θ, yaw ψ (3-2-1) of A in G, continuous in time (no 2π jumps);
    * ``rates``: body rates p, q, r in A;
    * ``alpha``, ``sideslip``: angle of attack α and sideslip angle β of the air velocity at the
      origin of A (``beta``: the old name of ``sideslip``, deprecated);
    * ``tip_deflection``: (right, left) −Δz_A of the wing-tip nodes from the undeformed shape
      (positive up); ``tip_acceleration``: their −z̈_A relative to A (positive up);
    * ``root_bending``: (right, left) flap bending moment of the wing section at the root node
      (element moment extrapolated to the root), positive when the wing tip is bent up (N m);
      ``root_moment``: the full right-root section moment (M_x, M_y, M_z) in its B frame;
    * ``load_factor``: n_z = −(aerodynamic + thrust force)·z_A / (m g), 1 in level flight
      (cos α: lift balances the weight's z_A component), what a z_A accelerometer reads;
    * ``coupling_converged``: the aero-structure iteration met ``coupling_tol`` this step.
    """

    time: float
    position_g: np.ndarray
    euler: np.ndarray  # roll φ, pitch θ, yaw ψ
    rates: np.ndarray  # p, q, r
    airspeed: float
    alpha: float
    sideslip: float
    tip_deflection: np.ndarray  # (right, left)
    root_moment: np.ndarray  # section moment at the right wing root, B frame
    aero_force_a: np.ndarray
    iterations: int = 0
    root_bending: np.ndarray = field(default_factory=lambda: np.zeros(2))  # (right, left)
    tip_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(2))  # (right, left)
    load_factor: float = 1.0
    coupling_converged: bool = True

    @property
    def beta(self) -> float:
        """Deprecated: the sideslip angle, now ``sideslip`` (β is the frame velocity elsewhere)."""
        warnings.warn("FlightOutputs.beta is renamed FlightOutputs.sideslip", DeprecationWarning,
                      stacklevel=2)  # fmt: skip
        return self.sideslip

    def as_row(self) -> np.ndarray:
        return np.r_[self.time, self.position_g, self.euler, self.rates, self.airspeed,
                     self.alpha, self.sideslip, self.tip_deflection, self.root_moment,
                     self.aero_force_a, self.iterations, self.root_bending,
                     self.tip_acceleration, self.load_factor,
                     float(self.coupling_converged)]  # fmt: skip


OUTPUT_COLUMNS = (
    "t x_g y_g z_g roll pitch yaw p q r airspeed alpha sideslip tip_right tip_left "
    "root_mx root_my root_mz fx_a fy_a fz_a coupling_iterations root_bending_right "
    "root_bending_left tip_acc_right tip_acc_left load_factor coupling_converged"
).split()

COUPLING_SCHEMES = ("quasi-newton", "fixed-point")

_KEEP = object()  # reset(): keep the disturbance given at construction


@dataclass
class CoupledSimulation:
    """A free-flying aircraft with UVLM aerodynamics (see module docstring).

    ``aircraft``: any :class:`flexgym.coupling.Aircraft` (e.g. the HALE of
    :func:`flexgym.aircraft.hale.build_hale`). ``integrator``: a structure integrator with
    ``initialize/step/checkpoint/restore`` and a ``loads`` attribute (NewmarkIntegrator or
    ModalIntegrator); by default the nonlinear beam.
    """

    aircraft: Aircraft
    trim: TrimResult
    dt: float = 0.05
    integrator: object | None = None
    gust: VelocityField | None = None
    wake_panels: int = 20  # V Δt = 1.5 m at 30 m/s, 0.05 s: 30 chords, the tail is at 10
    free_wake: bool = False
    max_coupling_iterations: int = 4
    coupling_tol: float = 1e-3
    relaxation: float = 1.0
    coupling: str = "quasi-newton"
    coupling_reuse: int = 8
    #: coupling passes reuse the velocity of the wake shed before t_n (UVLM.step reuse_wake),
    #: evaluated at the first pass's points: opt-in, since it is not exact (the lattice moves
    #: between passes) and its error is not small where the coupling is stiff: over the first
    #: second of the σ = 1.5 HALE roll (validation/hale_roll.py) it moves the tip accelerations
    #: by 5.7e-4 of their scale with the nonlinear beam and by 0.17 with the mean-axes structure,
    #: whose coupling pass counts change in a third of the steps (docs/hale.md §3.2)
    reuse_wake_velocity: bool = False
    #: the modal structure's Newton restarted from the previous coupling pass's solution:
    #: opt-in, since it converges to another iterate within the Newton tolerance, which moved
    #: the committed modal validation trajectories' tip accelerations by 1.2e-5 of their scale
    #: (the replay tests hold them to 1e-5); about 12 % fewer structure iterations per pass
    restart_modal_newton: bool = False
    gravity: float = GRAVITY
    controls: dict = field(default_factory=dict)
    thrust: float | None = None
    #: how the wake ends (flexgym.aero.uvlm.WAKE_ENDS); a finite one needs a trim with it
    wake_end: str = "semi-infinite"

    def __post_init__(self) -> None:
        check_aircraft(self.aircraft)
        if self.coupling not in COUPLING_SCHEMES:
            raise ValueError(f"coupling must be one of {COUPLING_SCHEMES}, got {self.coupling!r}")
        if not (isinstance(self.coupling_reuse, (int, np.integer)) and self.coupling_reuse >= 0):
            raise ValueError(f"coupling_reuse must be an integer >= 0, got {self.coupling_reuse!r}")
        if not (np.isfinite(self.relaxation) and 0.0 < self.relaxation < 2.0):
            raise ValueError(f"relaxation must be in (0, 2), got {self.relaxation!r}")
        self._qn = (
            InterfaceQuasiNewton(self.coupling_reuse, self.relaxation)
            if self.coupling == "quasi-newton"
            else None
        )
        model = self.aircraft.model
        if self.integrator is None:
            self.integrator = NewmarkIntegrator(model, self.dt, free_flying=True)
        self.integrator.loads = self._loads
        self.integrator.gravity_g = np.array([0.0, 0.0, self.gravity])
        self.u_ext = self.gust if self.gust is not None else _still_air
        self.uvlm = UVLM(self.aircraft.aero_map.surfaces, rho=self.trim.rho,
                         wake_panels=self.wake_panels, free_wake=self.free_wake,
                         wake_end=self.wake_end)  # fmt: skip
        check_trim_wake(self.trim, self.wake_end, self.wake_panels, self.dt)
        self._initial_controls = self._checked_controls(self.controls)
        self._initial_thrust = self._checked_thrust(self.thrust)
        self._trim_controls = trim_controls(self.trim, self.aircraft.aero_map.controls)
        self.controls = {**self._trim_controls, **self._initial_controls}
        self.thrust = self.trim.thrust if self._initial_thrust is None else self._initial_thrust
        self._forces_g: list[np.ndarray] | None = None
        self._thrust_cache: tuple | None = None
        self._root_elements = [root_element(self.aircraft, w) for w in ("right_wing", "left_wing")]
        self._euler_prev: np.ndarray | None = None
        self.converged = True
        self.coupling_fallbacks = 0  # quasi-Newton guesses the structure could not take

    # ---- geometry in G -----------------------------------------------------------------------
    def _lattice_g(self, st: BeamState):
        amap = self.aircraft.aero_map
        x_a = amap.vertices(st, self.controls)
        v_rel = amap.vertex_velocities(st, x_a)
        c = st.c_ga
        v, w = st.beta[:3], st.beta[3:]
        x_g = [st.position_g + x @ c.T for x in x_a]
        v_g = [(v + np.cross(w, x) + vr) @ c.T for x, vr in zip(x_a, v_rel)]
        return x_a, x_g, v_g

    def _loads(self, t: float, st: BeamState):
        c_ag = st.c_ga.T
        x_a = self.aircraft.aero_map.vertices(st, self.controls)
        f_a = [f @ c_ag.T for f in self._forces_g]
        aero = self.aircraft.aero_map.nodal_loads(st, x_a, f_a)
        return combine_loads(st.pos.shape[0], aero, self._thrust_loads())

    def _thrust_loads(self):
        """The thrust's nodal loads, rebuilt only when the thrust changes (they are asked for at
        every Newton iterate of the structure)."""
        if self._thrust_cache is None or self._thrust_cache[0] != self.thrust:
            self._thrust_cache = (self.thrust, thrust_loads(self.aircraft, self.thrust))
        return self._thrust_cache[1]

    # ---- inputs ------------------------------------------------------------------------------
    def _checked_controls(self, controls: dict | None) -> dict[str, float]:
        return check_controls(controls, self.aircraft.aero_map.controls)

    _checked_thrust = staticmethod(check_thrust)

    # ---- start -------------------------------------------------------------------------------
    def reset(
        self,
        initial: BeamState | None = None,
        roll: float = 0.0,
        *,
        equilibrium: bool = False,
        sideslip: float = 0.0,
        rates: np.ndarray | tuple = (0.0, 0.0, 0.0),
        gust: VelocityField | None | object = _KEEP,
        controls: dict | None = None,
        thrust: float | None = None,
    ) -> FlightOutputs:
        """Start a new flight from the trim: everything of the previous one is forgotten.

        The structure starts from the trimmed shape (or ``initial``) at pitch α_trim, banked by
        ``roll`` (rad), with the air velocity turned by ``sideslip`` (rad) and body ``rates``
        (p, q, r). ``equilibrium=True`` re-solves the static shape for the banked gravity first
        (the paper's start, Sec. IV.B.2; one static aeroelastic solve). Controls and thrust go
        back to the trim values (overridden by ``controls`` / ``thrust``); ``gust`` replaces the
        disturbance (a velocity field or None for still air; default: the one given at
        construction). The UVLM restarts from the steady solution on the new lattice.
        """
        ctrl = self._checked_controls(controls)
        thr = self._checked_thrust(thrust)
        if initial is None and equilibrium and roll:
            initial = perturbed_equilibrium(self.aircraft, self.trim, roll, self.gravity)
        st = start_state(self.trim, initial, roll, sideslip, rates)  # checks them before use
        self.controls = {**self._trim_controls, **self._initial_controls, **ctrl}
        self.thrust = (
            thr
            if thr is not None
            else (self._initial_thrust if self._initial_thrust is not None else self.trim.thrust)
        )
        if gust is not _KEEP:
            self.gust = gust
        self.u_ext = self.gust if self.gust is not None else _still_air
        _, x_g, v_g = self._lattice_g(st)
        res = self.uvlm.start(x_g, self.u_ext, self.dt, velocities=v_g, from_steady=True)
        self._forces_g = [f.copy() for f in res.forces.vertex]
        self.integrator.initialize(st)
        if self._qn is not None:
            self._qn.reset()  # the secant pairs describe the previous flight
        self.aero = res
        self.iterations = 0
        self.converged = True
        self._euler_prev = None
        return self.outputs()

    # ---- one step ----------------------------------------------------------------------------
    @limited  # one thread-limit entry for all passes (the quasi-Newton QRs included)
    def step(self, controls: dict | None = None, thrust: float | None = None) -> FlightOutputs:
        """Advance one Δt with ``controls`` (rad, by name; the others keep their values) and
        ``thrust`` (N per propeller); inputs are checked before anything is stored."""
        ctrl = self._checked_controls(controls)
        thr = self._checked_thrust(thrust)
        self.controls = {**self.controls, **ctrl}
        if thr is not None:
            self.thrust = thr
        integ, uv = self.integrator, self.uvlm
        cp = integ.checkpoint()
        snap = uv.checkpoint()
        guess = self._forces_g
        iterations = 0
        warm = None  # the last pass's structural solution, to restart Newton from
        qn = self._qn
        if qn is not None:
            qn.start_step()
        for _ in range(self.max_coupling_iterations):
            iterations += 1
            integ.restore(cp)
            self._forces_g = guess
            try:
                integ.step(guess=warm) if warm is not None else integ.step()
            except ConvergenceError:
                if qn is None or not qn.used_pairs:
                    raise
                # the quasi-Newton guess left the structure's Newton basin: forget the pairs
                # and take the plain update, as the fixed point would
                guess = _unflat(qn.plain_iterate(), guess)
                qn.reset()
                self.coupling_fallbacks += 1
                integ.restore(cp)
                self._forces_g = guess
                integ.step()
            st = integ.state
            warm = _newton_guess(integ, self.restart_modal_newton)
            uv.restore(snap)
            _, x_g, v_g = self._lattice_g(st)
            res = uv.step(x_g, self.u_ext, velocities=v_g, reuse_wake=self.reuse_wake_velocity)
            new = res.forces.vertex
            num = sum(float(np.abs(a - b).max()) for a, b in zip(new, guess))
            den = max(sum(float(np.abs(a).max()) for a in new), 1e-12)
            converged = num / den < self.coupling_tol
            if qn is not None:
                qn.observe(_flat(guess), _flat(new))
            if converged or iterations == self.max_coupling_iterations:
                break
            if qn is None:
                w = self.relaxation
                guess = [w * a + (1.0 - w) * b for a, b in zip(new, guess)]
            else:
                guess = _unflat(qn.next_iterate(), guess)
        if qn is not None:
            qn.end_step()
        self.converged = converged
        self._forces_g = [f.copy() for f in new]
        self.aero: AeroResult = res
        self.iterations = iterations
        return self.outputs()

    # ---- outputs -----------------------------------------------------------------------------
    def _root_bending(self, st: BeamState) -> tuple[np.ndarray, np.ndarray]:
        """Right-root section moment (B frame) and the (right, left) flap bending moments."""
        model = self.aircraft.model
        moments = [element_moment_at_node(model, st, e) for e in self._root_elements]
        # B: x_B outboard, y_B forward; the tip bent up is M_y < 0 on the right (z_B up) and
        # M_y > 0 on the left (x_B outboard to port makes z_B point down)
        return moments[0], np.array([-moments[0][1], moments[1][1]])

    def outputs(self) -> FlightOutputs:
        st = self.integrator.state
        model = self.aircraft.model
        c_ag = st.c_ga.T
        wind = self.u_ext(st.position_g[None], st.time)[0]
        speed, alpha, sideslip = air_data(st.beta[:3], c_ag, wind)
        tips = [self.aircraft.right_wing[-1], self.aircraft.left_wing[-1]]
        tip = -(st.pos[tips, 2] - model.nodes0[tips, 2])
        euler = quaternion_to_euler(st.quat)
        if self._euler_prev is not None:
            euler = wrap_near(euler, self._euler_prev)
        self._euler_prev = euler
        moment_right, bending = self._root_bending(st)
        f_aero = c_ag @ self.aero.total_force
        weight = model.total_mass() * self.gravity
        return FlightOutputs(
            time=st.time,
            position_g=st.position_g.copy(),
            euler=euler.copy(),
            rates=st.beta[3:].copy(),
            airspeed=speed,
            alpha=alpha,
            sideslip=sideslip,
            tip_deflection=tip,
            root_moment=moment_right,
            aero_force_a=f_aero,
            iterations=self.iterations,
            root_bending=bending,
            tip_acceleration=-st.acc[tips, 2].copy(),
            load_factor=float(-f_aero[2] / weight) if weight > 0 else 0.0,  # thrust is along x
            coupling_converged=bool(self.converged),
        )

    def run(self, duration: float, progress: bool = False, callback=None) -> np.ndarray:
        """March for ``duration`` seconds; returns the output rows (see OUTPUT_COLUMNS)."""
        return march(self, duration, progress, callback, desc="coupled")
