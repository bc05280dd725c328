#!/usr/bin/env bash
# The commands that made the shipped checkpoints (fmlog/seed/checkpoints/{fm,transformer}) and the
# README's result tables: the paper-size expert dataset (rendered at 160 x 120, as evaluated), both
# learned initializers at the `cpu` model size trained on it side by side (one thread each) with
# issue 23's encoder and recipe: the v2 PointNet++ encoder with cross-attention to level-1 tokens
# of the full 1,024-point cloud (both networks), B-spline residual targets normalized per token,
# rotation augmentation about base z, EMA weights, a cosine schedule that runs to its end (no
# early stopping; epochs sized to ~40 min each on a 2-core machine), the FM with 10 % cloud dropout; `--ship`
# installs the lowest-seen-validation-loss EMA epoch through the cloud-swap gate (FM: swap /
# noise ratio >= 0.5), then the evaluation OF THE SHIPPED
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
  "$FMLOG" generate --env 1..7 --preset paper --workers "$WORKERS" --rrd none --out "$DATA"
fi
if [[ $STAGE == all || $STAGE == train ]]; then
  COMMON="--preset cpu --representation bspline --residual --cross-attention --num-points 1024 --encoder v2 --sa-norm none
          --per-token-target --ema 0.999 --rotate-aug --patience 0 --ship --no-progress"
  # shellcheck disable=SC2086
  OMP_NUM_THREADS=1 "$FMLOG" train "$DATA" --model fm $COMMON --cloud-dropout 0.1 --epochs "${FM_EPOCHS:-65}" \
    --out recordings/train-paper/fm &
  FM=$!
  # shellcheck disable=SC2086
  OMP_NUM_THREADS=1 "$FMLOG" train "$DATA" --model transformer $COMMON --dropout 0.1 --weight-decay 0.05 \
    --epochs "${TF_EPOCHS:-52}" --out recordings/train-paper/transformer &
  TF=$!
  wait "$FM"
  wait "$TF"
fi
if [[ $STAGE == all || $STAGE == eval ]]; then
  "$FMLOG" eval "$DATA" --splits seen,unseen --init linear,linear-batch,transformer,transformer-batch,fm-1,fm-2,fm-2-sel50 \
    --budgets 0,5,25,100 --max-per-split "$MAX" --rrd failures --workers "$WORKERS" --no-progress --out recordings/eval/paper
fi
if [[ $STAGE == all || $STAGE == tables ]]; then
  "$FMLOG" tables recordings/eval/paper
fi
