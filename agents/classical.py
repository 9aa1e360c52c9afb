"""Classical baselines through the same env interface: a roll LQR and a root-moment feedback.

Roll recovery: a discrete linear model of the lateral motion x = (φ, p, r, β) augmented with
the previous command, u = (aileron, rudder), in the env's scaled observation and action units,
identified by a least-squares fit of one agent step of the fast fidelity (structure="modal",
aero="linear") near the trim (``identify_lateral_model``); ``dlqr`` (python-control) then gives
u = −K ξ, applied as output feedback on the observations (φ, p, r, β and the previous action are
all observed). The elevator stays at trim.

Gust load alleviation: a static output feedback of the measured wing-root bending-moment
increment (mean of both strain gauges, observation 5-6) to the two outboard flaps moved together
(symmetric: trailing edge up unloads the outer wing when the root moment rises), with its gain
chosen on the fast fidelity by flying a set of design gusts (``design_root_moment_gain``); and
a fixed-structure static output feedback of several sensors (α vane, root moment, load factor,
tip acceleration to the flaps; pitch rate and attitude to the elevator) with its six gains
tuned by Nelder-Mead on the same design gusts under the same damping requirement
(``tune_output_feedback``).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np

import flexgym  # noqa: F401  (registers the ids)
from agents.fidelities import fidelity_kwargs

ROLL_ID = "flexgym/RollRecovery-v0"
GLA_ID = "flexgym/GustLoadAlleviation-v0"
LATERAL_OBS = (0, 2, 4, 5)  # φ, p, r, β in the roll task's observation vector
LATERAL_ACTIONS = (0, 1)  # aileron, rudder
DEG_PER_OBS = {"phi": 20.0, "p": 10.0, "r": 10.0, "beta": 20.0}
#: the lateral model's state ξ (identify_lateral_model) in observation units, and where a law
#: on it reads each entry in the roll task's observation vector
LATERAL_STATES = ("phi/20deg", "p/(10deg/s)", "r/(10deg/s)", "beta/20deg", "aileron_prev",
                  "rudder_prev")  # fmt: skip
LATERAL_LQR_OBS = (*LATERAL_OBS, *(10 + i for i in LATERAL_ACTIONS))


def _lateral(obs: np.ndarray) -> np.ndarray:
    return np.asarray(obs, dtype=float)[list(LATERAL_OBS)]


def excitation_record(
    env: gym.Env,
    episodes: int = 4,
    steps: int = 150,
    amplitude: float = 0.3,
    hold: int = 8,
    seed: int = 0,
) -> tuple[np.ndarray, ...]:
    """(ξ_k, u_k, x_{k+1}) from episodes started banked ±10 deg, flown with a random three-level
    aileron/rudder sequence (±``amplitude``, 0; held ``hold`` steps), the elevator at trim."""
    rng = np.random.default_rng(seed)
    xi, u_all, x_next = [], [], []
    for ep in range(episodes):
        options = {
            "roll_deg": rng.uniform(-10, 10),
            "sideslip_deg": 0.0,
            "rates_deg": (0.0, 0.0, 0.0),
        }
        obs, _ = env.reset(seed=seed + ep, options=options)
        u = np.zeros(env.action_space.shape, dtype=np.float32)
        for k in range(steps):
            if k % hold == 0:
                u = np.zeros_like(u)
                u[list(LATERAL_ACTIONS)] = rng.choice([-amplitude, 0.0, amplitude], 2)
            nxt = env.step(u)[0]
            xi.append(_augmented(obs))
            u_all.append(u[list(LATERAL_ACTIONS)])
            x_next.append(_lateral(nxt))
            obs = nxt
    return np.array(xi), np.array(u_all), np.array(x_next)


def _augmented(obs: np.ndarray) -> np.ndarray:
    """ξ = (φ, p, r, β, aileron_{k−1}, rudder_{k−1}): the previous command is observed too."""
    obs = np.asarray(obs, dtype=float)
    return np.r_[_lateral(obs), obs[[10 + i for i in LATERAL_ACTIONS]]]


def identify_lateral_model(env: gym.Env, **record_kwargs) -> tuple[np.ndarray, np.ndarray, dict]:
    """(A, B) of ξ_{k+1} = A ξ_k + B u_k, ξ = (φ, p, r, β, u_{k−1}), by least squares.

    One-step central differences about the trim (reset options perturbing φ, p, r, β) were
    tried first and predict even the sign of the aileron's roll-rate response wrong after
    0.4 s: the flap's lift builds up over the following steps through the wake and the wing
    twist, states a four-state model cannot carry. Fitting x_{k+1} on (x_k, u_{k−1}, u_k) over
    an excitation record absorbs that lag into the previous-command term (one step of
    actuator-to-load delay), which the observation carries. Units: scaled observations and
    actions.
    """
    xi, u, x_next = excitation_record(env, **record_kwargs)
    z = np.c_[xi, u]
    theta, *_ = np.linalg.lstsq(z, x_next, rcond=None)
    n, m = 4, len(LATERAL_ACTIONS)
    a = np.zeros((n + m, n + m))
    b = np.zeros((n + m, m))
    a[:n] = theta[: n + m].T
    b[:n] = theta[n + m :].T
    b[n:] = np.eye(m)  # the command becomes next step's previous command
    residual = x_next - z @ theta
    fit = {
        "residual_rms": residual.std(axis=0).tolist(),
        "output_rms": x_next.std(axis=0).tolist(),
        "samples": int(len(z)),
    }
    return a, b, fit


@dataclass
class LinearFeedback:
    """a[outputs] = clip(−K y[inputs]) on the env's observations, other actions zero."""

    gain: list[list[float]]
    obs_index: list[int]
    action_index: list[int]
    action_dim: int = 3
    info: dict = field(default_factory=dict)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        y = np.asarray(obs, dtype=float)[self.obs_index]
        a = np.zeros(self.action_dim, dtype=np.float32)
        a[self.action_index] = np.clip(-np.asarray(self.gain) @ y, -1.0, 1.0)
        return a

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(asdict(self), indent=1))

    @classmethod
    def load(cls, path: str | Path) -> LinearFeedback:
        return cls(**json.loads(Path(path).read_text()))


