#!/usr/bin/env bash
# Train the shipped baseline agents: PPO and SAC x RollRecovery / GustLoadAlleviation x 3 seeds
# at one fidelity, two runs at a time, niced, one log per run under
# agents/trained/<env>/<run>/train.log. The gust task is flown at dt = 0.05 s, action_repeat = 1
# (the same 20 Hz agent rate; 4.4 % below the converged open-loop peak, docs/envs.md) in training
# and evaluation alike: at its default 0.025 s x 2 a step costs six times more, which this shared
# machine could not afford.
#
#   agents/train_all.sh                                    # modal-linear, agents/hyperparams/*.yml
#   FIDELITY=modal-reduced CONF_DIR=agents/hyperparams/reduced EVALS=10 agents/train_all.sh
set -u
cd "$(dirname "$0")/.."
export NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 PYTHONPATH=$PWD
export FIDELITY=${FIDELITY:-modal-linear} CONF_DIR=${CONF_DIR:-agents/hyperparams} EVALS=${EVALS:-4}
jobs=()
for seed in ${SEEDS:-0 1 2}; do
  for env in flexgym/RollRecovery-v0 flexgym/GustLoadAlleviation-v0; do
    for algo in ppo sac; do
      jobs+=("$algo $env $seed")
    done
  done
done
printf '%s\n' "${jobs[@]}" | xargs -P "${PARALLEL:-2}" -L 1 bash -c '
  out="agents/trained/${1//\//-}/$0-$FIDELITY-seed$2"; mkdir -p "$out"
  case "$1" in
    *Gust*) extra=(--env-kwargs dt:0.05 action_repeat:1 --n-evaluations "$EVALS" --eval-episodes 3);;
    *) extra=(--n-evaluations "$EVALS" --eval-episodes 1);;
  esac
  nice -n 10 python -m agents.train --algo "$0" --env "$1" --seed "$2" --out "$out" \
    --fidelity "$FIDELITY" --conf-file "$CONF_DIR/$0.yml" "${extra[@]}" \
    > "$out/train.log" 2>&1 && echo "done $0 $1 $2 $(date -u +%T)" || echo "FAILED $0 $1 $2"'
