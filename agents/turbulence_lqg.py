"""An LQG designed for the turbulence task: the gust LQG of agents.lqg with its disturbance model
chosen for continuous turbulence, on training seeds only.

Why. The gust references (agents.policies.gust_references) were designed on 1-cos gusts
(agents/gust_study.py: a gust filter of 10 m correlation length, root-moment weight 100, r =
10). In the von Kármán turbulence of ``flexgym/GustLoadAlleviation-Turbulence-v1`` (length scale
762 m) their Kalman filter reads the slow turbulence as short gusts, and at the easy and medium
levels they score below the open loop (envs/reference_scores.json). This design keeps the
LQG's structure and its identified model (agents/results/gust_model_v1.json, the task's own
settings) and searches its weights for the turbulence task:

* ``gust_scale``: the correlation length of the disturbance model's shaping filter (m), from the
  gust design's 10 m to the turbulence's 762 m;
* ``r``: the control weight; ``moment_weight``: the root moments' weight over the reward's;
* ``sensor_noise``: the Kalman filter's assumed measurement noise (observation units).

Each design flies the training seeds 0 .. ``--episodes`` - 1 at every level (the task's default
fast fidelity, one sub-env per episode of the native vector env); the objective is the mean
return over all of them, among designs without a departure. Two stages: the coarse grid GRID,
then a refinement around its best (each weight x 1/3, 1, 3; the gust scale at most the
turbulence's 762 m). The evaluation seeds (EVAL_SEED +
i, agents.reference_scores) are never flown here.

Writes agents/results/turbulence_lqg.json (the grid's scores and the chosen weights), from
which :func:`design` builds the controller. Run: ``python -m agents.turbulence_lqg`` (about 15
minutes on one core).

``--terms``: why the gust designs lose in turbulence. The mean per-step cost terms of the reward
(the env's ``reward_terms``: root moments, load factor, pitch, altitude, roll, effort, action
rate) of the open loop, the gust LQG, the robust LQG and this design, on the first
``--episodes`` training seeds of each level; writes agents/results/turbulence_reward_terms.json.
"""

from __future__ import annotations

import itertools
import json

import numpy as np

from agents import lqg
from agents.batch_eval import episodes_cli, fly_batch, summary
from agents.study import RESULTS

TASK = "flexgym/GustLoadAlleviation-Turbulence-v1"
LEVELS = ("easy", "medium", "hard")
OUT = RESULTS / "turbulence_lqg.json"
TRAINING_FIRST_SEED = 0
EPISODES = 12
#: the grid (gust_scale m, r, moment_weight, sensor_noise)
GRID = {
    "gust_scale": (10.0, 100.0, 762.0),
    "r": (1.0, 10.0, 100.0),
    "moment_weight": (1.0, 10.0, 100.0),
    "sensor_noise": (0.01, 0.3),
}


def _seed_range(episodes: int) -> list[int]:
    """The first and last training seed of ``episodes`` episodes."""
    return [TRAINING_FIRST_SEED, TRAINING_FIRST_SEED + episodes - 1]


def design(weights: dict | None = None):
    """The turbulence LQG at ``weights`` (default: the chosen ones of OUT)."""
    if weights is None:
        weights = json.loads(OUT.read_text())["chosen"]
    return lqg.design_lqg(lqg.load_model(lqg.V1_MODEL_FILE), **weights)


def score(weights: dict, episodes: int, **env_kwargs) -> dict:
    """Mean return, departures and effort of a design over the training seeds at every level."""
    controller = design(weights)
    rows = {}
    for level in LEVELS:
        runs = fly_batch(TASK, controller, episodes, first_seed=TRAINING_FIRST_SEED,
                         difficulty=level, **env_kwargs)  # fmt: skip
        rows[level] = summary(runs)
    return {"weights": weights,
            "mean_return": float(np.mean([r["mean_return"] for r in rows.values()])),
            "departures": int(sum(r["departures"] for r in rows.values())),
            "levels": rows}  # fmt: skip


def refinement(best: dict) -> dict:
    """The second stage's grid: every weight of ``best`` times 1/3, 1 and 3."""
    grid = {k: tuple(float(f"{v * f:.3g}") for f in (1 / 3, 1.0, 3.0)) for k, v in best.items()}
    grid["gust_scale"] = tuple(sorted({min(v, 762.0) for v in grid["gust_scale"]}))
    return grid