def design_roll_lqr(
    q_diag=(100.0, 4.0, 4.0, 25.0, 0.0, 0.0),
    r_diag=(4.0, 4.0),
    fidelity: str = "modal-linear",
    **env_kwargs,
) -> LinearFeedback:
    """Discrete LQR on the identified lateral model (Bryson-style weights in observation units:
    100 on φ/20° is 2 deg of bank worth one unit, 4 on the actions is half a deflection)."""
    import control

    env = gym.make(ROLL_ID, **fidelity_kwargs(fidelity), **env_kwargs)
    a, b, fit = identify_lateral_model(env)
    env.close()
    k, _, poles = control.dlqr(a, b, np.diag(q_diag), np.diag(r_diag))
    info = {
        "A": a.tolist(),
        "B": b.tolist(),
        "Q": list(q_diag),
        "R": list(r_diag),
        "open_loop_eigenvalues": _complex_list(np.linalg.eigvals(a)),
        "closed_loop_eigenvalues": _complex_list(poles),
        "fidelity": fidelity,
        "fit": fit,
        "states": list(LATERAL_STATES),
        "inputs": ["aileron", "rudder"],
    }
    return LinearFeedback(np.asarray(k).tolist(), list(LATERAL_LQR_OBS), list(LATERAL_ACTIONS),
                          info=info)  # fmt: skip


def _complex_list(z) -> list[list[float]]:
    return [[float(np.real(v)), float(np.imag(v))] for v in np.asarray(z).ravel()]


def root_moment_feedback(gain: float, info: dict | None = None) -> LinearFeedback:
    """Both outboard flaps a = −gain · mean(ΔM_right, ΔM_left)/(0.1 M_trim); elevator at trim."""
    k = [[0.5 * gain, 0.5 * gain], [0.5 * gain, 0.5 * gain]]
    return LinearFeedback(k, [5, 6], [0, 1], info=info or {"gain": gain})


#: design gusts (2H m, U_ds m/s) spanning the medium level: short/long, up/down
DESIGN_GUSTS = ((10.0, 2.0), (30.0, 1.5), (60.0, -1.0), (80.0, 2.0))


