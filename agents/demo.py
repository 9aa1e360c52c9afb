"""The main job: a shipped policy flying roll recovery next to the LQR and the open loop.

``python -m agents.demo`` flies one medium-difficulty roll-recovery episode (evaluation seed
1000) at the fast fidelity (modal structure, linear aerodynamics; the policy was trained on its
balanced truncation, ``modal-reduced``; ``--fidelity modal-nonlinear`` flies the nonlinear UVLM
instead, ~20x slower), prints each
controller's metrics and saves ``results/demo_roll.png`` (roll angle against time). For an
animation: ``flexgym rollout flexgym/RollRecovery-v0 --gif results/roll.gif``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from agents.classical import ROLL_ID
from agents.evaluate import make_env, run_episode
from agents.policies import TRAINED, RLPolicy, classical_policy, open_loop

#: the best shipped roll policy of the study (docs/agents.md: recovers within 15 s in every
#: evaluation episode at the fast fidelities, with less than half the LQR's control effort)
BEST_POLICY = TRAINED / "flexgym-RollRecovery-v0" / "ppo-modal-reduced-seed2"
POLICY_LABEL = "PPO (shipped)"


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fidelity", default="modal-linear")
    ap.add_argument("--seed", type=int, default=1000)
    ap.add_argument("--output", default="results/demo_roll.png")
    args = ap.parse_args(argv)
    controllers = {POLICY_LABEL: RLPolicy(BEST_POLICY), "LQR": classical_policy(ROLL_ID),
                   "open loop": open_loop()}  # fmt: skip
    env = make_env(ROLL_ID, args.fidelity)
    runs = {name: run_episode(env, pol, args.seed, record=True) for name, pol in
            controllers.items()}  # fmt: skip
    print(f"{ROLL_ID}, medium, fidelity {args.fidelity}, seed {args.seed}: "
          f"initial bank {runs['LQR']['history']['roll_deg'][0]:.2f} deg")  # fmt: skip
    print(f"{'controller':<15} {'return':>8} {'recovered (s)':>14} {'overshoot':>10} "
          f"{'effort':>8} {'end':>12}")  # fmt: skip
    for name, r in runs.items():
        t = r.get("time_to_recover")
        rec = f"{t:.2f}" if t is not None and np.isfinite(t) else "-"
        print(f"{name:<15} {r['return']:8.1f} {rec:>14} {r['overshoot_deg']:9.2f}° "
              f"{r['effort']:8.4f} "
              f"{r['termination'] or 'time limit':>12}")  # fmt: skip
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.6))
    for name, r in runs.items():
        ax.plot(r["history"]["time"], r["history"]["roll_deg"], label=name)
    ax.axhspan(-1, 1, color="0.9", label="|roll| < 1 deg")
    ax.set(xlabel="t (s)", ylabel="roll (deg)", title=f"roll recovery ({args.fidelity})")
    ax.legend()
    fig.tight_layout()
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"figure: {out}")
    return runs


if __name__ == "__main__":
    main()
