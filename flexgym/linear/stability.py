"""Stability of the monolithic discrete-time system: eigenvalues, damping, named modes.

The descriptor system E z_{n+1} = A z_n (:mod:`flexgym.linear.monolithic`) has the
generalized eigenproblem A v = z E v. Its eigenvalues near the flight-dynamics and low
aeroelastic region (z close to 1) are found by shift-invert Arnoldi on the sparse pencil,

    (A − σ E)^-1 E v = μ v,   z = σ + 1/μ,

(one sparse LU of A − σE, no dense eigensolve of the thousands of wake states), and mapped to
continuous time by λ = ln(z)/Δt (principal branch: exact for |Im λ| Δt < π), with frequency
ω = |Im λ| and damping ratio ζ = −Re λ / |λ|.

Modes are named from their eigenvectors, not their frequencies (docs/stability.md, "Mode
names", has the rules and the tests against independent classifications):

* shares: the rigid and elastic energies (the mean-axes momentum's kinetic energy against the
  elastic kinetic and strain energy, joules), the elastic part's kinetic/strain ratio
  (quasi-static or vibrating), the bound circulation's wake-induced part against its
  motion-induced part, the symmetry under y -> −y;
* flight modes: seeded on the same linearization frozen in its trimmed shape (the rigid
  aircraft's rules there), carried to the roots whose rigid motion correlates best (MAC) —
  or, along a root locus, carried from the neighbouring case (``reference``);
* the rest: aerodynamic lag (quasi-static structure, wake-driven circulation, or neither rigid
  nor elastic energy dominating 2:1), else elastic: (anti)symmetric + the dominant wing shape,
  numbered by |λ| within its class ("overdamped" when real).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from flexgym.linear.equilibration import equilibration
from flexgym.linear.monolithic import MonolithicSystem
from flexgym.threads import limited

__all__ = ["Mode", "StabilityError", "discrete_eigenvalues", "frozen_shape_system", "modes",
           "mode_table", "plot_modes"]  # fmt: skip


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
    #: the rigid motion's pattern (mean-axes velocities, angular ones × semi-span, m/s): what
    #: carries a flight-mode name from one case to the next (kept when ``vector`` is dropped)
    rigid_motion: np.ndarray | None = None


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


#: stiffness factor of the frozen-shape reference (the elastic frequencies x 100)
FROZEN_STIFFENING = 1e4
#: an elastic-dominated root is "aerodynamic" when the structure follows the flow
#: quasi-statically: kinetic / strain energy of its elastic part below this (a free vibration
#: has them equal; the stiff wing under a wake root, σ = 5000: 1e-4 to 1e-2)
QUASI_STATIC = 0.1
#: a root is "aerodynamic" when its bound circulation is this many times the part its own
#: motion induces (the rest is the wake's)
WAKE_DRIVEN = 30.0
#: least rigid-motion correlation (MAC) to carry a flight-mode name
MIN_FLIGHT_MAC = 0.5
#: an elastic name needs the elastic energy to be at least twice the rigid one (rigid fraction
#: below 1/3); a root in between that carries no flight name is one of the wake's lag roots
#: mixing both (σ = 1.5: −13.3 ± 4.6i, rigid 0.45, correlates < 0.45 with every in-vacuo mode)
ELASTIC_MAX_RIGID = 1.0 / 3.0


class _Energy:
    """The structural matrices that split an eigenvector's energy (see :func:`modes`)."""

    def __init__(self, system: MonolithicSystem):
        bl, ns = system.blocks, system.n_struct
        E = system.E.tocsr()
        self.ok = "stiffness" in system.info
        if not self.ok:
            return
        mass = E[bl["a"], :][:, bl["a"]].toarray()  # R3's block: M a_{n+1}
        k = system.info["stiffness"]
        k = (k.toarray() if sp.issparse(k) else np.asarray(k))[:ns, :ns]
        self.k = 0.5 * (k + k.T)
        if system.free_flying:
            m_rr, m_rs = mass[ns:, ns:], mass[ns:, :ns]
            self.coupling = np.linalg.solve(m_rr, m_rs)  # M_RR^-1 M_RS
            self.m_rr = m_rr
            self.m_el = mass[:ns, :ns] - m_rs.T @ self.coupling  # Schur complement
        else:
            self.coupling = None
            self.m_el = mass[:ns, :ns]
        self.kw = E[bl["bound"], :][:, bl["wake"]]
        self.kq = E[bl["bound"], :][:, bl["q"]]
        self.kv = E[bl["bound"], :][:, bl["v"]]


