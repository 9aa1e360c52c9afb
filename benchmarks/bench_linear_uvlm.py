"""Linear UVLM and its balanced-truncation ROM: assembly and step times, growth with the
chordwise panel count M and the wake length, balancing cost, ROM error vs order.
Writes benchmarks/results/linear_uvlm.json.

Run:  python benchmarks/bench_linear_uvlm.py
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's flexgym

from flexgym import provenance  # noqa: E402
from flexgym.aero import UVLM, flat_wing  # noqa: E402
from flexgym.aero.linear import LinearUVLM  # noqa: E402
from flexgym.aero.reduced import balance, reduce_linear_uvlm, vertical_gust_stations  # noqa: E402
from flexgym.aircraft.hale import AIR_DENSITY, build_hale  # noqa: E402
from flexgym.provenance import best_time  # noqa: E402
from flexgym.structure import BeamState  # noqa: E402

RHO = AIR_DENSITY
V_AIR = -30.0 * np.array([np.cos(np.radians(4.0)), 0.0, np.sin(np.radians(4.0))])


def hale_u(p: np.ndarray, t: float) -> np.ndarray:
    """Body frame A (x forward, z down): air at 30 m/s, 4 deg incidence."""
    return np.broadcast_to(V_AIR, p.shape)


def hale_lattice():
    """The coupled simulation's HALE lattice (wing, tail, fin), undeformed."""
    ac = build_hale()
    return ac.aero_map.surfaces, ac.aero_map.vertices(BeamState.undeformed(ac.model.nodes0), {})


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def linear_case(surfs, X, u, dt, wake_panels, rho=RHO, n_steps=50) -> dict:
    """Assembly time, full-linear step time and nonlinear step time on one lattice."""
    s = UVLM(surfs, rho, wake_panels=wake_panels)
    s.start(X, u, dt=dt, from_steady=True)
    lin, t_asm = _timed(lambda: LinearUVLM(s, u, check_steady=False))
    x = lin.zero_state()
    uu = np.random.default_rng(0).normal(size=lin.layout.n_u) * 1e-3
    t_lin = best_time(lambda: lin.step(x, uu), n_steps)
    cp = s.checkpoint()

    def nl():
        s.restore(cp)
        s.step(X, u)

    t_nl = best_time(nl, 5)
    # coupling-style use: 20 input directions (e.g. modes and their rates), 6 total loads
    dirs = np.random.default_rng(1).normal(size=(lin.layout.n_u, 20))
    Cy, Du = lin.load_matrices()
    proj = lin.projected(dirs, Cy, Du)
    v = np.ones(20) * 1e-3
    t_proj = best_time(lambda: proj.step(x, v), n_steps)
    return {
        "projected_step_ms_20in_6out": 1e3 * t_proj,
        "bound_panels": lin.layout.n_r,
        "wake_rings": lin.layout.n_w,
        "states": lin.layout.n_x,
        "inputs": lin.layout.n_u,
        "assembly_s": t_asm,
        "linear_step_ms": 1e3 * t_lin,
        "nonlinear_step_ms": 1e3 * t_nl,
    }


def wing(M=4, N=8, K=40, alpha=3.0):
    surf, R, C = flat_wing("w", 8.0, 1.0, M, N, elastic_axis=0.0, hinge=0.75)
    X = surf.vertices(R, C)
    a = np.radians(alpha)

    def u(p, t):
        return np.broadcast_to([np.cos(a), 0.0, np.sin(a)], p.shape)

    return [surf], [X], u, 1.0 / M, K


