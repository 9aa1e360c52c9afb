"""The maneuver task: the tuned bank-tracking laws against PPO trained on it.

Flies the open loop, the shipped bank-tracking laws (one designed per level) and every PPO seed
trained on flexgym/BankTracking-v1 (agents/hyperparams/v1) on the same evaluation episodes
(seeds EVAL_SEED + i) at the medium and hard levels, at the fast fidelity through the native
vector env; the PPO seeds are pooled as in agents.pareto (rliable IQM with a bootstrap interval,
never a best seed). Writes agents/results/bank_study.json.

Run: ``python -m agents.bank_study`` (about 3 minutes on 2 cores).
"""

from __future__ import annotations

import numpy as np

from agents.batch_eval import episodes_cli, fly_levels
from agents.classical import BANK_ID
from agents.pareto import pooled_groups
from agents.policies import CLASSICAL, RLPolicy, classical_policy, rl_runs
from agents.study import RESULTS

LEVELS = ("medium", "hard")
EPISODES = 30
OUT = RESULTS / "bank_study.json"


def main(argv: list[str] | None = None) -> None:
    args, prov = episodes_cli(__doc__, EPISODES, argv)
    controllers = {"open loop": None}
    controllers.update({name: classical_policy(BANK_ID, name) for name in CLASSICAL[BANK_ID]})
    controllers.update({name: RLPolicy(path) for name, path in rl_runs(BANK_ID).items()})
    levels, returns = fly_levels(BANK_ID, controllers, LEVELS, args.episodes)
    pooled = {}
    for level, by_name in returns.items():
        best = max(float(np.mean(r)) for k, r in by_name.items() if k.startswith("tuned"))
        pooled[level] = pooled_groups(by_name, best, label="above_best_tuned_law")
    data = {"task": BANK_ID, "fidelity": "modal-reduced", "episodes": args.episodes,
            "levels": levels, "pooled": pooled}  # fmt: skip
    prov.write_json(OUT, data)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
