"""One roll LQR gain for the whole training range of aircraft: the multi-model LQR.

The roll LQR family (agents.pareto.lqr_family) is designed on one identified lateral model, the
nominal aircraft's. The domain randomization of the v1 tasks flies nine training aircraft
(flexgym.envs.base.TRAINING_VARIANTS: stiffness, dihedral, payload and airspeed moved to the ends
of their ranges) and evaluates on eight beyond them; a reference an RL agent trained over that
range must beat should know the range too. This module

1. identifies the lateral model ξ_{k+1} = A_m ξ_k + B_m u_k of each training aircraft m
   (agents.classical.identify_lateral_model: ξ = (φ, p, r, β, aileron_{k−1}, rudder_{k−1}) in
   the roll task's observation units) on flexgym/RollRecovery-v1 at the fast fidelity, the
   episode's aircraft pinned (``fixed_variant``), at the noise-free easy level; written to
   :data:`MODELS_FILE` so every design follows from committed data;
2. designs one static gain K, u = −K ξ, minimizing the mean over the M models of the
   infinite-horizon LQR cost from a unit initial-state covariance X0,

       J(K) = (1/M) Σ_m tr(P_m X0),  P_m = A_cᵀ P_m A_c + Q + Kᵀ R K,  A_c = A_m − B_m K,

   with its exact gradient (the discrete-time form of Levine & Athans 1970):

       ∂J/∂K = (2/M) Σ_m ((R + B_mᵀ P_m B_m) K − B_mᵀ P_m A_m) Σ_m,
       Σ_m = A_c Σ_m A_cᵀ + X0,

   by L-BFGS from the nominal model's Riccati gain (python-control ``dlqr``); a gain that
   destabilizes any model costs +∞. For one model the minimizer is that model's Riccati gain
   whatever X0 (tests/test_multi_model_lqr.py holds it to dlqr's); for several, X0 = I weights
   each state's unit start alike. Q is the roll LQR family's (the shipped design's Bryson
   weights), R = r I.

Run: ``python -m agents.multi_model_lqr --identify`` (the nine models, seconds), then
``python -m agents.multi_model_lqr``: both families (R = r I, r = 2, 4, 8) flown on the roll
range study's cells (agents.range_study), written to agents/results/multi_model_lqr.json.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from flexgym.envs.base import TRAINING_VARIANTS, AircraftVariant

from agents.classical import (
    LATERAL_ACTIONS,
    LATERAL_LQR_OBS,
    LATERAL_STATES,
    LinearFeedback,
    identify_lateral_model,
)
from agents.fidelities import fidelity_kwargs
from agents.policies import TRAINED

TASK = "flexgym/RollRecovery-v1"
MODELS_FILE = TRAINED / "flexgym-RollRecovery-v1" / "classical" / "lateral_models.json"
#: the roll LQR family's state weights (agents/trained/flexgym-RollRecovery-v0/classical/lqr.json)
Q_DIAG = (100.0, 4.0, 4.0, 25.0, 0.0, 0.0)


class DesignError(RuntimeError):
    """The multi-model design found no gain that stabilizes every model."""


def identify_models(variants=TRAINING_VARIANTS, fidelity: str = "modal-reduced",
                    task: str = TASK, **record_kwargs) -> list[dict]:  # fmt: skip
    """[{"variant": {...}, "A", "B", "fit"}] of each aircraft in ``variants``."""
    import gymnasium as gym

    import flexgym  # noqa: F401  (registers the ids)

    env = gym.make(task, difficulty="easy", randomize="train", **fidelity_kwargs(fidelity))
    models = []
    try:
        for v in variants:
            env.unwrapped.fixed_variant = v
            a, b, fit = identify_lateral_model(env, **record_kwargs)
            models.append({"variant": _variant_dict(v), "A": a.tolist(), "B": b.tolist(),
                           "fit": fit})  # fmt: skip
    finally:
        env.close()
    return models


def _variant_dict(v: AircraftVariant) -> dict[str, float]:
    return {k: float(getattr(v, k)) for k in ("stiffness", "dihedral", "payload", "airspeed")}


def cost_and_gradient(k: np.ndarray, models, q: np.ndarray, r: np.ndarray,
                      x0: np.ndarray) -> tuple[float, np.ndarray]:  # fmt: skip
    """J(K) and ∂J/∂K of the module docstring; (inf, 0) if A_m − B_m K is not Schur for
    some m."""
    from scipy.linalg import solve_discrete_lyapunov

    total, grad = 0.0, np.zeros_like(k)
    for a, b in models:
        ac = a - b @ k
        if np.max(np.abs(np.linalg.eigvals(ac))) >= 1.0:
            return np.inf, np.zeros_like(k)
        p = solve_discrete_lyapunov(ac.T, q + k.T @ r @ k)
        sigma = solve_discrete_lyapunov(ac, x0)
        total += float(np.trace(p @ x0))
        grad += 2.0 * ((r + b.T @ p @ b) @ k - b.T @ p @ a) @ sigma
    m = len(models)
    return total / m, grad / m


def design(models, r: float, q_diag=Q_DIAG, k0: np.ndarray | None = None,
           gtol: float = 1e-9) -> tuple[np.ndarray, dict]:  # fmt: skip
    """The multi-model gain K (m x n) for R = r I, and what the optimizer reports."""
    import control
    from scipy.optimize import minimize

    mats = [(np.asarray(a, float), np.asarray(b, float)) for a, b in models]
    n, nu = mats[0][1].shape
    q, rr, x0 = np.diag(q_diag), r * np.eye(nu), np.eye(n)
    if k0 is None:  # the first model's Riccati gain (the nominal aircraft's, by convention)
        k0 = np.asarray(control.dlqr(*mats[0], q, rr)[0])
    j0, _ = cost_and_gradient(k0, mats, q, rr, x0)
    if not np.isfinite(j0):
        raise DesignError("the starting gain does not stabilize every model")

    def fun(x):
        j, g = cost_and_gradient(x.reshape(nu, n), mats, q, rr, x0)
        return j, g.ravel()

    res = minimize(fun, k0.ravel(), jac=True, method="L-BFGS-B",
                   options={"gtol": gtol, "ftol": 1e-15, "maxiter": 2000})  # fmt: skip
    k = res.x.reshape(nu, n)
    j, g = cost_and_gradient(k, mats, q, rr, x0)
    if not np.isfinite(j):
        raise DesignError(f"the optimizer ended on a destabilizing gain: {res.message}")
    radii = [float(np.max(np.abs(np.linalg.eigvals(a - b @ k)))) for a, b in mats]
    return k, {"r": r, "cost": j, "start_cost": j0, "gradient_norm": float(np.abs(g).max()),
               "iterations": int(res.nit), "message": str(res.message),
               "closed_loop_spectral_radii": radii}  # fmt: skip


def load_models(path: Path = MODELS_FILE) -> list[tuple[np.ndarray, np.ndarray]]:
    """The committed (A_m, B_m) of the training aircraft, the nominal first."""
    data = json.loads(Path(path).read_text())
    return [(np.array(m["A"]), np.array(m["B"])) for m in data["models"]]


def family(r_values=(2.0, 4.0, 8.0), path: Path = MODELS_FILE) -> dict[str, LinearFeedback]:
    """name "lqr-mm r=<r>" -> the multi-model roll LQR on the committed models, for each r."""
    models = load_models(path)
    laws = {}
    for r in r_values:
        k, info = design(models, r)
        laws[f"lqr-mm r={r:g}"] = LinearFeedback(k.tolist(), list(LATERAL_LQR_OBS),
                                                 list(LATERAL_ACTIONS), info=info)  # fmt: skip
    return laws


def fly(r_values=(2.0, 4.0, 8.0), episodes_per_aircraft: int = 4) -> dict:
    """The nominal and the multi-model families on the roll range study's cells
    (agents.range_study.fly_cells: every level x the training and the held-out aircraft)."""
    from agents.pareto import lqr_family
    from agents.range_study import fly_cells

    nominal, robust = lqr_family(r_values), family(r_values)
    cells = fly_cells({**nominal, **robust}, episodes_per_aircraft)
    table = {key: {name: {"mean_score": float(np.mean(c["scores"])),
                          "success_rate": c["summary"]["success_rate"],
                          "mean_effort": c["summary"]["mean_effort"],
                          "departures": c["summary"]["departures"]}
                   for name, c in cell.items()} for key, cell in cells.items()}  # fmt: skip
    gains = {}
    for r in r_values:
        kn = np.array(nominal[f"lqr r={r:g}"].gain)
        km = np.array(robust[f"lqr-mm r={r:g}"].gain)
        gains[f"r={r:g}"] = {"multi_model": robust[f"lqr-mm r={r:g}"].info,
                             "relative_gain_change": float(np.abs(km - kn).max()
                                                           / np.abs(kn).max())}  # fmt: skip
    return {"task": TASK, "fidelity": "modal-reduced",
            "episodes_per_aircraft": episodes_per_aircraft, "designs": gains, "cells": table}


def main(argv: list[str] | None = None) -> None:
    from agents.study import RESULTS
    from flexgym import provenance

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--identify", action="store_true",
                   help="re-identify the nine models (MODELS_FILE) instead of flying the designs")
    p.add_argument("--fidelity", default="modal-reduced", help="of the identification")
    provenance.add_dirty_option(p)
    a = p.parse_args(argv)
    prov = provenance.start(Path(__file__).resolve().parents[1], a.allow_dirty)
    if a.identify:
        models = identify_models(fidelity=a.fidelity)
        for m in models:
            print(m["variant"], "residual rms", np.round(m["fit"]["residual_rms"], 4), flush=True)
        MODELS_FILE.parent.mkdir(parents=True, exist_ok=True)
        prov.write_json(MODELS_FILE, {"task": TASK, "fidelity": a.fidelity, "difficulty": "easy",
                                      "states": list(LATERAL_STATES),
                                      "inputs": ["aileron", "rudder"],
                                      "models": models})  # fmt: skip
        print(f"wrote {MODELS_FILE}")
        return
    data = fly()
    for r, d in data["designs"].items():
        i = d["multi_model"]
        print(f"{r}: mean cost {i['cost']:.2f} (nominal gain {i['start_cost']:.2f}), gain moved "
              f"{100 * d['relative_gain_change']:.1f} %")  # fmt: skip
    out = RESULTS / "multi_model_lqr.json"
    prov.write_json(out, data)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
