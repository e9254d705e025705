#!/bin/bash
# After demos/training/pipeline.sh: evaluate the full model on the paper's protocol,
# then pre-train and fine-tune the two ablations. Resumable: rerun it.
set -e
# FOLDSFORMER is the binary (default target/release/foldsformer: build it
# with `cargo build --release -p foldsformer`). From the repository root:
#   mkdir -p runs && demos/training/pipeline2.sh > runs/pipeline2.log 2>&1
# (pipeline2.sh waits for pipeline.sh's log to say PIPELINE DONE).
cd "$(dirname "$0")/../.."
F=${FOLDSFORMER:-target/release/foldsformer}
export MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=68719476736
while ! grep -q "PIPELINE DONE" runs/pipeline.log 2>/dev/null; do sleep 20; done
mkdir -p runs/eval
for t in double-triangle double-straight all-corners-inward corners-edges-inward tshirt-fold shorts-fold; do
  [ -f runs/eval/full-$t.json ] || $F eval --task $t --policy runs/finetune --out runs/eval/full-$t.json --archive runs/eval/full-$t
done
echo EVAL DONE
EX="--data data/expert-double-triangle --data data/expert-double-straight --data data/expert-all-corners-inward --data data/expert-corners-edges-inward"
for v in no-time-attn goal-conditioned; do
  if [ -f runs/pretrain-$v/checkpoint.json ]; then R=--resume; else R=; fi
  if ! grep -q '"complete": true' runs/pretrain-$v/checkpoint.json 2>/dev/null; then
    $F train --config demos/training/pretrain-$v.toml --data data/random --out runs/pretrain-$v $R
  fi
  if [ -f runs/finetune-$v/checkpoint.json ]; then R=--resume; else R="--init runs/pretrain-$v"; fi
  if ! grep -q '"complete": true' runs/finetune-$v/checkpoint.json 2>/dev/null; then
    $F train --config demos/training/finetune-$v.toml $EX --out runs/finetune-$v $R
  fi
done
echo ABLATIONS DONE
for v in no-time-attn goal-conditioned; do
  for t in double-triangle double-straight all-corners-inward corners-edges-inward; do
    [ -f runs/eval/$v-$t.json ] || $F eval --task $t --policy runs/finetune-$v --out runs/eval/$v-$t.json --archive off
  done
done
echo ABLATION EVAL DONE
