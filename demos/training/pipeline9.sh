#!/bin/bash
# A slower last stage (docs/RESULTS.md, "A slower last stage"): each
# variant's 200-a-task run (runs/finetune-rot-15-75-200[-VARIANT], pipeline7.sh
# and pipeline8.sh) trained 3 more epochs on the same data at lr 2e-5 in place
# of 1e-4; the paper's evaluation of each, `compare` with the run it starts
# from, then each ablation against full. About 20 min of training for full
# and 6 to 10 for each ablation on the 2-core machine.
# Resumable: rerun it. From the repository root (NoTimeAttn's part after
# pipeline8.sh):
#   mkdir -p runs && demos/training/pipeline9.sh > runs/pipeline9.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
make_window_data 3
# NoTimeAttn's stage 4 comes from pipeline8.sh; until it is complete, its
# slower stage waits for a rerun.
done4() { grep -q '"complete": true' runs/finetune-rot-15-75-200$1/checkpoint.json 2>/dev/null; }
for v in "" -goal-conditioned -no-time-attn; do
  if ! done4 $v; then echo "runs/finetune-rot-15-75-200$v is not complete yet: skipped (rerun after pipeline8.sh)"; continue; fi
  train_and_eval rot-15-75-200-lr2e-5$v finetune-rot-15-75-200-lr2e-5$v.toml runs/finetune-rot-15-75-200$v $(window_data 3)
  for t in $TASKS; do
    $F compare --report runs/eval/rot-15-75-200$v-$t.json --report runs/eval/rot-15-75-200-lr2e-5$v-$t.json
  done
done
for v in -goal-conditioned -no-time-attn; do
  done4 $v || continue
  for t in $TASKS; do
    $F compare --report runs/eval/rot-15-75-200-lr2e-5-$t.json --report runs/eval/rot-15-75-200-lr2e-5$v-$t.json
  done
done
echo SLOWER LAST STAGE DONE
