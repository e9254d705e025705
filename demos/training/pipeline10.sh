#!/bin/bash
# Placing on the cloth (docs/RESULTS.md, "Placing on the cloth"): no
# training. The paper's evaluation of the trained runs with `--place
# on-cloth` (the place heatmap's maximum over the cloth) beside their
# reports with the paper's rule (runs/eval/NAME-TASK.json, pipelines 7 and
# 9), `compare` of each pair and of goal-conditioned against full; then
# archives of both rules and of the oracle on the four tasks, set step by
# step against the oracle's with `compare --archive`. About 15 min on the
# 2-core machine. Resumable: rerun it. From the repository root:
#   mkdir -p runs && demos/training/pipeline10.sh > runs/pipeline10.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
# name, the policy evaluated
RUNS="rot-15-75-200:demos/model/stage4 rot-15-75-200-goal-conditioned:demos/ablations/goal-conditioned/stage4
rot-15-75-200-lr2e-5:runs/finetune-rot-15-75-200-lr2e-5 rot-15-75-200-lr2e-5-goal-conditioned:runs/finetune-rot-15-75-200-lr2e-5-goal-conditioned
rot-15-75-300:runs/finetune-rot-15-75-300 rot-15-75-300-goal-conditioned:runs/finetune-rot-15-75-300-goal-conditioned"
for r in $RUNS; do eval_tasks ${r%%:*}-on-cloth ${r#*:} --place on-cloth; done
for t in tshirt-fold shorts-fold; do
  [ -f runs/eval/rot-15-75-200-on-cloth-$t.json ] || $F eval --task $t --policy demos/model/stage4 --place on-cloth --archive off --out runs/eval/rot-15-75-200-on-cloth-$t.json
done
for r in $RUNS; do
  n=${r%%:*}
  for t in $TASKS; do
    $F compare --report runs/eval/$n-$t.json --report runs/eval/$n-on-cloth-$t.json
    case $n in *-goal-conditioned)
      $F compare --report runs/eval/${n%-goal-conditioned}-on-cloth-$t.json --report runs/eval/$n-on-cloth-$t.json;;
    esac
  done
done
# Step by step against the oracle: archives of the stage-4 models with
# both rules (runs/archive/TASK/NAME/, one .mcap a configuration).
for t in $TASKS; do
  for p in oracle:oracle:anywhere demos/model/stage4:full:anywhere demos/model/stage4:full-on-cloth:on-cloth \
      demos/ablations/goal-conditioned/stage4:goal-conditioned:anywhere \
      demos/ablations/goal-conditioned/stage4:goal-conditioned-on-cloth:on-cloth; do
    IFS=: read -r pol name rule <<< "$p"
    [ -f runs/archive/$t/$name.json ] || $F eval --task $t --policy $pol --place $rule --archive runs/archive/$t/$name --out runs/archive/$t/$name.json
  done
  $F compare --expert runs/archive/$t/oracle --archive runs/archive/$t/full --archive runs/archive/$t/full-on-cloth \
    --archive runs/archive/$t/goal-conditioned --archive runs/archive/$t/goal-conditioned-on-cloth
done
echo PLACING ON THE CLOTH DONE
