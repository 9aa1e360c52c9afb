#!/usr/bin/env bash
# PPO (or SAC) on a v1 task over its whole range (agents/hyperparams/v1-range: every level and
# the nine training aircraft), 5 seeds at modal-reduced (PPO 1e6, SAC 2e5 env steps), one run at
# a time (the machine's two cores are shared), niced, each run's log in its folder:
# agents/trained/<env>/<algo>_range-modal-reduced-seed<k>/train.log.
#
#   agents/train_v1_range.sh                         # PPO, RollRecovery-v1, seeds 0-4
#   ALGO=sac SEEDS="0 1" agents/train_v1_range.sh
#   CONF=v1-range-memory agents/train_v1_range.sh    # PPO with a 4-frame stack: runs
#                                                    # ppo_range-memory-modal-reduced-seed<k>
set -u
cd "$(dirname "$0")/.."
export NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 PYTHONPATH=$PWD
env=${ENV:-flexgym/RollRecovery-v1}
algo=${ALGO:-ppo}
conf=${CONF:-v1-range}  # the hyperparameter folder; its name after "v1-" tags the runs
for seed in ${SEEDS:-0 1 2 3 4}; do
  out="agents/trained/${env//\//-}/${algo}_${conf#v1-}-modal-reduced-seed$seed"
  mkdir -p "$out"
  nice -n 10 python -m agents.train --algo "$algo" --env "$env" --seed "$seed" --out "$out" \
    --fidelity modal-reduced --conf-file "agents/hyperparams/$conf/$algo.yml" \
    > "$out/train.log" 2>&1 || echo "seed $seed failed: see $out/train.log"
done
