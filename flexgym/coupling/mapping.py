"""Structure <-> aerodynamics mapping: lattice vertices from the beam, vertex forces to nodes.

Each spanwise station j of a lifting surface is rigidly attached to a *host* beam node h_j: its
reference point is R_j = R_h + R(Ψ_h) d_j and its section axes C_j = R(Ψ_h) C0_j (columns c1 aft
along the chord, c2 spanwise, c3 = c1 × c2), with d_j and C0_j fixed in the host's undeformed
frame. Wing stations sit on their own nodes (d_j = 0); a rigid tail or fin hangs from the
reference node with large offsets. The lattice vertex X_ij = R_j + a_ij c1_j + b_ij c3_j.

Loads: a vertex force F_ij acts on the host of its station as the force F_ij and the moment
(X_ij − R_h) × F_ij. This is consistent (for the rigid motion of a station about its host the
virtual work of the vertex forces equals that of the nodal loads) and conservative (the total
force and moment about any point are unchanged), which tests/test_aeroelastic.py checks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numba import njit

from flexgym.aero import Surface
from flexgym.rotations import rotation_matrix, tangent_operator
from flexgym.structure import NodalLoads
from flexgym.structure.state import BeamState


@dataclass
class SurfaceAttachment:
    """A lifting surface and how its N+1 stations hang from beam nodes."""

    surface: Surface
    hosts: np.ndarray  # (N+1,) beam node of each station
    offsets: np.ndarray  # (N+1, 3) d_j in the host's undeformed frame (= A axes)
    axes0: np.ndarray  # (N+1, 3, 3) C0_j, columns (c1, c2, c3)
    control: str | None = None  # name of the control input deflecting its flap
    control_gain: np.ndarray | None = None  # (N+1,) deflection per unit input (e.g. ±1, 0)
    #: further inputs on the same flap, name -> (N+1,) gain; their deflections add up (e.g. the
    #: wing's antisymmetric ``aileron`` and the one-sided ``aileron_left`` / ``aileron_right``)
    extra_controls: dict[str, np.ndarray] | None = None

    def __post_init__(self) -> None:
        n = self.surface.N + 1
        self.hosts = np.asarray(self.hosts, dtype=np.int64)
        self.offsets = np.asarray(self.offsets, dtype=float)
        self.axes0 = np.asarray(self.axes0, dtype=float)
        if (
            self.hosts.shape != (n,)
            or self.offsets.shape != (n, 3)
            or self.axes0.shape != (n, 3, 3)
        ):
            raise ValueError(f"surface {self.surface.name!r}: need {n} stations of hosts, "
                             "offsets and axes")  # fmt: skip
        if self.control is not None:
            g = np.ones(n) if self.control_gain is None else np.asarray(self.control_gain, float)
            if g.shape != (n,):
                raise ValueError(f"surface {self.surface.name!r}: control_gain needs {n} values")
            self.control_gain = g
        extra = {} if self.extra_controls is None else dict(self.extra_controls)
        for name, gain in extra.items():
            extra[name] = np.asarray(gain, dtype=float)
            if extra[name].shape != (n,):
                raise ValueError(f"surface {self.surface.name!r}: {name!r} needs {n} gains")
        self.extra_controls = extra

    def gains(self) -> dict[str, np.ndarray]:
        """Every control input on this surface's flap, name -> (N+1,) deflection per unit input."""
        out = dict(self.extra_controls)
        if self.control is not None:
            out[self.control] = self.control_gain
        return out


@njit(cache=True)
def _rotations_and_tangents(psi):  # pragma: no cover - compiled
    """R(Ψ_i) and T(Ψ_i) of every row of ``psi`` (n, 3): one call instead of 2n."""
    n = psi.shape[0]
    rot = np.empty((n, 3, 3))
    tan = np.empty((n, 3, 3))
    for i in range(n):
        rot[i] = rotation_matrix(psi[i])
        tan[i] = tangent_operator(psi[i])
    return rot, tan


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b of (..., 3) arrays (np.cross without its axis bookkeeping)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _scalar(value) -> float | complex:
    """A control input as a number (complex passes through, for complex-step derivatives)."""
    return value if isinstance(value, complex) else float(value)


