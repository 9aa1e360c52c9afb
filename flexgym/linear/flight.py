"""The paper's Eq. (14): linear aeroelastic part in modal space, nonlinear rigid body.

About a trim (a geometrically-nonlinear static equilibrium), the structure is the modal model
of Eq. (8) — free-free modes Φ, the tensors c_ilr, k_ilrs, quaternion and inertial position, so
the rigid-body motion (attitude, rates, gravity) stays fully nonlinear — and the aerodynamics is
the linear UVLM of Eq. (10) on the lattice frozen in the body frame A (or its balanced
truncation). The two are coupled monolithically in each time step: the aerodynamic forces are
linear in the modal state at t_{n+1}, so they enter the Newmark residual as constant load
stiffness and damping matrices plus a known force, and one compiled Newton solve gives the
coupled step (no partitioned iteration).

Aerodynamic inputs, w = [y; u; δβ; δδ; δ̇; g_z; g_y] (the plant's reduced input coordinates):

* δX = Φ_X y + J_δ δδ: vertex displacements from the modal coordinates y (Φ_X = J_q Φ_S, the
  exact lattice Jacobian of flexgym.linear.vertex_map) and from the control deflections;
* δV = Φ_X u + δv + ω × X0 + J_δ δ̇: vertex velocities relative to the air at rest in A (elastic
  rates, the rigid-body velocity change β − β_trim, control rates);
* gusts: the vertical and lateral components in A of the gust at each distinct chordwise
  station x of the aerodynamic points, sampled on the aircraft's x axis (spanwise-uniform
  gusts: 1-cos and frozen 1-D turbulence).

Outputs: the generalized forces Q = Φᵀ E (F0 + δF) on every mode (E: vertex forces to nodal
generalized forces by virtual work, J_qᵀ on the structure and the resultant force and moment on
the frame) and the total aerodynamic force. Loads of the trim that turn with the structure (the
trim's aerodynamic forces, gravity and thrust on the deformed shape) add their first-order load
stiffness, computed by central differences of the nonlinear load map along each mode.

Outputs of the flight (root moments, tip deflections) are the first-order expansions about the
trim of the nonlinear model's outputs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from flexgym.aero import UVLM
from flexgym.aero.linear import LinearUVLM
from flexgym.aero.reduced import ReductionError, UnstableSystemError, balance
from flexgym.aeroelastic.coupled import VelocityField
from flexgym.aeroelastic.flight_io import (
    march,
    root_element,
)
from flexgym.aeroelastic.trim import TrimResult, check_trim_wake, thrust_loads
from flexgym.constants import GRAVITY
from flexgym.coupling.aircraft import Aircraft
from flexgym.linear.batched_flight import BatchedFlight, MemberFlight
from flexgym.linear.vertex_map import vertex_jacobians
from flexgym.structure import BeamState, NodalLoads
from flexgym.structure.modal import ExternalForces, ModalIntegrator
from flexgym.structure.outputs import element_moment_at_node
from flexgym.threads import limited

AERO_MODELS = ("linear", "reduced")
#: reduced-frequency range the reduced model must reproduce, k = ω c / (2 V) <= 1
MAX_REDUCED_FREQUENCY = 1.0


class LinearizationError(ValueError):
    """The linear model cannot be built about this reference (not an equilibrium, bad order)."""


@dataclass
class AeroPlant:
    """Discrete-time aerodynamic system in the flight model's input/output coordinates.

    x⁺ = A x + B w,  z = C x + D w;  w and z as in the module docstring; ``names`` labels the
    input blocks (slices of w), z = [δQ (m); δF_total (3)].
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    blocks: dict[str, slice]
    kind: str
    hsv: np.ndarray | None = None

    @property
    def order(self) -> int:
        return self.A.shape[0]

    def steady_state(self, w: np.ndarray) -> np.ndarray:
        """The state that a constant input w holds: (I − A)⁻¹ B w."""
        if not hasattr(self, "_lu"):
            self._lu = sla.lu_factor(np.eye(self.order) - self.A)
        return sla.lu_solve(self._lu, self.B @ w)


