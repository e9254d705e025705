#!/bin/bash
# Both ablations trained as the shipped full model was (2 epochs of
# pre-training, 20 of fine-tuning, the same data and seeds), then the
# paper's evaluation: the like-for-like Table I rows. About 3 h each on the
# 2-core machine. Resumable: rerun it. From the repository root:
#   demos/training/pipeline5.sh > runs/pipeline5.log 2>&1
set -e
cd "$(dirname "$0")/../.."
F=${FOLDSFORMER:-target/release/foldsformer}
export MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=68719476736 FOLDSFORMER_RERUN=${FOLDSFORMER_RERUN:-off}
EX="--data data/expert-double-triangle --data data/expert-double-straight --data data/expert-all-corners-inward --data data/expert-corners-edges-inward"
T=demos/training
for V in no-time-attn goal-conditioned; do
  P=runs/pretrain-long-$V
  if [ -f $P/checkpoint.json ]; then R=--resume; else R=; fi
  grep -q '"complete": true' $P/checkpoint.json 2>/dev/null || $F train --config $T/pretrain-long-$V.toml --data data/random --out $P $R
  Q=runs/finetune-long20-$V
  if [ -f $Q/checkpoint.json ]; then R=--resume; else R="--init $P"; fi
  grep -q '"complete": true' $Q/checkpoint.json 2>/dev/null || $F train --config $T/finetune-long20-$V.toml $EX --out $Q $R
  mkdir -p runs/eval
  for t in double-triangle double-straight all-corners-inward corners-edges-inward; do
    [ -f runs/eval/long20-$V-$t.json ] || $F eval --task $t --policy $Q --out runs/eval/long20-$V-$t.json --archive off
  done
done
echo ABLATIONS DONE
