"""Flutter and divergence of a clamped wing by a speed sweep of the monolithic clamped system.

At each speed V the clamped wing (undeformed, α = 0, no gravity) gets its own monolithic
system (:func:`flexgym.linear.monolithic.build_clamped_system`) with the time step tied to
the lattice, Δt = c / (M V) (one chordwise panel per step, the wake panels as long as the bound
ones) and a wake of ``wake_chords`` chords (``wake_chords`` · M rows). The structural modes are
followed from their in-vacuo frequencies and shapes at the first speed: at each speed, the
shift-invert eigensolver is centred on the previous eigenvalue of the mode (mapped to the new
Δt) and the candidate whose structural eigenvector best matches the branch's previous shape
(modal assurance criterion) continues it. Flutter is the lowest speed where an
oscillatory branch crosses Re λ = 0, divergence where a branch's frequency has gone to zero and
its real eigenvalue crosses zero; both are interpolated linearly between sweep speeds.

Wings (:data:`WINGS`): ``"patil"``, the 16-m wing of Patil, Hodges & Cesnik (2001; PHC01 in
docs/references.md), ρ = 0.0889 kg/m³: flutter 32.21 m/s at 22.61 rad/s, divergence 37.29 m/s
with 2-D finite-state (Peters) strip aerodynamics; ``"goland"``, the clean Goland wing (GOL45),
ρ = 1.02 kg/m³: flutter 137 m/s at 70.7 rad/s by Goland's strip theory, ≈ 166 m/s with a 3-D
vortex lattice (SHARPy). A *mirrored* wing is modelled with both semi-spans clamped at a common
root and one lattice from tip to tip (the root a symmetry plane); only its symmetric modes are
followed. The 3-D UVLM includes the tip loss that strip theory omits, so it predicts higher
critical speeds (docs/stability.md).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from flexgym.aero.uvlm import WAKE_ENDS
from flexgym.aircraft.cantilever_wing import CantileverWing, cantilever_aero_map
from flexgym.aircraft.goland_wing import RHO_GOLAND, build_goland_wing
from flexgym.aircraft.patil_wing import build_patil_wing
from flexgym.linear.monolithic import MonolithicSystem, build_clamped_system, mirror_map
from flexgym.linear.stability import continuous, discrete_eigenvalues
from flexgym.structure.linear import clamped_modes

__all__ = ["FlutterResult", "flutter_sweep", "clamped_wing_system", "followed_modes", "WINGS",
           "PATIL_2001", "GOLAND_1945"]  # fmt: skip

#: Patil, Hodges & Cesnik (2001), Table 2 (linear, undeformed wing)
PATIL_2001 = {"flutter_speed": 32.21, "flutter_frequency": 22.61, "divergence_speed": 37.29}
#: Goland (1945) exact modes with Theodorsen strip theory, as quoted by Palacios & Epureanu
#: (2011) and the Aeroelasticity.jl documentation (docs/references.md#G3)
GOLAND_1945 = {"flutter_speed": 137.0, "flutter_frequency": 70.7}
RHO_PATIL = 0.0889  # kg/m³, 20 km


@dataclass(frozen=True)
class ClampedWingCase:
    """A wing for the sweep: its builder (n_elements, σ, mirrored) -> CantileverWing, its air
    density, whether the published 3-D analyses mirror it, and how many modes to follow."""

    build: Callable[[int, float, bool], CantileverWing]
    rho: float
    mirrored: bool
    n_modes: int


def _goland(n_elements: int, sigma: float, mirrored: bool) -> CantileverWing:
    if sigma != 1.0:
        raise ValueError(f"the Goland wing has no stiffness factor: sigma must be 1, got {sigma}")
    return build_goland_wing(n_elements, mirrored)


#: 4 modes on the Patil wing (bending, bending, torsion, edgewise); 2 on the Goland wing (first
#: bending and torsion, the flutter pair; the Δt cap follows the highest one, see flutter_sweep)
WINGS = {
    "patil": ClampedWingCase(lambda n, s, m: build_patil_wing(s, n, mirrored=m), RHO_PATIL,
                             False, 4),
    "goland": ClampedWingCase(_goland, RHO_GOLAND, True, 2),
}  # fmt: skip


def _case(wing: str) -> ClampedWingCase:
    if wing not in WINGS:
        raise ValueError(f"unknown wing {wing!r}: choose one of {sorted(WINGS)}")
    return WINGS[wing]


@dataclass
class FlutterResult:
    speeds: np.ndarray
    branches: np.ndarray  # (n_speeds, n_modes) complex λ of each followed structural mode
    rho: float
    settings: dict = field(default_factory=dict)
    #: (n_speeds, n_modes) modal assurance criterion of each branch's eigenvector with its
    #: shape at the previous speed (the in-vacuo mode at the first): how surely it was followed
    correlation: np.ndarray | None = None

    @property
    def critical(self) -> np.ndarray:
        """Least stable followed eigenvalue at each speed."""
        idx = np.argmax(self.branches.real, axis=1)
        return self.branches[np.arange(len(self.speeds)), idx]

    def crossing(self, kind: str) -> tuple[float, float] | None:
        """(speed, frequency) of the first zero crossing of Re λ of an oscillatory
        (``flutter``) or real (``divergence``) branch; None if none in the sweep."""
        best = None
        for j in range(self.branches.shape[1]):
            lam = self.branches[:, j]
            for i in range(len(self.speeds) - 1):
                a, b = lam[i], lam[i + 1]
                if not (a.real < 0.0 <= b.real):
                    continue
                real = abs(b.imag) < 1e-3 * max(1.0, abs(b))
                if (kind == "divergence") != real:
                    continue
                t = -a.real / (b.real - a.real)
                v = self.speeds[i] + t * (self.speeds[i + 1] - self.speeds[i])
                w = abs(a.imag) + t * (abs(b.imag) - abs(a.imag))
                if best is None or v < best[0]:
                    best = (float(v), float(w))
                break
        return best

    def describe(self, kind: str) -> str:
        c = self.crossing(kind)
        if c is None:
            return f"none in {self.speeds[0]:g}-{self.speeds[-1]:g} m/s"
        return f"{c[0]:.2f} m/s" + (f", {c[1]:.2f} rad/s" if kind == "flutter" else "")


#: the least modal assurance criterion with which a branch counts as followed from one speed to
#: the next (followed branches score 0.95-1.0 on the coarse Patil wing; a branch lost to a too
#: large time step, ω Δt near π, scores 0.05-0.2)
MIN_CORRELATION = 0.5


class LostBranchWarning(UserWarning):
    """A followed mode's best candidate resembles its previous shape too little (MAC below
    :data:`MIN_CORRELATION`): the branch may have jumped to another root, and the crossings
    reported from it (e.g. "flutter: none") are not to be trusted."""


def _mac(phi: np.ndarray, q: np.ndarray) -> float:
    """Modal assurance criterion |φᴴ q|² / (|φ|² |q|²) of two structural vectors."""
    den = float(np.vdot(phi, phi).real * np.vdot(q, q).real)
    return float(abs(np.vdot(phi, q)) ** 2 / den) if den > 0 else 0.0


def followed_modes(wing: CantileverWing, n_modes: int) -> tuple[np.ndarray, np.ndarray]:
    """In-vacuo frequencies and shapes of the wing's lowest ``n_modes`` (symmetric ones only
    for a mirrored wing: its clamped halves vibrate independently, so each frequency comes
    twice; the symmetric member of each pair is its projection (q + S q)/2 under the
    reflection y -> −y)."""
    if not wing.mirrored:
        vac = clamped_modes(wing.model, n_modes)
        return vac.frequencies, vac.shapes
    vac = clamped_modes(wing.model, 2 * n_modes)
    perm, sign = mirror_map(wing.model)
    freqs, shapes = [], []
    for j in range(0, 2 * n_modes, 2):
        w = vac.frequencies[j : j + 2]
        if abs(w[1] - w[0]) > 1e-6 * w[0]:
            raise ValueError(f"mirrored wing: modes {j}, {j + 1} are not a pair ({w} rad/s)")
        pair = vac.shapes[:, j : j + 2]
        sym = 0.5 * (pair + sign[:, None] * pair[perm, :])
        k = int(np.argmax(np.linalg.norm(sym, axis=0)))
        freqs.append(w[0])
        shapes.append(sym[:, k] / np.linalg.norm(sym[:, k]))
    return np.array(freqs), np.column_stack(shapes)


def clamped_wing_system(speed: float, chordwise_panels: int = 8, wake_chords: float = 20.0,
                        n_elements: int = 16, sigma: float = 1.0, rho: float | None = None,
                        max_dt: float | None = None, *, wing: str = "patil",
                        mirrored: bool | None = None) -> MonolithicSystem:  # fmt: skip
    """Monolithic system of a clamped wing of :data:`WINGS` at ``speed``: Δt = c / (M V),
    capped at ``max_dt`` (Newmark's period error grows as (ω Δt)²/12: the cap keeps the
    structural frequencies of interest accurate at low speed), and ``wake_chords`` of wake.
    ``rho`` and ``mirrored`` default to the wing's own."""
    case = _case(wing)
    w = case.build(n_elements, sigma, case.mirrored if mirrored is None else mirrored)
    return _system(w, speed, chordwise_panels, wake_chords, case.rho if rho is None else rho,
                   max_dt)  # fmt: skip


