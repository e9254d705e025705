#!/bin/bash
# The policy's own states (docs/RESULTS.md, "The policy's own states"): one
# round of DAgger for each variant. Its 200-a-task run
# (runs/finetune-rot-15-75-200[-VARIANT], stage 4) folds 100 cloths a task
# in the rotation window (seed 5, a seed no expert data used), and every
# observation it meets is labelled with the expert's action from it
# (`datagen on-policy`); then 2 epochs at lr 2e-5 on those and the 200
# expert trajectories a task. "A slower last stage" (pipeline9.sh) is the
# same stage without the on-policy data: each `compare` against it says
# what the data did. Then the paper's evaluation of each, the same read
# with the place on the cloth, and each ablation against full.
# About 2 min of data a variant; 20 min of training for full, 6 to 12 for
# each ablation, on the 2-core machine.
# Resumable: rerun it. From the repository root, after pipeline9.sh:
#   mkdir -p runs && demos/training/pipeline12.sh > runs/pipeline12.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
make_window_data 3
# The on-policy data of variant $1 ("" for full) on task $2.
on_policy_folder() { echo data/on-policy-rot-15-75-200$1-$2; }
for v in "" -goal-conditioned -no-time-attn; do
  policy=runs/finetune-rot-15-75-200$v
  on=""
  for t in $TASKS; do
    $F datagen on-policy --task $t --policy $policy --episodes 100 --seed 5 --rotate-deg -15,75 --out $(on_policy_folder "$v" $t) --threads 2
    on="$on --data $(on_policy_folder "$v" $t)"
  done
  train_and_eval rot-15-75-200-dagger$v finetune-rot-15-75-200-dagger$v.toml $policy $(window_data 3) $on
  eval_tasks rot-15-75-200-dagger$v-on-cloth runs/finetune-rot-15-75-200-dagger$v --place on-cloth
  for t in $TASKS; do
    $F compare --report runs/eval/rot-15-75-200-lr2e-5$v-$t.json --report runs/eval/rot-15-75-200-dagger$v-$t.json
  done
  for t in $TASKS; do
    slower=runs/eval/rot-15-75-200-lr2e-5$v-on-cloth-$t.json
    [ -f $slower ] || continue
    $F compare --report $slower --report runs/eval/rot-15-75-200-dagger$v-on-cloth-$t.json
  done
done
for v in -goal-conditioned -no-time-attn; do
  for rule in "" -on-cloth; do
    for t in $TASKS; do
      $F compare --report runs/eval/rot-15-75-200-dagger$rule-$t.json --report runs/eval/rot-15-75-200-dagger$v$rule-$t.json
    done
  done
done
echo POLICY STATES DONE
