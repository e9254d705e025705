#!/bin/bash
# The place to a fraction of a pixel (docs/RESULTS.md, "The place to a
# fraction of a pixel"): no training. The stage-4 full model and
# goal-conditioned ablation evaluated with `--place anywhere-subpixel` (the
# paper's maximum, then read between pixels) on the four tasks, to
# runs/eval/rot-15-75-200[-goal-conditioned]-subpixel-TASK.json, and each
# paired with its evaluation with the paper's rule; then goal-conditioned
# against full, both read that way. About 6 min on the 2-core machine.
# Resumable: rerun it. From the repository root, after pipeline7.sh:
#   mkdir -p runs && demos/training/pipeline13.sh > runs/pipeline13.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
for v in "" -goal-conditioned; do
  eval_tasks rot-15-75-200$v $(stage4 "$v")
  eval_tasks rot-15-75-200$v-subpixel $(stage4 "$v") --place anywhere-subpixel
  for t in $TASKS; do
    $F compare --report runs/eval/rot-15-75-200$v-$t.json --report runs/eval/rot-15-75-200$v-subpixel-$t.json
  done
done
for t in $TASKS; do
  $F compare --report runs/eval/rot-15-75-200-subpixel-$t.json --report runs/eval/rot-15-75-200-goal-conditioned-subpixel-$t.json
done
echo SUBPIXEL DONE
