#!/bin/bash
# Choosing the shipped checkpoints (docs/RESULTS.md, "Choosing the shipped
# checkpoints"): no training. For each variant, its three candidates, stage
# 4 (window.sh's stage4) and the DAgger round at seeds 0 and 1
# (pipeline12.sh and pipeline14.sh), are read on the held-out
# configurations (`--configs validation`) with one view and with
# `--views wide`, to runs/eval/val-{stage4,dagger,dagger-seed1}[-VARIANT]-{one,wide}-TASK.json
# (the reports pipeline15.sh made are kept), and `compare --candidate`
# ranks them: each task and reading as a fraction of stage 4's, the lowest
# mean of the eight fractions is shipped. Seed 1 won for all three.
# Then the shipped runs on the paper's configurations (one view and wide,
# as pipeline14.sh and pipeline15.sh made them, the garments, zero shot,
# and the full model with the place on the cloth), each ablation
# `compare`d with full and full with stage 4, one view and wide; then
# All Corners Inward step by step against the oracle (`compare --archive`).
# About 40 min of evaluation on the 2-core machine. Resumable: rerun it.
# From the repository root, after pipeline12.sh and pipeline14.sh:
#   mkdir -p runs && demos/training/pipeline16.sh > runs/pipeline16.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
E=runs/eval
for name in full goal-conditioned no-time-attn; do
  v=$(suffix $name)
  for views in one wide; do
    eval_tasks val-stage4$v-$views $(stage4 "$v") --configs validation --views $views
    eval_tasks val-dagger$v-$views runs/finetune-rot-15-75-200-dagger$v --configs validation --views $views
    eval_tasks val-dagger-seed1$v-$views runs/finetune-rot-15-75-200-dagger-seed1$v --configs validation --views $views
  done
  $F compare --candidate $E/val-stage4$v-one,$E/val-stage4$v-wide \
    --candidate $E/val-dagger$v-one,$E/val-dagger$v-wide \
    --candidate $E/val-dagger-seed1$v-one,$E/val-dagger-seed1$v-wide
done
S=rot-15-75-200-dagger-seed1
for name in full goal-conditioned no-time-attn; do
  v=$(suffix $name)
  # Made by pipeline14.sh and pipeline15.sh; made here where missing.
  eval_tasks $S$v runs/finetune-$S$v
  eval_tasks $S$v-wide runs/finetune-$S$v --views wide
  eval_tasks rot-15-75-200$v-wide $(stage4 "$v") --views wide
  for t in tshirt-fold shorts-fold; do
    [ -f $E/$S$v-$t.json ] || $F eval --task $t --policy runs/finetune-$S$v --out $E/$S$v-$t.json --archive off
  done
done
eval_tasks $S-on-cloth runs/finetune-$S --place on-cloth
for r in "" -wide; do
  for t in $TASKS; do
    for v in -goal-conditioned -no-time-attn; do compare_if $E/$S$r-$t.json $E/$S$v$r-$t.json; done
    compare_if $E/rot-15-75-200$r-$t.json $E/$S$r-$t.json
  done
done
# Step by step against the oracle on All Corners Inward: the shipped full
# and goal-conditioned models, one view and wide, archived to
# runs/archive/all-corners-inward/{oracle,full5,gc5,full5-wide,gc5-wide}.
aci_steps full5:runs/finetune-$S gc5:runs/finetune-$S-goal-conditioned
echo CHOSEN DONE
