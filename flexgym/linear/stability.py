"""Stability of the monolithic discrete-time system: eigenvalues, damping, named modes.

The descriptor system E z_{n+1} = A z_n (:mod:`flexgym.linear.monolithic`) has the
generalized eigenproblem A v = z E v. Its eigenvalues near the flight-dynamics and low
aeroelastic region (z close to 1) are found by shift-invert Arnoldi on the sparse pencil,

    (A − σ E)^-1 E v = μ v,   z = σ + 1/μ,

(one sparse LU of A − σE, no dense eigensolve of the thousands of wake states), and mapped to
continuous time by λ = ln(z)/Δt (principal branch: exact for |Im λ| Δt < π), with frequency
ω = |Im λ| and damping ratio ζ = −Re λ / |λ|.

Modes are named from their eigenvectors, not their frequencies:

* rigid-body participation: attitude Θ times the semi-span and the translation δv/λ of A
  against the largest elastic nodal translation; a mode whose rigid fraction
  d_rig / (d_rig + d_el) exceeds one half is a flight-dynamics mode (on the very flexible wing,
  σ = 1.5, the roll subsidence carries as much wing bending as rigid roll: fraction 0.56);
* symmetry under the reflection y -> −y: longitudinal (δu, δw, θ; symmetric wing motion) or
  lateral (δv, φ, ψ; antisymmetric wing motion);
* flight-dynamics modes: longitudinal oscillatory -> phugoid when the speed change dominates
  the normal velocity, else short period; lateral oscillatory -> Dutch roll when the sideslip
  |δv|/V exceeds the roll helix angle |p| b/(2V), else a roll oscillation (roll coupled with
  wing bending); lateral
  real -> heading (λ = 0, pure ψ), spiral (heading change larger than the bank) or roll
  subsidence (roll rate larger than yaw rate); each name goes to the least damped mode of its
  class, the other members being the wake's aerodynamic-lag modes;
* elastic modes: (anti)symmetric + dominant wing shape (out-of-plane bending, in-plane bending,
  torsion), numbered by frequency within their class; modes whose structural motion is
  negligible against their circulation are "aerodynamic".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from flexgym.linear.equilibration import equilibration
from flexgym.linear.monolithic import MonolithicSystem
from flexgym.threads import limited

__all__ = ["Mode", "StabilityError", "discrete_eigenvalues", "modes", "mode_table",
           "plot_modes"]  # fmt: skip


class StabilityError(RuntimeError):
    """The eigensolver failed or returned non-finite values (with the shift used)."""


@dataclass
class Mode:
    name: str
    eigenvalue: complex  # continuous time λ (1/s)
    z: complex  # discrete
    frequency: float  # |Im λ| rad/s
    damping: float  # ζ = −Re λ / |λ|
    rigid_fraction: float
    symmetric_fraction: float
    vector: np.ndarray


@limited  # ARPACK's dense updates: one BLAS thread unless set (flexgym.threads)
def discrete_eigenvalues(
    system: MonolithicSystem, k: int = 50, shift: complex | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` eigenvalues z of A v = z E v closest to ``shift`` (default exp(−0.01 Δt), just
    inside z = 1, where the flight-dynamics and low elastic modes lie) and their vectors. A
    complex shift (e.g. exp(iω Δt) to look near a frequency ω) makes the solve complex.

    With a real shift the set is closed under conjugation: when the k-th closest eigenvalue is
    one of a complex pair (both lie at the same distance from the shift), its conjugate is
    added (k + 1 values), since which member Arnoldi returns is decided by round-off."""
    n = system.n_states
    if not 1 <= k < n - 1:
        raise ValueError(f"k must be in [1, {n - 2}], got {k}")
    sigma = complex(np.exp(-0.01 * system.dt) if shift is None else shift)
    dtype = float if sigma.imag == 0.0 else complex
    if dtype is float:
        sigma = sigma.real
    # equilibrate: the pencil mixes stiffness rows (~EA) with kinematic rows (~1); row and
    # column scaling leaves the eigenvalues unchanged and keeps the LU (and the eigenvectors'
    # backward error) at round-off
    rs, cs = equilibration(system.A, system.E)
    pencil = (sp.diags(rs) @ (system.A - sigma * system.E) @ sp.diags(cs)).tocsc()
    try:
        lu = spla.splu(pencil)
    except RuntimeError as exc:
        raise StabilityError(f"A − σE is singular at the shift σ = {sigma:.6g}: {exc}") from exc
    E = (sp.diags(rs) @ system.E).tocsr()
    op = spla.LinearOperator((n, n), matvec=lambda x: cs * lu.solve(E @ x), dtype=dtype)
    try:
        # a fixed start vector: the same system gives the same eigenvalues to the last digit
        start = np.random.default_rng(0).standard_normal(n).astype(dtype)
        mu, vec = spla.eigs(op, k=k, which="LM", ncv=min(n - 1, max(2 * k + 20, 80)), tol=1e-10,
                            v0=start)  # fmt: skip
    except spla.ArpackError as exc:
        raise StabilityError(f"shift-invert Arnoldi failed at σ = {sigma:.6g}: {exc}") from exc
    z = sigma + 1.0 / mu
    if not np.all(np.isfinite(z)) or not np.all(np.isfinite(vec)):
        raise StabilityError(f"non-finite eigenvalues at the shift σ = {sigma:.6g}")
    if dtype is float:
        lone = _unpaired(z)
        z, vec = np.r_[z, z[lone].conj()], np.hstack([vec, vec[:, lone].conj()])
    return z, vec


