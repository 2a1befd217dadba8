#!/usr/bin/env bash
# Train the Jaco primitives with SAC-SBD through RL Zoo as the shipped ones were: each by its recipe (sb3_sbd/recipes.py,
# `python -m sb3_sbd recipes`: its env, and hyperparams/sac_sbd_demos.yml, the paper's settings plus scripted
# demonstrations and behavior cloning), two at a time with one torch thread each, checkpointing every SAVE_FREQ steps.
# Runs land in $LOG/<name>/sac_sbd/<env>_<n>/ (one folder per name: two runs of one env started at the same moment
# into one folder would race for the same RL Zoo experiment id).
#
#   LOG=runs/primitives bash examples/train_primitives.sh             # all eight, two streams
#   STEPS=100000 bash examples/train_primitives.sh pick-right          # one of them, longer
#   CONF=hyperparams/sac_sbd.yml bash examples/train_primitives.sh pick-right   # the paper's recipe, no demonstrations
#
# Names: pick-right, place-center, place-towards-arm, push-left (diversity as the paper) and the same with
# "-div0" (diversity 0, the Modular baseline's primitives). Ship a finished run with `python -m sb3_sbd.ship`.
set -euo pipefail
STEPS=${STEPS:-30000}
LOG=${LOG:-runs/primitives}
SAVE_FREQ=${SAVE_FREQ:-20000}
SEED=${SEED:-0}
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1

train() {  # name
  local name=$1 conf_args=()
  [[ -n ${CONF:-} ]] && conf_args=(-conf "$CONF")  # after the recipe's file, so rl_zoo3 takes this one
  mkdir -p "$LOG"
  if ! python -m sb3_sbd recipes train "jaco/$name" -f "$LOG/$name" --seed "$SEED" -n "$STEPS" --save-freq "$SAVE_FREQ" \
    --eval-freq 20000 --eval-episodes 10 "${conf_args[@]}" > "$LOG/$name.log" 2>&1; then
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
