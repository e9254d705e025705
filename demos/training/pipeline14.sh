#!/bin/bash
# Two seeds of the last stage (docs/RESULTS.md, "Two seeds of the last
# stage"): the on-policy stage of pipeline12.sh for each variant again
# with seed 1 (another validation split, data order
# and augmentation; the same initial weights and data), the paper's
# evaluation of each, `compare` with its seed 0 run (how far one run of
# the same recipe moves) and with stage 4, then each ablation against
# full at seed 1. VARIANTS picks the variants and their order (default:
# "full goal-conditioned no-time-attn").
# About 10 to 20 min of training for full, 6 to 11 for each ablation, and
# 2 of evaluation each, on the 2-core machine.
# Resumable: rerun it. From the repository root, after pipeline12.sh:
#   mkdir -p runs && demos/training/pipeline14.sh > runs/pipeline14.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
make_window_data 3
VARIANTS=${VARIANTS:-full goal-conditioned no-time-attn}
for name in $VARIANTS; do
  v=$(suffix $name)
  train_and_eval rot-15-75-200-dagger-seed1$v finetune-rot-15-75-200-dagger-seed1$v.toml $(stage4 "$v") $(window_data 3) $(on_policy_data "$v")
  for t in $TASKS; do
    compare_if runs/eval/rot-15-75-200-dagger$v-$t.json runs/eval/rot-15-75-200-dagger-seed1$v-$t.json
    compare_if runs/eval/rot-15-75-200$v-$t.json runs/eval/rot-15-75-200-dagger-seed1$v-$t.json
  done
done
for v in -goal-conditioned -no-time-attn; do
  for t in $TASKS; do
    compare_if runs/eval/rot-15-75-200-dagger-seed1-$t.json runs/eval/rot-15-75-200-dagger-seed1$v-$t.json
  done
done
echo TWO SEEDS DONE