#: chordwise bin of the gust stations (m): an eighth of the main-wing chord
GUST_STATION_SPACING = 0.125


def _gust_stations(lin: LinearUVLM) -> tuple[np.ndarray, np.ndarray]:
    """(n_points,) station index of every aerodynamic point and the stations' x (sorted): the
    points binned by x at GUST_STATION_SPACING (a gust of length L is then sampled with a
    relative position error below spacing / L)."""
    x = np.round(lin.points[:, 0] / GUST_STATION_SPACING) * GUST_STATION_SPACING
    xs, inv = np.unique(x, return_inverse=True)
    return inv, xs


@dataclass
class FlightModel:
    """Everything Eq. (14) precomputes about one trim (see :func:`build_flight_model`)."""

    plant: AeroPlant
    q_aero0: np.ndarray  # Φᵀ E F0 (m,)
    total_force0: np.ndarray  # (3,) trim aerodynamic force in A
    stiffness_aero: np.ndarray  # −∂(Φᵀ E(η) F0)/∂y (m, m)
    gravity0: np.ndarray  # (m, 3): Q_grav = gravity0 @ g_A at the trim shape
    gravity_stiffness: np.ndarray  # (m, m, 3): −∂Q_grav/∂y per component of g_A
    thrust0: np.ndarray  # (m,) per N of thrust per propeller
    thrust_stiffness: np.ndarray  # (m, m)
    control_forces: np.ndarray  # (m, n_c): the trim forces at the deflected flaps' vertices
    controls: tuple[str, ...]
    station_x: np.ndarray  # gust stations (x in A)
    beta0: np.ndarray  # trim β = [v_A; 0]
    tip_rows: np.ndarray  # (2, m): −z displacement of the right, left tip per mode
    tip0: np.ndarray  # (2,) trim tip deflection
    root0: np.ndarray  # (2, 3) trim root section moments (right, left)
    root_rows: np.ndarray  # (2, 3, m)
    mass: float
    extras: dict = field(default_factory=dict)


def save_flight_model(path, fm: FlightModel) -> None:
    """Write a FlightModel to ``path`` (npz); see :func:`load_flight_model`."""
    p = fm.plant
    arrays = {k: v for k, v in vars(fm).items() if isinstance(v, np.ndarray)}
    blocks = np.array([[b.start, b.stop] for b in p.blocks.values()])
    np.savez(path, **arrays, plant_A=p.A, plant_B=p.B, plant_C=p.C, plant_D=p.D,
             plant_blocks=blocks, plant_block_names=np.array(list(p.blocks)),
             plant_kind=np.array(p.kind), controls=np.array(fm.controls), mass=fm.mass)  # fmt: skip


def load_flight_model(path) -> FlightModel:
    with np.load(path) as d:
        blocks = {str(n): slice(int(a), int(b))
                  for n, (a, b) in zip(d["plant_block_names"], d["plant_blocks"])}  # fmt: skip
        plant = AeroPlant(d["plant_A"], d["plant_B"], d["plant_C"], d["plant_D"], blocks,
                          str(d["plant_kind"]))  # fmt: skip
        names = [
            f
            for f in FlightModel.__dataclass_fields__
            if f not in ("plant", "controls", "mass", "extras")
        ]
        arrays = {n: d[n].copy() for n in names}
        return FlightModel(plant=plant, controls=tuple(str(c) for c in d["controls"]),
                           mass=float(d["mass"]), **arrays)  # fmt: skip


def _generalized(ext: ExternalForces, phi: np.ndarray, st: BeamState, loads, g_a) -> np.ndarray:
    return phi.T @ ext(st, loads, g_a)


