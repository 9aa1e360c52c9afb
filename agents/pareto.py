"""Effort against performance: the roll LQR family and the shipped RL agents on the same axes.

The LQR family re-solves the shipped roll LQR's Riccati equation (python-control ``dlqr``) on
its own identified lateral model (the A, B committed in
agents/trained/flexgym-RollRecovery-v0/classical/lqr.json, so every design follows from committed
data) for a sweep of the input weight R = r·I, the state weights held at the shipped ones.
Every design, the open loop and every shipped RL policy (the v0 study's, and those trained on
the v1 task with agents/hyperparams/v1) fly the same evaluation episodes
(seeds EVAL_SEED + i) of flexgym/RollRecovery-v1 at each level, at the fast fidelity
(modal-reduced) through the native vector env (agents.batch_eval). Writes
agents/results/pareto_roll.json and docs/figures/pareto_roll.png.

Run: ``python -m agents.pareto`` (about 5 minutes on 2 cores).
"""

from __future__ import annotations

import numpy as np

from agents.batch_eval import episodes_cli, fly_levels
from agents.classical import ROLL_ID, LinearFeedback
from agents.policies import TRAINED, RLPolicy, rl_runs
from agents.study import RESULTS, ROOT

TASK = "flexgym/RollRecovery-v1"
#: input weights r of R = r·I (the shipped LQR has r = 4)
R_SWEEP = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)
LEVELS = ("medium", "hard")
EPISODES = 30
OUT = RESULTS / "pareto_roll.json"
FIGURE = ROOT / "docs" / "figures" / "pareto_roll.png"


def lqr_family(r_values=R_SWEEP) -> dict[str, LinearFeedback]:
    """The shipped LQR's model and state weights with R = r·I, for each r."""
    import control

    shipped = LinearFeedback.load(TRAINED / "flexgym-RollRecovery-v0" / "classical" / "lqr.json")
    a, b = np.array(shipped.info["A"]), np.array(shipped.info["B"])
    q = np.diag(shipped.info["Q"])
    laws = {}
    for r in r_values:
        k, _, _ = control.dlqr(a, b, q, r * np.eye(b.shape[1]))
        laws[f"lqr r={r:g}"] = LinearFeedback(np.asarray(k).tolist(), shipped.obs_index,
                                              shipped.action_index, info={"r": r})  # fmt: skip
    return laws


def pooled_groups(returns: dict[str, np.ndarray], reference: float | None = None,
                  label: str = "above_best_lqr") -> dict[str, dict]:  # fmt: skip
    """Each RL algorithm over all its seeds (never a best seed): rliable's IQM of the episode
    returns pooled over seeds and episodes, with its 95 % percentile-bootstrap interval, and
    the fraction of episodes (``label``) above ``reference`` (default: the best LQR's mean
    return)."""
    from agents.report import iqm_ci

    if reference is None:
        reference = max(float(r.mean()) for k, r in returns.items() if k.startswith("lqr"))
    groups: dict[str, list[np.ndarray]] = {}
    for name, r in returns.items():
        if "-seed" in name:
            groups.setdefault(name.rsplit("-seed", 1)[0], []).append(r)
    out = {}
    for group, runs in groups.items():
        x = np.concatenate(runs)
        iqm, lo, hi = iqm_ci(x)
        out[group] = {"seeds": len(runs), "iqm_return": iqm, "ci95": [lo, hi],
                      label: float(np.mean(x > reference))}  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> None:
    args, prov = episodes_cli(__doc__, EPISODES, argv)
    controllers = {"open loop": None, **lqr_family()}
    controllers.update({name: RLPolicy(path) for name, path in rl_runs(ROLL_ID).items()})
    # agents trained on the v1 task itself (agents/hyperparams/v1), when shipped
    controllers.update({f"v1 {name}": RLPolicy(path) for name, path in rl_runs(TASK).items()})
    levels, returns = fly_levels(TASK, controllers, LEVELS, args.episodes)
    pooled = {level: pooled_groups(returns[level]) for level in LEVELS}
    data = {"task": TASK, "fidelity": "modal-reduced", "episodes": args.episodes,
            "r_sweep": list(R_SWEEP), "levels": levels, "pooled": pooled}  # fmt: skip
    prov.write_json(OUT, data)
    plot(data)
    print(f"wrote {OUT} and {FIGURE}")


def plot(data: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(data["levels"]), figsize=(5.5 * len(data["levels"]), 4.2),
                             squeeze=False)  # fmt: skip
    for ax, (level, rows) in zip(axes[0], data["levels"].items()):
        lqr = [(v["mean_effort"], v["mean_return"], k) for k, v in rows.items()
               if k.startswith("lqr")]  # fmt: skip
        ax.plot([x for x, _, _ in lqr], [y for _, y, _ in lqr], "k-o", ms=4, label="LQR, R sweep")
        for x, y, k in lqr:
            ax.annotate(k.split("=")[1], (x, y), fontsize=6, xytext=(3, -8),
                        textcoords="offset points")  # fmt: skip
        for k, v in rows.items():
            if k.startswith("v1 "):
                ax.plot(v["mean_effort"], v["mean_return"], "*", color="C3", ms=9, alpha=0.9)
            elif k.startswith(("ppo", "sac")):
                ax.plot(v["mean_effort"], v["mean_return"], "^" if k.startswith("ppo") else "s",
                        color="C0" if k.startswith("ppo") else "C1", ms=5, alpha=0.8)  # fmt: skip
        ax.plot([], [], "^", color="C0", label="PPO trained on v0 (each seed)")
        ax.plot([], [], "s", color="C1", label="SAC trained on v0 (each seed)")
        if any(k.startswith("v1 ") for k in rows):
            ax.plot([], [], "*", color="C3", ms=9, label="PPO trained on v1 (each seed)")
        ol = rows["open loop"]
        ax.axhline(ol["mean_return"], color="grey", ls=":", label="open loop")
        ax.set_xlabel("mean control effort |a|²/n per step")
        ax.set_ylabel("mean return")
        ax.set_title(f"{data['task']}, {level} ({data['episodes']} episodes, modal-reduced)",
                     fontsize=9)  # fmt: skip
        ax.legend(fontsize=7)
    fig.tight_layout()
    FIGURE.parent.mkdir(exist_ok=True)
    fig.savefig(FIGURE, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
