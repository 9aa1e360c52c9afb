"""Monolithic linear aeroelastic flight-dynamics system about a trim (paper Eq. 12-13).

One sparse discrete-time descriptor system

    E z_{n+1} = A z_n + B u_n,        y_{n+1} = C z_{n+1} + D u_n,

assembled from three linearizations about the same reference (the trim):

* structure: the free-flying beam on its nodal DoF, M ẍ + C ẋ + K x = Q (Eq. 4 linearized in
  *all* its variables: the consistent tangents at the trim state with β̄ = [v̄_A; 0], so the
  gyroscopic and rigid-body terms and the trim loads' geometric stiffness are in C and K),
  x = [q; ν], ẋ = [q̇; β]; orientation by Euler angles Θ = (φ, θ, ψ) (Eq. 13) with
  Θ̇ = E(Θ̄) ω, which linearizes gravity, g_A = C^{AG}(Θ) g;
  discretized by the same damped Newmark scheme as the nonlinear integrator (γ = ½ + α,
  β_N = (1 + α)²/4), Θ by the trapezoidal rule (the quaternion's midpoint rate);
* aerodynamics: the linear UVLM (:class:`flexgym.aero.linear.LinearUVLM`) in the body frame A
  about the trim's steady solution (free stream −v̄_A, frozen wake geometry), kept in descriptor
  form with the bound circulation Γb as an algebraic unknown (Eq. 10):
  Γw^{n+1} = T Γw^n + P Γb^n,  Γb^{n+1} = Kw Γw^{n+1} + Ku u_a^{n+1};
* transfer: vertex displacements δX = J_q q + J_δ δ and velocities δV = J_q q̇ + δv + δω × X̄
  (:func:`flexgym.linear.vertex_map.vertex_jacobians`); vertex forces to generalized forces
  by the same map as the nonlinear coupling (force at the host node, moment (X − R_h) × F, the
  moment's work through T(Ψ_h)); its follower/geometric part — the moment arms moving with q
  and δ at the trim forces F̄, T(Ψ) turning with Ψ, the thrust following the propeller nodes —
  enters K and B.

The aerodynamic forces at t_{n+1} act on the structure at t_{n+1} (strong coupling, as the
nonlinear simulation converges its coupling iterations to). The input u_n is held over the step
t_n -> t_{n+1} (as ``CoupledSimulation.step(controls=...)``), so y_{n+1} is what that step
returns; z = 0, u = 0 is the trim. State z = [q (n_s); v = [q̇; β] (n_d); a = [q̈; β̇] (n_d);
Θ (3); Γw (n_w); Γb (n_r); Γb^{prev} (n_r)], n_d = n_s + 6.

Inputs (``INPUTS``): the aircraft's control inputs (rad, as ``AeroStructureMap.controls``),
thrust (N per propeller), and a gust uniform over the aircraft (m/s in G: ``gust_vertical``
positive *up*, i.e. along −z_G, and ``gust_lateral`` along +y_G). A travelling gust field
(e.g. :class:`~flexgym.aero.gusts.OneMinusCosineGust`) is sampled at the aerodynamic points
along the reference trajectory by :meth:`MonolithicSystem.gust_inputs` and enters through
``B_gust_points`` / ``D_gust_points``.

Outputs (``OUTPUTS``, perturbations about the trim, FlightOutputs' definitions and signs): body
rates p, q, r; Euler angles φ, θ, ψ; airspeed, α, β of the air at A's origin; load factor
−ΣF_z/(m g); wing-tip deflections (right, left, positive up); wing-root flap bending moments
(right, left, positive tip-up).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from flexgym.aero import UVLM
from flexgym.aero.linear import LinearUVLM
from flexgym.aeroelastic.static import combine_loads
from flexgym.aeroelastic.trim import check_trim_wake, thrust_loads
from flexgym.coupling.mapping import AeroStructureMap
from flexgym.linear.equilibration import equilibration
from flexgym.linear.vertex_map import vertex_jacobians
from flexgym.rotations import (
    euler_to_quaternion,
    euler_to_rotation,
    quaternion_step,
    quaternion_to_euler,
    skew,
    tangent_operator,
)
from flexgym.structure import NodalLoads
from flexgym.structure.assembly import Assembler
from flexgym.structure.dynamic import newmark_parameters
from flexgym.structure.linear import tangent_matrices
from flexgym.structure.model import BeamModel
from flexgym.structure.state import BeamState
from flexgym.threads import limited

__all__ = [
    "NotAnEquilibriumError",
    "SteadyStateError",
    "MonolithicSystem",
    "build_monolithic",
    "build_clamped_system",
    "OUTPUTS",
    "CLAMPED_OUTPUTS",
]

OUTPUTS = (
    "p", "q", "r", "roll", "pitch", "yaw", "airspeed", "alpha", "sideslip", "load_factor",
    "tip_right", "tip_left", "root_bending_right", "root_bending_left",
)  # fmt: skip
CLAMPED_OUTPUTS = ("tip_deflection", "tip_twist")


class SteadyStateError(ValueError):
    """The descriptor system has no steady state for a constant input (E − A singular)."""


class NotAnEquilibriumError(ValueError):
    """The linearization point is not an equilibrium: its residual exceeds the tolerance.

    ``part`` names the largest offender ("structure", "rigid force" or "rigid moment"),
    ``residual`` is the full residual vector and ``relative`` the scaled value tested."""

    def __init__(self, message: str, part: str, relative: float, residual: np.ndarray) -> None:
        super().__init__(message)
        self.part, self.relative, self.residual = part, relative, residual


@dataclass
class MonolithicSystem:
    """E z_{n+1} = A z_n + B u_n, y_{n+1} = C z_{n+1} + D u_n (scipy.sparse, see module)."""

    E: sp.csc_matrix
    A: sp.csc_matrix
    B: sp.csc_matrix
    C: sp.csr_matrix
    D: sp.csr_matrix
    dt: float
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    blocks: dict[str, slice]  # state partition: q, v, a, euler, wake, bound, bound_previous
    n_struct: int
    free_flying: bool
    B_gust_points: sp.csc_matrix | None = None  # (n_z, 3 n_p): gust (A comps) at aero points
    D_gust_points: sp.csr_matrix | None = None
    D_gust_origin: np.ndarray | None = None  # (n_y, 3): gust (A comps) at A's origin
    aero_points: np.ndarray | None = None  # (n_p, 3) in A at the reference
    c_ga: np.ndarray = field(default_factory=lambda: np.eye(3))  # reference C^{GA}
    velocity_g: np.ndarray = field(default_factory=lambda: np.zeros(3))  # reference v in G
    mirror: tuple | None = None  # (perm, sign) of the structural DoF under y -> −y
    info: dict = field(default_factory=dict)
    _lu: object = None

    @property
    def n_states(self) -> int:
        return self.E.shape[0]

    def _solve(self, rhs: np.ndarray) -> np.ndarray:
        """E^-1 rhs, by a sparse LU of the row- and column-equilibrated E."""
        if self._lu is None:
            r, c = equilibration(self.E)
            self._lu = (spla.splu((sp.diags(r) @ self.E @ sp.diags(c)).tocsc()), r, c)
        lu, r, c = self._lu
        return c * lu.solve(r * rhs) if rhs.ndim == 1 else c[:, None] * lu.solve(r[:, None] * rhs)

    def input_index(self, name: str) -> int:
        if name not in self.inputs:
            raise ValueError(f"unknown input {name!r}; the system has {self.inputs}")
        return self.inputs.index(name)

    def output_index(self, name: str) -> int:
        if name not in self.outputs:
            raise ValueError(f"unknown output {name!r}; the system has {self.outputs}")
        return self.outputs.index(name)

    def gust_inputs(self, gust, n_steps: int) -> np.ndarray:
        """Samples (n_steps, 3 n_p + 3) of a G-frame gust field for :meth:`simulate`.

        Step n (t_n -> t_{n+1}) takes the field at t_{n+1} at the aerodynamic points and at
        A's origin, carried along the reference trajectory x_G(t) = C^{GA} x_A + v_G t (A's
        origin starts at the origin of G, as ``CoupledSimulation.reset``), in A components.
        """
        if self.aero_points is None:
            raise ValueError("this system has no distributed gust input")
        pts0 = np.vstack([self.aero_points, np.zeros((1, 3))]) @ self.c_ga.T
        out = np.empty((n_steps, 3 * pts0.shape[0]))
        for n in range(n_steps):
            t = (n + 1) * self.dt
            u_g = np.asarray(gust(pts0 + self.velocity_g * t, t), dtype=float)
            out[n] = (u_g @ self.c_ga).ravel()  # G -> A components
        if not np.all(np.isfinite(out)):
            raise ValueError("the gust field returned non-finite velocities")
        return out

    def simulate(self, inputs: np.ndarray, gust_samples: np.ndarray | None = None) -> np.ndarray:
        """Outputs y_1..y_N (N, n_y) for inputs u_0..u_{N-1} (N, n_u) from the trim (z_0 = 0);
        ``gust_samples`` from :meth:`gust_inputs` add a distributed gust."""
        u = np.asarray(inputs, dtype=float)
        if u.ndim != 2 or u.shape[1] != len(self.inputs):
            raise ValueError(f"inputs must be (n_steps, {len(self.inputs)}), got {u.shape}")
        z = np.zeros(self.n_states)
        ys = np.empty((u.shape[0], len(self.outputs)))
        for n in range(u.shape[0]):
            rhs = self.A @ z + self.B @ u[n]
            y_extra = 0.0
            if gust_samples is not None:
                g = gust_samples[n]
                rhs = rhs + self.B_gust_points @ g[:-3]
                y_extra = self.D_gust_points @ g[:-3] + self.D_gust_origin @ g[-3:]
            z = self._solve(rhs)
            ys[n] = self.C @ z + self.D @ u[n] + y_extra
        return ys

    def dc_gain(self) -> np.ndarray:
        """Steady-state gain (n_y, n_u): y_∞ = (C (E − A)^-1 B + D) u for a constant input u.

        The heading ψ of a free-flying aircraft is a pure integrator (its column of E − A is
        zero, z = 1 exactly): it is left out of the steady problem, so its gain is 0 (a steady
        turn's heading rate shows in r). Raises :class:`SteadyStateError` if the rest is
        singular (no steady state, e.g. at a divergence speed)."""
        n = self.n_states
        keep = np.arange(n)
        if self.free_flying:
            keep = np.delete(keep, self.blocks["euler"].start + 2)
        lhs = (self.E - self.A).tocsc()[keep][:, keep].tocsc()
        try:
            sol = spla.splu(lhs).solve(self.B.toarray()[keep])
        except RuntimeError as exc:
            raise SteadyStateError(f"E − A is singular: no steady state ({exc})") from exc
        z = np.zeros((n, self.B.shape[1]))
        z[keep] = sol
        return self.C @ z + self.D.toarray()


# ---------------------------------------------------------------------------------- pieces
def _euler_kinematics(euler: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """dΘ/dt per unit body rate ω at Θ̄ (3x3), by central differences through the quaternion
    propagation the nonlinear integrator uses."""
    q0 = euler_to_quaternion(euler)
    out = np.empty((3, 3))
    for k in range(3):
        w = np.zeros(3)
        w[k] = h
        out[:, k] = (quaternion_to_euler(quaternion_step(q0, w, 1.0))
                     - quaternion_to_euler(quaternion_step(q0, -w, 1.0))) / (2 * h)  # fmt: skip
    return out


def _gravity_jacobian(euler: np.ndarray, g_g: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """d g_A / dΘ with g_A = C^{AG}(Θ) g_G (3x3, central differences, error O(h²))."""
    out = np.empty((3, 3))
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        out[:, k] = (euler_to_rotation(euler + e).T @ g_g
                     - euler_to_rotation(euler - e).T @ g_g) / (2 * h)  # fmt: skip
    return out


def _load_application(model: BeamModel, state: BeamState, with_rigid: bool):
    """(L_f, L_m): generalized forces per body-frame nodal force / moment (A components).

    As the beam's load kernel: a force on a free node works through δR, a moment through
    T(Ψ_h) (δθ_A = Tᵀ δΨ); the rigid rows take the resultant about A's origin."""
    nn, ns = model.n_nodes, model.n_struct
    n = model.n_dof if with_rigid else ns
    lf = sp.lil_matrix((n, 3 * nn))
    lm = sp.lil_matrix((n, 3 * nn))
    dof = model.node_dof
    free = set(model.free_nodes.tolist())
    for h in range(nn):
        c = slice(3 * h, 3 * h + 3)
        if h in free:
            d = int(dof[h])
            lf[d : d + 3, c] = np.eye(3)
            lm[d + 3 : d + 6, c] = tangent_operator(state.rot[h])
        if with_rigid:
            lf[ns : ns + 3, c] = np.eye(3)
            lf[ns + 3 : ns + 6, c] = skew(state.pos[h])
            lm[ns + 3 : ns + 6, c] = np.eye(3)
    return lf.tocsr(), lm.tocsr()


def _vertex_hosts(amap: AeroStructureMap) -> np.ndarray:
    """Host node of every lattice vertex, in the linear UVLM's vertex order."""
    out = []
    for a in amap.attachments:
        m1 = a.surface.M + 1
        out.append(np.broadcast_to(a.hosts[None, :], (m1, a.hosts.size)).ravel())
    return np.concatenate(out)


def _host_selector(model: BeamModel, hosts: np.ndarray) -> sp.csr_matrix:
    """(3 n_v, n_s): δR of each vertex's host node (zero for clamped hosts)."""
    rows, cols = [], []
    free = set(model.free_nodes.tolist())
    for v, h in enumerate(hosts):
        if int(h) in free:
            d = int(model.node_dof[h])
            rows += [3 * v, 3 * v + 1, 3 * v + 2]
            cols += [d, d + 1, d + 2]
    return sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(3 * hosts.size, model.n_struct))


