"""The largest peak root-moment reduction the gust task's actuators allow: a linear program.

Why: the load-alleviation target asks for ≥ 50 % reduction of the peak incremental wing-root
bending moment on every 1-cos gust of the env's range, and every controller flown misses it on
the shortest gusts (docs/agents.md). This module asks whether any controller could meet it.

The model: at the fast fidelity the response of ΔM_root (both wings) to the flap and elevator
deflection histories is linear and time-invariant about the trim (Eq. 14; the superposition is
checked, see :func:`superposition_error`). With h_f, h_e the responses to a unit deflection
pulse of one simulation step (both flaps together, elevator) and M_0 the open-loop gust
response, any deflection history δ gives M = M_0 + H_f δ_f + H_e δ_e (H: the Toeplitz matrices
of h). The actuators bound every history the env can produce: |δ| ≤ δ_max and
|δ_k − δ_{k−1}| ≤ rate Δt per simulation step, from the trim (the env moves each surface toward
its command by at most rate Δt per step; at the study's one simulation step per action these
are exactly the histories a controller can command). So the linear program

    minimize t  subject to  −t ≤ M_j ≤ t (every step j, both wings), the actuator bounds

gives the smallest peak any controller can reach with these surfaces, knowing the whole gust in
advance: an upper bound on the reduction 1 − t / max|M_0|. Its optimum is not unique; a second
program picks, among the histories within 1 % of the open-loop peak of it, the one of least
total deflection (what is flown below). Two variants:

* ``preview``: the deflections may start at t = 0 (the gust front is 10 m ahead, 0.33 s);
* ``from_arrival``: the deflections stay at trim until the gust first changes the aircraft's
  response (the first step where |M_0| or any output departs from trim): a bound for controllers
  that sense the gust, not see it coming, and act perfectly afterwards.

The optimal history is then flown through the env (actions that reproduce it exactly), which
gives a reduction some (non-causal) controller achieves: the flown and the linear-program peaks
agree to the superposition error. Symmetric flaps suffice: the gust and the aircraft are
symmetric and the problem convex, so the mirror average of an optimal asymmetric history is
optimal too.

Run ``python -m agents.gust_bound`` (writes agents/results/gust_bound.json).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np
import scipy.sparse as sp
from scipy.linalg import toeplitz
from scipy.optimize import linprog

import flexgym  # noqa: F401  (registers the ids)
from agents.classical import GLA_ID
from agents.fidelities import fidelity_kwargs
from agents.policies import STUDY_KWARGS
from flexgym import provenance

RESULTS = Path(__file__).resolve().parent / "results" / "gust_bound.json"
#: the gust grid: the env's medium range of lengths 2H (m) and amplitudes (m/s, up-gusts; the
#: linear model answers a down-gust with the mirror image)
LENGTHS = (10.0, 15.0, 20.0, 40.0, 80.0)
AMPLITUDES = (0.5, 1.0, 2.0)
PULSE = 1e-3  # rad: small against δ_max, large against round-off
CALM = (20.0, 0.0)  # a gust of zero amplitude: still air
SLACK = 0.01  # of the open-loop peak: the least-deflection history may exceed the best peak by it
#: an output departs from trim above this fraction of the open-loop peak (the gust's arrival)
ARRIVAL = 1e-6


def make_env(fidelity: str = "modal-linear", seconds: float = 6.0, **kwargs) -> gym.Env:
    """The gust env at the study's settings (agents.policies.STUDY_KWARGS: Δt = 0.05 s, one
    simulation step per action), so that the program's deflection histories are exactly those
    the controllers flown in the study can produce."""
    kw = {**STUDY_KWARGS[GLA_ID], **fidelity_kwargs(fidelity), **kwargs}
    steps = int(round(seconds / kw["dt"]))
    return gym.make(GLA_ID, max_episode_steps=steps, **kw)


def _limits(env) -> tuple[np.ndarray, np.ndarray]:
    acts = env.unwrapped.actuators
    return np.array([a.limit for a in acts]), np.array([a.rate for a in acts])


def fly(env, deflections: np.ndarray, gust: tuple[float, float]) -> np.ndarray:
    """ΔM_root (steps, 2) of the episode with the gust (length, amplitude) and the given
    deflection increments (steps, 2: both flaps, elevator; rad about the trim), each commanded
    exactly (the history must respect the actuator rates)."""
    limit, _ = _limits(env)
    env.reset(seed=0, options={"gust_length": gust[0], "gust_amplitude": gust[1]})
    trim = env.unwrapped.trim_outputs.root_bending
    rows = []
    for d_flap, d_elev in deflections:
        action = np.array([d_flap, d_flap, d_elev]) / limit
        _, _, term, trunc, info = env.step(action)
        if term:
            raise RuntimeError(f"the episode departed: {info['termination']}")
        rows.append(np.asarray(info["root_bending"]) - trim)
        if trunc:
            break
    return np.array(rows)


def pulse_responses(env, steps: int) -> np.ndarray:
    """(2 inputs, steps, 2 wings): ΔM_root per radian of a one-step deflection pulse of both
    flaps (input 0) and of the elevator (input 1), in still air, less the still-air flight
    without the pulse (the trim is steady to ~1e-4 of M_trim over 6 s, a drift as large as a
    small pulse's response)."""
    calm = fly(env, np.zeros((steps, 2)), CALM)
    out = np.zeros((2, steps, 2))
    for i in range(2):
        d = np.zeros((steps, 2))
        d[0, i] = PULSE
        out[i] = (fly(env, d, CALM) - calm) / PULSE
    return out


def _convolution(pulses: np.ndarray, i: int, w: int, n: int) -> np.ndarray:
    """H (n, n): ΔM_root of wing w per radian of input i's deflection history (lower
    triangular Toeplitz matrix of the pulse response)."""
    return toeplitz(pulses[i, :n, w], np.zeros(n))


def predict(m0: np.ndarray, pulses: np.ndarray, deflections: np.ndarray) -> np.ndarray:
    """M = M_0 + H_f δ_f + H_e δ_e (superposition of the pulse responses)."""
    n = m0.shape[0]
    m = m0.copy()
    for i in range(2):
        for w in range(2):
            m[:, w] += _convolution(pulses, i, w, n) @ deflections[:n, i]
    return m


def superposition_error(env, pulses: np.ndarray, gust: tuple[float, float], seed: int = 0,
                        scale: float = 0.5) -> float:  # fmt: skip
    """Largest |flown − superposed| ΔM_root over the largest flown |ΔM_root − the gust's|, for
    a random deflection history within the actuator bounds (``scale`` of δ_max, a new target
    every 10 steps, rate-limited): the nonlinearity the program neglects."""
    limit, rate = _limits(env)
    n = pulses.shape[1]
    rng = np.random.default_rng(seed)
    d = np.zeros((n, 2))
    step = rate[[0, 2]] * env.unwrapped.dt
    target = rng.uniform(-scale, scale, (n // 10 + 1, 2)) * limit[[0, 2]]
    for k in range(n):
        prev = d[k - 1] if k else np.zeros(2)
        d[k] = prev + np.clip(target[k // 10] - prev, -step, step)
    m0 = fly(env, np.zeros((n, 2)), gust)
    flown = fly(env, d, gust)
    return float(np.abs(flown - predict(m0, pulses, d)).max() / np.abs(flown - m0).max())


def best_peak(env, m0: np.ndarray, pulses: np.ndarray, start: int = 0):
    """The linear programs of the module docstring, the deflections held at trim before step
    ``start``: (the smallest peak |ΔM_root|, the peak of the least-deflection history within
    SLACK of it, that history (steps, 2: rad))."""
    limit, rate = _limits(env)
    n = m0.shape[0]
    dmax = limit[[0, 2]]
    dstep = rate[[0, 2]] * env.unwrapped.dt
    # scaled unknowns (entries of order one: HiGHS fails to certify the unscaled problem):
    # x = δ / δ_max in [−1, 1], τ = t / max|M_0|
    scale = float(np.abs(m0).max())
    nv = 2 * n + 1  # x_f (n), x_e (n), τ
    blocks, rhs = [], []
    for w in range(2):
        h = sp.hstack([sp.csr_matrix(_convolution(pulses, i, w, n) * dmax[i] / scale)
                       for i in range(2)])  # fmt: skip
        t_col = sp.csr_matrix(np.ones((n, 1)))
        blocks += [sp.hstack([h, -t_col]), sp.hstack([-h, -t_col])]  # ±(M0 + H δ) ≤ t
        rhs += [-m0[:, w] / scale, m0[:, w] / scale]
    diff = sp.eye(n) - sp.eye(n, k=-1)  # δ_k − δ_{k−1}, δ_{−1} = 0 (trim)
    for i in range(2):
        sel = sp.csr_matrix((np.ones(n), (np.arange(n), np.arange(n) + i * n)), shape=(n, nv))
        blocks += [diff @ sel, -(diff @ sel)]
        rhs += [np.full(n, dstep[i] / dmax[i])] * 2
    bounds = [(-1.0, 1.0)] * (2 * n) + [(0.0, None)]
    for k in range(min(start, n)):
        bounds[k] = bounds[n + k] = (0.0, 0.0)
    a_ub, b_ub = sp.vstack(blocks).tocsr(), np.concatenate(rhs)
    c = np.zeros(nv)
    c[-1] = 1.0
    res = linprog(c, A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs")
    if res.status != 0:
        raise RuntimeError(f"the linear program failed: {res.message}")
    # the optimum is not unique (a perfect cancellation can be reached by large opposing flap
    # and elevator deflections, where the neglected nonlinearity is largest): among the
    # histories within SLACK of the best peak, the one of least total |x|, with s ≥ |x|
    tau = float(res.x[-1])
    eye = sp.eye(2 * n)
    a2 = sp.vstack([
        sp.hstack([a_ub, sp.csr_matrix((a_ub.shape[0], 2 * n))]),
        sp.hstack([eye, sp.csr_matrix((2 * n, 1)), -eye]),
        sp.hstack([-eye, sp.csr_matrix((2 * n, 1)), -eye]),
    ]).tocsr()  # fmt: skip
    b2 = np.concatenate([b_ub, np.zeros(4 * n)])
    bounds2 = bounds[:-1] + [(0.0, tau + SLACK)] + [(0.0, 1.0)] * (2 * n)
    c2 = np.r_[np.zeros(nv), np.ones(2 * n)]
    res = linprog(c2, A_ub=a2, b_ub=b2, bounds=bounds2, method="highs")
    if res.status != 0:
        raise RuntimeError(f"the least-deflection linear program failed: {res.message}")
    history = np.column_stack([res.x[:n] * dmax[0], res.x[n : 2 * n] * dmax[1]])
    chosen = float(np.abs(predict(m0, pulses, history)).max())
    return tau * scale, chosen, history


def gust_bound(env, pulses: np.ndarray, calm: np.ndarray, gust: tuple[float, float]) -> dict:
    """Open-loop peak, and for each variant the program's peak, the flown peak of its optimal
    history and both reductions; ``calm``: the still-air ΔM_root (its drift is not the gust's
    arrival)."""
    n = pulses.shape[1]
    m0 = fly(env, np.zeros((n, 2)), gust)
    peak0 = float(np.abs(m0).max())
    moved = np.flatnonzero(np.abs(m0 - calm).max(axis=1) > ARRIVAL * peak0)
    arrival = int(moved[0]) if moved.size else n
    row = {"gust_length": gust[0], "gust_amplitude": gust[1], "open_loop_peak": peak0,
           "arrival_step": arrival, "arrival_time": (arrival + 1) * env.unwrapped.dt}  # fmt: skip
    for name, start in (("preview", 0), ("from_arrival", arrival)):
        peak, chosen, d = best_peak(env, m0, pulses, start)
        flown = float(np.abs(fly(env, d, gust)).max())
        row[name] = {"peak": peak, "reduction": 1.0 - peak / peak0, "chosen_peak": chosen,
                     "chosen_reduction": 1.0 - chosen / peak0, "flown_peak": flown,
                     "flown_reduction": 1.0 - flown / peak0,
                     "max_flap_deg": float(np.degrees(np.abs(d[:, 0]).max())),
                     "max_elevator_deg": float(np.degrees(np.abs(d[:, 1]).max()))}  # fmt: skip
    return row


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fidelity", default="modal-linear")
    ap.add_argument("--out", type=Path, default=RESULTS)
    provenance.add_dirty_option(ap)
    args = ap.parse_args(argv)
    prov = provenance.start(Path(__file__).resolve().parents[1], args.allow_dirty)
    env = make_env(args.fidelity)
    steps = int(round(env.unwrapped.time_limit / env.unwrapped.dt))
    pulses = pulse_responses(env, steps)
    calm = fly(env, np.zeros((steps, 2)), CALM)
    check = {f"{s:g}": superposition_error(env, pulses, CALM, scale=s) for s in (0.1, 0.5, 1.0)}
    rows = []
    for length in LENGTHS:
        for amplitude in AMPLITUDES:
            r = gust_bound(env, pulses, calm, (length, amplitude))
            rows.append(r)
            print(f"2H = {length:5.1f} m, U = {amplitude:3.1f} m/s: open loop "
                  f"{r['open_loop_peak']:7.2f} N m; bound with preview "
                  f"{100 * r['preview']['reduction']:5.1f} % (least deflection "
                  f"{100 * r['preview']['chosen_reduction']:5.1f} %, flown "
                  f"{100 * r['preview']['flown_reduction']:5.1f} %), from the gust's arrival "
                  f"{100 * r['from_arrival']['reduction']:5.1f} % (least deflection "
                  f"{100 * r['from_arrival']['chosen_reduction']:5.1f} %, flown "
                  f"{100 * r['from_arrival']['flown_reduction']:5.1f} %)", flush=True)  # fmt: skip
    out = {"fidelity": args.fidelity, "dt": env.unwrapped.dt, "steps": steps,
           "pulse_rad": PULSE, "superposition_error": check, "gusts": rows}  # fmt: skip
    args.out.parent.mkdir(parents=True, exist_ok=True)
    prov.write_json(args.out, out)
    print(f"superposition error (still air, deflections up to 0.1 / 0.5 / 1 of δ_max): {check} of "
          f"the flown peak; wrote {args.out}")  # fmt: skip
    return out


if __name__ == "__main__":
    main()
