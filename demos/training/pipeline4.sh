#!/bin/bash
# The longer run's fine-tuning continued from 10 to 20 epochs (after
# pipeline3.sh), in its own folder so the 10-epoch checkpoint stays, then
# the paper's evaluation. Resumable: rerun it. From the repository root:
#   demos/training/pipeline4.sh > runs/pipeline4.log 2>&1
set -e
cd "$(dirname "$0")/../.."
F=${FOLDSFORMER:-target/release/foldsformer}
export MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=68719476736 FOLDSFORMER_RERUN=${FOLDSFORMER_RERUN:-off}
EX="--data data/expert-double-triangle --data data/expert-double-straight --data data/expert-all-corners-inward --data data/expert-corners-edges-inward"
grep -q '"complete": true' runs/finetune-long/checkpoint.json
[ -d runs/finetune-long20 ] || cp -r runs/finetune-long runs/finetune-long20
# Done when the checkpoint has 20 completed epochs.
if ! grep -q '"epoch": 20,' runs/finetune-long20/checkpoint.json; then
  $F train --config demos/training/finetune-long20.toml $EX --out runs/finetune-long20 --resume
fi
mkdir -p runs/eval
for t in double-triangle double-straight all-corners-inward corners-edges-inward; do
  [ -f runs/eval/long20-$t.json ] || $F eval --task $t --policy runs/finetune-long20 --out runs/eval/long20-$t.json --archive off
done
echo LONG20 DONE
