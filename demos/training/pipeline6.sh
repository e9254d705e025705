#!/bin/bash
# The rotation window (docs/RESULTS.md, "The rotation window"): 10 more
# epochs of fine-tuning for the 2 + 20 epoch full model (runs/finetune-long20,
# pipeline4.sh) and goal-conditioned ablation (runs/finetune-long20-goal-conditioned,
# pipeline5.sh) on expert data turned by U(-15, 75) deg, and the control (10
# more epochs for the full model on the paper's U(-45, 45) data); then the
# paper's evaluation of all three and `compare`. Its window runs were the
# shipped models (demos/model, demos/ablations/goal-conditioned) until their
# continuations replaced them (docs/RESULTS.md). About 32, 10 and
# 36 min for the three runs on the 2-core machine, 1.3 h with the evaluations.
# Resumable: rerun it. From the repository root:
#   mkdir -p runs && demos/training/pipeline6.sh > runs/pipeline6.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
# Data: a rerun into a folder skips the episodes already there. The same
# seed as the paper-window data (pipeline.sh), so the same cloths turned by 30 deg more.
for t in $TASKS; do
  $F datagen expert --task $t --episodes 100 --seed 2 --out data/expert-$t --threads 2
done
make_window_data 2
data() { for t in $TASKS; do echo --data data/expert-$1$t; done; }
# name, config, data prefix ("-": the paper-window data), initial weights
while read -r NAME CONFIG PREFIX INIT; do
  [ "$PREFIX" = - ] && PREFIX=
  train_and_eval $NAME $CONFIG $INIT $(data $PREFIX)
done <<RUNS
rot-15-75 finetune-rot-15-75.toml rot-15-75- runs/finetune-long20
rot-15-75-goal-conditioned finetune-rot-15-75-goal-conditioned.toml rot-15-75- runs/finetune-long20-goal-conditioned
more finetune-more.toml - runs/finetune-long20
RUNS
for t in $TASKS; do
  [ -f runs/eval/long20-$t.json ] || $F eval --task $t --policy runs/finetune-long20 --out runs/eval/long20-$t.json --archive off
  [ -f runs/eval/long20-goal-conditioned-$t.json ] || $F eval --task $t --policy runs/finetune-long20-goal-conditioned \
    --out runs/eval/long20-goal-conditioned-$t.json --archive off
  $F compare --report runs/eval/long20-$t.json --report runs/eval/more-$t.json --report runs/eval/rot-15-75-$t.json
  $F compare --report runs/eval/more-$t.json --report runs/eval/rot-15-75-$t.json
  $F compare --report runs/eval/long20-goal-conditioned-$t.json --report runs/eval/rot-15-75-goal-conditioned-$t.json
  $F compare --report runs/eval/rot-15-75-$t.json --report runs/eval/rot-15-75-goal-conditioned-$t.json
done
echo ROTATION WINDOW DONE
