#!/usr/bin/env bash
# Runs every fuzz target for a fixed time and says how many inputs each ran without a
# crash, a hang or an allocation blow-up. Needs a nightly toolchain and cargo-fuzz
# (`cargo install cargo-fuzz`). New inputs go to target/fuzz-corpus/, the seeds stay in
# fuzz/corpus/; a failure leaves its input in fuzz/artifacts/TARGET/ and stops.
#
#   fuzz/run.sh [SECONDS_PER_TARGET] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")"
SECONDS_EACH="${1:-60}"
shift || true
TARGETS=("$@")
if [ ${#TARGETS[@]} -eq 0 ]; then
  mapfile -t TARGETS < <(cargo +nightly fuzz list)
fi
cargo +nightly fuzz build -O >/dev/null 2>&1 || cargo +nightly fuzz build -O
printf '%-16s %12s %8s %s\n' target executions seconds result
for t in "${TARGETS[@]}"; do
  mkdir -p "../target/fuzz-corpus/$t"
  log="../target/fuzz-corpus/$t.log"
  if cargo +nightly fuzz run -O "$t" "../target/fuzz-corpus/$t" "corpus/$t" -- \
      -max_total_time="$SECONDS_EACH" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=512 \
      -print_final_stats=1 >"$log" 2>&1; then
    result=ok
  else
    result="FAILED (see fuzz/artifacts/$t and $log)"
  fi
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo '?')
  printf '%-16s %12s %8s %s\n' "$t" "$runs" "$SECONDS_EACH" "$result"
  [ "$result" = ok ] || exit 1
done