def _arm_operators(hosts: np.ndarray, pos: np.ndarray, x0: np.ndarray, f0: np.ndarray):
    """Sum S (3 n_nodes, 3 n_v) of vertex forces per host, arm matrix [X − R_h]× per vertex,
    and −[F̄]× per vertex (for δ((X − R_h) × F̄) = −[F̄]× (δX − δR_h))."""
    n_v, n_nodes = hosts.size, pos.shape[0]
    rows = (3 * hosts[:, None] + np.arange(3)).ravel()
    cols = np.arange(3 * n_v)
    summ = sp.csr_matrix((np.ones(3 * n_v), (rows, cols)), shape=(3 * n_nodes, 3 * n_v))
    arm = sp.block_diag([skew(r) for r in x0 - pos[hosts]])
    return summ, arm, sp.block_diag([-skew(f) for f in f0])


def _check_equilibrium(residual: np.ndarray, ns: int, scale: float, rigid_scale: tuple,
                       tol: float, with_rigid: bool) -> dict:  # fmt: skip
    if not np.all(np.isfinite(residual)):
        raise NotAnEquilibriumError("the residual at the linearization point is not finite",
                                    "structure", np.inf, residual)  # fmt: skip
    parts = {"structure": float(np.abs(residual[:ns]).max(initial=0.0)) / scale}
    if with_rigid:
        parts["rigid force"] = float(np.abs(residual[ns : ns + 3]).max()) / rigid_scale[0]
        parts["rigid moment"] = float(np.abs(residual[ns + 3 : ns + 6]).max()) / rigid_scale[1]
    worst = max(parts, key=parts.get)
    if parts[worst] > tol:
        raise NotAnEquilibriumError(
            f"the linearization point is not an equilibrium: {worst} residual "
            f"{parts[worst]:.3e} (relative) > tolerance {tol:g}; "
            + ", ".join(f"{k} {v:.2e}" for k, v in parts.items()),
            worst, parts[worst], residual,
        )  # fmt: skip
    return parts


