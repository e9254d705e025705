#!/bin/bash
# Views of the observation (docs/RESULTS.md, "Views of the observation"):
# no training in parts 1 to 3.
# 1. The held-out configurations (`--configs validation`): the DAgger
#    round's full model and goal-conditioned ablation (pipeline12.sh) read
#    with each view set, `--views one tta wide patch`, to
#    runs/eval/val-dagger[-goal-conditioned]-VIEWS-TASK.json. The set the
#    paper's configurations are read with is chosen here: `wide`.
# 2. The paper's configurations: the stage-4 models of the three variants
#    (window.sh's stage4; shipped) and, where pipeline12.sh and
#    pipeline14.sh made them, the DAgger round's at seeds 0 and 1, read
#    with `--views tta` and `--views wide`, to
#    runs/eval/NAME-tta-TASK.json and NAME-wide-TASK.json; each `compare`d
#    with its one-view report, and each ablation with full.
# 3. One task (docs/RESULTS.md, "One task, All Corners Inward"): the DAgger
#    round's full and goal-conditioned models fine-tuned 4 epochs on All
#    Corners Inward alone (finetune-rot-15-75-200-dagger-aci[-goal-conditioned].toml),
#    then read one view and wide on both configuration sets.
# About 40 min of evaluation and 15 of training on the 2-core machine.
# Resumable: rerun it. From the repository root, after pipeline12.sh and
# pipeline14.sh:
#   mkdir -p runs && demos/training/pipeline15.sh > runs/pipeline15.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
D=rot-15-75-200-dagger
# 1. Held out.
for views in one tta wide patch; do
  for v in "" -goal-conditioned; do
    eval_tasks val-dagger$v-$views runs/finetune-$D$v --configs validation --views $views
  done
done
# 2. The paper's configurations.
for name in full goal-conditioned no-time-attn; do
  v=$(suffix $name)
  runs="rot-15-75-200$v:$(stage4 "$v")"
  for s in "" -seed1; do
    [ -f runs/finetune-$D$s$v/checkpoint.json ] && runs="$runs $D$s$v:runs/finetune-$D$s$v"
  done
  for r in $runs; do
    eval_tasks ${r%%:*} ${r#*:}
    for views in tta wide; do
      eval_tasks ${r%%:*}-$views ${r#*:} --views $views
      for t in $TASKS; do
        $F compare --report runs/eval/${r%%:*}-$t.json --report runs/eval/${r%%:*}-$views-$t.json
      done
    done
  done
done
for views in tta wide; do
  for base in rot-15-75-200 $D $D-seed1; do
    for v in -goal-conditioned -no-time-attn; do
      for t in $TASKS; do
        compare_if runs/eval/$base-$views-$t.json runs/eval/$base$v-$views-$t.json
      done
    done
  done
done
# 3. One task.
aci=all-corners-inward
for v in "" -goal-conditioned; do
  q=runs/finetune-$D-aci$v
  if [ -f $q/checkpoint.json ]; then r=--resume; else r="--init runs/finetune-$D$v"; fi
  grep -q '"complete": true' $q/checkpoint.json 2>/dev/null \
    || $F train --config $T/finetune-$D-aci$v.toml --data $(window_folder $aci 2) --data $(window_folder $aci 3) \
      --data $(on_policy_folder "$v" $aci) --out $q $r
  for views in one wide; do
    for c in paper validation; do
      o=runs/eval/$D-aci$v-$views-$c-$aci.json
      [ -f $o ] || $F eval --task $aci --policy $q --views $views --configs $c --out $o --archive off
    done
  done
done
echo VIEWS DONE
