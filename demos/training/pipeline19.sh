#!/bin/bash
# A third seed, and the average of three (docs/RESULTS.md, "Averaging the
# seeds"): for each variant, the DAgger round again with seed 2 from stage
# 4 on the same data (finetune-rot-15-75-200-dagger-seed2[-VARIANT].toml),
# read on the paper's configurations; then seeds 0, 1 and 2 averaged into
# runs/soup-dagger-s012[-VARIANT] (`foldsformer average`, equal shares);
# both read on the held-out configurations, one view and wide, and ranked
# with `compare --candidate` against stage 4, the seeds and the average
# of seeds 0 and 1 (pipeline18.sh). VARIANTS picks the variants and their
# order (default: "full goal-conditioned no-time-attn").
# About 10 to 12 min of training for full and 4 to 7 for each ablation, and 16
# min of evaluation a variant, on the 2-core machine. Resumable: rerun it.
# From the repository root, after pipeline12.sh, pipeline14.sh,
# pipeline16.sh and pipeline18.sh:
#   mkdir -p runs && demos/training/pipeline19.sh > runs/pipeline19.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
make_window_data 3
E=runs/eval
VARIANTS=${VARIANTS:-full goal-conditioned no-time-attn}
for name in $VARIANTS; do
  v=$(suffix $name)
  train_and_eval rot-15-75-200-dagger-seed2$v finetune-rot-15-75-200-dagger-seed2$v.toml $(stage4 "$v") $(window_data 3) $(on_policy_data "$v")
  soup=runs/soup-dagger-s012$v
  [ -f $soup/checkpoint.json ] || $F average --checkpoint runs/finetune-rot-15-75-200-dagger$v \
    --checkpoint runs/finetune-rot-15-75-200-dagger-seed1$v \
    --checkpoint runs/finetune-rot-15-75-200-dagger-seed2$v --out $soup
  for views in one wide; do
    eval_tasks val-dagger-seed2$v-$views runs/finetune-rot-15-75-200-dagger-seed2$v --configs validation --views $views
    eval_tasks val-soup-s012$v-$views $soup --configs validation --views $views
  done
  rank_held_out "$v" val-stage4 val-dagger val-dagger-seed1 val-dagger-seed2 val-soup-s01 val-soup-s012
done
echo THREE SEEDS DONE
