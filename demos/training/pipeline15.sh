#!/bin/bash
# Views of the observation (docs/RESULTS.md, "Views of the observation"):
# no training in parts 1 and 2.
# 1. The held-out configurations (`--configs validation`): the DAgger
#    round's full model and goal-conditioned ablation (pipeline12.sh) read
#    with each view set, `--views one tta wide patch`, to
#    runs/eval/val-dagger[-goal-conditioned]-VIEWS-TASK.json. The set the
#    paper's configurations are read with is chosen here: `wide`. Then
#    stage 4 (val-stage4[-goal-conditioned]-wide-TASK.json) and DAgger
#    seed 1 (val-dagger-seed1[-goal-conditioned]-wide-TASK.json) read wide.
# 2. The paper's configurations: the stage-4 models of the three variants
#    (window.sh's stage4; shipped until 2026-12-17) and, where pipeline12.sh and
#    pipeline14.sh made them, the DAgger round's at seeds 0 and 1, read
#    with `--views tta` and `--views wide`, to
#    runs/eval/NAME-tta-TASK.json and NAME-wide-TASK.json; each `compare`d
#    with its one-view report, and each ablation with full; and the
#    stage-4 full and goal-conditioned models read wide with the place on
#    the cloth (runs/eval/NAME-on-cloth-wide-TASK.json).
# 3. One task (docs/RESULTS.md, "One task, All Corners Inward"): the DAgger
#    round's full and goal-conditioned models fine-tuned 4 epochs on All
#    Corners Inward alone (finetune-rot-15-75-200-dagger-aci[-goal-conditioned].toml),
#    then read one view and wide on both configuration sets, each paired
#    with the four-task model read the same way, and goal-conditioned
#    with full.
# About 40 min of evaluation and 32 of training on the 2-core machine.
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
for v in "" -goal-conditioned; do
  eval_tasks val-stage4$v-wide $(stage4 "$v") --configs validation --views wide
  if [ -f runs/finetune-$D-seed1$v/checkpoint.json ]; then
    eval_tasks val-dagger-seed1$v-wide runs/finetune-$D-seed1$v --configs validation --views wide
  fi
done
# 2. The paper's configurations.
for name in full goal-conditioned no-time-attn; do
  v=$(suffix $name)
  runs="rot-15-75-200$v:$(stage4 "$v")"
  for s in "" -seed1; do
    if [ -f runs/finetune-$D$s$v/checkpoint.json ]; then runs="$runs $D$s$v:runs/finetune-$D$s$v"; fi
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
# Both rules of ours: the stage-4 full and goal-conditioned models read
# wide with the place on the cloth, against the place on the cloth alone.
for v in "" -goal-conditioned; do
  eval_tasks rot-15-75-200$v-on-cloth $(stage4 "$v") --place on-cloth
  eval_tasks rot-15-75-200$v-on-cloth-wide $(stage4 "$v") --place on-cloth --views wide
  for t in $TASKS; do
    $F compare --report runs/eval/rot-15-75-200$v-on-cloth-$t.json --report runs/eval/rot-15-75-200$v-on-cloth-wide-$t.json
  done
done
for t in $TASKS; do
  $F compare --report runs/eval/rot-15-75-200-on-cloth-wide-$t.json --report runs/eval/rot-15-75-200-goal-conditioned-on-cloth-wide-$t.json
done
for views in tta wide; do
  for base in rot-15-75-200 $D $D-seed1; do
    for v in -goal-conditioned -no-time-attn; do
      for t in $TASKS; do
        compare_if runs/eval/$base-$views-$t.json runs/eval/$base$v-$views-$t.json
      done
    done
    # The DAgger round against stage 4, the full model read the same way.
    for t in $TASKS; do
      compare_if runs/eval/rot-15-75-200-$views-$t.json runs/eval/$base-$views-$t.json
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
# Each against the four-task model read the same way, then goal-conditioned against full.
four() { # the four-task report of variant $1, views $2, configurations $3
  local w=-$2
  if [ $2 = one ]; then w=""; fi
  if [ $3 = paper ]; then echo runs/eval/$D$1$w-$aci.json; else echo runs/eval/val-dagger$1-$2-$aci.json; fi
}
for views in one wide; do
  for c in paper validation; do
    for v in "" -goal-conditioned; do
      compare_if $(four "$v" $views $c) runs/eval/$D-aci$v-$views-$c-$aci.json
    done
    compare_if runs/eval/$D-aci-$views-$c-$aci.json runs/eval/$D-aci-goal-conditioned-$views-$c-$aci.json
  done
done
echo VIEWS DONE
