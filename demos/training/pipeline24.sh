#!/bin/bash
# A finer grid (docs/RESULTS.md, "A finer grid"; not shipped): the shipped
# full model and goal-conditioned, each fine-tuned on All Corners Inward
# alone for 2 epochs at 112 px (their size) and at 224 px (the paper's
# 14 x 14 grid of patches, the position embedding resampled by
# `train --init`), from the same weights on the same data with the same
# seed (finetune-aci-from-shipped-{112,224}[-goal-conditioned].toml).
# Each is read on All Corners Inward, the paper's configurations, with one
# view and wide; then 224 against 112 for each, and goal-conditioned
# against full at each size. Does the finer grid help the full model's
# places more than goal-conditioned's?
# About 20 min of training for full at 224 px, 8 for goal-conditioned, 6
# for both at 112 px, and 5 of evaluation, on the 2-core machine.
# Resumable: rerun it. From the repository root:
#   mkdir -p runs && demos/training/pipeline24.sh > runs/pipeline24.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
TASKS=all-corners-inward
make_window_data 3
E=runs/eval
for name in goal-conditioned full; do
  v=$(suffix $name)
  for px in 112 224; do
    train_and_eval aci-from-shipped-$px$v finetune-aci-from-shipped-$px$v.toml $(shipped "$v") $(window_data 3) $(on_policy_data "$v")
    eval_tasks aci-from-shipped-$px$v-wide runs/finetune-aci-from-shipped-$px$v --views wide
  done
done
for r in "" -wide; do
  for v in "" -goal-conditioned; do
    compare_if $E/aci-from-shipped-112$v$r-$TASKS.json $E/aci-from-shipped-224$v$r-$TASKS.json
  done
  for px in 112 224; do
    compare_if $E/aci-from-shipped-$px$r-$TASKS.json $E/aci-from-shipped-$px-goal-conditioned$r-$TASKS.json
  done
done
echo FINER GRID DONE