def fly_gla(env: gym.Env, policy, gust: tuple[float, float], settle: float = 2.0) -> dict:
    """One GLA episode with a fixed gust; returns the last info, the action effort and the
    largest |ΔM_root| over the last ``settle`` seconds (a stable loop has settled by then)."""
    obs, info = env.reset(seed=0, options={"gust_length": gust[0], "gust_amplitude": gust[1]})
    trim = env.unwrapped.trim_outputs.root_bending
    effort, done, late = 0.0, False, 0.0
    while not done:
        a = policy(obs)
        obs, _, term, trunc, info = env.step(a)
        effort += float(a @ a)
        if info["time"] > env.unwrapped.time_limit - settle:
            late = max(late, float(np.abs(info["root_bending"] - trim).max()))
        done = term or trunc
    return {**info, "effort": effort, "late_increment": late}


def design_root_moment_gain(
    gains=(0.0, 0.25, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.25, 1.5, 2.0),
    fidelity="modal-linear",
    **env_kwargs,
) -> LinearFeedback:
    """The gain of ``root_moment_feedback`` with the largest mean peak-ΔM_root reduction over
    ``DESIGN_GUSTS`` at the design fidelity, among the gains that add damping: every gust flown
    without departure, and the ringing after the gust (largest |ΔM_root| over the last 2 s over
    the peak, worst design gust) at most half the open loop's. Without that check k = 1 was
    picked (largest reduction) and found, in evaluation, to ring up into a growing oscillation
    after the gust (the rate limit holds it to a limit cycle): the loop is unstable there."""
    env = gym.make(GLA_ID, **fidelity_kwargs(fidelity), open_loop_reference=True, **env_kwargs)
    table = []
    for g in (0.0, *(g for g in gains if g != 0.0)):  # the open loop first: the reference
        runs = [fly_gla(env, root_moment_feedback(g), gust) for gust in DESIGN_GUSTS]
        ringing = max(
            r["late_increment"] / r["open_loop_peak_root_bending_increment"] for r in runs
        )
        limit = 0.5 * table[0]["ringing"] if table else math.inf
        table.append(
            {
                "gain": g,
                "departures": int(sum(r["termination"] is not None for r in runs)),
                "mean_reduction": float(np.mean([r["root_bending_reduction"] for r in runs])),
                "mean_effort": float(np.mean([r["effort"] for r in runs])),
                "ringing": float(ringing),
                "ok": g > 0.0 and ringing <= limit and all(r["termination"] is None for r in runs),
            }
        )
    env.close()
    best = max((t for t in table if t["ok"]), key=lambda t: t["mean_reduction"])
    return root_moment_feedback(
        best["gain"],
        info={
            "gain": best["gain"],
            "sweep": table,
            "design_gusts": DESIGN_GUSTS,
            "fidelity": fidelity,
        },
    )


#: observations read by the tuned GLA law: n_z, q, θ, α, ΔM_right, ΔM_left, tip acc. right, left
TUNED_OBS = (0, 1, 3, 4, 5, 6, 7, 8)
#: its gains, in order: (flaps) k_M on mean ΔM, k_α, k_n, k_acc on mean tip acceleration;
#: (elevator) k_q, k_θ
TUNED_GAINS = ("k_M", "k_alpha", "k_n", "k_acc", "k_q", "k_theta")


def output_feedback(gains, info: dict | None = None) -> LinearFeedback:
    """The tuned GLA law's structure: both flaps a_f = −(k_M mean ΔM + k_α α + k_n Δn_z +
    k_acc mean a_tip), elevator a_e = −(k_q q + k_θ Δθ), all in observation units."""
    k_m, k_a, k_n, k_acc, k_q, k_t = (float(g) for g in gains)
    flap = [k_n, 0.0, 0.0, k_a, 0.5 * k_m, 0.5 * k_m, 0.5 * k_acc, 0.5 * k_acc]
    elevator = [0.0, k_q, k_t, 0.0, 0.0, 0.0, 0.0, 0.0]
    return LinearFeedback([flap, flap, elevator], list(TUNED_OBS), [0, 1, 2],
                          info=info or dict(zip(TUNED_GAINS, map(float, gains))))  # fmt: skip


