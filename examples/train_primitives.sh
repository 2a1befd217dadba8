#!/usr/bin/env bash
# Train the Jaco primitives with SAC-SBD through RL Zoo, each by its recipe (sb3_sbd/experiments/recipes.py, `python -m sb3_sbd
# recipes`: its env, the agent it acts for and its hyperparameter file, hyperparams/sac_sbd.yml: the paper's recipe,
# from scratch, no demonstrations), two at a time with one torch thread each. By default each run takes the recipe's
# budget, 300k env steps (the reference's; the shipped primitives are checkpoints of such runs, docs/results.md):
# hours on two cores (150 env steps/s per run with two running, 40-80 once it succeeds). STEPS=30000 is a smoke run.
# The recipe checkpoints model and replay buffer every 10k steps (resume with `rl_zoo3 train ... -i <checkpoint>`);
# SAVE_FREQ adds RL Zoo's model-only checkpoints. Runs land in $LOG/<name>/sac_sbd/<env>_<n>/ (one folder per name:
# two runs of one env started at the same moment into one folder would race for the same RL Zoo experiment id).
#
#   LOG=runs/primitives bash examples/train_primitives.sh             # all eight, two streams, 300k steps each
#   STEPS=30000 bash examples/train_primitives.sh pick-right           # one of them, a smoke run
#   CONF=hyperparams/sac_sbd_demos.yml bash examples/train_primitives.sh pick-right   # with scripted demonstrations
#
# Names: pick-right, place-center, place-towards-arm, push-left (diversity as the paper) and the same with
# "-div0" (diversity 0, the Modular baseline's primitives). Demonstrations (CONF above) remove the diversity
# (docs/sac_sbd.md). Ship a finished run with `python -m sb3_sbd ship`.
set -euo pipefail
LOG=${LOG:-runs/primitives}
SEED=${SEED:-0}
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1

train() {  # name
  local name=$1 options=()
  [[ -n ${STEPS:-} ]] && options+=(-n "$STEPS")  # else the recipe's n_timesteps
  [[ -n ${SAVE_FREQ:-} ]] && options+=(--save-freq "$SAVE_FREQ")
  [[ -n ${CONF:-} ]] && options+=(-conf "$CONF")  # after the recipe's file, so rl_zoo3 takes this one
  mkdir -p "$LOG"
  if ! python -m sb3_sbd recipes train "jaco/$name" -f "$LOG/$name" --seed "$SEED" --eval-freq 20000 --eval-episodes 10 \
    "${options[@]}" > "$LOG/$name.log" 2>&1; then
    echo "$name failed: $(tail -n 1 "$LOG/$name.log")" >&2
    return 1
  fi
  echo "$name done ($(tail -n 1 "$LOG/$name.log"))"
}

if [[ $# -gt 0 ]]; then
  for name in "$@"; do train "$name"; done
else
  (train pick-right; train place-center; train pick-right-div0; train place-center-div0) &
  (train push-left; train place-towards-arm; train push-left-div0; train place-towards-arm-div0) &
  wait
fi
