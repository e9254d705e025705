#!/bin/bash
# The shipped model's pipeline (also in docs/RESULTS.md). Resumable: rerun it.
set -e
# FOLDSFORMER is the binary (default target/release/foldsformer: build it
# with `cargo build --release -p foldsformer`). From the repository root:
#   mkdir -p runs && demos/training/pipeline.sh > runs/pipeline.log 2>&1
# (pipeline2.sh waits for pipeline.sh's log to say PIPELINE DONE).
cd "$(dirname "$0")/../.."
F=${FOLDSFORMER:-target/release/foldsformer}
export MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=68719476736
$F datagen random --configs 1000 --seed 1 --out data/random --threads 2
for t in double-triangle double-straight all-corners-inward corners-edges-inward; do
  $F datagen expert --task $t --episodes 100 --seed 2 --out data/expert-$t --threads 2
done
if [ -f runs/pretrain/checkpoint.json ]; then R=--resume; else R=; fi
$F train --config demos/training/pretrain.toml --data data/random --out runs/pretrain $R
if [ -f runs/finetune/checkpoint.json ]; then R=--resume; else R="--init runs/pretrain"; fi
$F train --config demos/training/finetune.toml --data data/expert-double-triangle --data data/expert-double-straight \
  --data data/expert-all-corners-inward --data data/expert-corners-edges-inward --out runs/finetune $R
echo PIPELINE DONE