def tune_output_feedback(
    start=(0.5, 0.0, 0.0, 0.0, 0.0, 0.0),
    fidelity: str = "modal-linear",
    max_evaluations: int = 600,
    **env_kwargs,
) -> LinearFeedback:
    """The six gains of :func:`output_feedback` that maximize the mean peak-ΔM_root reduction
    over ``DESIGN_GUSTS`` at the design fidelity, by Nelder-Mead (scipy) from ``start`` (the
    shipped root-moment law), under the damping requirement of ``design_root_moment_gain``
    (ringing at most half the open loop's, no departure) as a penalty. Why not H2/LQG: the
    peak of a 1-cos gust response is not a quadratic cost, and the task's observations are the
    only measurements an RL policy gets, so the comparison stays like for like."""
    from scipy.optimize import minimize

    env = gym.make(GLA_ID, **fidelity_kwargs(fidelity), **env_kwargs)
    open_runs = [fly_gla(env, open_loop_law(), gust) for gust in DESIGN_GUSTS]
    open_peaks = [r["peak_root_bending_increment"] for r in open_runs]
    limit = 0.5 * max(r["late_increment"] / p for r, p in zip(open_runs, open_peaks, strict=True))
    history = []

    def score(gains) -> float:
        runs = [fly_gla(env, output_feedback(gains), gust) for gust in DESIGN_GUSTS]
        reductions = [1.0 - r["peak_root_bending_increment"] / p
                      for r, p in zip(runs, open_peaks, strict=True)]  # fmt: skip
        ringing = max(r["late_increment"] / p for r, p in zip(runs, open_peaks, strict=True))
        departures = sum(r["termination"] is not None for r in runs)
        ok = departures == 0 and ringing <= limit
        history.append({"gains": [float(g) for g in gains], "ok": ok, "ringing": float(ringing),
                        "mean_reduction": float(np.mean(reductions)),
                        "effort": float(np.mean([r["effort"] for r in runs]))})  # fmt: skip
        return -float(np.mean(reductions)) + 10.0 * (max(0.0, ringing - limit) + departures)

    options = {"maxfev": max_evaluations, "initial_simplex": _simplex(start)}
    result = minimize(score, np.asarray(start, float), method="Nelder-Mead", options=options)
    env.close()
    best = max((h for h in history if h["ok"]), key=lambda h: h["mean_reduction"])
    info = {**dict(zip(TUNED_GAINS, best["gains"])), "mean_reduction": best["mean_reduction"],
            "ringing": best["ringing"], "ringing_limit": float(limit), "effort": best["effort"],
            "evaluations": len(history), "optimizer_message": str(result.message),
            "design_gusts": DESIGN_GUSTS, "fidelity": fidelity, "start": list(start)}  # fmt: skip
    return output_feedback(best["gains"], info=info)


def open_loop_law() -> LinearFeedback:
    """Controls at trim, as a LinearFeedback (zero gains)."""
    return output_feedback(np.zeros(len(TUNED_GAINS)))


def _simplex(start) -> np.ndarray:
    """Nelder-Mead's first simplex: ``start`` and one step of 0.25 (observation units per unit
    deflection, half the root-moment gain) along each gain."""
    x0 = np.asarray(start, float)
    return np.vstack([x0, x0 + 0.25 * np.eye(x0.size)])


BANK_ID = "flexgym/BankTracking-v1"
#: observations read by the bank-tracking law: tracking error φ_c − φ, roll rate p, ΔV, Δθ
BANK_OBS = (16, 2, 7, 1)
#: its gains, in order: aileron on the error, roll damping (aileron and rudder), rudder on the
#: error, elevator on the airspeed change and on the pitch attitude change
BANK_GAINS = ("k_aileron", "k_p", "k_rudder", "k_speed", "k_theta")
#: the search's training seeds (the evaluation uses agents.study.EVAL_SEED + i)
BANK_TRAINING_SEEDS = (0, 1, 2)


