#!/bin/bash
# NoTimeAttn trained as the shipped models were (docs/RESULTS.md,
# "More expert data"): its 2 + 20 epochs (pipeline5.sh with
# VARIANTS=no-time-attn), then 20 epochs in the rotation window
# (finetune-rot-15-75-20-no-time-attn.toml), then 5 on twice the window data
# (finetune-rot-15-75-200-no-time-attn.toml); the paper's evaluation after
# each window stage and `compare` against the full model's reports of the
# same stage (runs/eval/rot-15-75-20-TASK.json, rot-15-75-200-TASK.json).
# About 2 h on the 2-core machine.
# Resumable: rerun it. From the repository root:
#   mkdir -p runs && demos/training/pipeline8.sh > runs/pipeline8.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
FOLDSFORMER=$F VARIANTS=no-time-attn demos/training/pipeline5.sh
make_window_data 2
train_and_eval rot-15-75-20-no-time-attn finetune-rot-15-75-20-no-time-attn.toml runs/finetune-long20-no-time-attn $(window_data 2)
# Stage 4: twice the window data (pipeline7.sh makes it too).
make_window_data 3
train_and_eval rot-15-75-200-no-time-attn finetune-rot-15-75-200-no-time-attn.toml runs/finetune-rot-15-75-20-no-time-attn $(window_data 3)
for N in 20 200; do
  for t in $TASKS; do
    $F compare --report runs/eval/rot-15-75-$N-$t.json --report runs/eval/rot-15-75-$N-no-time-attn-$t.json
  done
done
echo NOTIMEATTN IN THE WINDOW DONE
