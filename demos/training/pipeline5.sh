#!/bin/bash
# Both ablations trained as the shipped full model was (2 epochs of
# pre-training, 20 of fine-tuning, the same data and seeds), then the
# paper's evaluation: the like-for-like Table I rows, and the shipped full
# model's own reports to pair them with (`foldsformer compare`). Makes the
# data first if it is not there (the commands of pipeline.sh). About 1.5 h
# for NoTimeAttn and 1 h for goal-conditioned on the 2-core machine.
# Resumable: rerun it. VARIANTS picks the ablations. From the repository root:
#   mkdir -p runs && demos/training/pipeline5.sh > runs/pipeline5.log 2>&1
set -e
cd "$(dirname "$0")/../.."
F=${FOLDSFORMER:-target/release/foldsformer}
export MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=68719476736 FOLDSFORMER_RERUN=${FOLDSFORMER_RERUN:-off}
EX="--data data/expert-double-triangle --data data/expert-double-straight --data data/expert-all-corners-inward --data data/expert-corners-edges-inward"
T=demos/training
TASKS="double-triangle double-straight all-corners-inward corners-edges-inward"
# Data: a rerun into a folder skips the episodes already there.
$F datagen random --configs 1000 --seed 1 --out data/random --threads 2
for t in $TASKS; do
  $F datagen expert --task $t --episodes 100 --seed 2 --out data/expert-$t --threads 2
done
for V in ${VARIANTS:-no-time-attn goal-conditioned}; do
  P=runs/pretrain-long-$V
  if [ -f $P/checkpoint.json ]; then R=--resume; else R=; fi
  grep -q '"complete": true' $P/checkpoint.json 2>/dev/null || $F train --config $T/pretrain-long-$V.toml --data data/random --out $P $R
  Q=runs/finetune-long20-$V
  if [ -f $Q/checkpoint.json ]; then R=--resume; else R="--init $P"; fi
  grep -q '"complete": true' $Q/checkpoint.json 2>/dev/null || $F train --config $T/finetune-long20-$V.toml $EX --out $Q $R
  mkdir -p runs/eval
  for t in $TASKS; do
    [ -f runs/eval/long20-$V-$t.json ] || $F eval --task $t --policy $Q --out runs/eval/long20-$V-$t.json --archive off
  done
done
for t in $TASKS; do
  # The 2 + 20 full model (pipeline4.sh); demos/model holds its rotation-window continuation now.
  [ -f runs/eval/long20-$t.json ] || $F eval --task $t --policy runs/finetune-long20 --out runs/eval/long20-$t.json --archive off
  $F compare --report runs/eval/long20-$t.json $(for V in ${VARIANTS:-no-time-attn goal-conditioned}; do echo --report runs/eval/long20-$V-$t.json; done)
done
echo ABLATIONS DONE
