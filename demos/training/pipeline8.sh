#!/bin/bash
# NoTimeAttn trained as the shipped models were (docs/RESULTS.md,
# "NoTimeAttn in the window"): its 2 + 20 epochs (pipeline5.sh with
# VARIANTS=no-time-attn), then 20 epochs in the rotation window
# (finetune-rot-15-75-20-no-time-attn.toml); the paper's evaluation and
# `compare` against the shipped full model's reports (runs/eval/rot-15-75-20-TASK.json,
# "Longer in the window"). About 1 h 50 min on the 2-core machine.
# Resumable: rerun it. From the repository root:
#   mkdir -p runs && demos/training/pipeline8.sh > runs/pipeline8.log 2>&1
set -e
cd "$(dirname "$0")/../.."
F=${FOLDSFORMER:-target/release/foldsformer}
export FOLDSFORMER=$F
VARIANTS=no-time-attn demos/training/pipeline5.sh
export MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=68719476736 FOLDSFORMER_RERUN=${FOLDSFORMER_RERUN:-off}
TASKS="double-triangle double-straight all-corners-inward corners-edges-inward"
for t in $TASKS; do
  $F datagen expert --task $t --episodes 100 --seed 2 --rotate-deg -15,75 --out data/expert-rot-15-75-$t --threads 2
done
Q=runs/finetune-rot-15-75-20-no-time-attn
if [ -f $Q/checkpoint.json ]; then R=--resume; else R="--init runs/finetune-long20-no-time-attn"; fi
grep -q '"complete": true' $Q/checkpoint.json 2>/dev/null || $F train --config demos/training/finetune-rot-15-75-20-no-time-attn.toml \
  $(for t in $TASKS; do echo --data data/expert-rot-15-75-$t; done) --out $Q $R
for t in $TASKS; do
  [ -f runs/eval/rot-15-75-20-no-time-attn-$t.json ] || $F eval --task $t --policy $Q --out runs/eval/rot-15-75-20-no-time-attn-$t.json --archive off
  $F compare --report runs/eval/rot-15-75-20-$t.json --report runs/eval/rot-15-75-20-no-time-attn-$t.json
done
echo NOTIMEATTN IN THE WINDOW DONE
