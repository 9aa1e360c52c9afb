"""Multi-beam structural model: nodes, 2-/3-noded elements, sections, lumped masses, clamps.

The model is built once with :class:`StructureBuilder` and frozen into :class:`BeamModel`, which
holds the integration-point data of the compiled kernels and the block-sparsity pattern of the
tangent matrices. Unknowns per free node: R_A (position in A) and Ψ (CRV of the section rotation
from its undeformed orientation, in A); clamped nodes are fixed in A (the first clamped node is the
reference node to which frame A is attached). Six rigid-body unknowns β = [v_A; ω_A] follow the
structural ones in every global vector.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from flexgym.structure.banded import BandedLayout
from flexgym.structure.errors import BeamInputError
from flexgym.structure.sections import Section, rigid_body_mass_matrix

# Gauss-Legendre rules on ξ in [−1, 1]
_GAUSS = {
    1: (np.array([0.0]), np.array([2.0])),
    2: (np.array([-1.0, 1.0]) / np.sqrt(3.0), np.array([1.0, 1.0])),
    3: (np.array([-np.sqrt(0.6), 0.0, np.sqrt(0.6)]), np.array([5.0, 8.0, 5.0]) / 9.0),
}


def shape_functions(order: int, xi: float) -> tuple[np.ndarray, np.ndarray]:
    """Lagrange shape functions N and dN/dξ; nodes ordered along ξ = −1 (, 0), +1."""
    if order == 2:
        return np.array([0.5 * (1 - xi), 0.5 * (1 + xi)]), np.array([-0.5, 0.5])
    if order == 3:
        n = np.array([0.5 * xi * (xi - 1), 1 - xi * xi, 0.5 * xi * (xi + 1)])
        dn = np.array([xi - 0.5, -2 * xi, xi + 0.5])
        return n, dn
    raise BeamInputError(f"element order must be 2 or 3 nodes, got {order}")


@dataclass
class LumpedMass:
    """Rigid mass on a node: mass, inertia about its CG, CG offset (undeformed A axes)."""

    node: int
    mass: float
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass
class _Element:
    nodes: tuple[int, ...]
    section: Section
    y_vector: np.ndarray
    twist: tuple[float, ...]
    beam: int


class StructureBuilder:
    """Incremental construction of a multi-beam model.

    >>> b = StructureBuilder()
    >>> root = b.add_node([0, 0, 0])
    >>> tip = b.add_straight_beam(root, [0, 16, 0], n_elements=16, section=sec, y_vector=[-1, 0, 0])
    >>> b.clamp(root)
    >>> model = b.build()

    Beams are joined by sharing end nodes (kinks included: each element keeps its own undeformed
    section frame, and all elements at a node rotate with that node's Ψ).
    """

    def __init__(self) -> None:
        self._nodes: list[np.ndarray] = []
        self._elements: list[_Element] = []
        self._lumped: list[LumpedMass] = []
        self._clamped: list[int] = []
        self._n_beams = 0

    # ---- nodes and elements ----------------------------------------------------------------
    def add_node(self, position: Sequence[float]) -> int:
        p = np.asarray(position, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise BeamInputError(f"node position must be 3 finite numbers, got {position!r}")
        self._nodes.append(p)
        return len(self._nodes) - 1

    def node_position(self, node: int) -> np.ndarray:
        return self._nodes[node].copy()

    def add_element(
        self,
        nodes: Sequence[int],
        section: Section,
        y_vector: Sequence[float],
        twist: Sequence[float] | float = 0.0,
        beam: int | None = None,
    ) -> int:
        """Add one element given its 2 or 3 nodes in order along the element."""
        nodes = tuple(int(n) for n in nodes)
        if len(nodes) not in (2, 3):
            raise BeamInputError(f"an element has 2 or 3 nodes, got {len(nodes)}")
        for n in nodes:
            if not 0 <= n < len(self._nodes):
                raise BeamInputError(f"element node {n} does not exist")
        tw = (float(twist),) * len(nodes) if np.isscalar(twist) else tuple(map(float, twist))
        if len(tw) != len(nodes):
            raise BeamInputError("element twist needs one value per node")
        self._elements.append(
            _Element(
                nodes,
                section,
                np.asarray(y_vector, float),
                tw,
                self._n_beams if beam is None else beam,
            )
        )
        return len(self._elements) - 1

    def add_curve_beam(
        self,
        start_node: int,
        curve: Callable[[float], Sequence[float]],
        n_elements: int,
        section: Section | Sequence[Section],
        y_vector: Sequence[float] | Callable[[float], Sequence[float]],
        order: int = 3,
        end_node: int | None = None,
        twist: Callable[[float], float] | float = 0.0,
    ) -> list[int]:
        """Add a beam along ``curve(u)``, u in [0, 1], curve(0) at ``start_node``.

        Nodes are placed at equal steps of u (so arc-length-uniform if the curve is). Returns the
        node indices along the beam, start node included. ``end_node`` joins the beam's end onto an
        existing node.
        """
        if n_elements < 1:
            raise BeamInputError(f"n_elements must be >= 1, got {n_elements}")
        if not np.allclose(curve(0.0), self._nodes[start_node], atol=1e-9):
            raise BeamInputError("curve(0) must coincide with the start node")
        per = order - 1
        n_new = n_elements * per
        us = np.linspace(0.0, 1.0, n_new + 1)
        ids = [start_node]
        for k, u in enumerate(us[1:], start=1):
            if k == n_new and end_node is not None:
                if not np.allclose(curve(1.0), self._nodes[end_node], atol=1e-9):
                    raise BeamInputError("curve(1) must coincide with the end node")
                ids.append(end_node)
            else:
                ids.append(self.add_node(curve(u)))
        sections = [section] * n_elements if isinstance(section, Section) else list(section)
        if len(sections) != n_elements:
            raise BeamInputError("need one section per element")
        beam = self._n_beams
        for e in range(n_elements):
            enodes = ids[e * per : e * per + order]
            umid = us[e * per + per // 2] if order == 3 else 0.5 * (us[e] + us[e + 1])
            yv = y_vector(umid) if callable(y_vector) else y_vector
            tw = [twist(us[e * per + a]) if callable(twist) else twist for a in range(order)]
            self.add_element(enodes, sections[e], yv, tw, beam=beam)
        self._n_beams += 1
        return ids

    def add_straight_beam(
        self,
        start_node: int,
        end: Sequence[float] | int,
        n_elements: int,
        section: Section | Sequence[Section],
        y_vector: Sequence[float],
        order: int = 3,
        twist: Callable[[float], float] | float = 0.0,
    ) -> list[int]:
        """Straight beam from ``start_node`` to a point (or an existing node)."""
        p0 = self._nodes[start_node]
        end_node = end if isinstance(end, (int, np.integer)) else None
        p1 = self._nodes[end_node] if end_node is not None else np.asarray(end, float)
        if np.linalg.norm(p1 - p0) <= 0.0:
            raise BeamInputError("zero-length beam: start and end coincide")
        return self.add_curve_beam(
            start_node,
            lambda u: p0 + u * (p1 - p0),
            n_elements,
            section,
            y_vector,
            order=order,
            end_node=end_node,
            twist=twist,
        )

    def add_lumped_mass(
        self,
        node: int,
        mass: float,
        inertia: np.ndarray | Sequence[float] | None = None,
        offset: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> None:
        """Rigid body attached to ``node`` (e.g. payload, or a rigid fuselage and empennage).

        ``inertia`` is about the body's CG, in undeformed A axes; ``offset`` the CG position from
        the node in the same axes. It rotates with the node.
        """
        j = np.zeros((3, 3)) if inertia is None else np.asarray(inertia, float)
        if j.shape == (3,):
            j = np.diag(j)
        if mass < 0 or not np.isfinite(mass):
            raise BeamInputError(f"lumped mass at node {node} must be finite and >= 0")
        self._lumped.append(LumpedMass(int(node), float(mass), j, np.asarray(offset, float)))

    def clamp(self, node: int) -> None:
        """Fix a node in frame A. The first clamped node is the reference node of frame A."""
        if node not in self._clamped:
            self._clamped.append(int(node))

    def build(self) -> BeamModel:
        return BeamModel(
            np.array(self._nodes),
            self._elements,
            self._lumped,
            self._clamped,
        )


class BeamModel:
    """Frozen structural model with its kernel data and tangent sparsity (see module docstring)."""

    def __init__(
        self,
        nodes: np.ndarray,
        elements: list[_Element],
        lumped: list[LumpedMass],
        clamped: list[int],
    ) -> None:
        self.nodes0 = np.ascontiguousarray(nodes, dtype=float)
        self.n_nodes = len(nodes)
        self.elements = list(elements)
        self.lumped = list(lumped)
        self.clamped = list(clamped)
        self._validate()
        self.node_dof = -np.ones(self.n_nodes, dtype=np.int64)
        free = [n for n in range(self.n_nodes) if n not in set(clamped)]
        self.free_nodes = np.array(free, dtype=np.int64)
        self.node_dof[self.free_nodes] = 6 * np.arange(len(free))
        self.n_struct = 6 * len(free)
        self.n_dof = self.n_struct + 6
        self._build_points()
        self._build_pattern()

    # ---- checks ------------------------------------------------------------------------------
    def _validate(self) -> None:
        if not self.elements:
            raise BeamInputError("the model has no elements")
        used = np.zeros(self.n_nodes, bool)
        parent = list(range(self.n_nodes))

        def find(i: int) -> int:
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        for k, el in enumerate(self.elements):
            x = self.nodes0[list(el.nodes)]
            if np.linalg.norm(x[-1] - x[0]) <= 1e-12 * max(1.0, np.abs(x).max()):
                raise BeamInputError(f"element {k} has zero length (nodes {el.nodes})")
            used[list(el.nodes)] = True
            for n in el.nodes[1:]:
                parent[find(n)] = find(el.nodes[0])
        if not used.all():
            raise BeamInputError(f"nodes {np.flatnonzero(~used).tolist()} belong to no element")
        roots = {find(i) for i in range(self.n_nodes)}
        if len(roots) > 1:
            raise BeamInputError(
                f"the structure is disconnected: {len(roots)} separate groups of beams"
            )
        for lm in self.lumped:
            if not 0 <= lm.node < self.n_nodes:
                raise BeamInputError(f"lumped mass on missing node {lm.node}")
        for c in self.clamped:
            if not 0 <= c < self.n_nodes:
                raise BeamInputError(f"clamped node {c} does not exist")
        if not self.clamped:
            raise BeamInputError("no reference node: clamp one node (frame A is attached to it)")

    # ---- integration points ------------------------------------------------------------------
    def _frame(self, el: _Element, xi: float) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
        order = len(el.nodes)
        n, dn = shape_functions(order, xi)
        x = self.nodes0[list(el.nodes)]
        tangent = dn @ x
        jac = np.linalg.norm(tangent)
        ex = tangent / jac
        yv = el.y_vector - (el.y_vector @ ex) * ex
        if np.linalg.norm(yv) < 1e-9:
            raise BeamInputError("element y_vector is parallel to the element axis")
        ey = yv / np.linalg.norm(yv)
        tw = float(n @ np.array(el.twist))
        ez = np.cross(ex, ey)
        ey, ez = np.cos(tw) * ey + np.sin(tw) * ez, -np.sin(tw) * ey + np.cos(tw) * ez
        return np.column_stack([ex, ey, ez]), jac, n, dn / jac

    def _build_points(self) -> None:
        sp_rows: list[tuple] = []
        mp_rows: list[tuple] = []
        for k, el in enumerate(self.elements):
            order = len(el.nodes)
            for rule, rows in ((order - 1, sp_rows), (order, mp_rows)):
                xs, ws = _GAUSS[rule]
                for xi, w in zip(xs, ws):
                    c0, jac, n, dn = self._frame(el, xi)
                    rows.append((k, el.nodes, n, dn, w * jac, c0, el.section))
        ns = len(sp_rows)
        self.sp_elem = np.array([r[0] for r in sp_rows], dtype=np.int64)
        self.sp_nodes = -np.ones((ns, 3), np.int64)
        self.sp_nn = np.zeros(ns, np.int64)
        self.sp_n = np.zeros((ns, 3))
        self.sp_dn = np.zeros((ns, 3))
        self.sp_wj = np.zeros(ns)
        self.sp_c0 = np.zeros((ns, 3, 3))
        self.sp_e0 = np.zeros((ns, 3))
        self.sp_s = np.zeros((ns, 6, 6))
        for p, (_, nodes, n, dn, wj, c0, sec) in enumerate(sp_rows):
            nn = len(nodes)
            self.sp_nodes[p, :nn] = nodes
            self.sp_nn[p] = nn
            self.sp_n[p, :nn] = n
            self.sp_dn[p, :nn] = dn
            self.sp_wj[p] = wj
            self.sp_c0[p] = c0
            # e0 = C0ᵀ R0' (= e1 for an isoparametric reference line)
            self.sp_e0[p] = c0.T @ (dn @ self.nodes0[list(nodes)])
            self.sp_s[p] = sec.stiffness
        # mass points: element Gauss points, then lumped masses as single-node points
        nm = len(mp_rows) + len(self.lumped)
        self.mp_nodes = -np.ones((nm, 3), np.int64)
        self.mp_nn = np.zeros(nm, np.int64)
        self.mp_n = np.zeros((nm, 3))
        self.mp_wj = np.zeros(nm)
        self.mp_c0 = np.zeros((nm, 3, 3))
        self.mp_m = np.zeros((nm, 6, 6))
        for p, (_, nodes, n, _, wj, c0, sec) in enumerate(mp_rows):
            nn = len(nodes)
            self.mp_nodes[p, :nn] = nodes
            self.mp_nn[p] = nn
            self.mp_n[p, :nn] = n
            self.mp_wj[p] = wj
            self.mp_c0[p] = c0
            self.mp_m[p] = sec.mass
        for q, lm in enumerate(self.lumped):
            p = len(mp_rows) + q
            self.mp_nodes[p, 0] = lm.node
            self.mp_nn[p] = 1
            self.mp_n[p, 0] = 1.0
            self.mp_wj[p] = 1.0
            self.mp_c0[p] = np.eye(3)
            self.mp_m[p] = rigid_body_mass_matrix(lm.mass, lm.inertia, lm.offset)

    # ---- tangent sparsity --------------------------------------------------------------------
    def _build_pattern(self) -> None:
        nf = len(self.free_nodes)
        rig = nf  # the rigid-body unknowns form one extra block row/column
        bindex = -np.ones(self.n_nodes, np.int64)
        bindex[self.free_nodes] = np.arange(nf)
        pairs = {(rig, rig)}
        for nodes_arr, nn_arr in ((self.sp_nodes, self.sp_nn), (self.mp_nodes, self.mp_nn)):
            for nodes, nn in zip(nodes_arr, nn_arr):
                bs = [bindex[n] for n in nodes[:nn] if bindex[n] >= 0]
                for a in bs:
                    pairs.add((a, rig))
                    pairs.add((rig, a))
                    for b in bs:
                        pairs.add((a, b))
        for n in self.free_nodes:  # nodal loads may sit on any node
            pairs.update({(bindex[n], bindex[n]), (rig, bindex[n]), (bindex[n], rig)})
        order = sorted(pairs)
        ids = {pr: k for k, pr in enumerate(order)}
        self.n_blocks = len(order)
        rows = np.array([p[0] for p in order])
        cols = np.array([p[1] for p in order])
        self._bsr_indices = cols.astype(np.int32)
        self._bsr_indptr = np.searchsorted(rows, np.arange(nf + 2)).astype(np.int32)
        keep = (rows < rig) & (cols < rig)
        self._sub_ids = np.flatnonzero(keep)
        self._sub_indices = cols[keep].astype(np.int32)
        self._sub_indptr = np.searchsorted(rows[keep], np.arange(nf + 1)).astype(np.int32)

        def bid(a: int, b: int) -> int:
            return ids.get((a, b), -1) if a >= 0 and b >= 0 else -1

        def pair_table(nodes_arr: np.ndarray) -> np.ndarray:
            tab = -np.ones((len(nodes_arr), 3, 3), np.int64)
            for p, nodes in enumerate(nodes_arr):
                for a in range(3):
                    for b in range(3):
                        if nodes[a] >= 0 and nodes[b] >= 0:
                            tab[p, a, b] = bid(bindex[nodes[a]], bindex[nodes[b]])
            return tab

        self.blk_pair_sp = pair_table(self.sp_nodes)
        self.blk_pair_mp = pair_table(self.mp_nodes)
        nm = len(self.mp_nodes)
        self.blk_rig_row_mp = -np.ones((nm, 3), np.int64)
        self.blk_rig_col_mp = -np.ones((nm, 3), np.int64)
        for p, nodes in enumerate(self.mp_nodes):
            for a in range(3):
                if nodes[a] >= 0:
                    self.blk_rig_row_mp[p, a] = bid(rig, bindex[nodes[a]])
                    self.blk_rig_col_mp[p, a] = bid(bindex[nodes[a]], rig)
        self.blk_rr = ids[(rig, rig)]
        self._bindex = bindex
        self._rig = rig
        self._ids = ids

    def load_blocks(self, load_nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Block ids (node, node) and (rigid, node) for a list of loaded nodes (-1: none)."""
        tables = self.__dict__.get("_load_block_tables")
        if tables is None:  # per node, built once (asked for at every Newton iterate)
            b, ids = self._bindex, self._ids
            tables = (np.array([ids.get((b[n], b[n]), -1) for n in range(self.n_nodes)], np.int64),
                      np.array([ids.get((self._rig, b[n]), -1) for n in range(self.n_nodes)],
                               np.int64))  # fmt: skip
            self.__dict__["_load_block_tables"] = tables
        nodes = np.asarray(load_nodes, dtype=np.int64)
        return tables[0][nodes], tables[1][nodes]

    def sparse_matrix(self, blocks: np.ndarray, with_rigid: bool) -> sp.csc_matrix:
        """Global matrix from the 6x6 blocks (rigid row/column only if ``with_rigid``).

        The pattern is fixed: the first call per ``with_rigid`` converts block-entry numbers to
        CSC (the conversion's own entry order), later calls gather the blocks' values into it
        (Newmark builds this matrix at every Newton iterate; the BSR -> CSC conversion cost
        five times the gather)."""
        layouts = self.__dict__.setdefault("_csc_layout", {})  # also on models built before it
        if with_rigid not in layouts:
            numbered = (np.arange(blocks.size, dtype=float) + 1.0).reshape(blocks.shape)
            pattern = self._sparse_matrix(numbered, with_rigid)
            entries = pattern.data.astype(np.int64) - 1
            layouts[with_rigid] = (entries, pattern.indices, pattern.indptr, pattern.shape)
            plain = self._sparse_matrix(blocks, with_rigid)
            gathered = self._gathered(blocks, layouts[with_rigid])
            # the gather must be the conversion (no merged or dropped entries): else keep it
            if not (np.array_equal(pattern.data, entries + 1.0)
                    and np.array_equal(plain.indptr, gathered.indptr)
                    and np.array_equal(plain.indices, gathered.indices)
                    and np.array_equal(plain.data, gathered.data)):  # fmt: skip
                layouts[with_rigid] = None
        layout = layouts[with_rigid]
        if layout is None:
            return self._sparse_matrix(blocks, with_rigid)
        return self._gathered(blocks, layout)

    def banded_layout(self, blocks: np.ndarray, with_rigid: bool) -> BandedLayout | None:
        """The matrix of :meth:`sparse_matrix` as a banded block bordered by the rigid-body rows
        (:mod:`flexgym.structure.banded`), or None where its pattern is not banded."""
        cache = self.__dict__.setdefault("_banded_layout", {})
        if with_rigid not in cache:
            self.sparse_matrix(blocks, with_rigid)  # builds the CSC layout it is made from
            border = self.n_dof - self.n_struct if with_rigid else 0
            cache[with_rigid] = BandedLayout.for_pattern(self._csc_layout[with_rigid], border)
        return cache[with_rigid]

    @staticmethod
    def _gathered(blocks: np.ndarray, layout: tuple) -> sp.csc_matrix:
        entries, indices, indptr, shape = layout
        return sp.csc_matrix((blocks.reshape(-1)[entries], indices, indptr), shape=shape)

    def _sparse_matrix(self, blocks: np.ndarray, with_rigid: bool) -> sp.csc_matrix:
        if with_rigid:
            n = self.n_dof
            mat = sp.bsr_matrix(
                (blocks, self._bsr_indices, self._bsr_indptr), shape=(n, n), blocksize=(6, 6)
            )
        else:
            n = self.n_struct
            mat = sp.bsr_matrix(
                (blocks[self._sub_ids], self._sub_indices, self._sub_indptr),
                shape=(n, n),
                blocksize=(6, 6),
            )
        return mat.tocsc()

    # ---- convenience -------------------------------------------------------------------------
    @property
    def stiffness_scale(self) -> float:
        """Order of the largest tangent-stiffness entry, max |𝕊| |dN/ds|² w J."""
        s = np.abs(self.sp_s).max(axis=(1, 2))
        return float(np.max(s * np.abs(self.sp_dn).max(axis=1) ** 2 * self.sp_wj))

    @property
    def reference_node(self) -> int:
        return self.clamped[0]

    def total_mass(self) -> float:
        m = float(np.sum(self.mp_wj * self.mp_m[:, 0, 0]))
        return m

    def element_nodes(self) -> list[tuple[int, ...]]:
        return [el.nodes for el in self.elements]
