#!/usr/bin/env bash
# The development set every lever and checkpoint is chosen on (book/src/levers-history.md):
# dev4, 64 random maps and 64 mazes for each of 8, 16, 24, 32 agents, and dev5, 64 of
# each at 48 agents; 17-21 cells a side, 128 steps, seeds of their own (none of
# POGEMA's maps, none of a recipe's). Usage: benches/dev_set.sh [DTZOO] [DATA]; with
# CONFIRM=1 also data/confirm (below).
set -euo pipefail
DTZOO="${1:-target/release/dtzoo}"
DATA="${2:-data}"
gen() { "$DTZOO" map gen --max-steps 128 "$@" >/dev/null; }
mkdir -p "$DATA/dev4" "$DATA/dev5"
for i in $(seq 0 63); do
  size=$((17 + i % 5))
  d=$(echo "0.10 0.15 0.20 0.25 0.30" | cut -d' ' -f$(( (i / 5) % 5 + 1 )))
  for a in 8 16 24 32; do
    gen --kind random --size $size --density $d --agents $a --seed $((920000 + a * 100 + i)) \
      --out "$DATA/dev4/random-a$a-$i.json"
    gen --kind maze --size $size --density 0.3 --agents $a --seed $((920000 + a * 100 + i)) \
      --out "$DATA/dev4/maze-a$a-$i.json"
  done
  gen --kind random --size $size --density $d --agents 48 --seed $((950000 + 48 * 100 + i)) \
    --out "$DATA/dev5/random-a48-$i.json"
  gen --kind maze --size $size --density 0.3 --agents 48 --seed $((950000 + 48 * 100 + i)) \
    --out "$DATA/dev5/maze-a48-$i.json"
done
echo "dev4: $(ls "$DATA/dev4" | wc -l) instances, dev5: $(ls "$DATA/dev5" | wc -l)"
# confirm: the same design with seeds of its own, played once by a checkpoint chosen on
# dev4 + dev5, so that the choice's own luck is not counted as its gain.
if [ "${CONFIRM:-0}" = 1 ]; then
  mkdir -p "$DATA/confirm"
  for i in $(seq 0 63); do
    size=$((17 + i % 5))
    d=$(echo "0.10 0.15 0.20 0.25 0.30" | cut -d' ' -f$(( (i / 5) % 5 + 1 )))
    for a in 8 16 24 32 48; do
      gen --kind random --size $size --density $d --agents $a --seed $((990000 + a * 100 + i)) \
        --out "$DATA/confirm/random-a$a-$i.json"
      gen --kind maze --size $size --density 0.3 --agents $a --seed $((990000 + a * 100 + i)) \
        --out "$DATA/confirm/maze-a$a-$i.json"
    done
  done
  echo "confirm: $(ls "$DATA/confirm" | wc -l) instances"
fi
