"""The earliest any controller could level the wings: a linear-programming bound for the roll task.

Why: the roll LQR family recovers the medium and hard evaluation episodes of
flexgym/RollRecovery-v1 in about 3 and 6 s (agents/results/pareto_roll.json) and the RL agents
later. This module asks how early any controller could, with the aileron, rudder and elevator
within their deflection and rate limits and the whole episode known in advance.

The model (as agents/gust_bound.py for the gust task): the bank response φ_k (after agent step
k) of the fast fidelity (modal-reduced, the v1 default; Δt = 0.05 s, one simulation step per
action) to the deflection histories about the trim is taken linear and time-invariant:
φ = φ_0 + Σ_i H_i δ_i, with φ_0 the episode's own open-loop flight from its banked start
(flown through the env: the nonlinear free response is exact) and H_i the lower-triangular
Toeplitz matrices of the env's response to a one-step pulse of input i from the level trim.
What this neglects (the bank's effect on the control response, the nonlinear coupling) is
measured: the optimal history is flown through the env and the flown φ is compared with the
predicted one (``model_error``).

The actuators bound every history a controller can produce: |δ_k| ≤ δ_max and
|δ_k − δ_{k−1}| ≤ rate Δt per step, from the trim (the env moves each surface toward its
command by at most rate Δt per step; a history within these bounds is reproduced exactly by
commanding it). For an index m, the linear program "find δ within the actuator bounds with
|φ_j| ≤ 1 deg for every j ≥ m" is feasible for all m ≥ m* (feasibility is monotone in m), and
bisection gives m*: the recovery time T* = t_{m*−1} (the time of the last step with |φ| ≥ 1
deg, the quantity agents.batch_eval reports as ``time_to_recover``) is a lower bound on any
controller's recovery time on the linear model. At m*, the feasible history of least total
|δ|/δ_max is the one flown.

The return is not bounded here: the reward r = 1 − min(1, c) = max(0, 1 − c), with c a convex
quadratic of the state and action, is a convex (not concave) function of c, so its maximum is
not a convex program (see docs/agents.md, "Bounds for the roll task").

Run ``python -m agents.roll_bound --level medium`` and ``--level hard`` (two processes; each
writes agents/results/roll_bound_<level>.json in about 10 minutes of one core; without
``--level`` both levels go to agents/results/roll_bound.json).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import scipy.sparse as sp
from scipy.linalg import toeplitz
from scipy.optimize import linprog

import flexgym  # noqa: F401  (registers the ids)
from agents.batch_eval import episodes_cli
from agents.study import EVAL_SEED, RECOVERED_DEG, RESULTS

TASK = "flexgym/RollRecovery-v1"
LEVELS = ("medium", "hard")
EPISODES = 30
OUT = RESULTS / "roll_bound.json"
PULSE = 1e-3  # rad: small against δ_max, large against round-off
INPUTS = ("aileron", "rudder", "elevator")
#: the inputs of the programs: the elevator's bank response is nil at the symmetric trim (its
#: pulse response, stored as ``elevator_to_aileron``, is ~1e-8 of the aileron's), so it is held
#: at trim and the programs are a third smaller
ROLL_INPUTS = 2
FIRST_GUESS = 60  # steps: the search's start without a similar episode's m* (3 s)
TRIM_START = {"roll_deg": 0.0, "sideslip_deg": 0.0, "rates_deg": (0.0, 0.0, 0.0)}


class BoundError(RuntimeError):
    """A linear program of the bound failed (its HiGHS status and message attached)."""


def _venv(num_envs: int, difficulty: str = "medium"):
    return gym.make_vec(TASK, num_envs=num_envs, vectorization_mode="vector_entry_point",
                        difficulty=difficulty)  # fmt: skip


def limits(venv) -> tuple[np.ndarray, np.ndarray, float]:
    """(δ_max (rad), rate limit per step (rad), Δt) of the three surfaces."""
    env = venv.envs[0]
    acts = env.actuators[: len(INPUTS)]
    dt = float(env.dt)
    return np.array([a.limit for a in acts]), np.array([a.rate for a in acts]) * dt, dt


def _shipped_lqr():
    from agents.classical import LinearFeedback
    from agents.policies import TRAINED

    return LinearFeedback.load(TRAINED / "flexgym-RollRecovery-v0" / "classical" / "lqr.json")


def fly(venv, deflections: np.ndarray, seeds: list[int], options: dict | None = None,
        policy=None) -> dict:  # fmt: skip
    """Open-loop flight of every sub-env: deflection increments (envs, steps, 3: rad about the
    trim), each commanded exactly (the history must respect the actuator rates). Returns φ
    (envs, steps; rad, after each step), the deflections the env applied (rad about the trim)
    and the terminations. With ``policy`` (obs -> action), its actions are flown instead."""
    limit, _, _ = limits(venv)
    n_env, steps, _ = deflections.shape
    obs, _ = venv.reset(seed=seeds, options=options)
    trim = np.array([e._trim_surface[: len(INPUTS)] for e in venv.envs])
    phi = np.full((n_env, steps), np.nan)
    applied = np.full((n_env, steps, len(INPUTS)), np.nan)
    termination = [None] * n_env
    done = np.zeros(n_env, bool)
    for k in range(steps):
        if policy is None:
            action = deflections[:, k] / limit
        else:
            action = np.stack([policy(o) for o in obs])
        obs, _, term, trunc, info = venv.step(action.astype(np.float32))
        live = ~done
        phi[live, k] = np.radians(np.asarray(info["roll_deg"], float))[live]
        now = np.array([e._deflection[: len(INPUTS)] for e in venv.envs])
        applied[live, k] = (now - trim)[live]
        for i in np.flatnonzero(term & live):
            termination[i] = info["termination"][i]
        done |= term | trunc
        if done.all():
            break
    return {"phi": phi, "applied": applied, "termination": termination}


def pulse_flights(venv, steps: int, options: dict) -> np.ndarray:
    """(1 + 3, steps) φ of the trim flight (row 0) and of a one-step pulse of each input
    (rows 1-3), on a vector env of four sub-envs reset with ``options``."""
    d = np.zeros((1 + len(INPUTS), steps, len(INPUTS)))
    for i in range(len(INPUTS)):
        d[1 + i, 0, i] = PULSE
    return fly(venv, d, [0] * (1 + len(INPUTS)), options=options)["phi"]


def pulse_responses(steps: int) -> np.ndarray:
    """(3 inputs, steps): φ per radian of a one-step pulse of each input from the level trim,
    less the trim flight without it."""
    venv = _venv(1 + len(INPUTS))
    phi = pulse_flights(venv, steps, TRIM_START)
    venv.close()
    return (phi[1:] - phi[0]) / PULSE


def predict(phi0: np.ndarray, pulses: np.ndarray, deflections: np.ndarray) -> np.ndarray:
    """φ = φ_0 + Σ_i H_i δ_i (superposition of the pulse responses)."""
    n = phi0.shape[0]
    return phi0 + sum(toeplitz(pulses[i, :n], np.zeros(n)) @ deflections[:n, i]
                      for i in range(pulses.shape[0]))  # fmt: skip


def _program(phi0, pulses, dmax, dstep, first: int, rate_limited: bool = True):
    """(A_ub, b_ub, bounds) of "|φ_j| ≤ 1 deg for j ≥ first" on scaled unknowns x = δ/δ_max."""
    n, m = phi0.shape[0], pulses.shape[0]
    level = RECOVERED_DEG * math.pi / 180.0
    rows = slice(first, n)
    h = np.hstack([toeplitz(pulses[i, :n], np.zeros(n))[rows] * dmax[i] / level
                   for i in range(m)])  # fmt: skip
    target = phi0[rows] / level
    blocks = [sp.csr_matrix(h), sp.csr_matrix(-h)]
    rhs = [1.0 - target, 1.0 + target]
    if rate_limited:
        diff = sp.eye(n) - sp.eye(n, k=-1)  # δ_k − δ_{k−1}, δ_{−1} = 0 (the trim)
        for i in range(m):
            sel = sp.csr_matrix((np.ones(n), (np.arange(n), np.arange(n) + i * n)),
                                shape=(n, m * n))  # fmt: skip
            blocks += [diff @ sel, -(diff @ sel)]
            rhs += [np.full(n, dstep[i] / dmax[i])] * 2
    return sp.vstack(blocks).tocsr(), np.concatenate(rhs), [(-1.0, 1.0)] * (m * n)


def _solve(c, a, b, bounds):
    """HiGHS's interior-point method, then its dual simplex if that fails: the simplex stalled
    (> 30 s against 2 s) on the programs one or two steps from m*, where the feasible set
    shrinks to a point, and the interior-point method failed ("Solve error") on a few far
    from it; on the hard level's seed 1024 the interior-point method ran for over 20 minutes
    without an answer, hence its time limit. Returns the last result (status 0: solved, 2:
    infeasible, else failed)."""
    for method, options in (("highs-ipm", {"time_limit": 60.0}),
                            ("highs-ds", {"time_limit": 120.0})):
        res = linprog(c, A_ub=a, b_ub=b, bounds=bounds, method=method, options=options)
        if res.status in (0, 2):
            break
    return res


def feasible(phi0, pulses, dmax, dstep, first: int, rate_limited: bool = True) -> bool:
    """Whether some admissible history holds |φ_j| ≤ 1 deg for every j ≥ ``first``."""
    a, b, bounds = _program(phi0, pulses, dmax, dstep, first, rate_limited)
    res = _solve(np.zeros(a.shape[1]), a, b, bounds)
    if res.status == 2:
        return False
    if res.status != 0:
        raise BoundError(f"feasibility program from step {first} failed (status {res.status}): "
                         f"{res.message}")  # fmt: skip
    return True


def least_deflection(phi0, pulses, dmax, dstep, first: int, rate_limited: bool = True):
    """The feasible history (steps, 3: rad) of least Σ|δ|/δ_max from step ``first``."""
    a, b, bounds = _program(phi0, pulses, dmax, dstep, first, rate_limited)
    nx = a.shape[1]
    eye = sp.eye(nx)
    a2 = sp.vstack([sp.hstack([a, sp.csr_matrix((a.shape[0], nx))]),
                    sp.hstack([eye, -eye]), sp.hstack([-eye, -eye])]).tocsr()  # fmt: skip
    b2 = np.concatenate([b, np.zeros(2 * nx)])
    res = _solve(np.r_[np.zeros(nx), np.ones(nx)], a2, b2, bounds + [(0.0, 1.0)] * nx)
    if res.status != 0:
        raise BoundError(f"least-deflection program from step {first} failed (status "
                         f"{res.status}): {res.message}")  # fmt: skip
    n = phi0.shape[0]
    return (res.x[:nx].reshape(pulses.shape[0], n) * dmax[:, None]).T


def min_recovery_step(phi0, pulses, dmax, dstep, rate_limited: bool = True,
                      guess: int | None = None) -> int:  # fmt: skip
    """m*: the smallest step index from which |φ| ≤ 1 deg can be held to the end (a galloping
    search from ``guess``, then bisection, on the monotone feasibility); 0 if the start is
    already held, ``len(phi0)`` if never. Each program costs seconds: a good guess (a similar
    episode's m*) saves most of them."""
    n = phi0.shape[0]

    def ok(m: int) -> bool:
        return m >= n or (m >= 0 and feasible(phi0, pulses, dmax, dstep, m, rate_limited))

    g = min(max(FIRST_GUESS if guess is None else int(guess), 0), n - 1)
    width = 1
    if ok(g):  # feasible at hi, infeasible at lo (m = −1 counts as infeasible)
        hi, lo = g, g - width
        while lo >= 0 and ok(lo):
            hi, width = lo, 2 * width
            lo = hi - width
        lo = max(lo, -1)
    else:
        lo, hi = g, g + width
        while hi < n and not ok(hi):
            lo, width = hi, 2 * width
            hi = lo + width
        hi = min(hi, n)
        if hi == n and not ok(n - 1):
            return n
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if ok(mid):
            hi = mid
        else:
            lo = mid
    return hi


def recovery_time(m: int, dt: float) -> float:
    """T* for m*: the time of the last step that may have |φ| ≥ 1 deg (φ_k is after step k,
    at t = (k + 1) Δt), as agents.batch_eval measures the time to recover."""
    return m * dt


def flown_recovery_time(phi: np.ndarray, dt: float) -> float:
    """The env's time to recover for a flown φ history (NaN if it ends banked)."""
    bad = np.flatnonzero(~(np.abs(phi) < math.radians(RECOVERED_DEG)))
    if bad.size and bad[-1] == len(phi) - 1:
        return math.nan
    return float((bad[-1] + 1) * dt) if bad.size else 0.0


def level_summary(rows: list[dict]) -> dict:
    """Means over the episodes that have a bound; those without (HiGHS gave no answer: their
    row holds the ``error``) are listed, not averaged in."""
    solved = [r for r in rows if "error" not in r]
    t = np.array([r["t_star"] for r in solved])
    return {"mean_t_star": float(t.mean()), "max_t_star": float(t.max()),
            "mean_flown_time_to_recover": float(np.nanmean(
                [r["flown_time_to_recover"] for r in solved])),
            "max_model_error_deg": float(max(r["model_error_max_deg"] for r in solved)),
            "episodes_bounded": len(solved),
            "episodes_without_bound": [r["seed"] for r in rows if "error" in r]}  # fmt: skip


def bound_level(level: str, episodes: int, pulses: np.ndarray) -> dict:
    """T* of every evaluation episode of the level, its least-deflection history flown."""
    seeds = [EVAL_SEED + i for i in range(episodes)]
    venv = _venv(episodes, level)
    dmax, dstep, dt = limits(venv)
    steps = pulses.shape[1]
    # the free response φ_0 from the banked start, by superposition about the shipped LQR's
    # flight (the open loop departs on hard episodes): φ_0 = φ_LQR − Σ_i H_i δ_LQR,i
    base = fly(venv, np.zeros((episodes, steps, len(INPUTS))), seeds, policy=_shipped_lqr())
    if np.isnan(base["phi"]).any():
        raise BoundError(f"the shipped LQR departed on a {level} episode: no reference flight")
    phi0 = np.array([2 * base["phi"][e] - predict(base["phi"][e], pulses, base["applied"][e])
                     for e in range(episodes)])  # fmt: skip
    rows, histories = [], np.zeros((episodes, steps, len(INPUTS)))
    guess = None
    p, lim, rate = pulses[:ROLL_INPUTS], dmax[:ROLL_INPUTS], dstep[:ROLL_INPUTS]
    for e in range(episodes):
        row = {"seed": seeds[e], "start_bank_deg": math.degrees(phi0[e, 0])}
        try:
            m = min_recovery_step(phi0[e], p, lim, rate, guess=guess)
            histories[e, :, :ROLL_INPUTS] = least_deflection(phi0[e], p, lim, rate, m)
        except BoundError as err:  # HiGHS gave no answer: the episode has no bound, said so
            rows.append({**row, "error": str(err)})
            print(f"{level} seed {seeds[e]}: no bound ({err})", flush=True)
            continue
        guess = m
        rows.append({**row, "m_star": m, "t_star": recovery_time(m, dt)})
        print(f"{level} seed {seeds[e]}: bank {rows[-1]['start_bank_deg']:6.1f} deg, T* "
              f"{rows[-1]['t_star']:5.2f} s", flush=True)  # fmt: skip
    # the rate limit's share, on the replayed episode only (each search costs a minute)
    free = min_recovery_step(phi0[0], p, lim, rate, rate_limited=False, guess=rows[0]["m_star"])
    rows[0]["t_star_without_rate_limit"] = recovery_time(free, dt)
    flown = fly(venv, histories, seeds)
    venv.close()
    for e, row in enumerate(rows):
        if "error" in row:
            continue
        pred = predict(phi0[e], pulses, histories[e])
        err = np.abs(flown["phi"][e] - pred)
        row.update({
            "flown_time_to_recover": flown_recovery_time(flown["phi"][e], dt),
            "flown_termination": flown["termination"][e],
            "model_error_max_deg": float(np.degrees(np.nanmax(err))),
            "model_error_after_t_star_max_deg": float(np.degrees(np.nanmax(err[row["m_star"]:]))),
            "flown_max_bank_after_t_star_deg": float(
                np.degrees(np.nanmax(np.abs(flown["phi"][e, row["m_star"]:])))),
            "applied_error_max_rad": float(np.nanmax(np.abs(flown["applied"][e] - histories[e]))),
            "max_deflection_deg": np.degrees(np.abs(histories[e]).max(axis=0)).tolist(),
        })  # fmt: skip
    return {"summary": level_summary(rows), "episodes": rows, "replay": {"seed": seeds[0],
            "phi0": phi0[0].tolist()}}  # fmt: skip


def main(argv: list[str] | None = None) -> dict:
    # one level per process (``--level``: two cores, twice as fast) writes roll_bound_<level>.json
    level_arg = None
    if argv is None:
        import sys

        argv = sys.argv[1:]
    if "--level" in argv:
        i = argv.index("--level")
        level_arg, argv = argv[i + 1], argv[:i] + argv[i + 2 :]
        if level_arg not in LEVELS:
            raise ValueError(f"--level must be one of {LEVELS}, got {level_arg!r}")
    args, prov = episodes_cli(__doc__, EPISODES, argv)
    out_path = OUT if level_arg is None else OUT.with_name(f"roll_bound_{level_arg}.json")
    probe = _venv(1)
    dmax, dstep, dt = limits(probe)
    steps = int(round(probe.envs[0].time_limit / dt))
    probe.close()
    pulses = pulse_responses(steps)
    levels = {level: bound_level(level, args.episodes, pulses)
              for level in (LEVELS if level_arg is None else (level_arg,))}  # fmt: skip
    out = {"task": TASK, "fidelity": "modal-reduced", "episodes": args.episodes, "dt": dt,
           "steps": steps, "inputs": list(INPUTS), "limit_rad": dmax.tolist(),
           "rate_step_rad": dstep.tolist(), "pulse_rad": PULSE, "pulses": pulses.tolist(),
           "elevator_to_aileron": float(np.abs(pulses[2]).max() / np.abs(pulses[0]).max()),
           "levels": levels}  # fmt: skip
    return write_levels(prov, out_path, out)


def write_levels(prov, path, out: dict) -> dict:
    """Write a bound's results (stamped by ``prov``) and print each level's summary."""
    prov.write_json(path, out)
    for level, d in out["levels"].items():
        print(f"{level}: {d['summary']}")
    print(f"wrote {path}")
    return out


if __name__ == "__main__":
    main()
