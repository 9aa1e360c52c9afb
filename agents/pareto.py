"""Effort against performance: LQR families and the shipped RL agents on the same axes.

Roll (``--task roll``, the default): the LQR family re-solves the shipped roll LQR's Riccati
equation (python-control ``dlqr``) on its own identified lateral model (the A, B committed in
agents/trained/flexgym-RollRecovery-v0/classical/lqr.json, so every design follows from committed
data) for a sweep of the input weight R = r·I, the state weights held at the shipped ones.
Every design, the open loop and every shipped RL policy (the v0 study's, and those trained on
the v1 task) fly the same evaluation episodes (seeds EVAL_SEED + i) of flexgym/RollRecovery-v1
at each level, at the fast fidelity (modal-reduced) through the native vector env
(agents.batch_eval). Writes agents/results/pareto_roll.json and docs/figures/pareto_roll.png.

Bank (``--task bank``, the maneuver task): the bank-tracking LQR of
:func:`agents.classical.bank_lqr` on the same committed lateral model and state weights (with
the steady-bank feedforward and the tuned bank law's elevator loop) for the same sweep of r,
against the open loop, the two tuned bank laws and every RL run shipped for
flexgym/BankTracking-v1, at every level. Writes agents/results/pareto_bank.json and
docs/figures/pareto_bank.png.

Run: ``python -m agents.pareto [--task bank] [--replot]`` (about 5 minutes on 2 cores;
``--replot`` redraws the figure from the committed results). ``--training-sweep`` flies the bank
LQR sweep and the tuned laws on training seeds 0-11 instead (agents/results/
pareto_bank_training.json), from which the bank task's reference r = 0.5, 1, 4 were chosen.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from agents.batch_eval import episodes_cli, fly_levels
from agents.classical import BANK_ID, ROLL_ID, LinearFeedback, bank_lqr
from agents.policies import CLASSICAL, TRAINED, RLPolicy, classical_policy, rl_runs
from agents.study import RESULTS, ROOT

TASK = "flexgym/RollRecovery-v1"
#: input weights r of R = r·I (the shipped LQR has r = 4)
R_SWEEP = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)
LEVELS = ("medium", "hard")
EPISODES = 30
OUT = RESULTS / "pareto_roll.json"
FIGURE = ROOT / "docs" / "figures" / "pareto_roll.png"
BANK_OUT = RESULTS / "pareto_bank.json"
BANK_FIGURE = ROOT / "docs" / "figures" / "pareto_bank.png"
BANK_LEVELS = ("easy", "medium", "hard")
#: the bank LQR sweep on training seeds (0 + i), from which the references' r were picked
BANK_TRAINING_OUT = RESULTS / "pareto_bank_training.json"
BANK_TRAINING_EPISODES = 12


def lateral_model() -> tuple[LinearFeedback, np.ndarray, np.ndarray, np.ndarray]:
    """The shipped roll LQR and its identified lateral model (A, B) and state weights Q."""
    shipped = LinearFeedback.load(TRAINED / "flexgym-RollRecovery-v0" / "classical" / "lqr.json")
    return (shipped, np.array(shipped.info["A"]), np.array(shipped.info["B"]),
            np.diag(shipped.info["Q"]))  # fmt: skip


def lqr_family(r_values=R_SWEEP) -> dict[str, LinearFeedback]:
    """The shipped LQR's model and state weights with R = r·I, for each r."""
    import control

    shipped, a, b, q = lateral_model()
    laws = {}
    for r in r_values:
        k, _, _ = control.dlqr(a, b, q, r * np.eye(b.shape[1]))
        laws[f"lqr r={r:g}"] = LinearFeedback(np.asarray(k).tolist(), shipped.obs_index,
                                              shipped.action_index, info={"r": r})  # fmt: skip
    return laws


