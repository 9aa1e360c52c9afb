"""Trim for steady, straight and level flight: angle of attack, elevator and thrust per propeller.

The deformed shape is part of the solution: every trim iterate is a static aeroelastic equilibrium
(the structure clamped at the reference node), and the trim residual is the clamp reaction, i.e.
the resultant force and moment of gravity, aerodynamics and thrust on the free aircraft. Level
flight: pitch θ = α, v_A = V (cos α, 0, sin α) in A (x forward, z down), g_A = C^{AG} g_G.
Unknowns x = (α, δe, T) drive (F_x, F_z, M_y) to zero by Newton's method with a finite-difference
Jacobian refreshed by Broyden updates; each iterate warm-starts from the previous shape.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flexgym.aero import UVLM, AeroResult
from flexgym.aeroelastic.static import solve_static_aeroelastic
from flexgym.constants import GRAVITY
from flexgym.coupling.aircraft import Aircraft, check_aircraft
from flexgym.rotations import euler_to_rotation
from flexgym.structure import BeamState, ConvergenceError, NodalLoads
from flexgym.threads import limited

#: the control input the trim solves for (every other control input stays at zero)
PITCH_CONTROL = "elevator"


class TrimError(RuntimeError):
    """No trim within the bounds (or no convergence); carries the last iterate and residual."""

    def __init__(self, message: str, x: np.ndarray, residual: np.ndarray, history: list) -> None:
        super().__init__(message)
        self.x, self.residual, self.history = x, residual, history


@dataclass
class TrimResult:
    """A level-flight trim: angle of attack ``alpha``, elevator, thrust, and the deformed shape."""

    alpha: float  # angle of attack, rad
    elevator: float  # rad
    thrust: float  # N per propeller
    state: BeamState  # trimmed deformed structure (in A), β = [v_A, 0]
    aero: AeroResult
    vertices: list[np.ndarray]
    residual: np.ndarray  # (F_x, F_z, M_y) at the solution
    iterations: int
    speed: float  # m/s
    rho: float  # air density, kg/m³
    history: list = field(default_factory=list)
    control_names: tuple[str, ...] = ()  # every control input of the aircraft
    #: length (m) of the finite wake the trim was solved with; None: the semi-infinite wake
    wake_length: float | None = None

    @property
    def controls(self) -> dict[str, float]:
        """Every control input of the aircraft at its trim value (all zero but the elevator)."""
        return {**dict.fromkeys(self.control_names, 0.0), PITCH_CONTROL: self.elevator}

    def tip_deflection(self, aircraft: Aircraft) -> float:
        """Vertical tip deflection of the right wing, positive up (−z_A), in m."""
        tip = aircraft.right_wing[-1]
        return float(-(self.state.pos[tip, 2] - aircraft.model.nodes0[tip, 2]))


def thrust_loads(aircraft: Aircraft, thrust: float) -> NodalLoads:
    """Propeller thrust: follower forces along the local x of the thrust nodes."""
    loads = NodalLoads(aircraft.model.n_nodes)
    for n in aircraft.thrust_nodes:
        loads.follower_force[n] = [thrust, 0.0, 0.0]
    return loads


def level_flight_kinematics(alpha: float, speed: float, g: float):
    v_a = speed * np.array([np.cos(alpha), 0.0, np.sin(alpha)])
    g_a = g * np.array([-np.sin(alpha), 0.0, np.cos(alpha)])
    return v_a, g_a


@limited
def trim_level_flight(
    aircraft: Aircraft,
    speed: float,
    rho: float,
    g: float = GRAVITY,
    x0: tuple[float, float, float] = (np.deg2rad(4.0), 0.0, 2.5),
    bounds: tuple[tuple[float, float], ...] = (
        (np.deg2rad(-5.0), np.deg2rad(15.0)),
        (np.deg2rad(-25.0), np.deg2rad(25.0)),
        (0.0, 60.0),
    ),
    tol: float = 1e-4,
    max_iterations: int = 25,
    uvlm: UVLM | None = None,
) -> TrimResult:
    """Trim ``aircraft`` for level flight at ``speed`` (m/s) in air of density ``rho`` (kg/m³).

    Unknowns: angle of attack, the ``"elevator"`` control input and the thrust per propeller
    (see the module docstring). Converged when |F_x|, |F_z| < tol · W and |M_y| < tol · W · c.
    Raises :class:`TrimError` when an iterate leaves ``bounds`` twice in a row or the Newton
    iteration does not converge. ``uvlm``: the solver of the steady aerodynamics (default: the
    semi-infinite wake); with a finite wake (``UVLM(wake_end="finite", dt=...)``) the trim is
    in equilibrium with that wake, whose length it records (``TrimResult.wake_length``).
    """
    check_aircraft(aircraft)
    if PITCH_CONTROL not in aircraft.aero_map.controls:
        raise ValueError(f"the trim needs a control input {PITCH_CONTROL!r}; the aircraft has "
                         f"{aircraft.aero_map.controls}")  # fmt: skip
    model, amap = aircraft.model, aircraft.aero_map
    uv = uvlm if uvlm is not None else UVLM(amap.surfaces, rho=rho)
    # the steady horseshoe of a finite wake: wake_panels rows of V dt (the TE sees the free stream)
    wake_length = uv.wake_panels * uv.dt * speed if uv.finite_wake and uv.dt else None
    weight = model.total_mass() * g
    scale = np.array([weight, weight, weight * 1.0])
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    state = BeamState.undeformed(model.nodes0)

    def evaluate(x: np.ndarray, init: BeamState):
        v_a, g_a = level_flight_kinematics(x[0], speed, g)
        res = solve_static_aeroelastic(
            model, amap, uv, -v_a, controls={PITCH_CONTROL: x[1]},
            other_loads=thrust_loads(aircraft, x[2]), gravity_a=g_a, initial=init,
        )  # fmt: skip
        r = res.reaction[[0, 2, 4]] / scale
        return r, res

    x = np.array(x0, dtype=float)
    history: list = []
    r, res = evaluate(x, state)
    steps = np.array([1e-3, 1e-3, 0.05])
    jac = np.empty((3, 3))
    for k in range(3):
        xp = x.copy()
        xp[k] += steps[k]
        jac[:, k] = (evaluate(xp, res.state)[0] - r) / steps[k]
    outside = 0
    for it in range(1, max_iterations + 1):
        history.append((x.copy(), r.copy()))
        if np.all(np.abs(r) < tol):
            v_a, _ = level_flight_kinematics(x[0], speed, g)
            res.state.beta = np.r_[v_a, 0.0, 0.0, 0.0]
            # plain floats, as a trim loaded from the cache has them
            return TrimResult(float(x[0]), float(x[1]), float(x[2]), res.state, res.aero,
                              res.vertices, r * scale, it, speed, rho, history,
                              tuple(amap.controls), wake_length)  # fmt: skip
        try:
            dx = np.linalg.solve(jac, -r)
        except np.linalg.LinAlgError as exc:
            raise TrimError("singular trim Jacobian", x, r * scale, history) from exc
        x_new = x + dx
        if np.any(x_new < lo) or np.any(x_new > hi):
            outside += 1
            if outside >= 2:
                raise TrimError(
                    f"no trim within bounds: iterate (alpha {np.rad2deg(x_new[0]):.2f} deg, "
                    f"elevator {np.rad2deg(x_new[1]):.2f} deg, thrust {x_new[2]:.2f} N) is outside",
                    x_new, r * scale, history,
                )  # fmt: skip
            x_new = np.clip(x_new, lo, hi)
        else:
            outside = 0
        try:
            r_new, res = evaluate(x_new, res.state)
        except ConvergenceError as exc:
            raise TrimError(f"static aeroelastic solution failed: {exc}", x_new, r * scale,
                            history) from exc  # fmt: skip
        # Broyden's rank-one update of the Jacobian
        s, yv = x_new - x, r_new - r
        if float(s @ s) > 0:
            jac += np.outer(yv - jac @ s, s) / float(s @ s)
        x, r = x_new, r_new
    raise TrimError(f"trim did not converge in {max_iterations} iterations", x, r * scale, history)


def steady_uvlm(aircraft: Aircraft, trim: TrimResult) -> UVLM:
    """A UVLM whose steady solution has the trim's wake (semi-infinite, or finite of
    ``trim.wake_length``: one row of that length, the same horseshoe)."""
    if trim.wake_length is None:
        return UVLM(aircraft.aero_map.surfaces, rho=trim.rho)
    return UVLM(aircraft.aero_map.surfaces, rho=trim.rho, wake_panels=1, wake_end="finite",
                dt=trim.wake_length / trim.speed)  # fmt: skip


def check_trim_wake(trim: TrimResult, wake_end: str, wake_panels: int, dt: float) -> None:
    """Raise ValueError unless ``trim`` was solved with the wake a flight or a linearization
    uses (``wake_end``, ``wake_panels`` rows of V dt): otherwise the trim is no equilibrium."""
    want = wake_panels * dt * trim.speed if wake_end == "finite" else None
    have = trim.wake_length
    if (want is None) != (have is None) or (want is not None and abs(want - have) > 1e-9 * want):
        raise ValueError(f"the trim was solved with a {_wake_name(have)} wake, the simulation uses "
                         f"a {_wake_name(want)} one: trim with the same wake (trim_level_flight's "
                         "uvlm)")  # fmt: skip


def _wake_name(length: float | None) -> str:
    return "semi-infinite" if length is None else f"finite ({length:g} m)"


@limited
def perturbed_equilibrium(
    aircraft: Aircraft, trim: TrimResult, roll: float, g: float = GRAVITY
) -> BeamState:
    """Static equilibrium of the trimmed aircraft banked by ``roll`` (paper Sec. IV.B.2).

    Same free stream, controls and thrust as the trim; only gravity turns with the bank angle,
    so the wings re-deform for the new load before the open-loop response starts. The aircraft
    is free (inertia relief): the side force of the banked weight accelerates it as a whole, and
    the shape is in equilibrium with that acceleration, so the release causes no spurious shock.
    """
    v_a, _ = level_flight_kinematics(trim.alpha, trim.speed, g)
    c_ga = euler_to_rotation(np.array([roll, trim.alpha, 0.0]))
    g_a = c_ga.T @ np.array([0.0, 0.0, g])
    uv = steady_uvlm(aircraft, trim)
    res = solve_static_aeroelastic(
        aircraft.model, aircraft.aero_map, uv, -v_a, controls=trim.controls,
        other_loads=thrust_loads(aircraft, trim.thrust), gravity_a=g_a, initial=trim.state,
        inertia_relief=True,
    )  # fmt: skip
    st = res.state
    st.beta = np.r_[v_a, 0.0, 0.0, 0.0]
    return st