# ---------------------------------------------------------------------------------- core
@dataclass
class _Reference:
    model: BeamModel
    amap: AeroStructureMap
    state: BeamState  # at rest elastically, β = [v̄_A; 0]
    controls: dict
    euler: np.ndarray
    rho: float
    dt: float
    wake_panels: int
    gravity_g: np.ndarray
    other_loads: NodalLoads | None
    control_names: tuple[str, ...]
    thrust_loads: NodalLoads | None  # per unit thrust
    free_flying: bool
    wake_end: str = "semi-infinite"  # flexgym.aero.uvlm.WAKE_ENDS


def _assemble(ref: _Reference, equilibrium_tol: float, weight_scale: float,
              alpha: float = 0.01) -> dict:  # fmt: skip
    """All blocks of the descriptor system (see the module docstring for the rows)."""
    model, amap, st = ref.model, ref.amap, ref.state
    ns = model.n_struct
    ff = ref.free_flying
    nd = ns + 6 if ff else ns
    h = ref.dt
    gam, bn = newmark_parameters(h, alpha)
    c_ga = euler_to_rotation(ref.euler)
    g_a = c_ga.T @ ref.gravity_g

    # aerodynamics in A: steady reference on the trimmed lattice, free stream −v̄_A
    u_inf = -st.beta[:3].copy()

    def free_stream(p, t):
        return np.broadcast_to(u_inf, p.shape)

    uv = UVLM(amap.surfaces, rho=ref.rho, wake_panels=ref.wake_panels, wake_end=ref.wake_end)
    x_list = amap.vertices(st, ref.controls)
    uv.start(x_list, free_stream, h, from_steady=True)
    lin = LinearUVLM(uv, free_stream)
    lay = lin.layout
    x0 = lin.lattice_vertices
    f0 = lin.reference_forces

    # loads at the reference and the equilibrium check
    hosts = _vertex_hosts(amap)
    aero_loads = amap.nodal_loads(st, x_list, lin.vertex_forces(f0.ravel()))
    loads = combine_loads(model.n_nodes, aero_loads, ref.other_loads)
    asm = Assembler(model)
    r0 = asm.evaluate(st, loads, g_a, jacobian=False).copy()
    load_scale = max(float(np.abs(f0).sum()), weight_scale, 1e-12)
    check = _check_equilibrium(r0, ns, load_scale, (weight_scale, weight_scale),
                               equilibrium_tol, ff)  # fmt: skip

    # structure tangents (trim loads held: T(Ψ) m, R(Ψ) f_follower, R x f differentiated)
    tg = tangent_matrices(model, st, loads, g_a, with_rigid=ff)
    Mm, Cm, Km = tg.mass.tocsr(), tg.damping.tocsr(), tg.stiffness.tocsr()[:, :ns]

    # transfer
    jac = vertex_jacobians(amap, model, st, ref.controls)
    Jq = sp.csr_matrix(jac.structure)
    Jd = np.zeros((3 * lay.n_v, len(ref.control_names)))
    for i, c in enumerate(ref.control_names):
        Jd[:, i] = jac.controls[c]
    lf, lm = _load_application(model, st, ff)
    summ, arm, fx = _arm_operators(hosts, st.pos, x0, f0)
    BF = (lf @ summ + lm @ summ @ arm).tocsr()  # vertex forces -> generalized forces
    Hsel = _host_selector(model, hosts)
    K_arm = -(lm @ summ @ fx @ (Jq - Hsel))  # residual tangent of the moving moment arms
    Kq = (Km + K_arm).tocsr()
    Bd_struct = lm @ summ @ fx @ Jd  # flap deflection moves the arms too (δX = J_δ δ)
    if ref.thrust_loads is not None:
        rt = asm.evaluate(st, ref.thrust_loads, np.zeros(3), with_inertia=False,
                          jacobian=False).copy()  # fmt: skip
        r00 = asm.evaluate(st, NodalLoads(model.n_nodes), np.zeros(3), with_inertia=False,
                           jacobian=False).copy()  # fmt: skip
        b_thrust = -(rt - r00)[:nd]
    # vertex velocities: elastic J_q q̇, rigid δv + δω × X̄
    if ff:
        rig = sp.hstack([sp.kron(sp.csr_matrix(np.ones((lay.n_v, 1))), sp.eye(3)),
                         sp.csr_matrix(np.vstack([-skew(x) for x in x0]))]).tocsr()  # fmt: skip
        Tv = sp.hstack([Jq, rig]).tocsr()
    else:
        Tv = Jq
    Ku, Kw = lin.Ku, lin.Kw
    Ku_x, Ku_v, Ku_g = Ku[:, lay.displacement], Ku[:, lay.velocity], Ku[:, lay.gust]
    Fu = lin._Fu.tocsc()
    Fu_x, Fu_v, Fu_g = Fu[:, lay.displacement], Fu[:, lay.velocity], Fu[:, lay.gust]
    Fb, Fw, Fp = lin._Fb, lin._Fw, lin._Fp
    T, P = lin._T_P()
    n_w, n_r = lay.n_w, lay.n_r

    # state partition
    sizes = [("q", ns), ("v", nd), ("a", nd), ("euler", 3 if ff else 0), ("wake", n_w),
             ("bound", n_r), ("bound_previous", n_r)]  # fmt: skip
    blocks, off = {}, 0
    for name, n in sizes:
        blocks[name] = slice(off, off + n)
        off += n
    n_z = off
    n_u = len(ref.control_names) + (1 if ref.thrust_loads is not None else 0) + (2 if ff else 0)

    def block(rows: int, cols: int):
        return sp.csr_matrix((rows, cols))

    eb: dict[tuple[str, str], object] = {}
    ab: dict[tuple[str, str], object] = {}
    Iq = sp.eye(ns, format="csr")
    Sq = sp.hstack([Iq, block(ns, nd - ns)]).tocsr()  # q part of v / a
    # R1, R2: Newmark
    eb["q", "q"] = Iq
    eb["q", "a"] = -h * h * bn * Sq
    ab["q", "q"] = Iq
    ab["q", "v"] = h * Sq
    ab["q", "a"] = h * h * (0.5 - bn) * Sq
    Id = sp.eye(nd, format="csr")
    eb["v", "v"] = Id
    eb["v", "a"] = -h * gam * Id
    ab["v", "v"] = Id
    ab["v", "a"] = h * (1.0 - gam) * Id
    # R3: dynamics, M a + C v + K q + G Θ = B_F F + (arm, thrust) inputs
    BFs = sp.csr_matrix(BF)
    # F_{n+1} = Fw Γw + Fb Γb + Fp Γb^prev + Fu_x δX + Fu_v δV (+ inputs), Γb an unknown
    eb["a", "q"] = Kq - BFs @ (Fu_x @ Jq)
    eb["a", "v"] = Cm - BFs @ (Fu_v @ Tv)
    eb["a", "a"] = Mm
    eb["a", "wake"] = -sp.csr_matrix(BFs @ Fw)
    eb["a", "bound"] = -sp.csr_matrix(BFs @ Fb)
    eb["a", "bound_previous"] = -(BFs @ Fp)
    if ff:
        gthe = _gravity_jacobian(ref.euler, ref.gravity_g)
        # r depends on g_A through the apparent acceleration β̇[:3] − g_A: ∂r/∂g_A = −M[:, v]
        eb["a", "euler"] = -sp.csr_matrix(Mm[:, ns : ns + 3] @ gthe)
        ek = _euler_kinematics(ref.euler)
        Sw = sp.hstack([block(3, ns + 3), sp.csr_matrix(ek)]).tocsr()
        eb["euler", "euler"] = sp.eye(3)
        eb["euler", "v"] = -0.5 * h * Sw
        ab["euler", "euler"] = sp.eye(3)
        ab["euler", "v"] = 0.5 * h * Sw
    # R5: wake convection and shedding
    eb["wake", "wake"] = sp.eye(n_w)
    ab["wake", "wake"] = T
    ab["wake", "bound"] = P
    # R6: bound circulation
    eb["bound", "bound"] = sp.eye(n_r)
    eb["bound", "wake"] = -sp.csr_matrix(Kw)
    eb["bound", "q"] = -sp.csr_matrix(Ku_x @ Jq.toarray())
    eb["bound", "v"] = -sp.csr_matrix((Tv.T @ Ku_v.T).T)
    # R7: previous bound circulation
    eb["bound_previous", "bound_previous"] = sp.eye(n_r)
    ab["bound_previous", "bound"] = sp.eye(n_r)

    names = [n for n, _ in sizes if blocks[n].stop > blocks[n].start]

    def grid(d):
        return sp.bmat([[d.get((r, c)) if (r, c) in d else None for c in names] for r in names],
                       format="csc")  # fmt: skip

    # bmat needs every block row and column to have a defined size: explicit zero diagonals
    for r in names:
        for d in (eb, ab):
            if (r, r) not in d:
                d[r, r] = block(blocks[r].stop - blocks[r].start, blocks[r].stop - blocks[r].start)
    E = grid(eb)
    A = grid(ab)

    # inputs: controls, thrust, uniform gust (A components via C^{AG})
    Bm = np.zeros((n_z, n_u))
    sa, sb = blocks["a"], blocks["bound"]
    nc = len(ref.control_names)
    Bm[sa, :nc] = BFs @ (Fu_x @ Jd) + Bd_struct
    Bm[sb, :nc] = Ku_x @ Jd
    col = nc
    if ref.thrust_loads is not None:
        Bm[sa, col] = b_thrust
        col += 1
    n_p = lin.points.shape[0]
    Bg = sp.vstack([block(sa.start, 3 * n_p), sp.csr_matrix(BFs @ Fu_g),
                    block(sb.start - sa.stop, 3 * n_p), sp.csr_matrix(Ku_g),
                    block(n_z - sb.stop, 3 * n_p)]).tocsc()  # fmt: skip
    return dict(
        E=E, A=A, Bm=Bm, Bg=Bg, blocks=blocks, lin=lin, BF=BFs, Jq=Jq, Jd=Jd, Tv=Tv,
        Fu_x=Fu_x, Fu_v=Fu_v, Fu_g=Fu_g, Fb=Fb, Fw=Fw, Fp=Fp, n_u=n_u, nd=nd, c_ga=c_ga,
        check=check, f0=f0, x0=x0, residual=r0, stiffness=Kq,
    )  # fmt: skip


