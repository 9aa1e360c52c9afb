"""The paper's HALE aircraft (Hesse, Murua & Palacios, Sec. IV.B, Table 2; docs/formulation.md 4).

:func:`build_hale_structure` gives the beam alone, :func:`build_hale` the beam with its lifting
surfaces (a :class:`flexgym.coupling.Aircraft` for the aeroelastic engine). Frame A is the
flight-mechanics body frame: origin at the wing root on the elastic axis, x forward, y right wing,
z down. The wing is a flexible beam (two semi-spans, each kinked upward by the dihedral member);
the fuselage, tail plane, fin and payload are rigid bodies lumped at the root, the reference node
to which A is attached.

Every number the paper leaves open is set here once, with where it comes from:
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from flexgym.aero import Surface
from flexgym.constants import GRAVITY  # noqa: F401  (Table 2 lists it; re-exported)
from flexgym.coupling.mapping import AeroStructureMap, SurfaceAttachment
from flexgym.structure import BeamModel, Section, StructureBuilder

# ---- Table 2 of the paper (Section IV.B) -------------------------------------------------------
SEMI_SPAN = 16.0  # B, m, measured along the (kinked) beam
CHORD = 1.0  # m; elastic axis and CG at 50 % chord
WING_MASS = 0.75  # kg/m
WING_TORSIONAL_INERTIA = 0.1  # kg m
GJ, EI_FLAP, EI_CHORD = 1e4, 2e4, 4e6  # N m², each × σ
DIHEDRAL = np.deg2rad(20.0)  # of the outer pdih·B member
TAIL_SEMI_SPAN, TAIL_CHORD, TAIL_MASS = 2.5, 0.5, 0.08  # m, m, kg/m
TAIL_TORSIONAL_INERTIA = 0.01  # kg m (docs/formulation.md 4.1)
PAYLOAD = 50.0  # kg, at the front of the fuselage = the wing root (paper: moved forward for
# static pitch stability)
FLIGHT_SPEED = 30.0  # m/s
AIR_DENSITY = 0.0899  # kg/m³ at 20 km as the paper states (ISA gives 0.0889)
# GRAVITY = 9.81 m/s² (flexgym.constants, imported above)

# ---- left open by the paper: our choices (docs/formulation.md 4.2) -------------
# axial and shear stiffness "large": 1e9 N, scaled by σ with the rest of 𝕊 (σ scales the whole
# section stiffness, as for the FMB, docs/formulation.md 3.3)
EA = GA = 1e9
# the 0.1 kg m is the polar (torsional) inertia; a thin chordwise lamina has it about the normal
# axis too (J_zz = J_xx); the inertia about the chord is ~0, kept at 1e-4 kg m so that the
# rotational mass blocks stay invertible
WING_INERTIA_B = (WING_TORSIONAL_INERTIA, 1e-4, WING_TORSIONAL_INERTIA)
FUSELAGE_LENGTH, FUSELAGE_MASS = 10.0, 0.08  # m, kg/m (mass balance 75.4 kg, formulation 4.2)
EMPENNAGE_HEIGHT = 1.25  # m above the wing: the fuselage runs straight aft and up
FIN_HEIGHT, FIN_CHORD, FIN_MASS = 2.5, 0.5, 0.08  # m, m, kg/m; on top of the tail plane
PROPELLER_SPAN_FRACTION = 0.25  # propellers (massless) at y = ±B/4 on the wing elastic axis
# "rigidly-linked dihedral members" (paper Sec. IV.B) has two readings (docs/formulation.md 4.2):
# "flexible" (default): the member is joined rigidly at the kink and has the wing's section;
# "rigid": the member itself is rigid, modelled as the wing section with GJ, EI_flap and
# EI_chord × RIGID_MEMBER_FACTOR (EA, GA are already 1e9·σ); its mass is the wing's
DIHEDRAL_MEMBER_READINGS = ("flexible", "rigid")
RIGID_MEMBER_FACTOR = 1e3


@dataclass
class HaleStructure:
    """The structural model and the geometry the aerodynamics will need."""

    model: BeamModel
    sigma: float
    pdih: float
    root: int
    right_wing: list[int]  # node ids root -> tip
    left_wing: list[int]
    propellers: tuple[int, int]  # right, left
    fuselage_end: np.ndarray  # tail-plane root (quarter of its chord at its elastic axis), in A
    fin_tip: np.ndarray
    info: dict = field(default_factory=dict)


def wing_section(sigma: float, bending_factor: float = 1.0) -> Section:
    """Main-wing section in B (x_B spanwise, y_B along the chord, z_B normal).

    ``bending_factor`` multiplies GJ, EI_flap and EI_chord (a rigid dihedral member)."""
    k = sigma * bending_factor
    return Section.from_properties(
        EA * sigma,
        GA * sigma,
        GA * sigma,
        GJ * k,
        EI_FLAP * k,
        EI_CHORD * k,
        WING_MASS,
        WING_INERTIA_B,
    )


def _rod_inertia(mass: float, a: np.ndarray, b: np.ndarray, polar: float = 0.0) -> np.ndarray:
    """Inertia about the CG of a slender uniform rod from a to b (m L²/12 across, polar along)."""
    d = b - a
    length = np.linalg.norm(d)
    e = d / length
    return mass * length**2 / 12.0 * (np.eye(3) - np.outer(e, e)) + polar * np.outer(e, e)


def _split(n_total: int, lengths: list[float]) -> list[int]:
    # elements per segment in proportion to length, at least one each
    raw = np.array(lengths) / sum(lengths) * n_total
    out = np.maximum(1, np.round(raw)).astype(int)
    return out.tolist()


def build_hale_structure(
    sigma: float = 1.5,
    pdih: float = 0.25,
    n_elements_semispan: int = 16,
    dihedral_member: str = "flexible",
    payload_mass: float = PAYLOAD,
) -> HaleStructure:
    """Build the HALE structure for stiffness factor σ and dihedral fraction pdih in [0, 1/2].

    ``dihedral_member``: ``"flexible"`` (the member has the wing's section) or ``"rigid"``
    (bending and torsion stiffness × RIGID_MEMBER_FACTOR); see DIHEDRAL_MEMBER_READINGS.
    ``payload_mass``: the point mass at the wing root (kg; the paper's 50 kg by default).
    """
    if dihedral_member not in DIHEDRAL_MEMBER_READINGS:
        raise ValueError(
            f"dihedral_member must be one of {DIHEDRAL_MEMBER_READINGS}, got {dihedral_member!r}"
        )
    if not 0.0 <= pdih <= 0.5:
        raise ValueError(f"pdih must lie in [0, 1/2], got {pdih}")
    if sigma <= 0.0:
        raise ValueError(f"sigma must be positive, got {sigma}")
    if not (math.isfinite(payload_mass) and payload_mass >= 0.0):
        raise ValueError(f"payload_mass must be finite and >= 0 kg, got {payload_mass!r}")
    sec = wing_section(sigma)
    b = StructureBuilder()
    root = b.add_node([0.0, 0.0, 0.0])
    inner = (1.0 - pdih) * SEMI_SPAN
    y_prop = PROPELLER_SPAN_FRACTION * SEMI_SPAN
    seg_lengths = [y_prop, inner - y_prop] + ([pdih * SEMI_SPAN] if pdih > 0 else [])
    if int(n_elements_semispan) != n_elements_semispan or n_elements_semispan < len(seg_lengths):
        # fewer would be rounded up silently (at least one element per segment)
        raise ValueError(
            f"n_elements_semispan must be an integer >= {len(seg_lengths)} (one element per "
            f"segment: propeller, inner{', dihedral' if pdih > 0 else ''}), "
            f"got {n_elements_semispan}"
        )
    n_seg = _split(n_elements_semispan, seg_lengths)
    wings, props = [], []
    for side in (1.0, -1.0):
        chord_dir = [1.0, 0.0, 0.0]  # y_B along the chord (x_A, forward)
        ids = b.add_straight_beam(root, [0, side * y_prop, 0], n_seg[0], sec, chord_dir)
        props.append(ids[-1])
        ids += b.add_straight_beam(ids[-1], [0, side * inner, 0], n_seg[1], sec, chord_dir)[1:]
        if pdih > 0:
            kink = b.node_position(ids[-1])
            tip = kink + pdih * SEMI_SPAN * np.array(
                [0.0, side * np.cos(DIHEDRAL), -np.sin(DIHEDRAL)]  # z down: dihedral is −z
            )
            dih_sec = (
                sec if dihedral_member == "flexible" else wing_section(sigma, RIGID_MEMBER_FACTOR)
            )
            ids += b.add_straight_beam(ids[-1], tip, n_seg[2], dih_sec, chord_dir)[1:]
        wings.append(ids)
    # rigid bodies lumped at the root
    b.add_lumped_mass(root, float(payload_mass))
    horiz = np.sqrt(FUSELAGE_LENGTH**2 - EMPENNAGE_HEIGHT**2)
    fus_end = np.array([-horiz, 0.0, -EMPENNAGE_HEIGHT])
    zero = np.zeros(3)
    m_fus = FUSELAGE_MASS * FUSELAGE_LENGTH
    b.add_lumped_mass(root, m_fus, _rod_inertia(m_fus, zero, fus_end), 0.5 * fus_end)
    m_tail = TAIL_MASS * 2 * TAIL_SEMI_SPAN
    tail_a = fus_end + [0.0, -TAIL_SEMI_SPAN, 0.0]
    tail_b = fus_end + [0.0, TAIL_SEMI_SPAN, 0.0]
    j_tail = _rod_inertia(m_tail, tail_a, tail_b, TAIL_TORSIONAL_INERTIA * 2 * TAIL_SEMI_SPAN)
    b.add_lumped_mass(root, m_tail, j_tail, fus_end)
    fin_tip = fus_end + [0.0, 0.0, -FIN_HEIGHT]
    m_fin = FIN_MASS * FIN_HEIGHT
    b.add_lumped_mass(root, m_fin, _rod_inertia(m_fin, fus_end, fin_tip), 0.5 * (fus_end + fin_tip))
    b.clamp(root)
    model = b.build()
    return HaleStructure(
        model=model,
        sigma=sigma,
        pdih=pdih,
        root=root,
        right_wing=wings[0],
        left_wing=wings[1],
        propellers=(props[0], props[1]),
        fuselage_end=fus_end,
        fin_tip=fin_tip,
        info={
            "elements_per_segment": n_seg,
            "total_mass": model.total_mass(),
            "dihedral_member": dihedral_member,
        },
    )


# ---- lifting surfaces (left open by the paper; our choices) ------------------------------------
CHORDWISE_PANELS = 4  # M, as SHARPy's HALE template
CONTROL_HINGE = 0.75  # ailerons, elevator and rudder are the aft 25 % of the chord
AILERON_SPAN = (0.6, 1.0)  # along the flat inner member, as fractions of its length
TAIL_SPANWISE_PANELS = 8
FIN_SPANWISE_PANELS = 4


@dataclass
class HaleAircraft:
    """Structure, lifting surfaces and their attachment: the paper's HALE, ready for coupling.

    Control inputs (rad): ``elevator`` (δe > 0: trailing edge down, nose-down moment),
    ``aileron`` (δa > 0: right trailing edge up, left down: roll to the right),
    ``aileron_right`` / ``aileron_left`` (the same flaps one side at a time, trailing edge down
    > 0; δa is equivalent to aileron_right = −δa with aileron_left = +δa),
    ``rudder`` (δr > 0: trailing edge to port: nose-left yaw). ``thrust`` (N per propeller)
    acts along the local x of the propeller nodes (rigidly linked to the wing elastic axis).
    """

    structure: HaleStructure
    aero_map: AeroStructureMap
    wing_stations: list[int]  # node ids along the wing lattice, left tip -> right tip

    # ---- the flexgym.coupling.Aircraft protocol (what the aeroelastic engine reads) ----------
    @property
    def model(self) -> BeamModel:
        return self.structure.model

    @property
    def reference_node(self) -> int:
        return self.structure.root

    @property
    def right_wing(self) -> list[int]:
        return self.structure.right_wing

    @property
    def left_wing(self) -> list[int]:
        return self.structure.left_wing

    @property
    def thrust_nodes(self) -> tuple[int, int]:
        return self.structure.propellers


def _station_axes(points: np.ndarray, chord_dir: np.ndarray) -> np.ndarray:
    # c2 along the reference line (central differences), c1 the chord direction, c3 = c1 × c2
    tang = np.gradient(points, axis=0)
    tang /= np.linalg.norm(tang, axis=1)[:, None]
    c1 = np.broadcast_to(chord_dir, points.shape).copy()
    c1 -= np.einsum("ij,ij->i", c1, tang)[:, None] * tang
    c1 /= np.linalg.norm(c1, axis=1)[:, None]
    c3 = np.cross(c1, tang)
    return np.stack([c1, tang, c3], axis=2)


def build_hale(
    sigma: float = 1.5,
    pdih: float = 0.25,
    n_elements_semispan: int = 16,
    chordwise_panels: int = CHORDWISE_PANELS,
    dihedral_member: str = "flexible",
    payload_mass: float = PAYLOAD,
) -> HaleAircraft:
    """The HALE with its wing, tail and fin lattices (frame A: x forward, y right, z down).

    ``dihedral_member``: the reading of the paper's "rigidly-linked dihedral members",
    ``"flexible"`` (default) or ``"rigid"`` (see :func:`build_hale_structure`); ``payload_mass``
    (kg) as there.
    """
    hs = build_hale_structure(sigma, pdih, n_elements_semispan, dihedral_member, payload_mass)
    model = hs.model
    aft = np.array([-1.0, 0.0, 0.0])
    m = chordwise_panels
    # wing: one surface from the left tip to the right tip through the root
    stations = hs.left_wing[::-1] + hs.right_wing[1:]
    pts = model.nodes0[stations]
    n = len(stations) - 1
    wing = Surface.rectangular("wing", CHORD, m, n, elastic_axis=0.5, hinge=CONTROL_HINGE)
    inner = (1.0 - pdih) * SEMI_SPAN
    y = np.abs(pts[:, 1])
    flat = np.abs(pts[:, 2]) < 1e-9
    on = flat & (y >= AILERON_SPAN[0] * inner - 1e-9) & (y <= AILERON_SPAN[1] * inner + 1e-9)
    gain = np.where(on, -np.sign(pts[:, 1]), 0.0)  # right TE up for δa > 0
    # one-sided inputs (trailing edge down > 0 on that side): symmetric use for load alleviation
    sides = {"aileron_right": np.where(on & (pts[:, 1] > 0), 1.0, 0.0),
             "aileron_left": np.where(on & (pts[:, 1] < 0), 1.0, 0.0)}  # fmt: skip
    att = [SurfaceAttachment(wing, np.array(stations), np.zeros((n + 1, 3)),
                             _station_axes(pts, aft), "aileron", gain, sides)]  # fmt: skip
    # tail plane and fin: rigid, hung from the reference node (the root, at the origin of A)
    tail_pts = hs.fuselage_end + np.outer(
        np.linspace(-TAIL_SEMI_SPAN, TAIL_SEMI_SPAN, TAIL_SPANWISE_PANELS + 1), [0, 1, 0]
    )
    tail = Surface.rectangular("tail", TAIL_CHORD, m, TAIL_SPANWISE_PANELS, elastic_axis=0.5,
                               hinge=CONTROL_HINGE)  # fmt: skip
    nt = TAIL_SPANWISE_PANELS + 1
    att.append(SurfaceAttachment(tail, np.full(nt, hs.root), tail_pts - model.nodes0[hs.root],
                                 _station_axes(tail_pts, aft), "elevator"))  # fmt: skip
    fin_pts = hs.fuselage_end + np.outer(np.linspace(0.0, FIN_HEIGHT, FIN_SPANWISE_PANELS + 1),
                                         [0, 0, -1])  # fmt: skip
    fin = Surface.rectangular("fin", FIN_CHORD, m, FIN_SPANWISE_PANELS, elastic_axis=0.5,
                              hinge=CONTROL_HINGE)  # fmt: skip
    nf = FIN_SPANWISE_PANELS + 1
    # on the fin c3 points to port, and the lattice's δ > 0 moves the trailing edge to
    # starboard: gain −1 makes δr > 0 trailing edge to port
    att.append(SurfaceAttachment(fin, np.full(nf, hs.root), fin_pts - model.nodes0[hs.root],
                                 _station_axes(fin_pts, aft), "rudder", -np.ones(nf)))  # fmt: skip
    return HaleAircraft(hs, AeroStructureMap(att, model.n_nodes), stations)