def bank_tracking_law(gains, info: dict | None = None) -> LinearFeedback:
    """aileron = k_a e − k_p p, rudder = −k_r e + k_p p, elevator = −k_V ΔV + k_θ Δθ
    (observation units, e = φ_c − φ). The rudder leads because it rolls this aircraft: with
    the aileron alone the very flexible HALE holds about 2 deg of bank (the dihedral's
    roll-back), while a yaw into the turn rolls it through the dihedral effect (rudder > 0 yaws
    nose left, rolls left); the elevator holds the airspeed, which a banked glide would raise
    past the envelope, and the pitch attitude (without it the hard level's reversals ended at
    the pitch limit)."""
    k_a, k_p, k_r, k_v, k_t = (float(g) for g in gains)
    k = [[-k_a, k_p, 0.0, 0.0], [k_r, -k_p, 0.0, 0.0], [0.0, 0.0, k_v, -k_t]]
    gains_info = dict(zip(BANK_GAINS, (k_a, k_p, k_r, k_v, k_t)))
    return LinearFeedback(k, list(BANK_OBS), [0, 1, 2], info=info or gains_info)


def tune_bank_tracking_law(
    start=(1.0, 0.5, 1.5, 1.0, 1.0),
    fidelity: str = "modal-reduced",
    difficulty: str = "medium",
    max_evaluations: int = 120,
    **env_kwargs,
) -> LinearFeedback:
    """The five gains of :func:`bank_tracking_law` that maximize the mean return over
    ``BANK_TRAINING_SEEDS`` (drawn command schedules of the level), by Nelder-Mead (scipy) from
    ``start`` with a first step of 1 (0.5 on k_p) along each gain; one design per level."""
    from scipy.optimize import minimize

    env = gym.make(BANK_ID, **fidelity_kwargs(fidelity), difficulty=difficulty, **env_kwargs)
    history = []

    def score(gains) -> float:
        law = bank_tracking_law(gains)
        returns, successes = [], 0
        for seed in BANK_TRAINING_SEEDS:
            obs, _ = env.reset(seed=seed)
            total, done = 0.0, False
            while not done:
                obs, r, term, trunc, info = env.step(law(obs))
                total += r
                done = term or trunc
            returns.append(total)
            successes += bool(info["is_success"])
        history.append({"gains": [float(g) for g in gains], "mean_return": float(np.mean(returns)),
                        "successes": successes})  # fmt: skip
        return -float(np.mean(returns))

    x0 = np.asarray(start, float)
    simplex = np.vstack([x0, x0 + np.diag([1.0, 0.5, 1.0, 1.0, 1.0])])
    result = minimize(score, x0, method="Nelder-Mead",
                      options={"maxfev": max_evaluations, "initial_simplex": simplex})  # fmt: skip
    env.close()
    best = max(history, key=lambda h: h["mean_return"])
    info = {**dict(zip(BANK_GAINS, best["gains"])), "mean_return": best["mean_return"],
            "successes": best["successes"], "training_seeds": list(BANK_TRAINING_SEEDS),
            "difficulty": difficulty, "evaluations": len(history), "fidelity": fidelity,
            "optimizer_message": str(result.message), "start": list(start)}  # fmt: skip
    return bank_tracking_law(best["gains"], info=info)


#: the bank LQR's observations: ξ = (φ, p, r, β, aileron_{k−1}, rudder_{k−1}) as in the roll
#: task, the bank command φ_c, then ΔV and Δθ for the elevator loop
BANK_LQR_OBS = (0, 2, 4, 5, 10, 11, 15, 7, 1)