def bank_lqr_family(r_values=R_SWEEP) -> dict[str, LinearFeedback]:
    """The bank-tracking LQR (agents.classical.bank_lqr) on the roll LQR's model and state
    weights with R = r·I, for each r; the elevator loop of the tuned (medium) bank law."""
    _, a, b, q = lateral_model()
    tuned = classical_policy(BANK_ID, "tuned-feedback")
    elevator = (tuned.info["k_speed"], tuned.info["k_theta"])
    return {f"lqr r={r:g}": bank_lqr(a, b, q, r, elevator) for r in r_values}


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
    import json

    def options(ap) -> None:
        ap.add_argument("--task", choices=("roll", "bank"), default="roll")
        ap.add_argument("--replot", action="store_true",
                        help="redraw the figure from the committed results")
        ap.add_argument("--training-sweep", action="store_true",
                        help="bank: the LQR sweep and the tuned laws on training seeds only "
                             "(what the references' r are chosen from)")  # fmt: skip

    args, prov = episodes_cli(__doc__, EPISODES, argv, options)
    out, figure = (OUT, FIGURE) if args.task == "roll" else (BANK_OUT, BANK_FIGURE)
    if args.replot:
        plot(json.loads(out.read_text()), figure)
        print(f"wrote {figure}")
        return
    if args.training_sweep:
        laws = {**bank_lqr_family(),
                **{name: classical_policy(BANK_ID, name) for name in CLASSICAL[BANK_ID]}}
        levels, _ = fly_levels(BANK_ID, laws, BANK_LEVELS, BANK_TRAINING_EPISODES, first_seed=0)
        prov.write_json(BANK_TRAINING_OUT, {"task": BANK_ID, "fidelity": "modal-reduced",
                                            "seeds": f"0..{BANK_TRAINING_EPISODES - 1}",
                                            "r_sweep": list(R_SWEEP), "levels": levels})
        print(f"wrote {BANK_TRAINING_OUT}")
        return
    if args.task == "roll":
        task, levels_flown = TASK, LEVELS
        controllers = {"open loop": None, **lqr_family()}
        controllers.update({name: RLPolicy(path) for name, path in rl_runs(ROLL_ID).items()})
        # agents trained on the v1 task itself (agents/hyperparams/v1), when shipped
        controllers.update({f"v1 {name}": RLPolicy(path) for name, path in rl_runs(TASK).items()})
    else:
        task, levels_flown = BANK_ID, BANK_LEVELS
        controllers = {"open loop": None, **bank_lqr_family()}
        controllers.update({name: classical_policy(BANK_ID, name) for name in CLASSICAL[BANK_ID]})
        controllers.update({name: RLPolicy(path) for name, path in rl_runs(BANK_ID).items()})
    levels, returns = fly_levels(task, controllers, levels_flown, args.episodes)
    if args.task == "roll":
        pooled = {level: pooled_groups(returns[level]) for level in levels_flown}
    else:  # the bar: the best of the LQR family and the tuned laws
        pooled = {level: pooled_groups(returns[level],
                                       max(float(r.mean()) for k, r in returns[level].items()
                                           if k.startswith(("lqr", "tuned"))),
                                       label="above_best_reference")
                  for level in levels_flown}  # fmt: skip
    data = {"task": task, "fidelity": "modal-reduced", "episodes": args.episodes,
            "r_sweep": list(R_SWEEP), "levels": levels, "pooled": pooled}  # fmt: skip
    prov.write_json(out, data)
    plot(data, figure)
    print(f"wrote {out} and {figure}")


def plot(data: dict, figure: Path = FIGURE) -> None:
    """Per level: the LQR front (effort, return), the other references as diamonds and every RL
    seed, one marker per run group (its seeds pooled in the legend's name)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(data["levels"]), figsize=(5.5 * len(data["levels"]), 4.2),
                             squeeze=False)  # fmt: skip
    markers = "^svD<>pP*h"
    for ax, (level, rows) in zip(axes[0], data["levels"].items()):
        lqr = [(v["mean_effort"], v["mean_return"], k) for k, v in rows.items()
               if k.startswith("lqr")]  # fmt: skip
        ax.plot([x for x, _, _ in lqr], [y for _, y, _ in lqr], "k-o", ms=4, label="LQR, R sweep")
        for x, y, k in lqr:
            ax.annotate(k.split("=")[1], (x, y), fontsize=6, xytext=(3, -8),
                        textcoords="offset points")  # fmt: skip
        groups = sorted({k.rsplit("-seed", 1)[0] for k in rows if "-seed" in k})
        for g, group in enumerate(groups):
            pts = [v for k, v in rows.items() if k.rsplit("-seed", 1)[0] == group]
            ax.plot([v["mean_effort"] for v in pts], [v["mean_return"] for v in pts],
                    markers[g % len(markers)], color=f"C{g}", ms=6, alpha=0.85, ls="none",
                    label=f"{group} (each seed)")  # fmt: skip
        for k, v in rows.items():
            if k.startswith("tuned"):
                ax.plot(v["mean_effort"], v["mean_return"], "d", color="k", mfc="none", ms=8)
                ax.annotate(k, (v["mean_effort"], v["mean_return"]), fontsize=6, xytext=(4, 4),
                            textcoords="offset points")  # fmt: skip
        ol = rows["open loop"]
        ax.axhline(ol["mean_return"], color="grey", ls=":", label="open loop")
        ax.set_xlabel("mean control effort |a|²/n per step")
        ax.set_ylabel("mean return")
        ax.set_title(f"{data['task']}, {level} ({data['episodes']} episodes, modal-reduced)",
                     fontsize=9)  # fmt: skip
        ax.legend(fontsize=6)
    fig.tight_layout()
    figure.parent.mkdir(exist_ok=True)
    fig.savefig(figure, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
