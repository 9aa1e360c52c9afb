"""The least tracking error any controller could reach: a quadratic-programming bound for the
bank-tracking (maneuver) task.

The roll bound's question (agents/roll_bound.py) asked of flexgym/BankTracking-v1: with the
aileron, rudder and elevator within their deflection and rate limits and the episode's whole
command schedule known in advance, how small can the bank-tracking error be?

The model is the roll bound's: the bank φ_k after agent step k (modal-reduced, the v1 default;
Δt = 0.05 s, one simulation step per action) is taken linear in the deflection histories about
the trim, φ = φ_0 + Σ_i H_i δ_i, with H_i the lower-triangular Toeplitz matrices of the env's own
response to a one-step pulse of input i from the level trim and φ_0 the trim's own flight (the
episodes start level and calm, so φ_0 is the same for all of them). The elevator is held at trim:
its bank response at the symmetric trim is nil (``elevator_to_aileron`` in roll_bound.json).

The program, per evaluation episode, on the scaled unknowns x = δ/δ_max (aileron, rudder):

    minimize   Σ_k (φ_k − φ_c(t_k))²
    subject to |x| ≤ 1 and |x_k − x_{k−1}| ≤ rate Δt / δ_max from the trim,

a convex QP solved by Clarabel (Goulart & Chen 2024), an interior-point method (OSQP's
first-order iterations did not reach 1e-9 on these ill-conditioned 800-step programs in 200,000
iterations). The bound is the program's dual objective (weak duality: no admissible history does
better, to the solver's feasibility tolerance of 1e-8); it gives the smallest tracking RMS any
controller can reach on the linear model, in the env's measure (``info["tracking_rms_deg"]``:
the RMS of φ − φ_c over the records of the episode, the start's included). The load limits
and the other reward terms are left out: constraints and costs can only raise the least error,
so the bound still holds for every controller, and it says how much of a reference's error is
the actuators' (the bound) and how much the law's (the gap). The optimal history is flown
through the env, and the flown bank compared with the predicted one (``model_error``): the
linear model is exact only for small banks, and the commands reach 30 deg.

Run ``python -m agents.bank_bound`` (writes agents/results/bank_bound.json: each level's
episodes, the bound, the flown histories' errors, and the shipped bank laws' tracking RMS on
the same episodes, flown here; about 10 minutes of one core for 30 episodes a level).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import scipy.sparse as sp
from scipy.linalg import toeplitz

import flexgym  # noqa: F401  (registers the ids)
from agents.batch_eval import episodes_cli
from agents.roll_bound import (
    INPUTS,
    PULSE,
    BoundError,
    fly,
    limits,
    predict,
    pulse_flights,
    write_levels,
)
from agents.study import EVAL_SEED, RESULTS

TASK = "flexgym/BankTracking-v1"
LEVELS = ("easy", "medium", "hard")
EPISODES = 30
OUT = RESULTS / "bank_bound.json"
BANK_INPUTS = 2  # the elevator held at trim (module docstring)
#: the level schedule of the pulse flights (the commands do not enter the dynamics)
LEVEL_SCHEDULE = {"commands": [(0.0, 0.0)]}


def _venv(num_envs: int, difficulty: str = "medium"):
    return gym.make_vec(TASK, num_envs=num_envs, vectorization_mode="vector_entry_point",
                        difficulty=difficulty)  # fmt: skip


def free_and_pulses(steps: int) -> tuple[np.ndarray, np.ndarray]:
    """(φ_0 (steps,): the trim's own flight; H (3 inputs, steps): φ per radian of a one-step
    pulse of each input, less φ_0)."""
    venv = _venv(1 + len(INPUTS))
    phi = pulse_flights(venv, steps, LEVEL_SCHEDULE)
    venv.close()
    return phi[0], (phi[1:] - phi[0]) / PULSE


def commanded(venv, steps: int, dt: float) -> np.ndarray:
    """(envs, steps) φ_c (rad) at each record after a step (t = (k + 1) Δt) of the sub-envs'
    current schedules (read after their reset)."""
    return np.array([[env.command((k + 1) * dt)[0] for k in range(steps)] for env in venv.envs])


def tracking_rms_deg(phi: np.ndarray, command: np.ndarray) -> float:
    """The env's tracking RMS (deg) of a flown or predicted φ history: the start's record
    (level, command 0: no error) and one per step flown (an episode that ended early: the
    steps before its end, as the env reports it)."""
    e = phi - command
    e = e[np.isfinite(e)]
    return math.degrees(math.sqrt(float(e @ e) / (len(e) + 1)))


def least_tracking_error(phi0: np.ndarray, command: np.ndarray, pulses: np.ndarray,
                         dmax: np.ndarray, dstep: np.ndarray) -> tuple[np.ndarray, dict]:
    """The admissible history (steps, len(dmax): rad) of least Σ (φ − φ_c)² on the linear
    model, and the solver's report. Raises BoundError if Clarabel does not solve it."""
    import clarabel

    n, m = len(phi0), len(dmax)
    h = np.hstack([toeplitz(pulses[i, :n], np.zeros(n)) * dmax[i] for i in range(m)])
    r = phi0 - command
    hess = sp.csc_matrix(np.triu(2.0 * h.T @ h))
    q = 2.0 * h.T @ r
    diff = sp.eye(n) - sp.eye(n, k=-1)  # x_k − x_{k−1}, x_{−1} = 0 (the trim)
    rows = sp.vstack([sp.eye(m * n), sp.block_diag([diff] * m)]).tocsc()
    rate = np.concatenate([np.full(n, dstep[i] / dmax[i]) for i in range(m)])
    bound = np.r_[np.ones(m * n), rate]
    a = sp.vstack([rows, -rows]).tocsc()  # −bound ≤ rows x ≤ bound as a x + s = b, s ≥ 0
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    solver = clarabel.DefaultSolver(hess, q, a, np.r_[bound, bound],
                                    [clarabel.NonnegativeConeT(a.shape[0])], settings)
    res = solver.solve()
    if str(res.status) != "Solved":
        raise BoundError(f"tracking QP: Clarabel {res.status} after {res.iterations} iterations")
    x = np.clip(np.asarray(res.x), -1.0, 1.0)  # within the boxes to round-off
    # Σ (φ − φ_c)² = x'Px/2 + q'x + r'r: the primal value and the dual's lower bound on it
    report = {"status": str(res.status), "iterations": int(res.iterations),
              "objective": float(res.obj_val + r @ r),
              "dual_objective": float(res.obj_val_dual + r @ r)}  # fmt: skip
    return (x.reshape(m, n) * dmax[:, None]).T, report