def bank_lqr(a, b, q, r: float, elevator: tuple[float, float]) -> LinearFeedback:
    """Bank-command tracking by LQR on the identified lateral model ξ_{k+1} = A ξ_k + B u_k of
    :func:`identify_lateral_model` (the roll task's, whose first six observations the bank task
    shares): u = u_ss φ_c − K (ξ − ξ_ss φ_c), K = dlqr(A, B, Q, r·I). (ξ_ss, u_ss) is a steady
    bank of the model per unit command: ξ = A ξ + B u with φ = 1 (the model's last rows make the
    previous command u). Two surfaces hold one bank, so these are a one-parameter family (rank 7
    in 8 unknowns on the shipped model); the least-norm member is taken. On the shipped model it
    turns at a yaw rate of 6.36 deg/s per 20 deg of bank, where flight mechanics gives
    r = g sin φ cos θ / V, 6.54 to first order (tests/test_pareto.py). The elevator loop is the
    tuned bank law's (``elevator`` = (k_V, k_θ) of :func:`bank_tracking_law`): the lateral model
    has no airspeed or pitch. Observation units throughout."""
    import control

    a, b, q = np.asarray(a, float), np.asarray(b, float), np.asarray(q, float)
    n, m = b.shape
    # [A − I, B; e_φ, 0] [ξ; u] = [0; 1]
    lhs = np.zeros((n + 1, n + m))
    lhs[:n, :n], lhs[:n, n:] = a - np.eye(n), b
    lhs[n, 0] = 1.0
    rhs = np.zeros(n + 1)
    rhs[n] = 1.0
    steady, *_ = np.linalg.lstsq(lhs, rhs, rcond=None)
    residual = np.abs(lhs @ steady - rhs).max()
    if residual > 1e-9:
        raise ValueError("the lateral model has no steady bank (inconsistent steady-state "
                         f"equations, residual {residual:.3g})")  # fmt: skip
    xi_ss, u_ss = steady[:n], steady[n:]
    k, _, poles = control.dlqr(a, b, q, r * np.eye(m))
    k = np.asarray(k)
    k_v, k_t = elevator
    gain = np.zeros((3, len(BANK_LQR_OBS)))
    gain[:m, :n] = k
    gain[:m, n] = -(u_ss + k @ xi_ss)  # LinearFeedback applies −gain
    gain[2, n + 1], gain[2, n + 2] = k_v, -k_t
    info = {"r": r, "steady_bank_per_unit_command": {"xi": xi_ss.tolist(), "u": u_ss.tolist()},
            "closed_loop_eigenvalues": _complex_list(poles), "elevator": [k_v, k_t]}  # fmt: skip
    return LinearFeedback(gain.tolist(), list(BANK_LQR_OBS), [0, 1, 2], info=info)


#: the three-gain roll law's observations: φ, p (and the gains' names)
ROLL_GAINS = ("k_aileron", "k_p", "k_rudder")
#: its search grid per gain (observation units per unit deflection)
ROLL_GRID = ((0.0, 1.0, 2.0, 4.0, 8.0, 16.0), (0.0, 0.5, 1.0, 2.0, 4.0),
             (0.0, 1.0, 2.0, 4.0, 8.0, 16.0))  # fmt: skip


def roll_feedback(gains, info: dict | None = None) -> LinearFeedback:
    """The simplest roll law: aileron = −k_a φ − k_p p, rudder = k_r φ (observation units; the
    rudder rolls this aircraft through its dihedral: rudder > 0 rolls it left)."""
    k_a, k_p, k_r = (float(g) for g in gains)
    k = [[k_a, k_p], [-k_r, 0.0]]
    return LinearFeedback(k, [0, 2], [0, 1], info=info or dict(zip(ROLL_GAINS, (k_a, k_p, k_r))))


def tune_roll_feedback(difficulty: str = "hard", env_id: str = "flexgym/RollRecovery-v1",
                       grid=ROLL_GRID) -> LinearFeedback:  # fmt: skip
    """The gains of :func:`roll_feedback` with the largest mean return over the training seeds
    (BANK_TRAINING_SEEDS) of the level, by an exhaustive search of ``grid`` (180 laws) at the
    fast fidelity through the native vector env (the level's starts; v1 by default)."""
    import itertools

    from agents.batch_eval import fly_batch

    seeds = BANK_TRAINING_SEEDS
    table = []
    for gains in itertools.product(*grid):
        runs = fly_batch(env_id, roll_feedback(gains), len(seeds), first_seed=seeds[0],
                         difficulty=difficulty)  # fmt: skip
        table.append({"gains": list(gains), "mean_return": float(runs["return"].mean()),
                      "successes": int(runs["success"].sum())})  # fmt: skip
    best = max(table, key=lambda t: t["mean_return"])
    info = {**dict(zip(ROLL_GAINS, best["gains"])), "mean_return": best["mean_return"],
            "successes": best["successes"], "training_seeds": list(seeds),
            "difficulty": difficulty, "env_id": env_id, "grid": [list(g) for g in grid],
            "fidelity": "modal-reduced (the v1 default)"}  # fmt: skip
    return roll_feedback(best["gains"], info=info)
