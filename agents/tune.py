"""Optuna search of an algorithm's hyperparameters on a flexgym task, scored on validation
episodes only.

Each trial trains one run through :func:`agents.train.train` from the base RL-Zoo entry
(``--base``, default agents/hyperparams/v1/<algo>.yml) with the sampled values over it, for
``--steps`` env steps on the training seeds (seed = trial number + 100, so no trial shares a
seed with the shipped runs 0-4), and is scored by its best validation mean return (10 episodes,
seeds agents.train.VALIDATION_SEED + k, the same for every trial and evaluation). The evaluation
seeds (agents.study.EVAL_SEED + i) are never flown. Sampler: TPE, seeded; pruner: the median
rule on the validation returns after the first two validations of a trial (Optuna's
MedianPruner, five trials before it prunes).

The search space (PPO) is the usual one of on-policy tuning: learning rate (log-uniform
1e-5 to 1e-3), rollout length per sub-env, minibatch size, epochs, discount, GAE λ, clip range,
entropy coefficient (log-uniform), initial log standard deviation and the width of both
networks. The written results: ``agents/results/tune_<algo>_<task>.json`` (every trial's
values, score, state and steps) and the best trial as an RL-Zoo entry in
``agents/hyperparams/v1-tuned/<algo>.yml``.

Run: ``python -m agents.tune --algo ppo --env flexgym/RollRecovery-v1 --trials 16 --steps 200000``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from agents.study import RESULTS
from agents.train import HYPERPARAMS, load_hyperparams, train
from flexgym import provenance

TUNED = HYPERPARAMS / "v1-tuned"
#: the shipped runs use seeds 0-4; a trial k trains with seed TRIAL_SEED + k
TRIAL_SEED = 100


def sample_ppo(trial) -> dict[str, Any]:
    """PPO values over the base entry (RL-Zoo names; dict strings as RL Zoo writes them)."""
    n_steps = trial.suggest_categorical("n_steps", [64, 128, 256])
    width = trial.suggest_categorical("net_width", [64, 128])
    log_std = trial.suggest_float("log_std_init", -2.0, 0.0)
    return {
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 1e-3, log=True),
        "n_steps": n_steps,
        "batch_size": trial.suggest_categorical("batch_size", [128, 256, 512]),
        "n_epochs": trial.suggest_categorical("n_epochs", [5, 10, 20]),
        "gamma": trial.suggest_categorical("gamma", [0.98, 0.99, 0.995]),
        "gae_lambda": trial.suggest_categorical("gae_lambda", [0.9, 0.95, 0.98]),
        "clip_range": trial.suggest_categorical("clip_range", [0.1, 0.2, 0.3]),
        "ent_coef": trial.suggest_float("ent_coef", 1e-8, 1e-2, log=True),
        "policy_kwargs": f"dict(log_std_init={log_std:.4f}, net_arch=dict(pi=[{width}, {width}], "
        f"vf=[{width}, {width}]))",
    }


SAMPLERS = {"ppo": sample_ppo}


def search(algo: str, env_id: str, trials: int, steps: int, base: str | Path | None = None,
           fidelity: str = "modal-reduced", env_kwargs: dict | None = None,
           validations: int = 5, sampler_seed: int = 0,
           on_trial: Callable[[dict], None] | None = None) -> dict:  # fmt: skip
    """Run the study; returns {"trials": [...], "best": {...}} (see the module docstring).
    ``on_trial`` gets the same dict for the trials so far after each completed trial (the
    command line writes it: a search cut short keeps what it found)."""
    import optuna

    if algo not in SAMPLERS:
        raise ValueError(f"no search space for {algo!r}; known: {sorted(SAMPLERS)}")
    base_entry = load_hyperparams(algo, env_id, base or HYPERPARAMS / "v1" / f"{algo}.yml")
    rows: list[dict] = []

    def objective(trial) -> float:
        entry = {**base_entry, **SAMPLERS[algo](trial)}
        best = [float("-inf")]

        def report(step: int, mean_return: float) -> bool:
            best[0] = max(best[0], mean_return)
            trial.report(mean_return, step)
            return not trial.should_prune()

        with tempfile.TemporaryDirectory() as out:
            cfg = train(algo, env_id, out, seed=TRIAL_SEED + trial.number, fidelity=fidelity,
                        n_timesteps=steps, env_kwargs=env_kwargs, n_evaluations=validations,
                        hyperparams=entry, after_validation=report)  # fmt: skip
        pruned = cfg["timesteps_done"] < steps
        rows.append({"number": trial.number, "params": trial.params, "score": best[0],
                     "state": "pruned" if pruned else "complete",
                     "timesteps": cfg["timesteps_done"], "wall_s": cfg["wall_time_s"]})  # fmt: skip
        print(json.dumps(rows[-1]), flush=True)
        if pruned:
            raise optuna.TrialPruned()
        if on_trial is not None:
            on_trial(summarize(rows))
        return best[0]

    def summarize(done: list[dict]) -> dict:
        complete = [r for r in done if r["state"] == "complete"]
        if not complete:
            raise RuntimeError(f"every one of the {len(done)} trials was pruned")
        best = max(complete, key=lambda r: r["score"])
        entry = {**base_entry, **SAMPLERS[algo](optuna.trial.FixedTrial(best["params"]))}
        return {"algo": algo, "env_id": env_id, "fidelity": fidelity, "steps_per_trial": steps,
                "trials_planned": trials, "trials": list(done),
                "best": {**best, "entry": entry}}  # fmt: skip

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(
        direction="maximize",
        sampler=optuna.samplers.TPESampler(seed=sampler_seed),
        pruner=optuna.pruners.MedianPruner(n_startup_trials=5, n_warmup_steps=0,
                                           interval_steps=1),  # fmt: skip
    )
    study.optimize(objective, n_trials=trials)
    return summarize(rows)


def write_entry(algo: str, env_id: str, entry: dict, note: str, folder: Path = TUNED) -> Path:
    """The best trial as the task's entry of ``folder/<algo>.yml``, its ``note`` as a header
    line ``# <env_id>: <note>`` (other tasks' entries and header lines kept)."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{algo}.yml"
    text = path.read_text() if path.exists() else ""
    table = yaml.safe_load(text) if text else {}
    header = [line for line in text.splitlines() if line.startswith("#")
              and not line.startswith(f"# {env_id}: ")]  # fmt: skip
    table[env_id] = entry
    lines = [*header, f"# {env_id}: {note}"]
    path.write_text("\n".join(lines) + "\n" + yaml.safe_dump(table, sort_keys=False))
    return path


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--algo", default="ppo", choices=sorted(SAMPLERS))
    p.add_argument("--env", default="flexgym/RollRecovery-v1")
    p.add_argument("--trials", type=int, default=16)
    p.add_argument("--steps", type=int, default=200_000, help="env steps per trial")
    p.add_argument("--base", default=None, help="the base RL-Zoo file (default: v1/<algo>.yml)")
    p.add_argument("--validations", type=int, default=5, help="validations per trial")
    provenance.add_dirty_option(p)
    a = p.parse_args(argv)
    prov = provenance.start(Path(__file__).resolve().parents[1], a.allow_dirty)
    out = RESULTS / f"tune_{a.algo}_{a.env.split('/')[-1]}.json"

    def save(result: dict) -> None:  # after every trial: the search so far
        prov.write_json(out, result)
        print(f"wrote {out}", flush=True)

    result = search(a.algo, a.env, a.trials, a.steps, a.base, validations=a.validations,
                    on_trial=save)
    save(result)
    # the entry last: the hyperparameter file is source, and a change to it before the next
    # trial's results were written would stamp them dirty (and stop the search)
    note = (f"agents.tune: best of {len(result['trials'])} of {a.trials} TPE trials x "
            f"{a.steps} env steps on validation seeds (trial {result['best']['number']}, "
            f"score {result['best']['score']:.1f}); see {out.name}")  # fmt: skip
    print(f"wrote {write_entry(a.algo, a.env, result['best']['entry'], note)}", flush=True)


if __name__ == "__main__":
    main()
