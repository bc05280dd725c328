#!/usr/bin/env bash
# The whole chain for one preset: expert dataset -> both learned initializers -> shipped checkpoints
# -> evaluation OF THE SHIPPED CHECKPOINTS -> tables.
#   pipelines/reproduce.sh smoke|cpu|paper [WORKERS]
# Every step is resumable: run the same command again after an interruption.
# cpu / paper ship into the package (fmlog/seed/checkpoints/, the best-validation epoch, float16) and
# evaluate exactly those; smoke ships into recordings/train-smoke/shipped so the package stays untouched.
set -euo pipefail
cd "$(dirname "$0")/.."
PRESET=${1:-cpu}
WORKERS=${2:-2}
FMLOG=${FMLOG:-.venv/bin/fmlog}
case "$PRESET" in
  smoke) TRAIN=tiny; LIMIT=(--limit 1); SHIP=(--ship --ship-to "recordings/train-smoke/shipped"); CKPT=(--checkpoints "recordings/train-smoke/shipped");;
  cpu)   TRAIN=cpu;  LIMIT=(); SHIP=(--ship); CKPT=();;
  paper) TRAIN=paper; LIMIT=(); SHIP=(--ship); CKPT=();;
  *) echo "usage: $0 smoke|cpu|paper [WORKERS]" >&2; exit 2;;
esac
DATA=recordings/$PRESET
"$FMLOG" generate --env 1..7 --preset "$PRESET" --workers "$WORKERS" --out "$DATA"
"$FMLOG" dataset "$DATA" --out "$DATA.parquet"
# The two trainings are independent; on 2 cores they run side by side, one thread each.
OMP_NUM_THREADS=1 "$FMLOG" train "$DATA" --model fm --preset "$TRAIN" --out "recordings/train-$PRESET/fm" "${SHIP[@]}" --no-progress &
FM=$!
OMP_NUM_THREADS=1 "$FMLOG" train "$DATA" --model transformer --preset "$TRAIN" --out "recordings/train-$PRESET/transformer" "${SHIP[@]}" --no-progress &
TF=$!
wait "$FM"
wait "$TF"
"$FMLOG" eval "$DATA" --splits seen,unseen --init linear,linear-batch,transformer,transformer-batch,fm-1,fm-2 \
  --budgets 0,5,25,100 "${CKPT[@]}" "${LIMIT[@]}" --workers "$WORKERS" --out "recordings/eval/$PRESET"
"$FMLOG" tables "recordings/eval/$PRESET"