def _force_rows(parts: dict, n_z: int, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row vectors (n_z,), (n_c,) of wᵀ F_{n+1} with F the vertex forces (3 n_v) in A."""
    bl = parts["blocks"]
    c = np.zeros(n_z)
    c[bl["wake"]] = weights @ parts["Fw"]
    c[bl["bound"]] = weights @ parts["Fb"]
    c[bl["bound_previous"]] = parts["Fp"].T @ weights
    c[bl["q"]] = parts["Jq"].T @ (parts["Fu_x"].T @ weights)
    c[bl["v"]] = parts["Tv"].T @ (parts["Fu_v"].T @ weights)
    d = parts["Jd"].T @ (parts["Fu_x"].T @ weights)
    return c, d


def mirror_map(model: BeamModel, tol: float = 1e-6) -> tuple[np.ndarray, np.ndarray] | None:
    """Signed permutation of the structural DoF for the reflection y -> −y (None if the
    structure is not symmetric): δR (x, y, z) -> (x, −y, z), Ψ (axial) -> (−x, y, −z)."""
    p0 = model.nodes0
    fn = model.free_nodes
    idx = {int(n): i for i, n in enumerate(fn)}
    out = np.zeros(model.n_struct)
    perm = np.zeros(model.n_struct, dtype=int)
    sign = np.array([1, -1, 1, -1, 1, -1], dtype=float)
    for n in fn:
        target = p0[n] * np.array([1, -1, 1])
        d = np.linalg.norm(p0[fn] - target, axis=1)
        j = int(np.argmin(d))
        if d[j] > tol * (1 + np.abs(p0).max()):
            return None
        i = idx[int(n)]
        perm[6 * i : 6 * i + 6] = 6 * j + np.arange(6)
        out[6 * i : 6 * i + 6] = sign
    return perm, out


# ---------------------------------------------------------------------------------- builders
@limited
def build_monolithic(
    sim,
    *,
    equilibrium_tol: float = 1e-3,
    wake_panels: int | None = None,
    root_bending_step: float = 1e-6,
) -> MonolithicSystem:
    """Monolithic system of a trimmed HALE simulation (``CoupledSimulation``) about its trim.

    Same aircraft, trim, Δt, wake length (``sim.wake_panels`` unless given) and end
    (``sim.wake_end``: semi-infinite or finite; the trim's own), density and gravity as
    ``sim``. Raises :class:`NotAnEquilibriumError` when the trim's residual (the structure with
    the reference aerodynamic, thrust and gravity loads) exceeds ``equilibrium_tol`` relative
    to the weight (rigid rows) or the total aerodynamic load (structural rows).
    """
    ac, trim = sim.aircraft, sim.trim
    model, amap = ac.model, ac.aero_map
    st = trim.state.copy()
    for f in ("vel", "rotvel", "acc", "rotacc"):
        getattr(st, f)[:] = 0.0
    euler = np.array([0.0, trim.alpha, 0.0])
    st.quat = euler_to_quaternion(euler)
    st.beta_dot = np.zeros(6)
    controls = {**trim.controls}
    names = tuple(amap.controls)
    wake_end = getattr(sim, "wake_end", "semi-infinite")
    check_trim_wake(trim, wake_end, int(wake_panels or sim.wake_panels), sim.dt)
    ref = _Reference(
        model, amap, st, controls, euler, trim.rho, sim.dt,
        int(wake_panels or sim.wake_panels), np.array([0.0, 0.0, sim.gravity]),
        thrust_loads(ac, trim.thrust), names, thrust_loads(ac, 1.0), True, wake_end,
    )  # fmt: skip
    weight = model.total_mass() * sim.gravity
    parts = _assemble(ref, equilibrium_tol, max(weight, 1e-12))
    bl, ns, nd = parts["blocks"], model.n_struct, parts["nd"]
    n_z = parts["E"].shape[0]
    inputs = (*names, "thrust", "gust_vertical", "gust_lateral")
    n_y, n_u = len(OUTPUTS), len(inputs)
    Cm = np.zeros((n_y, n_z))
    Dm = np.zeros((n_y, n_u))
    Dg_origin = np.zeros((n_y, 3))
    sv = bl["v"].start
    v0 = st.beta[:3]
    speed = float(np.linalg.norm(v0))
    Cm[0:3, sv + ns + 3 : sv + ns + 6] = np.eye(3)  # p q r
    Cm[3:6, bl["euler"]] = np.eye(3)
    # air velocity at A's origin: v_A − C^{AG} u_gust
    d_speed = v0 / speed
    d_alpha = np.array([-v0[2], 0.0, v0[0]]) / (v0[0] ** 2 + v0[2] ** 2)
    d_sideslip = np.array([0.0, 1.0, 0.0]) / speed
    for row, grad in ((6, d_speed), (7, d_alpha), (8, d_sideslip)):
        Cm[row, sv + ns : sv + ns + 3] = grad
        Dg_origin[row] = -grad
    # load factor: −Σ δF_z / W
    n_v = parts["lin"].layout.n_v
    wz = np.zeros(3 * n_v)
    wz[2::3] = -1.0 / weight
    c_lf, d_lf = _force_rows(parts, n_z, wz)
    Cm[9] = c_lf
    Dm[9, : len(names)] = d_lf
    for row, node in ((10, ac.right_wing[-1]), (11, ac.left_wing[-1])):
        Cm[row, bl["q"].start + int(model.node_dof[node]) + 2] = -1.0
    Cm[12:14, bl["q"]] = _root_bending_rows(sim, st, model, root_bending_step)
    # uniform gust columns: the distributed gust with the same A-frame velocity at every point
    c_ga = parts["c_ga"]
    lin = parts["lin"]
    n_p = lin.points.shape[0]
    Bg = parts["Bg"]
    Dg = _gust_output_rows(parts, n_z, wz, n_y)
    Bm = parts["Bm"]
    ig = len(names) + 1
    for k, u_g in enumerate((np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0]))):
        u_a = c_ga.T @ u_g
        tile = np.tile(u_a, n_p)
        Bm[:, ig + k] = Bg @ tile
        Dm[:, ig + k] = Dg @ tile + Dg_origin @ u_a
    mirror = mirror_map(model)
    return MonolithicSystem(
        E=parts["E"], A=parts["A"].tocsc(), B=sp.csc_matrix(Bm), C=sp.csr_matrix(Cm),
        D=sp.csr_matrix(Dm), dt=sim.dt, inputs=inputs, outputs=OUTPUTS, blocks=bl,
        n_struct=ns, free_flying=True, B_gust_points=Bg, D_gust_points=sp.csr_matrix(Dg),
        D_gust_origin=Dg_origin, aero_points=lin.points.copy(), c_ga=c_ga,
        velocity_g=c_ga @ v0, mirror=mirror,
        info=dict(equilibrium=parts["check"], n_v=n_v, n_r=lin.layout.n_r, n_w=lin.layout.n_w,
                  n_dof=nd, speed=speed, mass=model.total_mass(), alpha=trim.alpha,
                  reference_forces=parts["f0"], stiffness=parts["stiffness"],
                  semispan=float(np.abs(model.nodes0[:, 1]).max()),
                  chord=float(_wing_chord(amap)), wing_dofs=_free_index(model, [
                      *ac.right_wing[1:], *ac.left_wing[1:]])),
    )  # fmt: skip


def _free_index(model: BeamModel, nodes) -> np.ndarray:
    """Positions of ``nodes`` among the free nodes (the 6-DoF blocks of q)."""
    pos = {int(n): i for i, n in enumerate(model.free_nodes)}
    return np.array([pos[int(n)] for n in nodes if int(n) in pos], dtype=int)


def _wing_chord(amap: AeroStructureMap) -> float:
    """Chord of the first (main) lifting surface: its lattice's extent along c1 at station 0."""
    a = amap.attachments[0]
    x = a.surface.vertices(
        np.zeros((a.hosts.size, 3)), np.broadcast_to(np.eye(3), (a.hosts.size, 3, 3))
    )
    return float(np.linalg.norm(x[-1, 0] - x[0, 0]))


def _gust_output_rows(parts: dict, n_z: int, wz: np.ndarray, n_y: int) -> np.ndarray:
    """(n_y, 3 n_p): direct feed-through of point gusts (load factor only)."""
    out = np.zeros((n_y, parts["Fu_g"].shape[1]))
    out[9] = parts["Fu_g"].T @ wz
    return out


def _root_bending_rows(sim, st: BeamState, model: BeamModel, step: float) -> np.ndarray:
    """d(root bending right, left)/dq (2, n_s) by central differences of the simulation's
    own definition (``CoupledSimulation._root_bending``) on the root elements' nodes."""
    nodes = set()
    for e in sim._root_elements:
        nodes.update(int(n) for n in model.element_nodes()[e])
    out = np.zeros((2, model.n_struct))
    fn = set(model.free_nodes.tolist())
    for n in sorted(nodes & fn):
        d = int(model.node_dof[n])
        for k in range(6):
            hk = step * (1.0 + (np.abs(st.pos[n]).max() if k < 3 else 1.0))
            sp_, sm = st.copy(), st.copy()
            fld_p = sp_.pos if k < 3 else sp_.rot
            fld_m = sm.pos if k < 3 else sm.rot
            fld_p[n, k % 3] += hk
            fld_m[n, k % 3] -= hk
            out[:, d + k] = (sim._root_bending(sp_)[1] - sim._root_bending(sm)[1]) / (2 * hk)
    return out


def build_clamped_system(
    model: BeamModel,
    amap: AeroStructureMap,
    speed: float,
    rho: float,
    dt: float,
    wake_panels: int,
    *,
    tip_node: int,
    state: BeamState | None = None,
    alpha: float = 0.0,
    equilibrium_tol: float = 1e-6,
    wake_end: str = "semi-infinite",
) -> MonolithicSystem:
    """Clamped wing (A fixed in space) in a free stream ``speed`` at incidence ``alpha``
    (the air comes along +x_A... from the front: u = −V (cos α, 0, sin α) in A), no gravity.

    Outputs: tip deflection (−δz, up positive) and tip twist (δΨ_y). No inputs but the
    aerodynamic points' gust (``B_gust_points``). ``wake_end``: the wake's end
    (flexgym.aero.uvlm.WAKE_ENDS; ``state`` must be the equilibrium with that wake)."""
    st = state.copy() if state is not None else BeamState.undeformed(model.nodes0)
    st.beta = np.r_[speed * np.array([np.cos(alpha), 0.0, np.sin(alpha)]), 0.0, 0.0, 0.0]
    ref = _Reference(model, amap, st, {}, np.zeros(3), rho, dt, wake_panels, np.zeros(3),
                     None, tuple(amap.controls), None, False, wake_end)  # fmt: skip
    # load scale of the check: the dynamic pressure on the planform (the wing carries no load)
    area = sum(float(np.abs(np.linalg.norm(np.cross(
        x[-1, 1:] - x[0, 1:], x[0, 1:] - x[0, :-1]), axis=-1)).sum())
        for x in amap.vertices(st, {}))  # fmt: skip
    parts = _assemble(ref, equilibrium_tol, 0.5 * rho * speed**2 * max(area, 1e-12))
    bl = parts["blocks"]
    n_z = parts["E"].shape[0]
    nc = len(ref.control_names)
    Cm = np.zeros((2, n_z))
    d = int(model.node_dof[tip_node])
    Cm[0, bl["q"].start + d + 2] = -1.0
    Cm[1, bl["q"].start + d + 4] = 1.0
    return MonolithicSystem(
        E=parts["E"], A=parts["A"].tocsc(), B=sp.csc_matrix(parts["Bm"][:, :nc]),
        C=sp.csr_matrix(Cm), D=sp.csr_matrix((2, nc)), dt=dt, inputs=ref.control_names,
        outputs=CLAMPED_OUTPUTS, blocks=bl, n_struct=model.n_struct, free_flying=False,
        B_gust_points=parts["Bg"], mirror=None,
        info=dict(equilibrium=parts["check"], n_v=parts["lin"].layout.n_v,
                  n_r=parts["lin"].layout.n_r, n_w=parts["lin"].layout.n_w, speed=speed),
    )  # fmt: skip