@limited
def build_flight_model(
    aircraft: Aircraft,
    trim: TrimResult,
    integrator: ModalIntegrator,
    dt: float,
    wake_panels: int,
    aero: str = "linear",
    order: int | None = None,
    gravity: float = GRAVITY,
    step: float = 1e-4,
    wake_end: str = "semi-infinite",
) -> FlightModel:
    """Linearize the aerodynamics and the trim loads about ``trim`` for Eq. (14); ``wake_end``:
    the wake's end (flexgym.aero.uvlm.WAKE_ENDS), the one the trim was solved with."""
    if aero not in AERO_MODELS:
        raise ValueError(f"aero must be one of {AERO_MODELS}, got {aero!r}")
    check_trim_wake(trim, wake_end, wake_panels, dt)
    amap, model, modal = aircraft.aero_map, aircraft.model, integrator.modal
    phi, ns, m = modal.phi, model.n_struct, modal.n_modes
    st0 = trim.state.copy()
    ctrl0 = trim.controls
    v0 = st0.beta[:3].copy()

    def free_stream(pts: np.ndarray, t: float) -> np.ndarray:
        return np.broadcast_to(-v0, pts.shape).copy()

    # the reference: the trimmed lattice at rest in A, air at −v_A, steady wake
    uv = UVLM(amap.surfaces, rho=trim.rho, wake_panels=wake_panels, wake_end=wake_end)
    x0 = amap.vertices(st0, ctrl0)
    res = uv.start(x0, free_stream, dt, from_steady=True)
    lin = LinearUVLM(uv, free_stream)
    lay = lin.layout
    f0 = np.concatenate([f.reshape(-1, 3) for f in res.forces.vertex])
    X0 = lin.lattice_vertices

    jac = vertex_jacobians(amap, model, st0, ctrl0)
    phi_x = jac.structure @ phi[:ns]  # (3 n_v, m)
    controls = tuple(amap.controls)
    j_ctrl = np.stack([jac.controls[c] for c in controls], axis=1)  # (3 n_v, n_c)
    inv, xs = _gust_stations(lin)
    n_st, n_c = xs.size, len(controls)

    # input directions T (n_u, n_w)
    sizes = {"y": m, "u": m, "beta": 6, "controls": n_c, "rates": n_c, "gust_z": n_st,
             "gust_y": n_st}  # fmt: skip
    blocks, k = {}, 0
    for name, n in sizes.items():
        blocks[name] = slice(k, k + n)
        k += n
    T = np.zeros((lay.n_u, k))
    dsp, vel = lay.displacement, lay.velocity
    T[dsp, blocks["y"]] = phi_x
    T[vel, blocks["u"]] = phi_x
    nv = lay.n_v
    for c in range(3):
        e = np.zeros(3)
        e[c] = 1.0
        T[vel.start + c : vel.stop : 3, blocks["beta"].start + c] = 1.0
        T[vel, blocks["beta"].start + 3 + c] = np.cross(e, X0).ravel()
    T[dsp, blocks["controls"]] = j_ctrl
    T[vel, blocks["rates"]] = j_ctrl
    g = lay.gust.start + 3 * np.arange(lin.points.shape[0])
    T[g + 2, blocks["gust_z"].start + inv] = 1.0
    T[g + 1, blocks["gust_y"].start + inv] = 1.0

    # outputs: generalized forces by virtual work, and the total force
    e_frame = np.zeros((6, 3 * nv))
    for c in range(3):
        e_frame[c, c::3] = 1.0
    rx = np.zeros((3, nv, 3))  # (X0 × f)_c = Σ_k ε_cjk X_j f_k
    rx[0, :, 1], rx[0, :, 2] = -X0[:, 2], X0[:, 1]
    rx[1, :, 0], rx[1, :, 2] = X0[:, 2], -X0[:, 0]
    rx[2, :, 0], rx[2, :, 1] = -X0[:, 1], X0[:, 0]
    e_frame[3:] = rx.reshape(3, -1)
    b = phi[:ns].T @ jac.structure.T + phi[ns:].T @ e_frame  # (m, 3 n_v)
    cy = np.vstack([b, e_frame[:3]])
    A_full = lin.A
    plant = AeroPlant(A_full, lin.B @ T, cy @ lin.C, cy @ lin.D @ T, blocks, "linear")
    if aero == "reduced":
        plant = _reduce(plant, lin, T, cy, trim.speed, order)

    # load stiffness of the trim loads on the deformed structure (central differences)
    ext = ExternalForces(model)
    f0_list = lin.vertex_forces(f0.ravel())
    zero = np.zeros(3)

    def loads_at(y_vec: np.ndarray):
        st = modal.equilibrium.copy()
        modal.nodal_state(y_vec, np.zeros(m), np.zeros(m), st)
        return st

    def q_aero(st, ctrl=ctrl0):
        la = amap.nodal_loads(st, amap.vertices(st, ctrl), f0_list)
        return _generalized(ext, phi, st, la, zero)

    def q_gravity(st):
        none = NodalLoads(model.n_nodes)
        return np.stack([_generalized(ext, phi, st, none, e) for e in np.eye(3)], 1)  # per m/s²

    def q_thrust(st):
        return _generalized(ext, phi, st, thrust_loads(aircraft, 1.0), zero)

    k_aero = np.zeros((m, m))
    k_grav = np.zeros((m, m, 3))
    k_thr = np.zeros((m, m))
    st_ref = loads_at(np.zeros(m))
    elastic = np.flatnonzero(np.abs(phi[:ns]).max(axis=0) > 0)
    for j in elastic:
        dy = np.zeros(m)
        dy[j] = step
        sp, sm = loads_at(dy), loads_at(-dy)
        k_aero[:, j] = -(q_aero(sp) - q_aero(sm)) / (2 * step)
        k_grav[:, j, :] = -(q_gravity(sp) - q_gravity(sm)) / (2 * step)
        k_thr[:, j] = -(q_thrust(sp) - q_thrust(sm)) / (2 * step)

    # a flap deflection moves the vertices where the trim forces act (their moment arms)
    k_ctrl = np.zeros((m, n_c))
    h = 1e-5
    for c, name in enumerate(controls):
        up = {**ctrl0, name: ctrl0.get(name, 0.0) + h}
        dn = {**ctrl0, name: ctrl0.get(name, 0.0) - h}
        k_ctrl[:, c] = (q_aero(st_ref, up) - q_aero(st_ref, dn)) / (2 * h)

    # outputs of the flight, first order about the trim
    fn = list(model.free_nodes)
    tips = [aircraft.right_wing[-1], aircraft.left_wing[-1]]
    tip_rows = np.stack([-phi[6 * fn.index(t) + 2, :] for t in tips])
    tip0 = -(st0.pos[tips, 2] - model.nodes0[tips, 2])
    roots = [root_element(aircraft, w) for w in ("right_wing", "left_wing")]
    root0 = np.stack([element_moment_at_node(model, st_ref, e) for e in roots])
    root_rows = np.zeros((2, 3, m))
    for j in elastic:
        dy = np.zeros(m)
        dy[j] = step
        sp, sm = loads_at(dy), loads_at(-dy)
        for w, e in enumerate(roots):
            root_rows[w, :, j] = (element_moment_at_node(model, sp, e)
                                  - element_moment_at_node(model, sm, e)) / (2 * step)  # fmt: skip
    return FlightModel(
        plant=plant, q_aero0=b @ f0.ravel(), total_force0=f0.sum(axis=0), stiffness_aero=k_aero,
        gravity0=q_gravity(st_ref), gravity_stiffness=k_grav, thrust0=q_thrust(st_ref),
        thrust_stiffness=k_thr, control_forces=k_ctrl, controls=controls, station_x=xs,
        beta0=st0.beta.copy(),
        tip_rows=tip_rows, tip0=tip0, root0=root0, root_rows=root_rows,
        mass=model.total_mass(), extras={"linear_uvlm_states": lay.n_x, "stations": n_st},
    )  # fmt: skip