def _unpaired(z: np.ndarray, rtol: float = 1e-8) -> np.ndarray:
    """Indices of the complex values of ``z`` whose conjugate is not among them."""
    out = []
    for i in np.flatnonzero(np.abs(z.imag) > rtol * np.maximum(1.0, np.abs(z))):
        if not np.any(np.abs(z - z[i].conj()) <= rtol * max(1.0, abs(z[i]))):
            out.append(i)
    return np.array(out, dtype=np.int64)


def continuous(z: np.ndarray, dt: float) -> np.ndarray:
    """λ = ln(z)/Δt; z = 0 (the Newmark and wake-shift roots) maps to −inf."""
    z = np.asarray(z, dtype=complex)
    with np.errstate(divide="ignore"):
        return np.where(np.abs(z) > 1e-300, np.log(z + 0j) / dt, -np.inf)


def _ordinal(n: int) -> str:
    return {1: "1st", 2: "2nd", 3: "3rd"}.get(n, f"{n}th")


def _features(system: MonolithicSystem, v: np.ndarray, lam: complex) -> dict:
    info, bl, ns = system.info, system.blocks, system.n_struct
    span = info.get("semispan", 1.0)
    chord = info.get("chord", 1.0)
    q = v[bl["q"]]
    trans = q.reshape(-1, 6)[:, :3]
    d_el = float(np.abs(trans).max(initial=0.0))
    sym_el = asym_el = 0.0
    if system.mirror is not None:
        perm, sign = system.mirror
        mq = sign * q[perm]
        s, a = 0.5 * (q + mq), 0.5 * (q - mq)
        sym_el = float(np.sum(np.abs(s.reshape(-1, 6)[:, :3]) ** 2))
        asym_el = float(np.sum(np.abs(a.reshape(-1, 6)[:, :3]) ** 2))
    feat = dict(d_el=d_el, sym_el=sym_el, asym_el=asym_el, long=0.0, lat=0.0, d_rig=0.0)
    if system.free_flying:
        beta = v[bl["v"]][ns:]
        eul = v[bl["euler"]]
        tr = beta[:3] / lam if abs(lam) > 1e-9 else np.zeros(3)
        long_ = np.array([tr[0], tr[2], eul[1] * span])
        lat = np.array([tr[1], eul[0] * span, eul[2] * span])
        feat.update(
            long=float(np.sum(np.abs(long_) ** 2)),
            lat=float(np.sum(np.abs(lat) ** 2)),
            d_rig=float(np.sqrt(np.sum(np.abs(long_) ** 2) + np.sum(np.abs(lat) ** 2))),
            du=abs(beta[0]), dw=abs(beta[2]), phi=abs(eul[0]), psi=abs(eul[2]),
            p=abs(beta[3]), r=abs(beta[5]), dv=abs(beta[1]), span=span,
        )  # fmt: skip
    # wing shape: out-of-plane (z), in-plane (x) translations, torsion (Ψ_y × chord/2)
    nodes = info.get("wing_dofs")
    if nodes is not None:
        w = q.reshape(-1, 6)[nodes]
        feat["shape"] = {
            "bending": float(np.sum(np.abs(w[:, 2]) ** 2)),
            "in-plane bending": float(np.sum(np.abs(w[:, 0]) ** 2)),
            "torsion": float(np.sum(np.abs(w[:, 4] * 0.5 * chord) ** 2)),
        }
    gb = v[bl["bound"]]
    feat["aero"] = float(np.abs(gb).max(initial=0.0)) / (info.get("speed", 1.0) * chord)
    return feat


_FLIGHT = ("phugoid", "short period", "Dutch roll", "roll oscillation", "spiral",
           "roll subsidence")  # fmt: skip


