#!/usr/bin/env bash
# The commands that made the shipped checkpoints (fmlog/seed/checkpoints/{fm,transformer}) and the
# README's result tables (docs/results.md):
#   data      the paper-size expert dataset (rendered at 160 x 120, as evaluated);
#   train-fm  the FM initializer at the `cpu` model size with issue 23's encoder and recipe: the v2
#             PointNet++ encoder with cross-attention to level-1 tokens of the full 1,024-point cloud,
#             B-spline residual targets normalized per token, rotation augmentation about base z, EMA
#             weights, a cosine schedule that runs to its end (no early stopping; epochs sized to ~45
#             min on one thread), 10 % cloud dropout; it ships with classifier-free guidance weight 2
#             (`--ship-guidance 2`: fm-K samples guided, fm-K-g1 unguided), through the cloud-swap gate
#             (swap / noise ratio >= 0.5, measured as shipped) into recordings/ckpt-paper/fm;
#   train-tf  the Transformer the same way (dropout 0.1, weight decay 0.05) into recordings/ckpt-paper/transformer;
#   eval-linear       the evaluation of linear and linear-batch (needs nothing trained);
#   eval-transformer  the evaluation of transformer and transformer-batch (needs train-tf);
#   eval-fm           the evaluation of fm-1 and fm-2 (needs train-fm);
#   eval-fm-extra     fm-2-g1 (the same network unguided: the paired test of the shipped guidance) and
#                     fm-2-sel50, on the first EXTRA_MAX (default 50, as run) problems of each split by sha256(problem_id)
#                     (a 2-core session's time did not allow them on every problem);
#   eval-views        linear-batch and fm-2 with 3 fused views (`--cameras 3`) on the first 200 problems of
#                     each split, into recordings/eval/paper-3views (outside the one-view folder);
#   tables    `fmlog tables` over the three one-view folders (one table: the same problems, seeds and field),
#             with the 3-view column when eval-views ran;
#   install   copy recordings/ckpt-paper/{fm,transformer} into the package's shipped checkpoints.
# The evaluations are separate folders so that each can start as soon as what it needs exists (eval-linear
# beside the trainings); each perceives every problem the same way (the same seeds) and plans every validation problem (all of them by default; MAX_PER_SPLIT = N takes the first N of
# each split by sha256(problem_id)).
#   pipelines/ship_cpu_on_paper.sh [stage: all|data|train|train-fm|train-tf|eval|eval-linear|eval-transformer|eval-fm|eval-fm-extra|eval-views|tables|install] [MAX_PER_SPLIT (0 = all)] [WORKERS]
# Every step is resumable: run the same command again after an interruption.
set -euo pipefail
cd "$(dirname "$0")/.."
STAGE=${1:-all}
MAX=${2:-0}
WORKERS=${3:-2}
FMLOG=${FMLOG:-.venv/bin/fmlog}
DATA=recordings/paper
CKPT=recordings/ckpt-paper
EVAL=recordings/eval/paper
COMMON="--preset cpu --representation bspline --residual --cross-attention --num-points 1024 --encoder v2 --sa-norm none
        --per-token-target --ema 0.999 --rotate-aug --patience 0 --ship --ship-to $CKPT --no-progress"
want() { [[ $STAGE == all || $STAGE == "$1" || ( $STAGE == train && $1 == train-* ) || ( $STAGE == eval && $1 == eval-* ) ]]; }
if want data; then
  "$FMLOG" generate --env 1..7 --preset paper --workers "$WORKERS" --rrd none --out "$DATA"
fi
if want train-fm; then
  # shellcheck disable=SC2086
  OMP_NUM_THREADS=1 "$FMLOG" train "$DATA" --model fm $COMMON --cloud-dropout 0.1 --ship-guidance 2 \
    --epochs "${FM_EPOCHS:-65}" --out recordings/train-paper/fm &
  FM=$!
fi
if want train-tf; then
  # shellcheck disable=SC2086
  OMP_NUM_THREADS=1 "$FMLOG" train "$DATA" --model transformer $COMMON --dropout 0.1 --weight-decay 0.05 \
    --epochs "${TF_EPOCHS:-52}" --out recordings/train-paper/transformer &
  TF=$!
fi
[[ -n ${FM:-} ]] && wait "$FM"
[[ -n ${TF:-} ]] && wait "$TF"
EVAL_FLAGS=(--splits seen,unseen --budgets 0,5,25,100 --checkpoints "$CKPT" --rrd failures --no-progress)
if want eval-linear; then
  "$FMLOG" eval "$DATA" --init linear,linear-batch "${EVAL_FLAGS[@]}" --max-per-split "$MAX" --workers "${EVAL_WORKERS:-$WORKERS}" \
    --out "$EVAL/linear"
fi
if want eval-transformer; then
  "$FMLOG" eval "$DATA" --init transformer,transformer-batch "${EVAL_FLAGS[@]}" --max-per-split "$MAX" --workers "${EVAL_WORKERS:-$WORKERS}" \
    --out "$EVAL/transformer"
fi
if want eval-fm; then
  "$FMLOG" eval "$DATA" --init fm-1,fm-2 "${EVAL_FLAGS[@]}" --max-per-split "$MAX" --workers "${EVAL_WORKERS:-$WORKERS}" --out "$EVAL/fm"
fi
if want eval-fm-extra; then
  "$FMLOG" eval "$DATA" --init fm-2-g1,fm-2-sel50 "${EVAL_FLAGS[@]}" --max-per-split "${EXTRA_MAX:-50}" --workers "${EVAL_WORKERS:-$WORKERS}" \
    --out "$EVAL/fm-extra"
fi
VIEWS=recordings/eval/paper-3views
if want eval-views; then
  "$FMLOG" eval "$DATA" --init linear-batch,fm-2 --cameras 3 --splits seen,unseen --budgets 0,5,25,100 \
    --max-per-split "${VIEWS_MAX:-200}" --checkpoints "$CKPT" --rrd none --no-progress --workers "${EVAL_WORKERS:-$WORKERS}" \
    --out "$VIEWS"
fi
if want tables; then
  if [[ -d $VIEWS ]]; then "$FMLOG" tables "$EVAL" --views "$VIEWS"; else "$FMLOG" tables "$EVAL"; fi
fi
if want install; then
  for kind in fm transformer; do
    rm -rf "fmlog/seed/checkpoints/$kind.new" && cp -r "$CKPT/$kind" "fmlog/seed/checkpoints/$kind.new"
    rm -rf "fmlog/seed/checkpoints/$kind" && mv "fmlog/seed/checkpoints/$kind.new" "fmlog/seed/checkpoints/$kind"
  done
fi