def _best(results: list[dict]) -> dict:
    ok = [r for r in results if r["departures"] == 0]
    if not ok:
        raise RuntimeError("every turbulence LQG design departed on the training seeds")
    return max(ok, key=lambda r: r["mean_return"])


def search(episodes: int = EPISODES, grid: dict = GRID, refine: bool = True,
           **env_kwargs) -> dict:  # fmt: skip
    """Every design of ``grid`` (then of its refinement around the best, if ``refine``) and the
    open loop on the training seeds; the best without a departure is ``chosen``."""
    open_loop = {level: summary(fly_batch(TASK, None, episodes, first_seed=TRAINING_FIRST_SEED,
                                          difficulty=level, **env_kwargs))
                 for level in LEVELS}  # fmt: skip
    results: list[dict] = []
    stages = [grid]
    while stages:
        stage = stages.pop()
        names = list(stage)
        for values in itertools.product(*(stage[n] for n in names)):
            weights = dict(zip(names, values))
            if any(r["weights"] == weights for r in results):
                continue
            row = score(weights, episodes, **env_kwargs)
            row["stage"] = 1 if stage is grid else 2
            results.append(row)
            print(f"{row['weights']}: mean return {row['mean_return']:.2f}, "
                  f"departures {row['departures']}", flush=True)  # fmt: skip
        if refine and stage is grid:
            stages.append(refinement(_best(results)["weights"]))
    best = _best(results)
    return {"task": TASK, "training_seeds": _seed_range(episodes),
            "levels": list(LEVELS), "open_loop": open_loop,
            "open_loop_mean_return": float(np.mean([r["mean_return"]
                                                    for r in open_loop.values()])),
            "grid": results, "chosen": best["weights"],
            "chosen_mean_return": best["mean_return"]}  # fmt: skip


TERMS_OUT = RESULTS / "turbulence_reward_terms.json"


def reward_terms(controller, level: str, episodes: int, **env_kwargs) -> dict[str, float]:
    """Mean per-step cost terms of the reward of ``controller`` (None: the open loop) over the
    training seeds 0 .. episodes - 1 at ``level`` (one env, episodes in turn)."""
    import copy

    import gymnasium as gym

    env = gym.make(TASK, difficulty=level, **env_kwargs)
    inner = env.unwrapped
    total: dict[str, float] = {}
    steps = 0
    for seed in range(TRAINING_FIRST_SEED, TRAINING_FIRST_SEED + episodes):
        obs, _ = env.reset(seed=seed)
        policy = None if controller is None else copy.deepcopy(controller)
        if policy is not None:
            policy.reset()
        previous = np.zeros(env.action_space.shape)
        done = False
        while not done:
            a = np.zeros(env.action_space.shape) if policy is None else policy(obs)
            a = np.clip(np.asarray(a, dtype=float), -1.0, 1.0)  # what the env flies
            obs, _, terminated, truncated, _ = env.step(a.astype(np.float32))
            flown = a.astype(np.float32).astype(float)
            for k, v in inner.reward_terms(inner.out, flown, previous).items():
                total[k] = total.get(k, 0.0) + v
            previous, steps, done = flown, steps + 1, terminated or truncated
    env.close()
    return {k: float(v / steps) for k, v in total.items()}


def terms_study(episodes: int, **env_kwargs) -> dict:
    from agents.policies import gust_references

    refs = gust_references()
    controllers = {"open loop": None, "lqg": refs["lqg"], "lqg-robust": refs["lqg-robust"],
                   "lqg-turbulence": design()}  # fmt: skip
    return {"task": TASK, "training_seeds": _seed_range(episodes),
            "levels": {level: {name: reward_terms(c, level, episodes, **env_kwargs)
                               for name, c in controllers.items()}
                       for level in LEVELS}}  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    def terms_option(ap) -> None:
        ap.add_argument("--terms", action="store_true",
                        help="the reward's cost terms of the designs (TERMS_OUT) instead")

    args, prov = episodes_cli(__doc__, EPISODES, argv, terms_option)
    if args.terms:
        prov.write_json(TERMS_OUT, terms_study(args.episodes))
        print(f"wrote {TERMS_OUT}")
        return
    data = search(args.episodes)
    prov.write_json(OUT, data)
    print(f"chosen {data['chosen']}: mean return {data['chosen_mean_return']:.2f} "
          f"(open loop {data['open_loop_mean_return']:.2f}); wrote {OUT}")


if __name__ == "__main__":
    main()