class AeroStructureMap:
    """Builds lattices from a beam state and maps vertex forces back to nodal loads (frame A)."""

    def __init__(self, attachments: list[SurfaceAttachment], n_nodes: int) -> None:
        self.attachments = attachments
        self.surfaces = [a.surface for a in attachments]
        self.n_nodes = n_nodes
        self.controls = sorted({name for a in attachments for name in a.gains()})
        # the real-valued hot path (coupled time marching evaluates the map at every Newton
        # iterate): host frames in one compiled call, flap offsets cached per deflection, and
        # the vertex -> host-node sums as one sparse product; complex states (complex-step
        # derivatives) take the general path
        self._hosts = np.unique(np.concatenate([a.hosts for a in attachments]))
        self._host_index = [np.searchsorted(self._hosts, a.hosts) for a in attachments]
        self._offset_cache: list[tuple | None] = [None] * len(attachments)
        self._frames: tuple | None = None  # (rot, pos, R, T) of the last real state
        cols = np.concatenate([np.broadcast_to(a.hosts[None, :], (a.surface.M + 1, a.hosts.size))
                               .ravel() for a in attachments])  # fmt: skip
        self._vertex_hosts = cols  # host node of every vertex, surfaces stacked
        self._sum_to_hosts = sp.csr_matrix(
            (np.ones(cols.size), (cols, np.arange(cols.size))), shape=(n_nodes, cols.size)
        )

    def _host_frames(self, state: BeamState):
        hosts = np.unique(np.concatenate([a.hosts for a in self.attachments]))
        rot = {int(h): rotation_matrix(state.rot[h]) for h in hosts}
        return rot

    def _real_frames(self, state: BeamState) -> tuple[np.ndarray, np.ndarray]:
        """R(Ψ_h), T(Ψ_h) of the hosts (n_hosts, 3, 3), reused while Ψ is unchanged."""
        psi = state.rot[self._hosts]
        f = self._frames
        if f is None or not np.array_equal(f[0], psi):
            f = (psi, *_rotations_and_tangents(np.ascontiguousarray(psi)))
            self._frames = f
        return f[1], f[2]

    @staticmethod
    def _is_real(state: BeamState) -> bool:
        return not (np.iscomplexobj(state.rot) or np.iscomplexobj(state.pos))

    def stations(self, state: BeamState) -> list[tuple[np.ndarray, np.ndarray]]:
        """(R_j, C_j) per surface, in A."""
        if self._is_real(state):
            rot_all, _ = self._real_frames(state)
            out = []
            for a, idx in zip(self.attachments, self._host_index, strict=True):
                rm = rot_all[idx]
                r = state.pos[a.hosts] + np.matmul(rm, a.offsets[..., None])[..., 0]
                out.append((r, np.matmul(rm, a.axes0)))
            return out
        rot = self._host_frames(state)
        out = []
        for a in self.attachments:
            rm = np.stack([rot[int(h)] for h in a.hosts])
            r = state.pos[a.hosts] + np.einsum("jab,jb->ja", rm, a.offsets)
            c = np.einsum("jab,jbc->jac", rm, a.axes0)
            out.append((r, c))
        return out

    def deflections(self, controls: dict[str, float] | None) -> list[np.ndarray | None]:
        controls = controls or {}
        unknown = set(controls) - set(self.controls)
        if unknown:
            raise ValueError(f"unknown control inputs {sorted(unknown)}; have {self.controls}")
        out = []
        for a in self.attachments:
            gains = a.gains()
            if not gains:
                out.append(None)
            else:
                out.append(sum(g * _scalar(controls.get(k, 0.0)) for k, g in gains.items()))
        return out

    def vertices(self, state: BeamState, controls: dict[str, float] | None = None):
        """Vertex grids (M+1, N+1, 3) per surface, in A."""
        defl = self.deflections(controls)
        stations = self.stations(state)
        if not self._is_real(state) or any(np.iscomplexobj(d) for d in defl):
            return [a.surface.vertices(r, c, d) for a, (r, c), d in
                    zip(self.attachments, stations, defl)]  # fmt: skip
        out = []
        for k, (a, (r, c), d) in enumerate(zip(self.attachments, stations, defl, strict=True)):
            off_a, off_b = self._deflected_offsets(k, d)
            # the expression of vertex_grid, with its deflected section offsets cached
            x = (r[None, :, :] + off_a[..., None] * c[None, :, :, 0]
                 + off_b[..., None] * c[None, :, :, 2])  # fmt: skip
            if not np.all(np.isfinite(x)):
                raise ValueError(f"surface {a.surface.name!r}: non-finite (NaN/inf) vertices "
                                 "from the beam state")  # fmt: skip
            out.append(x)
        return out

    def _deflected_offsets(self, k: int, deflection) -> tuple[np.ndarray, np.ndarray]:
        """Section offsets (a'_ij, b'_ij) of surface k at a flap deflection (cached for the last
        one: it is fixed over a time step): the vertex grid of stations at the origin with
        the identity axes, X = a' e1 + b' e3."""
        key = None if deflection is None else np.asarray(deflection, float).tobytes()
        hit = self._offset_cache[k]
        if hit is None or hit[0] != key:
            surf = self.attachments[k].surface
            n = surf.N + 1
            unit = surf.vertices(np.zeros((n, 3)), np.broadcast_to(np.eye(3), (n, 3, 3)),
                                 deflection)  # fmt: skip
            hit = (key, unit[..., 0].copy(), unit[..., 2].copy())
            self._offset_cache[k] = hit
        return hit[1], hit[2]

    def vertex_velocities(self, state: BeamState, vertices: list[np.ndarray]):
        """Velocities of the vertices relative to A (elastic motion only), in A.

        A vertex moves with its host: Ṙ_h + ω_h × (X − R_h), ω_h = Tᵀ(Ψ_h) Ψ̇_h in A.
        """
        if self._is_real(state) and not np.iscomplexobj(state.rotvel):
            _, tan_all = self._real_frames(state)
            out = []
            for a, idx, x in zip(self.attachments, self._host_index, vertices, strict=True):
                w = np.matmul(np.swapaxes(tan_all[idx], 1, 2), state.rotvel[a.hosts][..., None])
                arm = x - state.pos[a.hosts][None]
                out.append(state.vel[a.hosts][None] + _cross(w[None, :, :, 0], arm))
            return out
        out = []
        for a, x in zip(self.attachments, vertices):
            w = np.stack([tangent_operator(state.rot[h]).T @ state.rotvel[h] for h in a.hosts])
            arm = x - state.pos[a.hosts][None]
            out.append(state.vel[a.hosts][None] + np.cross(w[None], arm))
        return out

    def nodal_loads(
        self, state: BeamState, vertices: list[np.ndarray], forces: list[np.ndarray]
    ) -> NodalLoads:
        """Vertex forces (A components, per surface (M+1, N+1, 3)) -> body loads on host nodes."""
        if self._is_real(state) and not any(np.iscomplexobj(f) for f in forces):
            x = np.concatenate([v.reshape(-1, 3) for v in vertices])
            fv = np.concatenate([f.reshape(-1, 3) for f in forces])
            loads = NodalLoads(self.n_nodes)
            loads.body_force = self._sum_to_hosts @ fv
            loads.body_moment = self._sum_to_hosts @ _cross(x - state.pos[self._vertex_hosts], fv)
            return loads
        f_nodes = np.zeros((self.n_nodes, 3))
        m_nodes = np.zeros((self.n_nodes, 3))
        for a, x, f in zip(self.attachments, vertices, forces):
            hosts = np.broadcast_to(a.hosts[None, :], x.shape[:2]).ravel()
            fv = f.reshape(-1, 3)
            arm = x.reshape(-1, 3) - state.pos[hosts]
            np.add.at(f_nodes, hosts, fv)
            np.add.at(m_nodes, hosts, np.cross(arm, fv))
        loads = NodalLoads(self.n_nodes)
        loads.body_force = f_nodes
        loads.body_moment = m_nodes
        return loads
