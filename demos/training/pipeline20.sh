#!/bin/bash
# The models chosen in "Averaging the seeds" (docs/RESULTS.md) on the
# paper's configurations: no training. For each variant, the candidate
# that `compare --candidate` chose in pipeline19.sh (CHOSEN_FULL,
# CHOSEN_GC, CHOSEN_NTA: run folders; NAME_FULL, NAME_GC, NAME_NTA: their
# report names) is read with one view and with `--views wide`, on the
# garments (zero shot), and the full model with the place on the cloth;
# each ablation `compare`d with full and full with stage 5 (the round at
# seed 1), one view and wide; then All Corners Inward step by step against
# the oracle (`compare --archive`), the chosen full and goal-conditioned
# models, one view and wide.
# About 30 min of evaluation on the 2-core machine. Resumable: rerun it.
# From the repository root, after pipeline19.sh:
#   mkdir -p runs && demos/training/pipeline20.sh > runs/pipeline20.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
E=runs/eval
CHOSEN_FULL=${CHOSEN_FULL:-runs/soup-dagger-s012} NAME_FULL=${NAME_FULL:-soup-s012}
CHOSEN_GC=${CHOSEN_GC:-runs/soup-dagger-s012-goal-conditioned} NAME_GC=${NAME_GC:-soup-s012-goal-conditioned}
CHOSEN_NTA=${CHOSEN_NTA:-runs/soup-dagger-s012-no-time-attn} NAME_NTA=${NAME_NTA:-soup-s012-no-time-attn}
for p in $CHOSEN_FULL:$NAME_FULL $CHOSEN_GC:$NAME_GC $CHOSEN_NTA:$NAME_NTA; do
  q=${p%%:*} n=${p#*:}
  eval_tasks $n $q
  eval_tasks $n-wide $q --views wide
  for t in tshirt-fold shorts-fold; do
    [ -f $E/$n-$t.json ] || $F eval --task $t --policy $q --out $E/$n-$t.json --archive off
  done
done
eval_tasks $NAME_FULL-on-cloth $CHOSEN_FULL --place on-cloth
S=rot-15-75-200-dagger-seed1
for r in "" -wide; do
  for t in $TASKS; do
    for n in $NAME_GC $NAME_NTA; do compare_if $E/$NAME_FULL$r-$t.json $E/$n$r-$t.json; done
    compare_if $E/$S$r-$t.json $E/$NAME_FULL$r-$t.json
  done
done
A=runs/archive/all-corners-inward
mkdir -p $A
[ -f $A/oracle.json ] || $F eval --task all-corners-inward --policy oracle --archive $A/oracle --out $A/oracle.json
for p in full6:$CHOSEN_FULL gc6:$CHOSEN_GC; do
  n=${p%%:*} q=${p#*:}
  [ -f $A/$n.json ] || $F eval --task all-corners-inward --policy $q --archive $A/$n --out $A/$n.json
  [ -f $A/$n-wide.json ] || $F eval --task all-corners-inward --policy $q --views wide --archive $A/$n-wide --out $A/$n-wide.json
done
$F compare --expert $A/oracle --archive $A/full6 --archive $A/gc6 --archive $A/full6-wide --archive $A/gc6-wide
echo CHOSEN AVERAGES DONE
