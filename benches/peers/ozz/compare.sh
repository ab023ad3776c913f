#!/usr/bin/env bash
# Tendon's SkinningJob against ozz's (build.sh first), alternating processes: each round
# runs Tendon, ozz AVX2+FMA and ozz SSE4.2 on one core (taskset -c 0) and on two threads.
#   bash compare.sh [ROUNDS] [REPS]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
rounds=${1:-6}
reps=${2:-50}
peers="$here/.."
skin="$peers/target/release/skin"
[ -x "$skin" ] || (cd "$peers" && cargo build --release --ignore-rust-version --bin skin)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$skin" write "$work/workload"
# One checked run: both sides skin the same bytes to the same result.
"$here/target/ozz_skin_avx2" "$work/workload" --reps 1 --out "$work/ozz.out" > /dev/null
"$skin" time --reps 1 --check "$work/ozz.out" | tail -1
for round in $(seq "$rounds"); do
  echo "round $round"
  for threads in 1 2; do
    pin=()
    [ "$threads" = 1 ] && pin=(taskset -c 0)
    "${pin[@]}" "$skin" time --threads "$threads" --reps "$reps"
    "${pin[@]}" "$here/target/ozz_skin_avx2" "$work/workload" --threads "$threads" --reps "$reps"
    "${pin[@]}" "$here/target/ozz_skin_sse42" "$work/workload" --threads "$threads" --reps "$reps"
  done
done
