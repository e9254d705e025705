#!/bin/bash
# More expert data (docs/RESULTS.md, "More expert data"): 100 more expert
# trajectories a task in the rotation window (seed 3), then 5 epochs on all
# 200 a task for the 20-window-epoch full model and goal-conditioned ablation
# (runs/finetune-rot-15-75-20 and runs/finetune-rot-15-75-20-goal-conditioned,
# "Longer in the window"); then 100 more (seed 4) and 4 epochs on all 300
# from those. The paper's evaluation of each and `compare`. About 3 min of
# data a round; 34 and 10 min of training for the first round, 36 and 12
# for the second, on the 2-core machine.
# Resumable: rerun it. From the repository root:
#   mkdir -p runs && demos/training/pipeline7.sh > runs/pipeline7.log 2>&1
set -e
cd "$(dirname "$0")/../.."
. demos/training/window.sh
make_window_data 4
# One round: name, config, last seed, initial weights, and the run whose
# reports it is paired with (the same variant, one round earlier).
while read -r NAME CONFIG SEEDS INIT BEFORE; do
  train_and_eval $NAME $CONFIG $INIT $(window_data $SEEDS)
  for t in $TASKS; do
    $F compare --report runs/eval/$BEFORE-$t.json --report runs/eval/$NAME-$t.json
  done
  # After a round's goal-conditioned run: goal-conditioned against full.
  case $NAME in *-goal-conditioned)
    for t in $TASKS; do
      $F compare --report runs/eval/${NAME%-goal-conditioned}-$t.json --report runs/eval/$NAME-$t.json
    done;;
  esac
done <<RUNS
rot-15-75-200 finetune-rot-15-75-200.toml 3 runs/finetune-rot-15-75-20 rot-15-75-20
rot-15-75-200-goal-conditioned finetune-rot-15-75-200-goal-conditioned.toml 3 runs/finetune-rot-15-75-20-goal-conditioned rot-15-75-20-goal-conditioned
rot-15-75-300 finetune-rot-15-75-300.toml 4 runs/finetune-rot-15-75-200 rot-15-75-200
rot-15-75-300-goal-conditioned finetune-rot-15-75-300-goal-conditioned.toml 4 runs/finetune-rot-15-75-200-goal-conditioned rot-15-75-200-goal-conditioned
RUNS
echo MORE DATA DONE
