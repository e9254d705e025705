#!/bin/bash
# The policy's own states (docs/RESULTS.md, "The policy's own states"): one
# round of DAgger for each variant. Its 200-a-task run (stage 4:
# runs/finetune-rot-15-75-200[-VARIANT], or the shipped copy, window.sh's
# stage4) folds 100 cloths a task in the rotation window (seed 5, a seed no
# expert data used), and every observation it meets is labelled with the
# expert's action from it (`datagen on-policy`); then 2 epochs at lr 2e-5 on
# those and the 200 expert trajectories a task. Then the paper's evaluation
# of each and the same read with the place on the cloth, each `compare`d
# with stage 4 (evaluated here where pipeline7.sh's reports are missing)
# and with "A slower last stage" (pipeline9.sh: the same stage without the
# on-policy data, where its reports are there), and each ablation against
# full. VARIANTS picks the variants and their order (default: "full
# goal-conditioned no-time-attn").
# About 2 min of data a variant; 20 min of training for full, 6 to 12 for
# each ablation, 2 min an evaluation of the four tasks, on the 2-core machine.
# Resumable: rerun it. From the repository root:
#   mkdir -p runs && demos/training/pipeline12.sh > runs/pipeline12.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
make_window_data 3
VARIANTS=${VARIANTS:-full goal-conditioned no-time-attn}
for name in $VARIANTS; do
  v=$(suffix $name)
  policy=$(stage4 "$v")
  on=""
  for t in $TASKS; do
    $F datagen on-policy --task $t --policy $policy --episodes 100 --seed 5 --rotate-deg -15,75 --out $(on_policy_folder "$v" $t) --threads 2
    on="$on --data $(on_policy_folder "$v" $t)"
  done
  train_and_eval rot-15-75-200-dagger$v finetune-rot-15-75-200-dagger$v.toml $policy $(window_data 3) $on
  eval_tasks rot-15-75-200-dagger$v-on-cloth runs/finetune-rot-15-75-200-dagger$v --place on-cloth
  eval_tasks rot-15-75-200$v $policy
  eval_tasks rot-15-75-200$v-on-cloth $policy --place on-cloth
  for rule in "" -on-cloth; do
    for t in $TASKS; do
      compare_if runs/eval/rot-15-75-200$v$rule-$t.json runs/eval/rot-15-75-200-dagger$v$rule-$t.json
      compare_if runs/eval/rot-15-75-200-lr2e-5$v$rule-$t.json runs/eval/rot-15-75-200-dagger$v$rule-$t.json
    done
  done
done
for v in -goal-conditioned -no-time-attn; do
  for rule in "" -on-cloth; do
    for t in $TASKS; do
      compare_if runs/eval/rot-15-75-200-dagger$rule-$t.json runs/eval/rot-15-75-200-dagger$v$rule-$t.json
    done
  done
done
echo POLICY STATES DONE
