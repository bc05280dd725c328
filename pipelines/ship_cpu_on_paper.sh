#!/usr/bin/env bash
# The commands that made the shipped checkpoints (fmlog/seed/checkpoints/{fm,transformer}) and the
# README's result tables: the paper-size expert dataset, both learned initializers at the `cpu`
# model size trained on it side by side (one thread each; 27.6 min FM, 57.5 min Transformer on 2 cores; early stopping
# on seen-validation loss, the best-validation epoch shipped), then the evaluation OF THE SHIPPED
# CHECKPOINTS on the validation split (all of it by default; MAX_PER_SPLIT = N takes the first N of each split by sha256(problem_id)) and the tables.
#   pipelines/ship_cpu_on_paper.sh [stage: all|data|train|eval|tables] [MAX_PER_SPLIT (0 = all)] [WORKERS]
# Every step is resumable: run the same command again after an interruption.
set -euo pipefail
cd "$(dirname "$0")/.."
STAGE=${1:-all}
MAX=${2:-0}
WORKERS=${3:-2}
FMLOG=${FMLOG:-.venv/bin/fmlog}
DATA=recordings/paper
if [[ $STAGE == all || $STAGE == data ]]; then
  "$FMLOG" generate --env 1..7 --preset paper --workers "$WORKERS" --out "$DATA"
fi
if [[ $STAGE == all || $STAGE == train ]]; then
  # FM: 16 B-spline control points as a residual from linear interpolation (the study's pick, issue 13);
  # Transformer: the paper's 128 waypoints, tuned (dropout 0.1, weight decay 0.05).
  OMP_NUM_THREADS=1 "$FMLOG" train --data "$DATA" --model fm --preset cpu --representation bspline --residual \
    --epochs 220 --patience 30 --out recordings/train-paper/fm --ship --no-progress &
  FM=$!
  OMP_NUM_THREADS=1 "$FMLOG" train --data "$DATA" --model transformer --preset cpu --dropout 0.1 --weight-decay 0.05 \
    --epochs 70 --patience 20 --out recordings/train-paper/transformer --ship --no-progress &
  TF=$!
  wait "$FM"
  wait "$TF"
fi
if [[ $STAGE == all || $STAGE == eval ]]; then
  "$FMLOG" eval --data "$DATA" --splits seen,unseen --inits linear,linear-batch,transformer,transformer-batch,fm-1,fm-2 \
    --iters 0,5,25,100 --max-per-split "$MAX" --rrd failures --workers "$WORKERS" --no-progress --out recordings/eval/paper
fi
if [[ $STAGE == all || $STAGE == tables ]]; then
  "$FMLOG" tables recordings/eval/paper
fi