def reference_laws() -> dict:
    """The shipped bank laws (agents.policies.CLASSICAL), name -> controller."""
    from agents.classical import BANK_ID
    from agents.policies import CLASSICAL, classical_policy

    return {name: classical_policy(BANK_ID, name) for name in CLASSICAL[BANK_ID]}


def bound_level(level: str, episodes: int, phi0: np.ndarray, pulses: np.ndarray) -> dict:
    """The bound of every evaluation episode of the level, its history flown, and the shipped
    laws' tracking RMS on the same episodes."""
    seeds = [EVAL_SEED + i for i in range(episodes)]
    venv = _venv(episodes, level)
    dmax, dstep, dt = limits(venv)
    steps = pulses.shape[1]
    venv.reset(seed=seeds)
    command = commanded(venv, steps, dt)
    p, lim, rate = pulses[:BANK_INPUTS], dmax[:BANK_INPUTS], dstep[:BANK_INPUTS]
    histories = np.zeros((episodes, steps, len(INPUTS)))
    rows, predicted = [], []
    for e in range(episodes):
        histories[e, :, :BANK_INPUTS], report = least_tracking_error(phi0, command[e], p, lim,
                                                                     rate)  # fmt: skip
        pred = predict(phi0, pulses, histories[e])
        predicted.append(pred)
        first = math.degrees(command[e][command[e] != 0][0])
        rows.append({"seed": seeds[e], "first_bank_deg": first, "solver": report,
                     "bound_rms_deg": math.degrees(math.sqrt(max(0.0, report["dual_objective"])
                                                             / (steps + 1))),
                     "optimal_predicted_rms_deg": tracking_rms_deg(pred, command[e])})  # fmt: skip
        print(f"{level} seed {seeds[e]}: command {rows[-1]['first_bank_deg']:6.1f} deg, least "
              f"RMS {rows[-1]['bound_rms_deg']:5.2f} deg", flush=True)  # fmt: skip
    flown = fly(venv, histories, seeds)
    laws = {name: fly(venv, np.zeros_like(histories), seeds, policy=law)
            for name, law in reference_laws().items()}  # fmt: skip
    venv.close()
    for e, (row, pred) in enumerate(zip(rows, predicted)):
        row.update({
            "flown_rms_deg": tracking_rms_deg(flown["phi"][e], command[e]),
            "flown_termination": flown["termination"][e],
            "model_error_max_deg": float(np.degrees(np.nanmax(np.abs(flown["phi"][e] - pred)))),
            "applied_error_max_rad": float(np.nanmax(np.abs(flown["applied"][e] - histories[e]))),
            "references_rms_deg": {name: tracking_rms_deg(f["phi"][e], command[e])
                                   for name, f in laws.items()},
            "references_termination": {name: f["termination"][e] for name, f in laws.items()},
        })  # fmt: skip
    bound = np.array([r["bound_rms_deg"] for r in rows])
    summary = {"mean_bound_rms_deg": float(bound.mean()), "max_bound_rms_deg": float(bound.max()),
               "mean_flown_rms_deg": float(np.mean([r["flown_rms_deg"] for r in rows])),
               "max_model_error_deg": float(max(r["model_error_max_deg"] for r in rows)),
               "references_mean_rms_deg": {
                   name: float(np.mean([r["references_rms_deg"][name] for r in rows]))
                   for name in laws}}  # fmt: skip
    return {"summary": summary, "episodes": rows,
            "replay": {"seed": seeds[0], "history": histories[0, :, :BANK_INPUTS].tolist()}}


def main(argv: list[str] | None = None) -> dict:
    args, prov = episodes_cli(__doc__, EPISODES, argv)
    probe = _venv(1)
    dmax, dstep, dt = limits(probe)
    steps = int(round(probe.envs[0].time_limit / dt))
    probe.close()
    phi0, pulses = free_and_pulses(steps)
    levels = {level: bound_level(level, args.episodes, phi0, pulses) for level in LEVELS}
    out = {"task": TASK, "fidelity": "modal-reduced", "episodes": args.episodes, "dt": dt,
           "steps": steps, "inputs": list(INPUTS), "limit_rad": dmax.tolist(),
           "rate_step_rad": dstep.tolist(), "pulse_rad": PULSE, "free": phi0.tolist(),
           "pulses": pulses.tolist(), "levels": levels}  # fmt: skip
    return write_levels(prov, OUT, out)


if __name__ == "__main__":
    main()
