#!/usr/bin/env bash
# Issue 13's side-by-side study of seed-network variants on one dataset, one process at a time:
# for each variant, train (early stopping on seen-validation loss), ship the best epoch into
# $ROOT/ship/<variant>/ (what --ship produces, outside the package), evaluate fm-1 / fm-2 on the
# dataset's validation problems; the Transformer is tuned (dropout, weight decay) and evaluated
# with linear-batch as the shared baseline. Then the side-by-side tables.
#   [VARIANTS="bspline-residual waypoints ..."] pipelines/study13.sh DATA ROOT [EPOCHS] [ITERS]
# Resumable: rerun the same command after an interruption.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${1:?dataset folder}
ROOT=${2:?output folder}
EPOCHS=${3:-80}
ITERS=${4:-0,5,25}
FMLOG=${FMLOG:-.venv/bin/fmlog}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
train() {  # label model flags...
  local label=$1 model=$2; shift 2
  "$FMLOG" train "$DATA" --model "$model" --preset cpu --epochs "$EPOCHS" --patience 25 "$@" \
    --out "$ROOT/train/$label/$model" --ship --ship-to "$ROOT/ship/$label" --no-progress > "$ROOT/train-$label.json"
}
evaluate() {  # label inits
  "$FMLOG" eval "$DATA" --splits seen,unseen --init "$2" --budgets "$ITERS" --checkpoints "$ROOT/ship/$1" \
    --workers 1 --no-progress --out "$ROOT/eval/$1"
}
mkdir -p "$ROOT"
read -r -a VARIANTS <<< "${VARIANTS:-transformer waypoints waypoints-residual bspline bspline-residual bspline-residual-xattn-1024}"
for v in "${VARIANTS[@]}"; do
  case "$v" in
    bspline)            train "$v" fm --representation bspline;;
    transformer)        train "$v" transformer --dropout 0.1 --weight-decay 0.05;;
    waypoints)          train "$v" fm;;
    waypoints-residual) train "$v" fm --residual;;
    bspline-xattn-1024) train "$v" fm --representation bspline --cross-attention --num-points 1024;;
    bspline-residual)   train "$v" fm --representation bspline --residual;;
    bspline-residual-xattn-1024) train "$v" fm --representation bspline --residual --cross-attention --num-points 1024;;
    *) echo "unknown variant $v" >&2; exit 2;;
  esac
  if [ "$v" = transformer ]; then evaluate "$v" linear-batch,transformer-batch; else evaluate "$v" fm-1,fm-2; fi
done
ARGS=()  # the paper's waypoints first: the reference every other FM variant is tested against
for v in transformer waypoints waypoints-residual bspline bspline-residual bspline-xattn-1024 bspline-residual-xattn-1024; do
  [ -d "$ROOT/eval/$v" ] && ARGS+=("$v=$ROOT/eval/$v")
done
"${PYTHON:-.venv/bin/python}" benchmarks/study_seed_variants.py "${ARGS[@]}" > "$ROOT/study.md"
cat "$ROOT/study.md"