def _name(f: dict, lam: complex, free: bool, mirrored: bool) -> tuple[str, float, float]:
    """Provisional name from the eigenvector features (see the module docstring)."""
    oscill = abs(lam.imag) > 1e-6 * max(1.0, abs(lam))
    rig = f["d_rig"] / max(f["d_rig"] + f["d_el"], 1e-300)
    if free:
        tot_sym = f["long"] + f["sym_el"]
        tot = tot_sym + f["lat"] + f["asym_el"]
    else:
        tot_sym, tot = f["sym_el"], f["sym_el"] + f["asym_el"]
    sym = tot_sym / tot if tot > 0 else 1.0
    if max(f["d_rig"], f["d_el"]) < 1e-3 * f["aero"]:
        return "aerodynamic", rig, sym
    if free and rig > 0.5:
        if f["long"] >= f["lat"]:
            if not oscill:
                return "longitudinal real", rig, sym
            return ("phugoid" if f["du"] > f["dw"] else "short period"), rig, sym
        if abs(lam) < 1e-6 and f["psi"] > 10 * f["phi"]:
            return "heading", rig, sym
        if oscill:
            # sideslip |δv|/V against the roll helix angle |p| b / (2V)
            dutch = f["dv"] >= f["p"] * f["span"]
            return ("Dutch roll" if dutch else "roll oscillation"), rig, sym
        if f["psi"] > f["phi"]:
            return "spiral", rig, sym
        return ("roll subsidence" if f["p"] > f["r"] else "lateral real"), rig, sym
    prefix = ("symmetric " if sym >= 0.5 else "antisymmetric ") if mirrored else ""
    shape = f.get("shape")
    kind = max(shape, key=shape.get) if shape else "elastic"
    return f"{prefix}{kind}", rig, sym


def modes(system: MonolithicSystem, k: int = 50, shift: float | None = None) -> list[Mode]:
    """Named modes (one of each complex pair, Im λ ≥ 0), sorted by frequency.

    Eigenvalues at z ≈ 0 (no continuous counterpart) are dropped. Each flight-dynamics name
    goes to the least damped mode of its class (largest Re λ); the other, heavily damped
    members of a class are the aerodynamic-lag modes the wake adds to the rigid body
    ("aerodynamic lag, longitudinal/lateral"). Elastic modes are numbered by frequency."""
    z, vec = discrete_eigenvalues(system, k, shift)
    lam = continuous(z, system.dt)
    keep = np.isfinite(lam) & (lam.imag >= -1e-9)
    out = []
    for zi, li, vi in zip(z[keep], lam[keep], vec.T[keep]):
        f = _features(system, vi, complex(li))
        name, rig, sym = _name(f, complex(li), system.free_flying, system.mirror is not None)
        mag = abs(li)
        out.append(Mode(name, complex(li), complex(zi), float(abs(li.imag)),
                        float(-li.real / mag) if mag > 1e-6 else 0.0, rig, sym, vi))  # fmt: skip
    for label in _FLIGHT:
        same = [m for m in out if m.name == label]
        if len(same) > 1:
            best = max(same, key=lambda m: m.eigenvalue.real)
            for m in same:
                if m is not best:
                    m.name = "aerodynamic lag, " + (
                        "longitudinal" if m.symmetric_fraction >= 0.5 else "lateral"
                    )
    for m in out:
        if m.name in ("longitudinal real", "lateral real"):
            m.name = "aerodynamic lag, " + m.name.split()[0]
    out.sort(key=lambda m: (m.frequency, -m.eigenvalue.real))
    counts: dict[str, int] = {}
    for m in out:
        if m.name.startswith(("symmetric ", "antisymmetric ", "elastic")):
            counts[m.name] = counts.get(m.name, 0) + 1
            m.name = f"{m.name} {_ordinal(counts[m.name])}"
    return out


def mode_table(mode_list: list[Mode]) -> str:
    """Plain-text table: name, λ, frequency (rad/s and Hz), damping ratio."""
    lines = [f"{'mode':32s} {'Re lambda':>11s} {'Im lambda':>11s} {'omega rad/s':>11s} "
             f"{'f Hz':>8s} {'zeta':>8s}"]  # fmt: skip
    for m in mode_list:
        lines.append(
            f"{m.name:32s} {m.eigenvalue.real:11.5f} {m.eigenvalue.imag:11.5f} "
            f"{m.frequency:11.4f} {m.frequency / (2 * np.pi):8.4f} {m.damping:8.4f}"
        )
    return "\n".join(lines)


def plot_modes(mode_list: list[Mode], path, title: str = "", xlim=None, ylim=None) -> None:
    """Eigenvalue map (Re λ, Im λ) with the flight-dynamics and elastic modes labelled."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5))
    for m in mode_list:
        lag = m.name.startswith("aerodynamic")
        ax.plot(m.eigenvalue.real, m.eigenvalue.imag, "x" if lag else "o",
                color="0.6" if lag else "C0", ms=5)  # fmt: skip
        if not lag:
            ax.annotate(m.name, (m.eigenvalue.real, m.eigenvalue.imag), fontsize=7,
                        xytext=(3, 3), textcoords="offset points")  # fmt: skip
    ax.axvline(0.0, color="k", lw=0.6)
    ax.set(xlabel="Re λ (1/s)", ylabel="Im λ (rad/s)", title=title)
    if xlim:
        ax.set_xlim(*xlim)
    if ylim:
        ax.set_ylim(*ylim)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
