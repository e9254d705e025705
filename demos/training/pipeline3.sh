#!/bin/bash
# The longer run of the full model: 2 epochs of pre-training (the shipped
# model had 1) and 10 of fine-tuning on the same data as pipeline.sh (about
# 1.5 h on the 2-core machine), then the paper's evaluation. Resumable: rerun it. From the
# repository root:
#   mkdir -p runs && demos/training/pipeline3.sh > runs/pipeline3.log 2>&1
set -e
cd "$(dirname "$0")/../.."
F=${FOLDSFORMER:-target/release/foldsformer}
export MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=68719476736 FOLDSFORMER_RERUN=${FOLDSFORMER_RERUN:-off}
EX="--data data/expert-double-triangle --data data/expert-double-straight --data data/expert-all-corners-inward --data data/expert-corners-edges-inward"
if [ -f runs/pretrain-long/checkpoint.json ]; then R=--resume; else R=; fi
if ! grep -q '"complete": true' runs/pretrain-long/checkpoint.json 2>/dev/null; then
  $F train --config demos/training/pretrain-long.toml --data data/random --out runs/pretrain-long $R
fi
if [ -f runs/finetune-long/checkpoint.json ]; then R=--resume; else R="--init runs/pretrain-long"; fi
if ! grep -q '"complete": true' runs/finetune-long/checkpoint.json 2>/dev/null; then
  $F train --config demos/training/finetune-long.toml $EX --out runs/finetune-long $R
fi
mkdir -p runs/eval
for t in double-triangle double-straight all-corners-inward corners-edges-inward; do
  [ -f runs/eval/long-$t.json ] || $F eval --task $t --policy runs/finetune-long --out runs/eval/long-$t.json --archive off
done
echo LONG DONE
