"""The reference returns behind the v1 tasks' normalized scores (flexgym.envs.scores).

For every v1 task and level this flies the open loop and each reference controller of agents/
(the classical designs of :data:`agents.policies.CLASSICAL` and ``V1_CLASSICAL``; for the roll
task the LQR family r = 2, 4, 8 of agents/pareto.py as well; for the two gust tasks the LQG,
robust LQG and MPC without preview of :func:`agents.policies.gust_references`, and for the
turbulence task also the LQG designed for turbulence, agents/turbulence_lqg.py; for the bank
task the bank LQR family r = 0.5, 1, 4 of agents/pareto.py) on the
evaluation seeds
(``EVAL_SEED + i``, disjoint from every design's and every RL run's seeds) at the fast fidelity
(the v1 default, modal-reduced) through the native vector env, one episode per sub-env, and
writes the mean returns to envs/reference_scores.json (shipped with the package). The best
reference per level defines the score's 1.

Run: ``python -m agents.reference_scores`` (about 3 minutes on 2 cores).
"""

from __future__ import annotations

from flexgym.envs import LATEST
from flexgym.envs.scores import REFERENCE_FILE

from agents.batch_eval import episodes_cli, fly_batch, summary
from agents.classical import BANK_ID, GLA_ID, ROLL_ID
from agents.pareto import bank_lqr_family, lqr_family
from agents.policies import CLASSICAL, V1_CLASSICAL, classical_policy, gust_references
from agents.study import EVAL_SEED

#: v1 id -> (the task whose classical designs it uses, their names)
REFERENCES = {
    LATEST["RollRecovery"]: (ROLL_ID, [*CLASSICAL[ROLL_ID], *V1_CLASSICAL[ROLL_ID]]),
    LATEST["GustLoadAlleviation"]: (GLA_ID, list(CLASSICAL[GLA_ID])),
    LATEST["GustLoadAlleviation-Turbulence"]: (GLA_ID, list(CLASSICAL[GLA_ID])),
    LATEST["BankTracking"]: (BANK_ID, list(CLASSICAL[BANK_ID])),
}


def turbulence_references() -> dict:
    """The gust references and the LQG whose weights were searched in turbulence."""
    from agents import turbulence_lqg

    return {**gust_references(), "lqg-turbulence": turbulence_lqg.design()}


#: v1 id -> a builder of its further (model-based) references: name -> controller
MODEL_BASED = {
    LATEST["RollRecovery"]: lambda: lqr_family((2.0, 4.0, 8.0)),
    LATEST["GustLoadAlleviation"]: gust_references,
    LATEST["GustLoadAlleviation-Turbulence"]: turbulence_references,
    # the bank LQR's front on the training seeds 0-11 (agents/results/pareto_bank_training.json,
    # python -m agents.pareto --training-sweep) is flat at r = 0.5-1 (medium 712, hard 622-623)
    # and falls off by r = 16 (696, 612)
    LATEST["BankTracking"]: lambda: bank_lqr_family((0.5, 1.0, 4.0)),
}
LEVELS = ("easy", "medium", "hard")
EPISODES = 30


def reference_controllers(env_id: str) -> dict:
    """A v1 task's references: its classical designs and its model-based ones, name -> law."""
    design_task, names = REFERENCES[env_id]
    laws = {name: classical_policy(design_task, name) for name in names}
    laws.update(MODEL_BASED.get(env_id, dict)())
    return laws


def main(argv: list[str] | None = None) -> None:
    args, prov = episodes_cli(__doc__, EPISODES, argv)
    tasks: dict = {}
    for env_id in REFERENCES:
        laws = reference_controllers(env_id)
        tasks[env_id] = {}
        for level in LEVELS:
            row = {"open_loop_run": summary(fly_batch(env_id, None, args.episodes,
                                                      difficulty=level))}  # fmt: skip
            row["reference_runs"] = {
                name: summary(fly_batch(env_id, law, args.episodes, difficulty=level))
                for name, law in laws.items()}  # fmt: skip
            best = max(row["reference_runs"], key=lambda k: row["reference_runs"][k]["mean_return"])
            row.update(
                open_loop=row["open_loop_run"]["mean_return"],
                best=row["reference_runs"][best]["mean_return"],
                best_name=best,
                references={k: v["mean_return"] for k, v in row["reference_runs"].items()},
            )
            tasks[env_id][level] = row
            print(f"{env_id} {level}: open loop {row['open_loop']:.1f}, best {best} "
                  f"{row['best']:.1f}", flush=True)  # fmt: skip
    data = {"fidelity": "modal-reduced (the v1 default)", "episodes": args.episodes,
            "seeds": f"{EVAL_SEED}..{EVAL_SEED + args.episodes - 1}", "tasks": tasks}  # fmt: skip
    prov.write_json(REFERENCE_FILE, data)
    print(f"wrote {REFERENCE_FILE}")


if __name__ == "__main__":
    main()