def _reduce(
    full: AeroPlant,
    lin: LinearUVLM,
    T: np.ndarray,
    cy: np.ndarray,
    speed: float,
    order: int | None,
) -> AeroPlant:
    """Balanced truncation of the plant; default order: the smallest whose frequency response
    matches the full plant within 1 % (per output-input pair, relative to its peak) for reduced
    frequencies up to 1 (main-wing chord 1 m)."""
    # dense square-root balancing (SLICOT when slycot is installed, else scipy): the plant's
    # inputs span eight orders of magnitude, where the snapshot Gramians lose the 1 % accuracy
    try:
        import slycot  # noqa: F401

        method = "slycot"
    except ImportError:
        method = "scipy"
    bal = balance(full.A, full.B, full.C, full.D, lin.dt, method=method)
    n = bal.A.shape[0]
    if order is not None:
        if int(order) != order or not 1 <= order <= n:
            raise ReductionError(
                f"order must be an integer in 1..{n} (the state count), got {order}"
            )
        rom = bal.truncate(int(order))
    else:
        omega = np.linspace(0.0, 2.0 * speed * MAX_REDUCED_FREQUENCY / 1.0, 40)
        # the full plant's response on the bound unknowns (cheap: n_r, not n_x, unknowns)
        h_full = np.einsum("pk,wkm->wpm", cy, lin.frequency_response(omega, T))
        # each output-input pair relative to its own peak, floored at 1e-6 of the largest: pairs
        # that are zero by symmetry carry only round-off, which must not set the order
        scale = np.abs(h_full).max(axis=0)
        scale = np.maximum(scale, 1e-6 * scale.max())

        def good(r: int):
            try:
                cand = bal.truncate(r)
            except UnstableSystemError:
                return None
            h = _frequency_response(AeroPlant(cand.A, cand.B, cand.C, cand.D, {}, ""), omega,
                                    lin.dt)  # fmt: skip
            return cand if (np.abs(h - h_full) / scale).max() < 0.01 else None

        # the error falls with the order (Hankel singular values descend): bisect on it
        lo, hi = 1, n
        rom = good(hi)
        if rom is None:
            raise ReductionError("no reduced order reproduces the linear UVLM within 1 %")
        while hi - lo > 1:
            mid = (lo + hi) // 2
            cand = good(mid)
            if cand is not None:
                hi, rom = mid, cand
            else:
                lo = mid
    return AeroPlant(rom.A, rom.B, rom.C, rom.D, full.blocks, "reduced", getattr(rom, "hsv", None))


