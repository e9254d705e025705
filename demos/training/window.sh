# Sourced, from the repository root, by pipeline6.sh to pipeline23.sh and table1.sh: the
# program, the environment of a long run, the four tasks, the rotation
# window's expert data (docs/RESULTS.md, "The rotation window" and "More
# expert data"), the stage-4 and stage-5 models, and training and evaluation loops.
F=${FOLDSFORMER:-target/release/foldsformer}
export MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=68719476736 FOLDSFORMER_RERUN=${FOLDSFORMER_RERUN:-off}
T=demos/training
TASKS="double-triangle double-straight all-corners-inward corners-edges-inward"
# The window data of task $1 made with seed $2; seed 2's folders
# (pipeline6.sh, the paper-window data's seed) have no suffix.
window_folder() { if [ $2 = 2 ]; then echo data/expert-rot-15-75-$1; else echo data/expert-rot-15-75-s$2-$1; fi; }
# Makes the window data of seeds 2 to $1, 100 trajectories a task and seed;
# a rerun into a folder skips the episodes already there.
make_window_data() {
  for t in $TASKS; do
    for s in $(seq 2 $1); do
      $F datagen expert --task $t --episodes 100 --seed $s --rotate-deg -15,75 --out $(window_folder $t $s) --threads 2
    done
  done
}
# The --data arguments of the window data of seeds 2 to $1.
window_data() { for t in $TASKS; do for s in $(seq 2 $1); do echo --data $(window_folder $t $s); done; done; }
# The 200-a-task run (stage 4) of variant $1 ("" for full,
# -goal-conditioned, -no-time-attn): runs/finetune-rot-15-75-200$1 where
# pipeline7.sh made it, else the shipped copy of the same weights
# (demos/model/stage4, demos/ablations/VARIANT/stage4: what the shipped
# models were trained from), so that a fresh clone can run what builds on it.
stage4() { run_or_shipped runs/finetune-rot-15-75-200$1 $(shipped "$1")/stage4; }
# Stage 5 of variant $1 (the DAgger round at seed 1, pipeline14.sh): its
# run folder where it is there, else the shipped copy where that is stage
# 5 (NoTimeAttn). The full model and goal-conditioned ship averages of five
# seeds instead (docs/RESULTS.md, "Five seeds"), so their stage 5 needs
# the run folder: pipeline14.sh makes it. Call it as an assignment,
# `five=$(stage5 "$v")`, so that `set -e` stops the script when it fails.
stage5() {
  local run=runs/finetune-rot-15-75-200-dagger-seed1$1
  if [ ! -f $run/checkpoint.json ] && grep -q averaged_from $(shipped "$1")/checkpoint.json; then
    echo "$run holds no checkpoint: run demos/training/pipeline14.sh first ($(shipped "$1") holds an average of seeds, not stage 5)" >&2
    return 1
  fi
  run_or_shipped $run $(shipped "$1")
}
# The shipped folder of variant suffix $1: demos/model or demos/ablations/VARIANT.
shipped() { if [ -z "$1" ]; then echo demos/model; else echo demos/ablations/${1#-}; fi; }
# The run folder $1 where it holds a checkpoint, else $2.
run_or_shipped() { if [ -f $1/checkpoint.json ]; then echo $1; else echo $2; fi; }
# The run-name suffix of variant $1 (full, goal-conditioned, no-time-attn):
# "" for full, -VARIANT otherwise.
suffix() { [ $1 = full ] || echo -$1; }
# The on-policy data (pipeline12.sh) of variant suffix $1 on task $2.
on_policy_folder() { echo data/on-policy-rot-15-75-200$1-$2; }
# The --data arguments of the on-policy data of variant suffix $1, the four tasks.
on_policy_data() { for t in $TASKS; do echo --data $(on_policy_folder "$1" $t); done; }
# `compare --candidate` of the held-out reports of variant suffix $1: for
# each report prefix that follows (the first is the reference), its
# readings with one view and wide, runs/eval/PREFIX$1-{one,wide}-TASK.json.
rank_held_out() {
  local v=$1 p args=""
  shift
  for p in "$@"; do args="$args --candidate runs/eval/$p$v-one,runs/eval/$p$v-wide"; done
  $F compare $args
}
# The paper's configurations for the policy $2, to runs/eval/$1-TASK.json:
# with one view, `--views wide` ($1-wide-TASK.json) and the garments, zero
# shot ($1-tshirt-fold.json, $1-shorts-fold.json); reports already there are kept.
read_paper() {
  local t
  eval_tasks $1 $2
  eval_tasks $1-wide $2 --views wide
  for t in tshirt-fold shorts-fold; do
    [ -f runs/eval/$1-$t.json ] || $F eval --task $t --policy $2 --out runs/eval/$1-$t.json --archive off
  done
}
# All Corners Inward step by step against the oracle: each NAME:RUN
# that follows is evaluated with one view and `--views wide`, archived to
# runs/archive/all-corners-inward/NAME[-wide] (archives already there are
# kept), then `compare --expert` sets them all, one view first, against
# the oracle's.
aci_steps() {
  local A=runs/archive/all-corners-inward p n q one="" wide=""
  mkdir -p $A
  [ -f $A/oracle.json ] || $F eval --task all-corners-inward --policy oracle --archive $A/oracle --out $A/oracle.json
  for p in "$@"; do
    n=${p%%:*} q=${p#*:}
    [ -f $A/$n.json ] || $F eval --task all-corners-inward --policy $q --archive $A/$n --out $A/$n.json
    [ -f $A/$n-wide.json ] || $F eval --task all-corners-inward --policy $q --views wide --archive $A/$n-wide --out $A/$n-wide.json
    one="$one --archive $A/$n" wide="$wide --archive $A/$n-wide"
  done
  $F compare --expert $A/oracle $one $wide
}
# `compare` of the reports $1 and $2 where both are there.
compare_if() { if [ -f $1 ] && [ -f $2 ]; then $F compare --report $1 --report $2; fi; }
# Trains runs/finetune-$1 with the configuration $T/$2 from the weights of
# $3 on the data arguments that follow (or resumes it; a complete run is
# left as it is), then evaluates it on the four tasks to
# runs/eval/$1-TASK.json (reports already there are kept).
train_and_eval() {
  local name=$1 config=$2 init=$3 r
  shift 3
  local q=runs/finetune-$name
  if [ -f $q/checkpoint.json ]; then r=--resume; else r="--init $init"; fi
  grep -q '"complete": true' $q/checkpoint.json 2>/dev/null || $F train --config $T/$config "$@" --out $q $r
  eval_tasks $name $q
}
# Evaluates the policy $2 on the four tasks to runs/eval/$1-TASK.json, with
# the eval arguments that follow (reports already there are kept).
eval_tasks() {
  local name=$1 policy=$2 t
  shift 2
  mkdir -p runs/eval
  for t in $TASKS; do
    [ -f runs/eval/$name-$t.json ] || $F eval --task $t --policy $policy --out runs/eval/$name-$t.json --archive off "$@"
  done
}
