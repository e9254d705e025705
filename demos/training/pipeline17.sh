#!/bin/bash
# A second round of DAgger (docs/RESULTS.md, "A second round of DAgger"):
# each variant's stage 5, seed 1 (window.sh's stage5; shipped then) folds 100 cloths a
# task in the rotation window (seed 6, a seed no other data used), every
# observation labelled with the expert's action from it; then 2 epochs at
# lr 2e-5 from stage 5 on the 200 expert trajectories a task, the first
# round's folds (pipeline12.sh's, made again here where missing) and these
# (finetune-rot-15-75-200-dagger2[-VARIANT].toml). The round is read on the
# held-out configurations first, one view and wide, and ranked against
# stage 5 with `compare --candidate` (the rule that chose stage 5); then on
# the paper's configurations, `compare`d with stage 5 and goal-conditioned
# with full. VARIANTS picks the variants (default: "full goal-conditioned";
# NoTimeAttn has no configuration for this round).
# About 2 min of data a variant, 14 min of training for full and 5 for
# goal-conditioned, and 10 min of evaluation a variant, on the 2-core
# machine (about 45 min in all). Resumable: rerun it. From the repository
# root (after pipeline12.sh and pipeline14.sh; the ablations can use their
# shipped copies, the full model needs pipeline14.sh's run folder):
#   mkdir -p runs && demos/training/pipeline17.sh > runs/pipeline17.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
make_window_data 3
E=runs/eval
S=rot-15-75-200-dagger-seed1
R=rot-15-75-200-dagger2
VARIANTS=${VARIANTS:-full goal-conditioned}
for name in $VARIANTS; do
  v=$(suffix $name)
  five=$(stage5 "$v")
  on=""
  for t in $TASKS; do
    # The first round's (pipeline12.sh), where they are not there yet.
    [ -f $(on_policy_folder "$v" $t)/manifest-shard-0-of-1.json ] ||
      $F datagen on-policy --task $t --policy $(stage4 "$v") --episodes 100 --seed 5 --rotate-deg -15,75 --out $(on_policy_folder "$v" $t) --threads 2
    $F datagen on-policy --task $t --policy $five --episodes 100 --seed 6 --rotate-deg -15,75 --out data/on-policy2-rot-15-75-200$v-$t --threads 2
    on="$on --data $(on_policy_folder "$v" $t) --data data/on-policy2-rot-15-75-200$v-$t"
  done
  q=runs/finetune-$R$v
  if [ -f $q/checkpoint.json ]; then r=--resume; else r="--init $five"; fi
  grep -q '"complete": true' $q/checkpoint.json 2>/dev/null || $F train --config $T/finetune-$R$v.toml $(window_data 3) $on --out $q $r
  # Held out first: the choice.
  for views in one wide; do
    eval_tasks val-dagger-seed1$v-$views $five --configs validation --views $views
    eval_tasks val-dagger2$v-$views $q --configs validation --views $views
  done
  $F compare --candidate $E/val-dagger-seed1$v-one,$E/val-dagger-seed1$v-wide --candidate $E/val-dagger2$v-one,$E/val-dagger2$v-wide
  # Then the paper's configurations (stage 5's made here where missing).
  eval_tasks $S$v $five
  eval_tasks $S$v-wide $five --views wide
  eval_tasks $R$v $q
  eval_tasks $R$v-wide $q --views wide
  for reading in "" -wide; do
    for t in $TASKS; do compare_if $E/$S$v$reading-$t.json $E/$R$v$reading-$t.json; done
  done
done
for reading in "" -wide; do
  for t in $TASKS; do compare_if $E/$R$reading-$t.json $E/$R-goal-conditioned$reading-$t.json; done
done
echo ROUND TWO DONE
