#!/bin/bash
# Table I today (docs/RESULTS.md): the shipped models, read from their
# folders in demos/ as a fresh clone has them (no run folder needed), and
# the baselines, on the paper's 40 configurations a task. Each shipped
# model with one view, `--views wide` and on the garments (zero shot);
# the full model with `--place on-cloth` too; oracle, replay and
# random-corner with one view. Reports go to runs/eval/table1-NAME-TASK.json
# (those already there are kept), then each ablation is `compare`d with
# the full model. No training: about 20 min on the 2-core machine, quiet.
# From the repository root:
#   mkdir -p runs && demos/training/table1.sh > runs/table1.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
for p in oracle replay random-corner; do eval_tasks table1-$p $p; done
read_paper table1-full demos/model
eval_tasks table1-full-on-cloth demos/model --place on-cloth
for v in goal-conditioned no-time-attn; do read_paper table1-$v demos/ablations/$v; done
for v in goal-conditioned no-time-attn; do
  for r in "" -wide; do
    for t in $TASKS; do compare_if runs/eval/table1-full$r-$t.json runs/eval/table1-$v$r-$t.json; done
  done
done