def rom_study() -> dict:
    """AR = 8 wing (tests/test_aero_reduced.py case): error vs order, balancing cost."""
    surfs, X, u, dt, K = wing()
    s = UVLM(surfs, 1.0, wake_panels=K)
    s.start(X, u, dt=dt, from_steady=True)
    lin = LinearUVLM(s, u)
    Cy, Du = lin.load_matrices([0.25, 0.0, 0.0])
    y = lin.lattice_vertices[:, 1]
    root = np.zeros(lin.layout.n_y)
    root[2::3] = np.where(y > 0, y, 0.0)
    outputs = np.vstack([Cy[2], Cy[4], root])
    feed = np.vstack([Du[2], Du[4], np.zeros(lin.layout.n_u)])
    Xv = lin.lattice_vertices
    pat = np.zeros_like(Xv)
    pat[:, 2] = -np.clip(Xv[:, 0] - 0.75, 0.0, None)
    flap = np.zeros((lin.layout.n_u, 2))
    flap[lin.layout.displacement, 0] = pat.ravel()
    flap[lin.layout.velocity, 1] = pat.ravel()
    Bg, xs = vertical_gust_stations(lin)
    inputs = np.hstack([Bg, flap])
    A, B = lin.A, lin.B @ inputs
    C, D = outputs @ lin.C, outputs @ lin.D @ inputs + feed @ inputs
    timings = {}
    bal = None
    for method in ("scipy", "slycot"):
        try:
            b, t = _timed(lambda m=method: balance(A, B, C, D, lin.dt, m))
        except ImportError:
            continue
        timings[method] = t
        bal = bal or b
    omega = np.linspace(0.0, 2.0, 41)  # k = omega b / U up to 1
    Hf = (
        np.einsum("pk,wkm->wpm", outputs, lin.frequency_response(omega, inputs))
        + (feed @ inputs)[None]
    )
    ng = xs.size
    delay = np.exp(-1j * omega[:, None] * xs[None, :])

    def physical(H):
        return (
            np.einsum("wps,ws->wp", H[:, :, :ng], delay),
            H[:, :, ng] + 1j * omega[:, None] * H[:, :, ng + 1],
        )

    gf, ff = physical(Hf)
    n = 160
    t = dt * np.arange(1, n + 1)[:, None]
    xi = t - xs[None, :]
    ug = np.where((xi > 0) & (xi < 5.0), 0.005 * (1 - np.cos(2 * np.pi * xi / 5.0)), 0.0)
    yg = (outputs @ lin.simulate(ug @ Bg.T).T).T + ug @ (feed @ Bg).T
    uf = np.zeros((n, 2))
    uf[:, 0] = np.radians(1.0)
    yf = (outputs @ lin.simulate(uf @ flap.T).T).T + uf @ (feed @ flap).T

    def rel(a, b):
        return float(np.abs(a - b).max() / np.abs(b).max())

    table = []
    for r in (1, 2, 3, 4, 5, 6, 8, 10, 12, 16, 20, 30):
        rom = bal.truncate(r)
        gr, fr = physical(rom.frequency_response(omega))
        yr_g = rom.simulate(np.hstack([ug, np.zeros((n, 2))]))
        yr_f = rom.simulate(np.hstack([np.zeros((n, ng)), uf]))
        table.append(
            {
                "order": r,
                "freq_gust_lift": rel(gr[:, 0], gf[:, 0]),
                "freq_gust_root_moment": rel(gr[:, 2], gf[:, 2]),
                "freq_flap_pitch_moment": rel(fr[:, 1], ff[:, 1]),
                "freq_flap_lift": rel(fr[:, 0], ff[:, 0]),
                "time_1cos_gust_lift": rel(yr_g[:, 0], yg[:, 0]),
                "time_1cos_gust_root_moment": rel(yr_g[:, 2], yg[:, 2]),
                "time_flap_step_moment": rel(yr_f[:, 1], yf[:, 1]),
                "hsv_bound": rom.error_bound,
            }
        )
    rom = bal.truncate(8)
    x = np.zeros(rom.order)
    u1 = np.ones(rom.B.shape[1])
    return {
        "case": "AR=8, M=4, N=8, K=40, alpha=3 deg, 9 gust stations + flap (delta, delta_dot)",
        "full_states": lin.layout.n_x,
        "minimal_balanced_states": int(bal.A.shape[0]),
        "hsv_first_12": [float(v) for v in bal.hsv[:12]],
        "balance_s": timings,
        "error_vs_order": table,
        "rom_step_us_order8": 1e6 * best_time(lambda: rom.step(x, u1), 200),
    }


def balance_cost() -> list[dict]:
    """Balancing time against the state count (wake length), 11 inputs, 3 outputs."""
    out = []
    for K in (20, 40, 80, 160, 320):
        surfs, X, u, dt, _ = wing(K=K)
        s = UVLM(surfs, 1.0, wake_panels=K)
        s.start(X, u, dt=dt, from_steady=True)
        lin = LinearUVLM(s, u)
        Bg, _ = vertical_gust_stations(lin)
        Cy, _ = lin.load_matrices()
        A, B, C = lin.A, lin.B @ Bg, Cy[:3] @ lin.C
        D = Cy[:3] @ lin.D @ Bg
        row = {"wake_rows": K, "states": lin.layout.n_x}
        for method in ("scipy", "slycot"):
            if K > 160:
                continue  # dense O(n^3): minutes
            t0 = time.perf_counter()
            try:
                balance(A, B, C, D, lin.dt, method)
            except ImportError:
                continue
            row[f"{method}_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        reduce_linear_uvlm(lin, Bg, Cy[:3], order=8, method="snapshots")
        row["snapshots_s"] = time.perf_counter() - t0
        out.append(row)
    return out


def hale_rom() -> dict:
    """HALE lattice, 20 wake rows: ROM of gust stations -> total force and moment."""
    surfs, X = hale_lattice()
    s = UVLM(surfs, RHO, wake_panels=20)
    s.start(X, hale_u, dt=0.05, from_steady=True)
    lin = LinearUVLM(s, hale_u)
    Bg, xs = vertical_gust_stations(lin)
    Cy, Du = lin.load_matrices()
    out = {"states": lin.layout.n_x, "gust_stations": int(xs.size)}
    for method in ("snapshots", "scipy"):
        t0 = time.perf_counter()
        rom = reduce_linear_uvlm(lin, Bg, Cy, order=20, output_feedthrough=Du, method=method)
        out[f"{method}_s"] = time.perf_counter() - t0
        out[f"{method}_hsv_first_5"] = [float(v) for v in rom.hsv[:5]]
    return out


def main() -> None:
    prov = provenance.start_cli(Path(__file__).resolve().parents[1])  # refuse if dirty
    hale_surfs, hale_X = hale_lattice()
    dt = 0.05
    res = {
        "numba_threads": numba.get_num_threads(),
        "hale_dt0.05_wake20": linear_case(hale_surfs, hale_X, hale_u, dt, 20),
        "hale_rom": hale_rom(),
        "scaling_M_wing_wake10chords": [
            {"M": M, **linear_case(*wing(M=M, K=10 * M)[:4], 10 * M, rho=1.0)}
            for M in (2, 4, 8, 16)
        ],
        "scaling_wake_wing_M4": [
            {"wake_rows": K, **linear_case(*wing(K=K)[:4], K, rho=1.0)} for K in (10, 40, 160, 640)
        ],
        "rom": rom_study(),
        "balance_cost": balance_cost(),
    }
    path = Path(__file__).parent / "results" / "linear_uvlm.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    prov.write_json(path, res, indent=2)
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