def _features(system: MonolithicSystem, v: np.ndarray, lam: complex, en: _Energy) -> dict:
    info, bl, ns = system.info, system.blocks, system.n_struct
    span = info.get("semispan", 1.0)
    chord = info.get("chord", 1.0)
    q = v[bl["q"]]
    qdot = v[bl["v"]][:ns]
    sym_el = asym_el = 0.0
    if system.mirror is not None:
        perm, sign = system.mirror
        mq = sign * q[perm]
        s, a = 0.5 * (q + mq), 0.5 * (q - mq)
        sym_el = float(np.sum(np.abs(s.reshape(-1, 6)[:, :3]) ** 2))
        asym_el = float(np.sum(np.abs(a.reshape(-1, 6)[:, :3]) ** 2))
    feat = dict(sym_el=sym_el, asym_el=asym_el, long=0.0, lat=0.0, rigid=np.zeros(6))
    # energies (J per the eigenvector's scale): rigid = the kinetic energy of the total
    # momentum, 1/2 b^H M_RR b with b = beta + M_RR^-1 M_RS qdot (the mean axes' velocity);
    # elastic = the rest of the kinetic energy, 1/2 qdot^H (M_SS - M_SR M_RR^-1 M_RS) qdot,
    # plus the strain energy 1/2 |q^H K q|. The two kinetic parts add up to 1/2 v^H M v exactly
    e_rig = 0.0
    if en.ok:
        e_kin = 0.5 * float(np.real(qdot.conj() @ en.m_el @ qdot))
        e_strain = 0.5 * float(abs(q.conj() @ en.k @ q))
        if system.free_flying:
            b = v[bl["v"]][ns:] + en.coupling @ qdot
            e_rig = 0.5 * float(np.real(b.conj() @ en.m_rr @ b))
        gw = en.kw @ v[bl["wake"]]
        gm = en.kq @ q + en.kv @ v[bl["v"]]
        wake_ratio = float(np.linalg.norm(gw) / max(np.linalg.norm(gm), 1e-300))
    else:  # no structural matrices: displacement norms (the elastic share by translations)
        e_kin = e_strain = float(np.sum(np.abs(q.reshape(-1, 6)[:, :3]) ** 2))
        wake_ratio = 0.0
    feat.update(e_rig=e_rig, e_kin=e_kin, e_strain=e_strain, wake_ratio=wake_ratio)
    if system.free_flying:
        beta = v[bl["v"]][ns:]
        eul = v[bl["euler"]]
        b = beta + (en.coupling @ qdot if en.ok else 0.0)
        feat["rigid"] = np.r_[b[:3], b[3:] * span]  # m/s: the rigid motion's pattern
        tr = beta[:3] / lam if abs(lam) > 1e-9 else np.zeros(3)
        long_ = np.array([tr[0], tr[2], eul[1] * span])
        lat = np.array([tr[1], eul[0] * span, eul[2] * span])
        feat.update(
            long=float(np.sum(np.abs(long_) ** 2)),
            lat=float(np.sum(np.abs(lat) ** 2)),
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
    return feat


_FLIGHT = ("phugoid", "short period", "Dutch roll", "roll oscillation", "spiral",
           "roll subsidence")  # fmt: skip


def _shares(f: dict, free: bool) -> tuple[float, float]:
    """(rigid energy fraction, symmetric fraction) of a root's features."""
    total = f["e_rig"] + f["e_kin"] + f["e_strain"]
    rig = f["e_rig"] / total if total > 0 else (1.0 if free else 0.0)
    if free:
        tot_sym = f["long"] + f["sym_el"]
        tot = tot_sym + f["lat"] + f["asym_el"]
    else:
        tot_sym, tot = f["sym_el"], f["sym_el"] + f["asym_el"]
    return rig, (tot_sym / tot if tot > 0 else 1.0)


def _flight_class(f: dict, lam: complex) -> str:
    """The rigid-aircraft name of a rigid-dominated root (the frozen-shape reference's rule)."""
    oscill = abs(lam.imag) > 1e-6 * max(1.0, abs(lam))
    if f["long"] >= f["lat"]:
        if not oscill:
            return "longitudinal real"
        return "phugoid" if f["du"] > f["dw"] else "short period"
    if oscill:
        # sideslip |δv|/V against the roll helix angle |p| b / (2V)
        return "Dutch roll" if f["dv"] >= f["p"] * f["span"] else "roll oscillation"
    if f["psi"] > f["phi"]:
        return "spiral"
    return "roll subsidence" if f["p"] > f["r"] else "lateral real"


def _is_heading(f: dict, lam: complex) -> bool:
    return abs(lam) < 1e-6 and f.get("psi", 0.0) > 10 * f.get("phi", 0.0)


def _mac(a: np.ndarray, b: np.ndarray) -> float:
    den = float(np.real(a.conj() @ a) * np.real(b.conj() @ b))
    return float(abs(a.conj() @ b) ** 2 / den) if den > 0 else 0.0


def frozen_shape_system(
    system: MonolithicSystem, factor: float = FROZEN_STIFFENING
) -> MonolithicSystem:
    """The same linearization with the elastic stiffness (K_SS, the trimmed shape's tangent)
    multiplied by ``factor``: the aircraft frozen in its trimmed shape, whose flight modes are
    those of a rigid aircraft (the elastic ones move out of the slow region, x √factor)."""
    bl, ns = system.blocks, system.n_struct
    k = sp.csr_matrix(system.info["stiffness"])
    k_ss = k[:ns, :ns]
    n, ra, cq = system.n_states, bl["a"].start, bl["q"].start
    add = sp.coo_matrix(((factor - 1.0) * k_ss).tocoo())
    extra = sp.csc_matrix((add.data, (add.row + ra, add.col + cq)), shape=(n, n))
    stiffer = sp.vstack([k_ss * factor, k[ns:, :]]).tocsr()
    return replace(system, E=(system.E + extra).tocsc(), _lu=None,
                   info={**system.info, "stiffness": stiffer})  # fmt: skip


def _modes_of(system: MonolithicSystem, k: int, shift) -> list[tuple[Mode, dict]]:
    z, vec = discrete_eigenvalues(system, k, shift)
    lam = continuous(z, system.dt)
    keep = np.isfinite(lam) & (lam.imag >= -1e-9)
    en = _Energy(system)
    out = []
    for zi, li, vi in zip(z[keep], lam[keep], vec.T[keep]):
        li = complex(li)
        f = _features(system, vi, li, en)
        rig, sym = _shares(f, system.free_flying)
        mag = abs(li)
        m = Mode("", li, complex(zi), float(abs(li.imag)),
                 float(-li.real / mag) if mag > 1e-6 else 0.0, rig, sym, vi,
                 f["rigid"] if system.free_flying else None)  # fmt: skip
        out.append((m, f))
    return out


def _lag(m: Mode) -> str:
    return "aerodynamic lag, " + ("longitudinal" if m.symmetric_fraction >= 0.5 else "lateral")


def _name_rigid_limit(found: list[tuple[Mode, dict]]) -> None:
    """Names of a (near-)rigid aircraft: each flight-mode class's least damped rigid-dominated
    root takes the class's name; the other members are the wake's aerodynamic-lag roots."""
    for m, f in found:
        if _is_heading(f, m.eigenvalue):
            m.name = "heading"
        elif m.rigid_fraction > 0.5:
            m.name = _flight_class(f, m.eigenvalue)
    for label in _FLIGHT:
        same = [m for m, _ in found if m.name == label]
        # the short period: the slowest pitch-heave pair (|λ|); the wake's lag pairs with the
        # same rigid pattern are faster (|λ| ≈ 0.2-0.5 V/c) though some are less damped
        # (σ = 5000: −3.53 ± 8.74i against the short period's −3.10 ± 1.87i)
        best = (min(same, key=lambda x: abs(x.eigenvalue)) if label == "short period" else
                max(same, key=lambda x: x.eigenvalue.real)) if same else None  # fmt: skip
        for m in same:
            if m is not best:
                m.name = _lag(m)
    # one roll mode: the roll subsidence of the rigid aircraft, or its oscillatory form
    roll = [m for m, _ in found if m.name in ("roll oscillation", "roll subsidence")]
    for m in roll:
        if m is not max(roll, key=lambda x: x.eigenvalue.real):
            m.name = _lag(m)


def _carry_flight_names(found: list[tuple[Mode, dict]], reference: list[Mode]) -> None:
    """Each named flight mode of ``reference`` goes to the root whose rigid motion correlates
    best with its own (MAC of the mean-axes velocities, angular ones × semi-span), greedily
    from the highest correlation, at least MIN_FLIGHT_MAC; a roll mode is called "roll
    subsidence" where its root is real and "roll oscillation" where it is a pair."""
    refs = [r for r in reference if r.name in _FLIGHT and r.rigid_motion is not None]
    pairs = []
    for i, (m, f) in enumerate(found):
        if m.name == "heading":
            continue
        for j, r in enumerate(refs):
            pairs.append((_mac(f["rigid"], r.rigid_motion), i, j))
    taken_i, taken_j = set(), set()
    for c, i, j in sorted(pairs, reverse=True):
        if c < MIN_FLIGHT_MAC:
            break
        if i in taken_i or j in taken_j:
            continue
        m = found[i][0]
        name = refs[j].name
        if name in ("roll oscillation", "roll subsidence"):
            name = "roll oscillation" if m.frequency > 0 else "roll subsidence"
        m.name = name
        taken_i.add(i)
        taken_j.add(j)


def modes(
    system: MonolithicSystem,
    k: int = 50,
    shift: float | None = None,
    reference: list[Mode] | None = None,
) -> list[Mode]:
    """Named modes (one of each complex pair, Im λ ≥ 0), sorted by frequency.

    Eigenvalues at z ≈ 0 (no continuous counterpart) are dropped. Names (docs/stability.md,
    "Mode names"): a free aircraft's flight modes are seeded on the same linearization frozen
    in its trimmed shape (:func:`frozen_shape_system`, named by the rigid aircraft's rules) and
    carried to the roots whose rigid motion correlates best with theirs; with ``reference``
    (the modes of a neighbouring case, e.g. the previous point of a root locus, vectors kept)
    they are carried from those instead. Then: λ = 0 with pure yaw is the heading; a root
    whose elastic part moves quasi-statically (kinetic/strain energy < QUASI_STATIC) or whose
    bound circulation is wake-driven (> WAKE_DRIVEN times its motion-induced part) is an
    aerodynamic-lag root; a remaining one with rigid energy fraction >= ELASTIC_MAX_RIGID
    (1/3) too; an elastic-dominated oscillatory root is (anti)symmetric + its dominant wing shape,
    numbered by frequency within its class; a real one is "overdamped" + that name."""
    found = _modes_of(system, k, shift)
    for m, f in found:
        if _is_heading(f, m.eigenvalue):
            m.name = "heading"
    if system.free_flying:
        if reference is None and _Energy(system).ok:
            frozen = _modes_of(frozen_shape_system(system), k, shift)
            _name_rigid_limit(frozen)
            reference = [m for m, _ in frozen]
        if reference is not None:
            _carry_flight_names(found, reference)
        else:
            _name_rigid_limit(found)
    mirrored = system.mirror is not None
    for m, f in found:
        if m.name:
            continue
        quasi_static = f["e_kin"] < QUASI_STATIC * f["e_strain"]
        if (
            quasi_static
            or f["wake_ratio"] > WAKE_DRIVEN
            or (system.free_flying and m.rigid_fraction >= ELASTIC_MAX_RIGID)
        ):
            m.name = _lag(m) if system.free_flying else "aerodynamic"
            continue
        prefix = ("symmetric " if m.symmetric_fraction >= 0.5 else "antisymmetric ") \
            if mirrored else ""  # fmt: skip
        shape = f.get("shape")
        kind = max(shape, key=shape.get) if shape else "elastic"
        m.name = f"{prefix}{kind}" if m.frequency > 0 else f"overdamped {prefix}{kind}"
    out = [m for m, _ in found]
    # ordinals by the natural frequency |λ| (the in-vacuo frequency's continuation: an
    # aerodynamically damped bending keeps |λ| near it while its Im λ falls)
    counts: dict[str, int] = {}
    for m in sorted(out, key=lambda m: abs(m.eigenvalue)):
        if m.name.startswith(("symmetric ", "antisymmetric ", "elastic")):
            counts[m.name] = counts.get(m.name, 0) + 1
            m.name = f"{m.name} {_ordinal(counts[m.name])}"
    out.sort(key=lambda m: (m.frequency, -m.eigenvalue.real))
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
