#!/usr/bin/env bash
# Tendon's TwoBoneIkJob against ozz's IKTwoBoneJob (build.sh first), on one core
# (taskset -c 0), alternating processes: each round runs Tendon (built for the baseline
# x86-64, and for x86-64-v3: AVX2+FMA), ozz AVX2+FMA and ozz SSE4.2 on the same chains;
# the first run checks both sides solve them alike.
#   bash compare_ik.sh [ROUNDS] [REPS]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
rounds=${1:-4}
reps=${2:-200}
ik="$here/../ik/target/release/tendon_peer_ik"
ik_v3="$here/../ik/target/v3/release/tendon_peer_ik"
(cd "$here/../ik" && cargo build --release -q)
(cd "$here/../ik" && RUSTFLAGS="-C target-cpu=x86-64-v3" cargo build --release -q --target-dir target/v3)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$ik" write "$work/chains"
"$here/target/ozz_ik_avx2" "$work/chains" --reps 1 --out "$work/ozz.out" > /dev/null
"$ik" time "$work/chains" --reps 1 --check "$work/ozz.out" | tail -1
for round in $(seq "$rounds"); do
  echo "round $round"
  taskset -c 0 "$ik" time "$work/chains" --reps "$reps"
  echo -n "(x86-64-v3) "; taskset -c 0 "$ik_v3" time "$work/chains" --reps "$reps"
  taskset -c 0 "$here/target/ozz_ik_avx2" "$work/chains" --reps "$reps"
  taskset -c 0 "$here/target/ozz_ik_sse42" "$work/chains" --reps "$reps"
done
