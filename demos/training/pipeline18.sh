#!/bin/bash
# Averaged weights (docs/RESULTS.md, "Averaging the seeds"): for each
# variant, the DAgger round's two seeds (pipeline12.sh's seed 0 and
# pipeline14.sh's seed 1, both fine-tuned from stage 4) are averaged into
# runs/soup-dagger-s01[-VARIANT] (`foldsformer average`, equal shares), read
# on the held-out configurations, one view and wide, and ranked with
# `compare --candidate` against stage 4 and the two seeds (the rule that
# chose stage 5, pipeline16.sh). No training.
# About 7 min of evaluation a variant on the 2-core machine. Resumable:
# rerun it. From the repository root, after pipeline12.sh, pipeline14.sh
# and pipeline16.sh:
#   mkdir -p runs && demos/training/pipeline18.sh > runs/pipeline18.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
E=runs/eval
VARIANTS=${VARIANTS:-full goal-conditioned no-time-attn}
for name in $VARIANTS; do
  v=$(suffix $name)
  soup=runs/soup-dagger-s01$v
  [ -f $soup/checkpoint.json ] || $F average --checkpoint runs/finetune-rot-15-75-200-dagger$v \
    --checkpoint runs/finetune-rot-15-75-200-dagger-seed1$v --out $soup
  for views in one wide; do
    eval_tasks val-soup-s01$v-$views $soup --configs validation --views $views
  done
  rank_held_out "$v" val-stage4 val-dagger val-dagger-seed1 val-soup-s01
done
echo SOUP DONE
