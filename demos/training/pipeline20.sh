#!/bin/bash
# The models chosen in "Averaging the seeds" (docs/RESULTS.md) on the
# paper's configurations: no training. pipeline19.sh's `compare
# --candidate` chose, on the held-out configurations, the average of the
# three seeds for the full model (runs/soup-dagger-s012) and seed 1 for
# both ablations, as before (their reports and archives, made by
# pipeline14.sh to pipeline16.sh, are kept). The average is read with one
# view and with `--views wide`, on the garments (zero shot) and with the
# place on the cloth; each ablation is `compare`d with it and it with
# stage 5 (seed 1), one view and wide; then All Corners Inward step by
# step against the oracle (`compare --archive`): the average and the
# goal-conditioned model, one view and wide.
# About 15 min of evaluation on the 2-core machine. Resumable: rerun it.
# From the repository root, after pipeline16.sh and pipeline19.sh:
#   mkdir -p runs && demos/training/pipeline20.sh > runs/pipeline20.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
E=runs/eval
S=rot-15-75-200-dagger-seed1
CHOSEN_FULL=runs/soup-dagger-s012 NAME_FULL=soup-s012
NAME_GC=$S-goal-conditioned NAME_NTA=$S-no-time-attn
read_paper $NAME_FULL $CHOSEN_FULL
eval_tasks $NAME_FULL-on-cloth $CHOSEN_FULL --place on-cloth
for r in "" -wide; do
  for t in $TASKS; do
    for n in $NAME_GC $NAME_NTA; do compare_if $E/$NAME_FULL$r-$t.json $E/$n$r-$t.json; done
    compare_if $E/$S$r-$t.json $E/$NAME_FULL$r-$t.json
  done
done
# gc5: the goal-conditioned model's archives, made by pipeline16.sh.
aci_steps full6:$CHOSEN_FULL gc5:runs/finetune-$S-goal-conditioned
echo CHOSEN AVERAGES DONE
