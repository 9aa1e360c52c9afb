#!/usr/bin/env bash
# PPO on a v1 task over its whole range (agents/hyperparams/v1-range: every level and the nine
# training aircraft drawn per episode), 5 seeds x 1e6 env steps at modal-reduced, one run at a
# time (the machine's two cores are shared), niced, each run's log in its folder:
# agents/trained/<env>/ppo_range-modal-reduced-seed<k>/train.log.
#
#   agents/train_v1_range.sh                         # RollRecovery-v1, seeds 0-4
#   ENV=flexgym/BankTracking-v1 SEEDS="0 1" agents/train_v1_range.sh
set -u
cd "$(dirname "$0")/.."
export NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 PYTHONPATH=$PWD
env=${ENV:-flexgym/RollRecovery-v1}
for seed in ${SEEDS:-0 1 2 3 4}; do
  out="agents/trained/${env//\//-}/ppo_range-modal-reduced-seed$seed"
  mkdir -p "$out"
  nice -n 10 python -m agents.train --algo ppo --env "$env" --seed "$seed" --out "$out" \
    --fidelity modal-reduced --conf-file agents/hyperparams/v1-range/ppo.yml \
    > "$out/train.log" 2>&1 || echo "seed $seed failed: see $out/train.log"
done