def _system(w: CantileverWing, speed: float, chordwise_panels: int, wake_chords: float,
            rho: float, max_dt: float | None,
            wake_end: str = "semi-infinite") -> MonolithicSystem:  # fmt: skip
    amap = cantilever_aero_map(w, chordwise_panels)
    dt = w.chord / (chordwise_panels * speed)
    if max_dt is not None:
        dt = min(dt, max_dt)
    wake = max(2, int(round(wake_chords * w.chord / (speed * dt))))
    return build_clamped_system(w.model, amap, speed, rho, dt, wake, tip_node=w.nodes[-1],
                                wake_end=wake_end)  # fmt: skip


def flutter_sweep(
    speeds,
    *,
    wing: str = "patil",
    chordwise_panels: int = 8,
    wake_chords: float = 20.0,
    n_elements: int = 16,
    sigma: float = 1.0,
    rho: float | None = None,
    mirrored: bool | None = None,
    n_modes: int | None = None,
    candidates: int = 8,
    max_phase: float = 0.2,
    wake_end: str = "semi-infinite",
) -> FlutterResult:
    """Follow the lowest ``n_modes`` structural modes of ``wing`` over ``speeds`` (ascending,
    m/s); ``rho``, ``mirrored`` and ``n_modes`` default to the wing's own (:data:`WINGS`).

    Branches are followed by eigenvector: at each speed the candidate eigenvalues nearest the
    branch's previous one are compared by their structural part with the branch's previous
    shape (modal assurance criterion), each candidate going to one branch only. An extra
    branch holds the least stable real eigenvalue with structural content (divergence).
    Δt is capped so that ω Δt <= ``max_phase`` for the highest followed mode. The branches
    start from the in-vacuo modes at the first speed: start low enough for them to be still
    recognisable there (e.g. below ~40 % of the flutter speed on a coarse lattice).
    ``wake_end``: the semi-infinite wake (default: ``wake_chords`` of rows ending in a long
    closing row) or a finite one (``wake_chords`` and nothing beyond; flexgym.aero.uvlm)."""
    if wake_end not in WAKE_ENDS:
        raise ValueError(f"wake_end must be one of {WAKE_ENDS}, got {wake_end!r}")
    speeds = np.asarray(speeds, dtype=float)
    if speeds.ndim != 1 or speeds.size < 2 or np.any(np.diff(speeds) <= 0) or speeds[0] <= 0:
        raise ValueError("speeds must be at least two ascending positive values")
    case = _case(wing)
    mirrored = case.mirrored if mirrored is None else bool(mirrored)
    rho = case.rho if rho is None else float(rho)
    n_modes = case.n_modes if n_modes is None else int(n_modes)
    w = case.build(n_elements, sigma, mirrored)
    freqs, vac_shapes = followed_modes(w, n_modes)
    lam = 1j * freqs.astype(complex)
    shapes = [vac_shapes[:, j].astype(complex) for j in range(n_modes)]
    max_dt = max_phase / float(freqs.max())
    out = np.empty((speeds.size, n_modes + 1), dtype=complex)
    corr, dts = np.zeros((speeds.size, n_modes)), np.zeros(speeds.size)
    for i, v in enumerate(speeds):
        system = _system(w, v, chordwise_panels, wake_chords, rho, max_dt, wake_end)
        dts[i] = system.dt
        q = system.blocks["q"]
        taken: list[complex] = []
        for j in range(n_modes):
            z, vec = discrete_eigenvalues(system, candidates,
                                          shift=complex(np.exp(lam[j] * system.dt)))  # fmt: skip
            cand = continuous(z, system.dt)
            best, score = None, -1.0
            for k in range(z.size):
                c = complex(cand[k].real, abs(cand[k].imag))
                if any(abs(c - t) < 1e-9 * (1 + abs(c)) for t in taken):
                    continue
                mac = _mac(shapes[j], vec[q, k])
                if mac > score:
                    best, score = k, mac
            lam[j] = complex(cand[best].real, abs(cand[best].imag))
            shapes[j] = vec[q, best]
            taken.append(lam[j])
            corr[i, j] = score
        # static branch: least stable real eigenvalue near z = 1 with bending/torsion content
        z, vec = discrete_eigenvalues(system, candidates)
        cand = continuous(z, system.dt)
        real = [
            k
            for k in range(z.size)
            if abs(cand[k].imag) < 1e-6 * max(1.0, abs(cand[k]))
            and max(_mac(vac_shapes[:, m], vec[q, k]) for m in range(n_modes)) > 0.05
        ]
        out[i, :n_modes] = lam
        out[i, n_modes] = max((cand[k] for k in real), key=lambda c: c.real, default=np.nan)
    lost = []
    for j in range(n_modes):
        bad = np.flatnonzero(corr[:, j] < MIN_CORRELATION)
        if bad.size:
            i = int(bad[0])
            lost.append(f"branch {j} (in-vacuo {freqs[j]:.4g} rad/s) followed with MAC "
                        f"{corr[i, j]:.2f} < {MIN_CORRELATION} at {speeds[i]:g} m/s (Δt = "
                        f"{dts[i]:.3g} s, ω Δt = {freqs[j] * dts[i]:.2f})")  # fmt: skip
    if lost:
        warnings.warn(LostBranchWarning("; ".join(lost) + ": a branch may have jumped to another "
                                        "root; lower max_phase or start the sweep lower"),
                      stacklevel=2)  # fmt: skip
    settings = dict(wing=wing, chordwise_panels=chordwise_panels, wake_chords=wake_chords,
                    n_elements=n_elements, sigma=sigma, mirrored=mirrored, n_modes=n_modes,
                    max_dt=max_dt, in_vacuo_frequencies=freqs.tolist(),
                    wake_end=wake_end)  # fmt: skip
    return FlutterResult(speeds, out, rho, settings, corr)
