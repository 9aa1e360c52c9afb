"""LQG (H2) gust-load alleviation on an identified reduced linear model of the gust task.

The model. The env's fast fidelities fly Eq. 14 (modal structure, linear or balanced-truncated
UVLM) with a nonlinear rigid body; about the trim, for the small gusts of the task, the map
from the surfaces and the gust to the observations is linear and time-invariant (the
superposition the gust LP bound checks, agents/gust_bound.py). The env does not hand out its
state-space matrices (the reduced aerodynamics sit inside the flight integrator, the rigid body
is nonlinear), so the model is *identified* from the env itself at the design fidelity
(``modal-reduced``, the v1 default, the balanced truncation of Eq. 14), at the study's settings
(Δt = 0.05 s, one simulation step per action):

* the responses of every observation channel (and the altitude) to a one-step deflection pulse
  of both flaps and of the elevator (as :func:`agents.gust_bound.pulse_responses`), and to a
  unit "hat" gust: a vertical gust field, piecewise linear along the track between nodes
  Δx = V Δt = 1.5 m apart, of one unit node. Any gust sampled at these nodes and linearly
  interpolated is a sum of such hats, so the hat response is the gust's Markov parameter for
  the input w_k = the upward gust 5 m ahead of the wing root at step k (the first point of the
  env's preview);
* an eigensystem realization (ERA, Juang & Pappa 1985) of these Markov parameters gives
  x_{k+1} = A x_k + B u_k + B_w w_k, y_k = C x_k (u: deflections in action units, flaps
  together; y: the observations 0-9 and the altitude change / 2 m).

The disturbance model: w at 5, 6.5, ..., 20 m ahead as a delay line (the air moves 1.5 m a
step towards the aircraft), fed at its far end by a second-order (critically damped) shaping
filter of white noise with correlation length ``gust_scale`` (a Dryden-like spectrum). Without
preview the Kalman filter sees only the aircraft's sensors (the delay line ahead is then
estimated at its prior, zero, until the gust arrives); with preview it also sees the env's
three look-ahead samples (5, 10, 20 m), which are delay-line states.

The design: discrete LQR (``control.dlqr``) on the augmented state with the task reward's
quadratic weights on the outputs (root moments, load factor, pitch, altitude) and r · I on the
actions; a current-estimate Kalman filter (``control.dlqe``) of the augmented state from the
env's observations. The controller models the env's actuators (clip to [-1, 1], rate limit) so
that the filter is fed the deflection actually flown.

Run ``python -m agents.lqg`` to identify the model and write it to
agents/results/gust_model.json (the committed data every design starts from);
``--v1-settings`` identifies it at the env's own settings (Δt = 0.025 s, two simulation steps
per action) into agents/results/gust_model_v1.json, the model of the references that set the
task's normalized score (agents/reference_scores.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np

import flexgym  # noqa: F401  (registers the ids)
from agents.fidelities import fidelity_kwargs
from flexgym import provenance
from flexgym.aero.gusts import GustField

GUST_V1 = "flexgym/GustLoadAlleviation-v1"
#: the study's settings (as agents.policies.STUDY_KWARGS for the gust task): 20 Hz, Δt = 0.05 s
STUDY = {"dt": 0.05, "action_repeat": 1}
MODEL_FILE = Path(__file__).resolve().parent / "results" / "gust_model.json"
#: the env's own v1 settings (Δt = 0.025 s, two simulation steps per action: the agent step is
#: the study's 0.05 s) and the model identified at them (the references of the task's score)
V1_SETTINGS: dict = {"dt": 0.025, "action_repeat": 2}
V1_MODEL_FILE = MODEL_FILE.with_name("gust_model_v1.json")
#: the observation channels the model predicts (n_z, q, φ, θ, α, ΔM_R, ΔM_L, a_R, a_L, ΔV) and
#: one more output: the altitude change over 2 m (the reward's scale)
OBS = tuple(range(10))
ALT = 10
M_CHANNELS = (5, 6)
#: the gust input's reference point (m ahead of the wing root; the env's first preview point)
REF_AHEAD = 5.0
#: the env's preview look-ahead distances (m) and their scale (m/s per observation unit)
PREVIEW = (5.0, 10.0, 20.0)
PREVIEW_SCALE = 3.0
PULSE = 1e-3  # rad: small against δ_max, large against round-off (as the LP bound)
HAT_NODE = 4  # the unit node sits 5 + 4 Δx m ahead at reset: it passes the reference at step 4
#: the task reward's quadratic weights, per model output in observation units: ½ (ΔM/0.1M)² per
#: wing, ½ (Δn/0.2)², 0.2 (Δθ/5°)² = 3.2 (Δθ/20°)², 0.2 (Δh/2 m)²
REWARD_WEIGHTS = {5: 0.5, 6: 0.5, 0: 0.5, 3: 0.2 * (20 / 5) ** 2, ALT: 0.2}
#: the reward's effort weight per action component (0.05 |a|²/3)
REWARD_EFFORT = 0.05 / 3


class IdentificationError(RuntimeError):
    """The identification flight departed or the realized model does not reproduce it."""


class SampledGust(GustField):
    """A vertical gust, piecewise linear along +x_G between nodes ``x0 + j dx`` (values: the
    upward velocity, m/s), zero outside them; frozen in the air."""

    def __init__(self, x0: float, dx: float, values) -> None:
        self.x = x0 + dx * np.arange(len(values))
        self.values = np.asarray(values, dtype=float)

    def _velocity(self, points: np.ndarray, t: float) -> np.ndarray:
        out = np.zeros_like(points)
        out[:, 2] = -np.interp(points[:, 0], self.x, self.values, left=0.0, right=0.0)
        return out


def make_env(fidelity: str = "modal-reduced", settings: dict | None = None, **kwargs) -> gym.Env:
    """The v1 gust env at a named fidelity and ``settings`` (Δt and action_repeat; default the
    study's), 6 s long (120 agent steps of 0.05 s)."""
    kw = {**(STUDY if settings is None else settings), **fidelity_kwargs(fidelity), **kwargs}
    steps = int(round(6.0 / (kw["dt"] * kw.get("action_repeat", 1))))
    return gym.make(GUST_V1, max_episode_steps=steps, **kw)


def agent_step(u) -> float:
    """The time between two actions (s): Δt times the env's action_repeat."""
    return float(u.dt) * int(u.action_repeat)


def _record(env, deflections: np.ndarray, gust=None) -> np.ndarray:
    """Outputs y_0..y_n (n = len(deflections); obs 0-9, altitude / 2 m) of a flight from the
    trim with the given deflection increments (rad: both flaps, elevator) and gust field."""
    u = env.unwrapped
    env.reset(seed=0, options={"gust_length": 20.0, "gust_amplitude": 0.0})
    if gust is not None:  # the same episode in another gust field
        u.disturbance = gust
        u.out = u.sim.reset(gust=gust.velocity)
    limit = np.array([a.limit for a in u.actuators])
    rows = [_outputs(u._observation(u.out), u.out)]
    for d_flap, d_elev in deflections:
        obs, _, term, _, info = env.step(np.array([d_flap, d_flap, d_elev]) / limit)
        if term:
            raise IdentificationError(f"the identification flight departed: {info['termination']}")
        rows.append(_outputs(obs, u.out))
    return np.array(rows)


def _outputs(obs: np.ndarray, out) -> np.ndarray:
    return np.r_[np.asarray(obs, float)[list(OBS)], -float(out.position_g[2]) / 2.0]


def markov_parameters(env, steps: int = 120) -> tuple[np.ndarray, float]:
    """(steps + 1 - HAT_NODE, 11 outputs, 3 inputs) Markov parameters Y_j (Y_0 = 0) of the
    inputs (both flaps, elevator: per unit action; gust: per m/s at the reference point) and
    the node spacing Δx = V Δt (m)."""
    u = env.unwrapped
    limit = np.array([a.limit for a in u.actuators])
    dx = float(u.trim_outputs.airspeed) * agent_step(u)
    calm = _record(env, np.zeros((steps, 2)))
    out = np.zeros((steps + 1, calm.shape[1], 3))
    for i, lim in enumerate((limit[0], limit[2])):
        d = np.zeros((steps, 2))
        d[0, i] = PULSE
        out[:, :, i] = (_record(env, d) - calm) / PULSE * lim  # per unit action
    hat = np.zeros(2 * HAT_NODE + 1)
    hat[HAT_NODE] = 1.0  # the node HAT_NODE Δx beyond the reference point
    gust = SampledGust(REF_AHEAD, dx, hat)
    g = _record(env, np.zeros((steps, 2)), gust) - calm
    n = steps + 1 - HAT_NODE
    out[:n, :, 2] = g[HAT_NODE:]  # w_k = δ_{k, HAT_NODE}: the response shifted to step 0
    return out[:n], dx


def era(markov: np.ndarray, order: int, rows: int | None = None):
    """Eigensystem realization of Markov parameters Y_j (j ≥ 0, Y_0 the feedthrough, here 0):
    (A, B, C, Hankel singular values) with y_k = C x_k + Y_0 u_k."""
    n, p, m = markov.shape
    r = rows or (n - 1) // 2
    h0 = np.block([[markov[1 + i + j] for j in range(r)] for i in range(r)])
    h1 = np.block([[markov[2 + i + j] for j in range(r)] for i in range(r)])
    uu, s, vt = np.linalg.svd(h0, full_matrices=False)
    if order > s.size or s[order - 1] <= 1e-12 * s[0]:
        raise IdentificationError(f"order {order} exceeds the Hankel matrix's rank")
    ur, vr = uu[:, :order], vt[:order]
    sq = np.sqrt(s[:order])
    a = (ur.T @ h1 @ vr.T) / np.outer(sq, sq)
    b = (sq[:, None] * vr)[:, :m]
    c = (ur * sq)[:p]
    return a, b, c, s


def simulate(model: dict, u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """y_0..y_n of the model from rest for inputs u (n, 2: action units) and w (n: m/s)."""
    a, b, c = (np.asarray(model[k]) for k in ("A", "B", "C"))
    x = np.zeros(a.shape[0])
    ys = [c @ x]
    for uk, wk in zip(u, w, strict=True):
        x = a @ x + b @ np.r_[uk, wk]
        ys.append(c @ x)
    return np.array(ys)


def gust_samples(length: float, amplitude: float, steps: int, dx: float) -> np.ndarray:
    """w_k (m/s up) of the env's 1-cos gust at the reference point, k = 0..steps-1."""
    from flexgym.envs.base import GUST_FRONT

    s = REF_AHEAD + dx * np.arange(steps) - GUST_FRONT  # distance past the front
    inside = (s >= 0) & (s <= length)
    return np.where(inside, 0.5 * amplitude * (1 - np.cos(2 * math.pi * s / length)), 0.0)


def _fly_outputs(env, actions: np.ndarray, gust: tuple[float, float]) -> np.ndarray:
    """y_0..y_n of the env's 1-cos gust (length, amplitude) flown with the given actions
    (n, 2: flaps together, elevator; action units)."""
    u = env.unwrapped
    env.reset(seed=0, options={"gust_length": gust[0], "gust_amplitude": gust[1]})
    rows = [_outputs(u._observation(u.out), u.out)]
    for a in actions:
        obs, *_ = env.step(np.array([a[0], a[0], a[1]]))
        rows.append(_outputs(obs, u.out))
    return np.array(rows)


def validate(env, model: dict, gusts=((20.0, 1.0), (80.0, -2.0)), seed: int = 0) -> dict:
    """The identified model against the env (the flight it linearizes) on flights it was not
    built from: 1-cos gusts open loop, and random rate-limited deflections (a new target every
    5 steps within half the range, moving at most one simulation step's rate limit per agent
    step) in the first gust. Returns per flight the largest
    |model − env| root moment over the env's largest |ΔM|."""
    u = env.unwrapped
    steps = int(round(u.time_limit / agent_step(u)))
    calm = _record(env, np.zeros((steps, 2)))
    # commands within what the surfaces follow in one simulation step, so that the deflection
    # flown is the command held over the agent step (the model's input) at any action_repeat
    rate = np.array([a.rate * u.dt / a.limit for a in u.actuators])[[0, 2]]
    target = np.random.default_rng(seed).uniform(-0.5, 0.5, (steps // 5 + 1, 2))
    act = np.zeros((steps, 2))
    for k in range(steps):
        prev = act[k - 1] if k else np.zeros(2)
        act[k] = prev + np.clip(target[k // 5] - prev, -rate, rate)
    flights = {f"gust {g[0]:g} m {g[1]:g} m/s": (np.zeros((steps, 2)), g) for g in gusts}
    flights["random deflections in the first gust"] = (act, gusts[0])
    m = list(M_CHANNELS)
    errors = {}
    for name, (actions, gust) in flights.items():
        y = _fly_outputs(env, actions, gust) - calm
        pred = simulate(model, actions, gust_samples(*gust, steps, model["dx"]))
        errors[name] = float(np.abs(pred[:, m] - y[:, m]).max() / np.abs(y[:, m]).max())
    return errors


def identify(fidelity: str = "modal-reduced", order: int = 40,
             settings: dict | None = None) -> dict:  # fmt: skip
    """The identified model (module docstring) as a JSON-able dict, at ``settings`` (Δt and
    action_repeat; default the study's). Its "dt" is the agent step, the model's sample time."""
    env = make_env(fidelity, settings)
    u = env.unwrapped
    steps = int(round(u.time_limit / agent_step(u)))
    markov, dx = markov_parameters(env, steps)
    a, b, c, s = era(markov, order)
    model = {"A": a.tolist(), "B": b.tolist(), "C": c.tolist(), "dx": dx,
             "fidelity": fidelity, "dt": agent_step(u), "simulation_dt": u.dt,
             "action_repeat": u.action_repeat, "order": order, "ref_ahead": REF_AHEAD,
             "inputs": ["flaps (action units)", "elevator (action units)",
                        f"gust w (m/s up, {REF_AHEAD:g} m ahead)"],
             "outputs": [f"obs[{i}]" for i in OBS] + ["altitude change / 2 m"],
             "hankel_singular_values": s[: 2 * order].tolist(),
             "open_loop_eigenvalue_max_abs": float(np.abs(np.linalg.eigvals(a)).max()),
             "markov": markov.tolist()}  # fmt: skip
    model["validation"] = validate(env, model)
    env.close()
    return model


def load_model(path: Path = MODEL_FILE) -> dict:
    """The committed identified model (``python -m agents.lqg`` writes it)."""
    import json

    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: run `python -m agents.lqg` to identify it")
    return json.loads(path.read_text())


# ---- the augmented plant and the LQG design ---------------------------------------------------
def augmented(model: dict, gust_scale: float, preview: bool):
    """(A, B, G, C_meas, C_out, n_plant): the plant with the gust delay line and its shaping
    filter (module docstring); G: the white noise's input; C_meas: the measured channels (obs
    0-9, then the preview's three samples in observation units when ``preview``)."""
    a, b, c = (np.asarray(model[k]) for k in ("A", "B", "C"))
    n, dx = a.shape[0], model["dx"]
    n_line = int(round((PREVIEW[-1] - REF_AHEAD) / dx)) + 1  # w at 5, 6.5, ..., 20 m ahead
    nd = n_line + 1  # + the filter's second state
    big = np.zeros((n + nd, n + nd))
    big[:n, :n] = a
    big[:n, n] = b[:, 2]  # w_k = the delay line's first element
    for j in range(n_line - 1):
        big[n + j, n + j + 1] = 1.0  # the air moves one node a step towards the aircraft
    # far end: a critically damped second-order filter (time constant gust_scale / V)
    omega = dx / gust_scale  # rad per step
    phi = math.exp(-omega)
    f = n + n_line - 1
    big[f, f], big[f, f + 1] = phi, 1.0
    big[f + 1, f + 1] = phi
    g = np.zeros((n + nd, 1))
    g[f + 1, 0] = 1.0
    bb = np.zeros((n + nd, 2))
    bb[:n] = b[:, :2]
    c_out = np.zeros((c.shape[0], n + nd))
    c_out[:, :n] = c
    rows = [c_out[list(OBS)]]
    if preview:
        p = np.zeros((len(PREVIEW), n + nd))
        for i, dist in enumerate(PREVIEW):
            pos = (dist - REF_AHEAD) / dx
            j = min(int(math.floor(pos)), n_line - 2)
            frac = pos - j
            p[i, n + j] += (1 - frac) / PREVIEW_SCALE
            p[i, n + j + 1] += frac / PREVIEW_SCALE
        rows.append(p)
    return big, bb, g, np.vstack(rows), c_out, n


def state_weight(c_out: np.ndarray, moment_weight: float) -> np.ndarray:
    """Q = C' W C: the reward's output weights, ``moment_weight`` times on the root moments."""
    w = np.zeros(c_out.shape[0])
    for i, v in REWARD_WEIGHTS.items():
        w[i] = v * (moment_weight if i in M_CHANNELS else 1.0)
    q = c_out.T @ np.diag(w) @ c_out
    return 0.5 * (q + q.T)  # symmetric to round-off, as dare asks


@dataclass
class GustLQG:
    """An LQG (H2) gust controller: Kalman filter of the augmented state from the observations,
    LQR gain, the env's actuators modelled; callable obs -> action (3,), ``reset()`` per
    episode."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    K: np.ndarray  # (2, n): u = −K x̂
    M: np.ndarray  # (n, n_meas): the filter's measurement-update gain
    preview: bool
    rate_step: np.ndarray  # largest action change per step (flaps, elevator)
    info: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.x = np.zeros(self.A.shape[0])  # the prediction x̂_{k|k−1}
        self.act = np.zeros(2)  # the deflections flown (action units)

    def measurement(self, obs: np.ndarray) -> np.ndarray:
        o = np.asarray(obs, dtype=float)
        y = o[list(OBS)]
        if self.preview:
            if o.size < 16:
                raise ValueError("a preview design needs the env's gust_preview=True observations")
            y = np.r_[y, o[13:16]]
        return y

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        y = self.measurement(obs)
        xk = self.x + self.M @ (y - self.C @ self.x)  # x̂_{k|k}
        cmd = np.clip(-self.K @ xk, -1.0, 1.0)
        self.act = self.act + np.clip(cmd - self.act, -self.rate_step, self.rate_step)
        self.x = self.A @ xk + self.B @ self.act
        return np.array([cmd[0], cmd[0], cmd[1]], dtype=np.float32)


def design_lqg(model: dict, r: float = 0.1, gust_scale: float = 30.0, preview: bool = False,
               sensor_noise: float = 0.01, model_noise: float = 1e-3,
               moment_weight: float = 1.0) -> GustLQG:  # fmt: skip
    """The LQG of the module docstring: the reward's output weights (``moment_weight`` times
    on the root moments), r · I on the actions (action units), Kalman noise: unit white noise
    into the gust filter, ``model_noise`` (std) on every plant state, ``sensor_noise`` (std,
    observation units) on every measurement."""
    import control

    if r <= 0 or gust_scale <= 0:
        raise ValueError(f"r and gust_scale must be positive, got {r!r}, {gust_scale!r}")
    a, b, g, c_meas, c_out, n = augmented(model, gust_scale, preview)
    q = state_weight(c_out, moment_weight)
    k, _, poles = control.dlqr(a, b, q, r * np.eye(2))
    nx = a.shape[0]
    gg = np.hstack([g, np.vstack([model_noise * np.eye(n), np.zeros((nx - n, n))])])
    qn = np.eye(gg.shape[1])
    rn = sensor_noise**2 * np.eye(c_meas.shape[0])
    _, p, _ = control.dlqe(a, gg, c_meas, qn, rn)  # p: the prediction covariance
    m = p @ c_meas.T @ np.linalg.inv(c_meas @ p @ c_meas.T + rn)
    rate = np.array([60.0 / 10.0, 60.0 / 5.0]) * model["dt"]  # deg/s / deg → action units
    info = {"r": r, "gust_scale": gust_scale, "preview": preview, "sensor_noise": sensor_noise,
            "model_noise": model_noise, "moment_weight": moment_weight,
            "closed_loop_max_abs_eig": float(np.abs(poles).max()),
            "model_fidelity": model["fidelity"], "order": model["order"]}  # fmt: skip
    return GustLQG(a, b, c_meas, np.asarray(k), m, preview, rate, info)


def main(argv: list[str] | None = None) -> dict:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fidelity", default="modal-reduced")
    ap.add_argument("--order", type=int, default=40)
    ap.add_argument("--v1-settings", action="store_true",
                    help=f"identify at the env's own settings {V1_SETTINGS} (written to "
                         f"{V1_MODEL_FILE.name}) instead of the study's {STUDY}")  # fmt: skip
    provenance.add_dirty_option(ap)
    args = ap.parse_args(argv)
    prov = provenance.start(Path(__file__).resolve().parents[1], args.allow_dirty)
    settings, path = (V1_SETTINGS, V1_MODEL_FILE) if args.v1_settings else (STUDY, MODEL_FILE)
    model = identify(args.fidelity, args.order, settings)
    print(f"ERA order {args.order}; largest |eig| {model['open_loop_eigenvalue_max_abs']:.5f}; "
          f"validation (largest root-moment error / peak): {model['validation']}")  # fmt: skip
    prov.write_json(path, model)
    print(f"wrote {path}")
    return model


if __name__ == "__main__":
    main()
