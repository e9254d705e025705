#!/bin/bash
# Five seeds (docs/RESULTS.md, "Five seeds"): for the full model and the
# goal-conditioned ablation, the DAgger round again with seeds 3 and 4
# from stage 4 on the same data (finetune-rot-15-75-200-dagger-seed{3,4}[-goal-conditioned].toml),
# then seeds 0 to 4 averaged into runs/soup-dagger-s01234[-goal-conditioned]
# (`foldsformer average`, equal shares), read on the held-out
# configurations, one view and wide, and ranked with `compare --candidate`
# against stage 4, the seeds 0 to 2 and the averages of pipeline18.sh and
# pipeline19.sh (the rule of "Choosing the shipped checkpoints"). The
# seeds themselves are not read. VARIANTS picks the variants (default
# "full goal-conditioned"; NoTimeAttn stops at three seeds).
# About 20 to 28 min of training for full and 10 to 16 for goal-conditioned, and 7
# min of evaluation a variant, on the 2-core machine. Resumable: rerun it.
# From the repository root, after pipeline19.sh:
#   mkdir -p runs && demos/training/pipeline21.sh > runs/pipeline21.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
make_window_data 3
E=runs/eval
VARIANTS=${VARIANTS:-full goal-conditioned}
for name in $VARIANTS; do
  v=$(suffix $name)
  for s in 3 4; do
    q=runs/finetune-rot-15-75-200-dagger-seed$s$v
    if [ -f $q/checkpoint.json ]; then r=--resume; else r="--init $(stage4 "$v")"; fi
    grep -q '"complete": true' $q/checkpoint.json 2>/dev/null ||
      $F train --config $T/finetune-rot-15-75-200-dagger-seed$s$v.toml $(window_data 3) $(on_policy_data "$v") --out $q $r
  done
  soup=runs/soup-dagger-s01234$v
  [ -f $soup/checkpoint.json ] || $F average --checkpoint runs/finetune-rot-15-75-200-dagger$v \
    $(for s in 1 2 3 4; do echo --checkpoint runs/finetune-rot-15-75-200-dagger-seed$s$v; done) --out $soup
  for views in one wide; do
    eval_tasks val-soup-s01234$v-$views $soup --configs validation --views $views
  done
  rank_held_out "$v" val-stage4 val-dagger val-dagger-seed1 val-dagger-seed2 val-soup-s01 val-soup-s012 val-soup-s01234
done
echo FIVE SEEDS DONE
