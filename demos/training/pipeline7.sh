#!/bin/bash
# Twice the expert data (docs/RESULTS.md, "Twice the expert data"): 100 more
# expert trajectories a task in the rotation window (seed 3), then 5 epochs
# on all 200 a task for the 20-window-epoch full model and goal-conditioned
# ablation (runs/finetune-rot-15-75-20 and runs/finetune-rot-15-75-20-goal-conditioned,
# "Longer in the window"); the paper's evaluation of both and `compare`.
# About 3 min of data, 35 and 12 min of training on the 2-core machine.
# Resumable: rerun it. From the repository root:
#   mkdir -p runs && demos/training/pipeline7.sh > runs/pipeline7.log 2>&1
set -e
cd "$(dirname "$0")/../.."
F=${FOLDSFORMER:-target/release/foldsformer}
export MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=68719476736 FOLDSFORMER_RERUN=${FOLDSFORMER_RERUN:-off}
T=demos/training
TASKS="double-triangle double-straight all-corners-inward corners-edges-inward"
# A rerun into a folder skips the episodes already there.
for t in $TASKS; do
  $F datagen expert --task $t --episodes 100 --seed 2 --rotate-deg -15,75 --out data/expert-rot-15-75-$t --threads 2
  $F datagen expert --task $t --episodes 100 --seed 3 --rotate-deg -15,75 --out data/expert-rot-15-75-s3-$t --threads 2
done
data() { for t in $TASKS; do echo --data data/expert-rot-15-75-$t --data data/expert-rot-15-75-s3-$t; done; }
# name, config, initial weights
while read -r NAME CONFIG INIT; do
  Q=runs/finetune-$NAME
  if [ -f $Q/checkpoint.json ]; then R=--resume; else R="--init $INIT"; fi
  grep -q '"complete": true' $Q/checkpoint.json 2>/dev/null || $F train --config $T/$CONFIG $(data) --out $Q $R
  mkdir -p runs/eval
  for t in $TASKS; do
    [ -f runs/eval/$NAME-$t.json ] || $F eval --task $t --policy $Q --out runs/eval/$NAME-$t.json --archive off
  done
done <<RUNS
rot-15-75-200 finetune-rot-15-75-200.toml runs/finetune-rot-15-75-20
rot-15-75-200-goal-conditioned finetune-rot-15-75-200-goal-conditioned.toml runs/finetune-rot-15-75-20-goal-conditioned
RUNS
for t in $TASKS; do
  $F compare --report runs/eval/rot-15-75-20-$t.json --report runs/eval/rot-15-75-200-$t.json
  $F compare --report runs/eval/rot-15-75-20-goal-conditioned-$t.json --report runs/eval/rot-15-75-200-goal-conditioned-$t.json
  $F compare --report runs/eval/rot-15-75-200-$t.json --report runs/eval/rot-15-75-200-goal-conditioned-$t.json
done
echo TWICE THE DATA DONE
