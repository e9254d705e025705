#!/bin/bash
# The models chosen in "Five seeds" (docs/RESULTS.md) on the paper's
# configurations: no training. pipeline21.sh's `compare --candidate`
# chose, on the held-out configurations, the average of five seeds for
# the full model (runs/soup-dagger-s01234) and for goal-conditioned
# (runs/soup-dagger-s01234-goal-conditioned); NoTimeAttn keeps seed 1 (its
# reports, made by pipeline14.sh to pipeline16.sh, are kept). Each average is read with one
# view and with `--views wide`, on the garments (zero shot) and with the
# place on the cloth; each ablation is `compare`d with it and it with
# stage 5 (seed 1) and with the average of three seeds (pipeline20.sh),
# goal-conditioned's average with its seed 1,
# one view and wide; then All Corners Inward step by step against the
# oracle (`compare --archive`): the average and the goal-conditioned
# model, one view and wide.
# About 15 min of evaluation on the 2-core machine. Resumable: rerun it.
# From the repository root, after pipeline20.sh and pipeline21.sh:
#   mkdir -p runs && demos/training/pipeline22.sh > runs/pipeline22.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
E=runs/eval
S=rot-15-75-200-dagger-seed1
CHOSEN_FULL=runs/soup-dagger-s01234 NAME_FULL=soup-s01234
CHOSEN_GC=runs/soup-dagger-s01234-goal-conditioned NAME_GC=soup-s01234-goal-conditioned
NAME_NTA=$S-no-time-attn
read_paper $NAME_GC $CHOSEN_GC
read_paper $NAME_FULL $CHOSEN_FULL
eval_tasks $NAME_FULL-on-cloth $CHOSEN_FULL --place on-cloth
for r in "" -wide; do
  for t in $TASKS; do
    for n in $NAME_GC $NAME_NTA; do compare_if $E/$NAME_FULL$r-$t.json $E/$n$r-$t.json; done
    compare_if $E/$S$r-$t.json $E/$NAME_FULL$r-$t.json
    compare_if $E/soup-s012$r-$t.json $E/$NAME_FULL$r-$t.json
    compare_if $E/$S-goal-conditioned$r-$t.json $E/$NAME_GC$r-$t.json
  done
done
aci_steps full7:$CHOSEN_FULL gc7:$CHOSEN_GC
echo FIVE SEEDS READ
