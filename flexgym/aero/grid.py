"""Vortex-ring topology and per-step geometry of a multi-surface lattice.

Ring (i, j) of a grid with ring-vertex array P (m+1, n+1) has corners
A = P[i, j], B = P[i, j+1], C = P[i+1, j+1], D = P[i+1, j] and positive circulation
along A -> B -> C -> D (Katz & Plotkin 2001, Sec. 12.3 / 13.12).  For a wing with the
chordwise index aft and the spanwise index to starboard, Gamma > 0 is lift.

Unique segments: spanwise (i, j): P[i, j] -> P[i, j+1], i = 0..m (m+1 rows);
chordwise (i, j): P[i, j] -> P[i+1, j], j = 0..n.  Ring (i, j) = +span(i, j) - span(i+1, j)
+ chord(i, j+1) - chord(i, j), so a segment shared by two rings carries the *difference*
of their circulations: Gamma_seg = S @ Gamma_ring with a sparse incidence S.  The
Biot-Savart law is evaluated once per unique segment and accumulated through S.

Bound rings are offset a quarter panel chord downstream (P_i = X_i + (X_{i+1} - X_i)/4,
trailing-edge row P_M = X_M + (X_M - X_{M-1})/4); collocation points are the ring
centres (3/4 panel chord); normals are the normalized cross product of the diagonals of
the actual (deformed) panel, n = (X_{i+1,j} - X_{i,j+1}) x (X_{i+1,j+1} - X_{i,j}),
which equals +c3 (section normal) for a flat undeformed surface.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.sparse as sp

from .lattice import Surface

__all__ = ["GridTopology", "grid_topology", "BoundLattice", "Geometry"]


@dataclass(frozen=True)
class GridTopology:
    """Segments of an m x n ring grid on an (m+1) x (n+1) vertex grid (local indices)."""

    m: int
    n: int
    ia: np.ndarray  # (n_seg,) start vertex of each segment
    ib: np.ndarray  # (n_seg,) end vertex
    S: sp.csr_matrix  # (n_seg, m*n): Gamma_seg = S @ Gamma_ring

    @property
    def n_span(self) -> int:
        return (self.m + 1) * self.n

    @property
    def n_seg(self) -> int:
        return self.ia.size


@lru_cache(maxsize=4096)
def grid_topology(m: int, n: int) -> GridTopology:
    """Topology of an m x n ring grid (cached: wakes reuse it every step)."""
    vid = np.arange((m + 1) * (n + 1)).reshape(m + 1, n + 1)
    ia = np.concatenate([vid[:, :-1].ravel(), vid[:-1, :].ravel()])
    ib = np.concatenate([vid[:, 1:].ravel(), vid[1:, :].ravel()])
    n_span = (m + 1) * n
    sid_s = np.arange(n_span).reshape(m + 1, n)
    sid_c = n_span + np.arange(m * (n + 1)).reshape(m, n + 1)
    rid = np.arange(m * n).reshape(m, n)
    rows = np.concatenate(
        [sid_s[:-1].ravel(), sid_s[1:].ravel(), sid_c[:, 1:].ravel(), sid_c[:, :-1].ravel()]
    )
    cols = np.tile(rid.ravel(), 4)
    vals = np.repeat([1.0, -1.0, 1.0, -1.0], m * n)
    S = sp.csr_matrix((vals, (rows, cols)), shape=(ia.size, m * n))
    for arr in (ia, ib):
        arr.setflags(write=False)
    return GridTopology(m, n, ia, ib, S)


@dataclass
class Geometry:
    """Bound-lattice geometry at one instant (all surfaces stacked, caller's frame)."""

    X: np.ndarray  # (n_v, 3) lattice vertices
    V: np.ndarray  # (n_v, 3) lattice vertex velocities
    P: np.ndarray  # (n_v, 3) ring vertices
    VP: np.ndarray  # (n_v, 3) ring vertex velocities
    colloc: np.ndarray  # (n_r, 3)
    v_colloc: np.ndarray  # (n_r, 3)
    normal: np.ndarray  # (n_r, 3) unit normals
    area: np.ndarray  # (n_r,)
    centre: np.ndarray  # (n_r, 3) panel centres (mean of the 4 lattice vertices)
    seg_a: np.ndarray  # (3, n_seg) SoA start points of bound segments
    seg_b: np.ndarray  # (3, n_seg)
    mid: np.ndarray  # (n_seg, 3) segment midpoints
    v_mid: np.ndarray  # (n_seg, 3) surface velocity at the midpoints
    dl: np.ndarray  # (n_seg, 3) segment vectors B - A


class BoundLattice:
    """Global (all-surface) topology and sparse operators of the bound lattice."""

    def __init__(self, surfaces: list[Surface]) -> None:
        if len(surfaces) == 0:
            raise ValueError("at least one lifting surface is required")
        names = [s.name for s in surfaces]
        if len(set(names)) != len(names):
            raise ValueError(f"surface names must be unique, got {names}")
        self.surfaces = list(surfaces)
        self.M = [s.M for s in surfaces]
        self.N = [s.N for s in surfaces]
        nv = [(m + 1) * (n + 1) for m, n in zip(self.M, self.N, strict=True)]
        nr = [m * n for m, n in zip(self.M, self.N, strict=True)]
        self.v_off = np.concatenate([[0], np.cumsum(nv)]).astype(int)
        self.r_off = np.concatenate([[0], np.cumsum(nr)]).astype(int)
        self.n_v, self.n_r = int(self.v_off[-1]), int(self.r_off[-1])

        ia, ib, S_blocks, force_mask, te_rv, te_ring = [], [], [], [], [], []
        W_r, W_c, W_v = [], [], []  # ring vertex <- lattice vertex weights
        q = []  # panel corner lattice-vertex ids (n_r, 4): 00, 10, 11, 01
        Pf_r, Pf_c, Pf_v = [], [], []  # panel <- segment force assignment
        s_off = 0
        self.s_off = [0]
        for k, (m, n) in enumerate(zip(self.M, self.N, strict=True)):
            topo = grid_topology(m, n)
            vo, ro = self.v_off[k], self.r_off[k]
            ia.append(topo.ia + vo)
            ib.append(topo.ib + vo)
            S_blocks.append(topo.S)
            fm = np.ones(topo.n_seg, dtype=bool)
            fm[m * n : topo.n_span] = False  # trailing-edge span row: shed vorticity, no load
            force_mask.append(fm)
            vid = np.arange((m + 1) * (n + 1)).reshape(m + 1, n + 1) + vo
            rid = np.arange(m * n).reshape(m, n) + ro
            te_rv.append(vid[m].copy())
            te_ring.append(rid[m - 1].copy())
            # P_i = 0.75 X_i + 0.25 X_{i+1};  P_M = 1.25 X_M - 0.25 X_{M-1}
            W_r += [vid[:m].ravel(), vid[:m].ravel(), vid[m], vid[m]]
            W_c += [vid[:m].ravel(), vid[1:].ravel(), vid[m], vid[m - 1]]
            W_v += [np.full(m * (n + 1), 0.75), np.full(m * (n + 1), 0.25)]
            W_v += [np.full(n + 1, 1.25), np.full(n + 1, -0.25)]
            q.append(
                np.stack(
                    [
                        vid[:-1, :-1].ravel(),
                        vid[1:, :-1].ravel(),
                        vid[1:, 1:].ravel(),
                        vid[:-1, 1:].ravel(),
                    ],
                    axis=1,
                )
            )
            # segment -> panel: front span segment of ring i -> panel i; chordwise segments
            # split half/half between the two rings that share them.
            sid_s = np.arange(topo.n_span).reshape(m + 1, n) + s_off
            sid_c = topo.n_span + np.arange(m * (n + 1)).reshape(m, n + 1) + s_off
            Pf_r += [rid.ravel()]
            Pf_c += [sid_s[:m].ravel()]
            Pf_v += [np.ones(m * n)]
            wl = np.full((m, n), 0.5)
            wl[:, 0] = 1.0
            wr = np.full((m, n), 0.5)
            wr[:, -1] = 1.0
            Pf_r += [rid.ravel(), rid.ravel()]
            Pf_c += [sid_c[:, :-1].ravel(), sid_c[:, 1:].ravel()]
            Pf_v += [wl.ravel(), wr.ravel()]
            s_off += topo.n_seg
            self.s_off.append(s_off)
        self.n_seg = s_off
        self.ia = np.concatenate(ia)
        self.ib = np.concatenate(ib)
        self.S = sp.block_diag(S_blocks, format="csr")
        self.force_mask = np.concatenate(force_mask)
        self.te_rv = te_rv
        self.te_ring = te_ring
        self.W = sp.csr_matrix(
            (np.concatenate(W_v), (np.concatenate(W_r), np.concatenate(W_c))),
            shape=(self.n_v, self.n_v),
        )
        self.quad = np.concatenate(q)
        self.Pf = sp.csr_matrix(
            (np.concatenate(Pf_v), (np.concatenate(Pf_r), np.concatenate(Pf_c))),
            shape=(self.n_r, self.n_seg),
        )
        # ring-vertex -> segment: each segment force split half to each end vertex, then
        # ring vertex -> lattice vertex by W^T (same weights as P = W X): force and moment
        # are both preserved exactly.
        seg = np.arange(self.n_seg)
        H = sp.csr_matrix(
            (np.full(2 * self.n_seg, 0.5), (np.concatenate([self.ia, self.ib]), np.tile(seg, 2))),
            shape=(self.n_v, self.n_seg),
        )
        self.Vseg = (self.W.T @ H).tocsr()
        qr = np.repeat(np.arange(self.n_r), 4)
        self.Vpan = sp.csr_matrix(
            (np.full(4 * self.n_r, 0.25), (self.quad.ravel(), qr)), shape=(self.n_v, self.n_r)
        )
        # panel corner ring-vertex ids have the same numbering (vertex grid == ring grid)
        self.Ccol = sp.csr_matrix(
            (np.full(4 * self.n_r, 0.25), (qr, self.quad.ravel())), shape=(self.n_r, self.n_v)
        )

    # ------------------------------------------------------------------ geometry
    def stack(self, grids: list[np.ndarray] | None, what: str, allow_none: bool) -> np.ndarray:
        """Stack per-surface (M+1, N+1, 3) arrays into (n_v, 3), validating shape/finite."""
        if grids is None:
            if allow_none:
                return np.zeros((self.n_v, 3))
            raise ValueError(f"{what} are required")
        if len(grids) != len(self.surfaces):
            raise ValueError(f"{what}: expected {len(self.surfaces)} arrays, got {len(grids)}")
        out = []
        for s, g in zip(self.surfaces, grids, strict=True):
            g = np.asarray(g, dtype=float)
            if g.shape != (s.M + 1, s.N + 1, 3):
                raise ValueError(
                    f"{what} of surface {s.name!r}: expected shape {(s.M + 1, s.N + 1, 3)}, "
                    f"got {g.shape}"
                )
            if not np.all(np.isfinite(g)):
                raise ValueError(f"{what} of surface {s.name!r} contain NaN/inf")
            out.append(g.reshape(-1, 3))
        return np.concatenate(out)

    def _check_panels(self, X: np.ndarray, cr: np.ndarray, area: np.ndarray) -> None:
        q = self.quad
        c = X[q]  # (n_r, 4, 3) corners in polygon order 00 -> 10 -> 11 -> 01
        edges = np.roll(c, -1, axis=1) - c
        scale = np.max(np.sum(edges**2, axis=2), axis=1)  # squared longest edge
        corner = np.cross(edges, -np.roll(edges, 1, axis=1))  # (next - cur) x (prev - cur)
        # crossed (bow-tie): two corners turn in opposite senses (checked against the
        # largest corner so degenerate triangle corners, cross = 0, are accepted)
        kmax = np.argmax(np.einsum("rkc,rkc->rk", corner, corner), axis=1)
        ref = corner[np.arange(len(q)), kmax]
        sgn = np.einsum("rkc,rc->rk", corner, ref)
        bad_cross = np.any(sgn < -1e-9 * scale[:, None] ** 2, axis=1)
        bad_zero = (area <= 1e-10 * scale) & ~bad_cross
        for bad, what in ((bad_cross, "crossed (self-intersecting)"), (bad_zero, "zero-area")):
            if np.any(bad):
                r = int(np.flatnonzero(bad)[0])
                k = int(np.searchsorted(self.r_off, r, side="right") - 1)
                i, j = divmod(r - int(self.r_off[k]), self.N[k])
                raise ValueError(
                    f"{what} panel on surface {self.surfaces[k].name!r} at (i={i}, j={j}) "
                    f"({int(np.sum(bad))} such panels)"
                )

    def geometry(self, vertices: list[np.ndarray], velocities: list[np.ndarray] | None) -> Geometry:
        """Ring vertices, collocation points, normals, areas, segments (vectorized)."""
        X = self.stack(vertices, "vertex positions", allow_none=False)
        V = self.stack(velocities, "vertex velocities", allow_none=True)
        q = self.quad
        d1 = X[q[:, 2]] - X[q[:, 0]]  # X_{i+1,j+1} - X_{i,j}
        d2 = X[q[:, 1]] - X[q[:, 3]]  # X_{i+1,j} - X_{i,j+1}
        cr = np.cross(d2, d1)
        area = 0.5 * np.linalg.norm(cr, axis=1)
        self._check_panels(X, cr, area)
        normal = cr / (2.0 * area)[:, None]
        P = self.W @ X
        VP = self.W @ V
        PT = np.ascontiguousarray(P.T)
        seg_a = np.ascontiguousarray(PT[:, self.ia])
        seg_b = np.ascontiguousarray(PT[:, self.ib])
        return Geometry(
            X=X,
            V=V,
            P=P,
            VP=VP,
            colloc=self.Ccol @ P,
            v_colloc=self.Ccol @ VP,
            normal=normal,
            area=area,
            centre=X[q].mean(axis=1),
            seg_a=seg_a,
            seg_b=seg_b,
            mid=0.5 * (seg_a + seg_b).T,
            v_mid=0.5 * (VP[self.ia] + VP[self.ib]),
            dl=(seg_b - seg_a).T,
        )

    def split_rings(self, g: np.ndarray) -> list[np.ndarray]:
        """Global ring array (n_r, ...) -> per-surface (M, N, ...)."""
        return [
            g[self.r_off[k] : self.r_off[k + 1]].reshape((m, n) + g.shape[1:])
            for k, (m, n) in enumerate(zip(self.M, self.N, strict=True))
        ]

    def split_vertices(self, x: np.ndarray) -> list[np.ndarray]:
        """Global vertex array (n_v, ...) -> per-surface (M+1, N+1, ...)."""
        return [
            x[self.v_off[k] : self.v_off[k + 1]].reshape((m + 1, n + 1) + x.shape[1:])
            for k, (m, n) in enumerate(zip(self.M, self.N, strict=True))
        ]
