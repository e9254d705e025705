#!/bin/bash
# NoTimeAttn in the rotation window, read both ways (docs/RESULTS.md,
# "NoTimeAttn in the rotation window"): no training. Needs pipeline8.sh's
# stages 3 and 4 (runs/finetune-rot-15-75-20-no-time-attn and
# runs/finetune-rot-15-75-200-no-time-attn), pipeline9.sh's slower stage
# (runs/finetune-rot-15-75-200-lr2e-5-no-time-attn) and their reports with
# the paper's rule, and pipeline10.sh's. Evaluates the three with `--place on-cloth` to
# runs/eval/NAME-on-cloth-TASK.json and prints `compare` of each against
# the full model of the same stage read the same way (full's 200 stage is
# demos/model/stage4; its 20 stage, and goal-conditioned's, are evaluated on the
# cloth here too), and NoTimeAttn's All Corners Inward step by step. About
# 15 min on the 2-core machine. Resumable: rerun it. From the repository root:
#   mkdir -p runs && demos/training/pipeline11.sh > runs/pipeline11.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
# name, the policy evaluated
RUNS="rot-15-75-20:runs/finetune-rot-15-75-20 rot-15-75-20-no-time-attn:runs/finetune-rot-15-75-20-no-time-attn
rot-15-75-20-goal-conditioned:runs/finetune-rot-15-75-20-goal-conditioned
rot-15-75-200:demos/model/stage4 rot-15-75-200-no-time-attn:runs/finetune-rot-15-75-200-no-time-attn
rot-15-75-200-lr2e-5-no-time-attn:runs/finetune-rot-15-75-200-lr2e-5-no-time-attn"
for r in $RUNS; do eval_tasks ${r%%:*}-on-cloth ${r#*:} --place on-cloth; done
for n in 20 200 200-lr2e-5; do
  for t in $TASKS; do
    $F compare --report runs/eval/rot-15-75-$n-$t.json --report runs/eval/rot-15-75-$n-no-time-attn-$t.json
    $F compare --report runs/eval/rot-15-75-$n-on-cloth-$t.json --report runs/eval/rot-15-75-$n-no-time-attn-on-cloth-$t.json
  done
done
# Goal-conditioned's stage 3 on the cloth (its stage 4: pipeline10.sh).
for t in $TASKS; do
  $F compare --report runs/eval/rot-15-75-20-on-cloth-$t.json --report runs/eval/rot-15-75-20-goal-conditioned-on-cloth-$t.json
done
# Step by step against the oracle on All Corners Inward, beside the
# stage-4 models' archives (pipeline10.sh makes those).
t=all-corners-inward
[ -f runs/archive/$t/no-time-attn-on-cloth.json ] || $F eval --task $t --policy demos/ablations/no-time-attn/stage4 --place on-cloth --archive runs/archive/$t/no-time-attn-on-cloth --out runs/archive/$t/no-time-attn-on-cloth.json
$F compare --expert runs/archive/$t/oracle --archive runs/archive/$t/full-on-cloth --archive runs/archive/$t/no-time-attn-on-cloth --archive runs/archive/$t/goal-conditioned-on-cloth
echo NOTIMEATTN ON THE CLOTH DONE
