#!/bin/bash
# The demonstration's cloth (docs/RESULTS.md, "The demonstration's cloth";
# not shipped): stage 5 at seed 1 (pipeline14.sh) again for
# goal-conditioned and full, with each expert sample's demonstration taken
# from its own trajectory, as the paper trains, instead of another
# episode's (finetune-rot-15-75-200-dagger-seed1-same[-goal-conditioned].toml).
# Each run is read with one view and wide on the paper's configurations and
# `compare`d with its seed-1 run (where pipeline14.sh left its reports),
# then goal-conditioned with full. Does goal-conditioned lose more than
# full when it never sees a demonstration of another cloth in this stage?
# About 15 min of training for full and 6 for goal-conditioned, and 8 of
# evaluation, on the 2-core machine. Resumable: rerun it.
# From the repository root, after pipeline12.sh:
#   mkdir -p runs && demos/training/pipeline23.sh > runs/pipeline23.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
make_window_data 3
E=runs/eval
for name in goal-conditioned full; do
  v=$(suffix $name)
  train_and_eval rot-15-75-200-dagger-seed1-same$v finetune-rot-15-75-200-dagger-seed1-same$v.toml $(stage4 "$v") $(window_data 3) $(on_policy_data "$v")
  eval_tasks rot-15-75-200-dagger-seed1-same$v-wide runs/finetune-rot-15-75-200-dagger-seed1-same$v --views wide
done
for r in "" -wide; do
  for t in $TASKS; do
    for v in "" -goal-conditioned; do
      compare_if $E/rot-15-75-200-dagger-seed1$v$r-$t.json $E/rot-15-75-200-dagger-seed1-same$v$r-$t.json
    done
    compare_if $E/rot-15-75-200-dagger-seed1-same$r-$t.json $E/rot-15-75-200-dagger-seed1-same-goal-conditioned$r-$t.json
  done
done
echo DEMONSTRATION CLOTH DONE
