#!/usr/bin/env bash
# One on-policy round over a model (book/src/field.md): it plays its own suite of mazes
# (and some random maps) with the `decentralised` preset, LaCAM solves again the states
# of its failed episodes, and the model is fine-tuned with those states as a quarter of
# each batch. The suite has seeds of its own (none of dev4/dev5, none of a recipe's,
# none of POGEMA's maps), fixed in advance and the same every round.
# Usage: benches/dagger_round.sh ROUND MODEL [STEPS] [DTZOO] [DATA]
#   ROUND  1, 2, ...: names the store (data/stores/dagger.db gets every round's states)
#          and the model (gpt-dagger-ROUND, in DATA/runs/train/)
#   MODEL  the model the round starts from: a zoo name or a checkpoint folder
# With PLAY=raw the model plays alone (the paper's acting, sampling at temperature 1,
# as MAPF-GPT's DAgger plays it) and a state is taken every 16 steps: the states where
# the model itself fails, not the levers; the store is dagger-raw.db, the model
# gpt-dagger-raw-ROUND.
set -euo pipefail
ROUND="$1"
MODEL="$2"
STEPS="${3:-2500}"
DTZOO="${4:-target/release/dtzoo}"
DATA="${5:-data}"
FLAGS=(--target replan --target-offset 5 --mask-walls --unstick-after 4 --yield-after 2
  --back-off-after 4 --detour-after 8 --detour-narrow 2 --detour-memory 3
  --unstick-temperature 2 --seed "$ROUND")
SUITE="$DATA/dagger-suite"
EVERY=()
TAG=dagger
if [ "${PLAY:-preset}" = raw ]; then
  FLAGS=(--acting paper --sample --temperature 1 --seed "$ROUND")
  EVERY=(--every 16)
  TAG=dagger-raw
fi

if [ ! -d "$SUITE" ]; then
  mkdir -p "$SUITE"
  for i in $(seq 0 95); do
    size=$((17 + i % 5))
    for a in 24 32 48; do
      "$DTZOO" map gen --max-steps 128 --kind maze --size $size --density 0.3 --agents $a \
        --seed $((970000 + a * 100 + i)) --out "$SUITE/maze-a$a-$i.json" >/dev/null
    done
    if [ "$i" -lt 32 ]; then
      "$DTZOO" map gen --max-steps 128 --kind random --size $size --density 0.2 --agents 48 \
        --seed $((980000 + i)) --out "$SUITE/random-a48-$i.json" >/dev/null
    fi
  done
fi

run=$("$DTZOO" eval --model "$MODEL" --suite "$SUITE" "${FLAGS[@]}" --json |
  python3 -c 'import json, sys; print(json.load(sys.stdin)["run"])')
echo "round $ROUND: $MODEL played $SUITE as run $run"
"$DTZOO" collect --from-run "$run" "${EVERY[@]}" --expert lacam --work-limit 1500 --time-limit 10 \
  --db "$DATA/stores/$TAG.db" --json >"$DATA/$TAG-$ROUND-collect.json"
"$DTZOO" train --variant zoo/variants/gpt-medium-dagger.toml --name "gpt-$TAG-$ROUND" --init "$MODEL" \
  --mix "$DATA/stores/$TAG.db" --mix-ratio 0.25 --steps "$STEPS" --json \
  >"$DATA/$TAG-$ROUND-train.json"
echo "round $ROUND: trained gpt-$TAG-$ROUND"
