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
# Then each 224 px run is trained 2 epochs more, in a copy of its folder.
# About 45 min of training for full at 224 px, 15 for goal-conditioned, 6
# for both at 112 px, and 10 of evaluation, on the 2-core machine.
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
# Then 2 more epochs at 224 px for each, in a copy of the 2-epoch run
# folder (kept as it is, with its reports), resumed with epochs = 4.
for name in goal-conditioned full; do
  v=$(suffix $name)
  q=runs/finetune-aci-from-shipped-224-4ep$v
  [ -d $q ] || cp -r runs/finetune-aci-from-shipped-224$v $q
  # The copy says complete (at 2 epochs): --resume with epochs = 4 goes on.
  grep -q '"epoch": 4,' $q/checkpoint.json || $F train --config $T/finetune-aci-from-shipped-224-4ep$v.toml $(window_data 3) $(on_policy_data "$v") --out $q --resume
  eval_tasks aci-from-shipped-224-4ep$v $q
  eval_tasks aci-from-shipped-224-4ep$v-wide $q --views wide
done
for r in "" -wide; do
  for v in "" -goal-conditioned; do
    compare_if $E/aci-from-shipped-112$v$r-$TASKS.json $E/aci-from-shipped-224$v$r-$TASKS.json
    compare_if $E/aci-from-shipped-224$v$r-$TASKS.json $E/aci-from-shipped-224-4ep$v$r-$TASKS.json
  done
  for px in 112 224 224-4ep; do
    compare_if $E/aci-from-shipped-$px$r-$TASKS.json $E/aci-from-shipped-$px-goal-conditioned$r-$TASKS.json
  done
done
echo FINER GRID DONE
