#!/usr/bin/env bash
# Tendon's SamplingJob + LocalToModelJob against ozz's on the Fox's Run clip, one core
# (taskset -c 0), alternating processes. The clip is converted by ozz's own gltf2ozz
# (OZZ_GLTF2OZZ=/path/to/gltf2ozz; build.sh builds the ozz drivers), unoptimized so
# both sides sample the file's keys; the first run checks both poses agree.
#   OZZ_GLTF2OZZ=... bash compare_sampling.sh [ROUNDS] [REPS]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
rounds=${1:-4}
reps=${2:-300}
: "${OZZ_GLTF2OZZ:?set OZZ_GLTF2OZZ to the gltf2ozz of ozz-animation 0.16}"
fox="$here/../../../assets/Fox.glb"
tendon="${TENDON_PEER_SAMPLING:-$here/../sampling/target/release/tendon_peer_sampling}"
[ -x "$tendon" ] || (cd "$here/../sampling" && cargo build --release)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
(cd "$work" && "$OZZ_GLTF2OZZ" --file="$fox" \
  --config='{"animations":[{"clip":"*","filename":"*.ozz","optimize":false}]}' > /dev/null 2>&1)
"$here/target/ozz_sampling_avx2" "$work/skeleton.ozz" "$work/Run.ozz" --reps 1 \
  --out "$work/ozz.txt" --at 0.5 > /dev/null
"$tendon" "$fox" --reps 1 --check "$work/ozz.txt" --at 0.5
for round in $(seq "$rounds"); do
  echo "round $round"
  taskset -c 0 "$tendon" "$fox" --reps "$reps"
  taskset -c 0 "$here/target/ozz_sampling_avx2" "$work/skeleton.ozz" "$work/Run.ozz" --reps "$reps"
  taskset -c 0 "$here/target/ozz_sampling_sse42" "$work/skeleton.ozz" "$work/Run.ozz" --reps "$reps"
done
