#!/usr/bin/env bash
# The whole chain for one preset: expert dataset -> both learned initializers -> evaluation -> tables.
#   pipelines/reproduce.sh smoke|cpu|paper [WORKERS]
# Every step is resumable: run the same command again after an interruption.
set -euo pipefail
cd "$(dirname "$0")/.."
PRESET=${1:-cpu}
WORKERS=${2:-2}
FMLOG=${FMLOG:-.venv/bin/fmlog}
case "$PRESET" in
  smoke) TRAIN=tiny; LIMIT=(--limit 1);;
  cpu)   TRAIN=cpu;  LIMIT=();;
  paper) TRAIN=paper; LIMIT=();;
  *) echo "usage: $0 smoke|cpu|paper [WORKERS]" >&2; exit 2;;
esac
DATA=recordings/$PRESET
"$FMLOG" generate --env 1..7 --preset "$PRESET" --workers "$WORKERS" --out "$DATA"
"$FMLOG" dataset "$DATA" --out "$DATA.parquet"
# The two trainings are independent; on 2 cores they run side by side, one thread each.
OMP_NUM_THREADS=1 "$FMLOG" train --data "$DATA" --model fm --preset "$TRAIN" --out "recordings/train-$PRESET/fm" --no-progress &
OMP_NUM_THREADS=1 "$FMLOG" train --data "$DATA" --model transformer --preset "$TRAIN" --out "recordings/train-$PRESET/transformer" --no-progress &
wait
"$FMLOG" eval --data "$DATA" --splits seen,unseen --inits linear,linear-batch,transformer,transformer-batch,fm-1,fm-2 \
  --iters 0,5,25,100 --checkpoints "recordings/train-$PRESET" "${LIMIT[@]}" --workers "$WORKERS" --out "recordings/eval/$PRESET"
"$FMLOG" tables "recordings/eval/$PRESET"