def _frequency_response(p: AeroPlant, omega: np.ndarray, dt: float) -> np.ndarray:
    n = p.order
    out = []
    for w in omega:
        z = np.exp(1j * w * dt)
        out.append(p.C @ np.linalg.solve(z * np.eye(n) - p.A, p.B) + p.D)
    return np.array(out)


class LinearAeroSimulation(MemberFlight):
    """Eq. (14) flight behind the interface of :class:`~flexgym.aeroelastic.coupled.
    CoupledSimulation` (``reset``, ``step``, ``outputs``, ``run``; FlightOutputs).

    The step is the compiled one of :mod:`flexgym.linear.flight_kernels`: this flight is
    the batch of one of :class:`~flexgym.linear.batched_flight.BatchedFlight` (the same
    code flies N aircraft at once)."""

    def __init__(
        self,
        aircraft: Aircraft,
        trim: TrimResult,
        integrator: ModalIntegrator,
        dt: float = 0.05,
        aero: str = "linear",
        order: int | None = None,
        gust: VelocityField | None = None,
        wake_panels: int = 20,
        gravity: float = GRAVITY,
        controls: dict | None = None,
        thrust: float | None = None,
        model: FlightModel | None = None,
        wake_end: str = "semi-infinite",
    ) -> None:
        if not isinstance(integrator, ModalIntegrator):
            raise ValueError("the linear aerodynamics needs a modal structure (modal, mean-axes "
                             "or rigid), not a nonlinear beam on a frozen lattice")  # fmt: skip
        self.aero = aero
        if model is None:
            model = build_flight_model(aircraft, trim, integrator, dt, wake_panels, aero, order,
                                       gravity, wake_end=wake_end)  # fmt: skip
        batch = BatchedFlight(aircraft, trim, integrator, model, 1, dt, gravity, controls, thrust,
                              gust)  # fmt: skip
        super().__init__(batch, 0)

    def run(self, duration: float, progress: bool = False, callback=None) -> np.ndarray:
        """March for ``duration`` seconds; output rows as CoupledSimulation.run."""
        return march(self, duration, progress, callback, desc=f"{self.aero} aero")
