#!/usr/bin/env bash
# Builds ozz-animation 0.16's SkinningJob with ./driver.cc, its IKTwoBoneJob with
# ./ik_driver.cc and its SamplingJob + LocalToModelJob with ./sampling_driver.cc, each
# twice: for SSE4.2 and for AVX2+FMA (ozz picks its SIMD path from the compiler's
# target flags).
#   OZZ_DIR=/path/to/ozz-animation bash build.sh      # a checkout of tag 0.16.0
set -euo pipefail
: "${OZZ_DIR:?set OZZ_DIR to an ozz-animation 0.16 checkout}"
here=$(cd "$(dirname "$0")" && pwd)
out="$here/target"
mkdir -p "$out"
for flavour in sse42:-msse4.2 avx2:-mavx2\ -mfma; do
  name=${flavour%%:*}
  flags=${flavour#*:}
  # shellcheck disable=SC2086
  g++ -O3 -DNDEBUG -std=c++17 $flags -DOZZ_FLAVOUR="\"$name\"" -I"$OZZ_DIR/include" \
    "$here/driver.cc" "$OZZ_DIR/src/geometry/runtime/skinning_job.cc" -lpthread \
    -o "$out/ozz_skin_$name"
  echo "built $out/ozz_skin_$name"
  # shellcheck disable=SC2086
  g++ -O3 -DNDEBUG -std=c++17 $flags -DOZZ_FLAVOUR="\"$name\"" -I"$OZZ_DIR/include" \
    "$here/ik_driver.cc" "$OZZ_DIR/src/animation/runtime/ik_two_bone_job.cc" \
    -o "$out/ozz_ik_$name"
  echo "built $out/ozz_ik_$name"
  # shellcheck disable=SC2086
  g++ -O3 -DNDEBUG -std=c++17 $flags -DOZZ_FLAVOUR="\"$name\"" -I"$OZZ_DIR/include" -I"$OZZ_DIR/src" \
    "$here/sampling_driver.cc" "$OZZ_DIR/src/animation/runtime/sampling_job.cc" \
    "$OZZ_DIR/src/animation/runtime/local_to_model_job.cc" \
    "$OZZ_DIR/src/animation/runtime/skeleton.cc" "$OZZ_DIR/src/animation/runtime/animation.cc" \
    $(find "$OZZ_DIR/src/base" -name '*.cc') -o "$out/ozz_sampling_$name"
  echo "built $out/ozz_sampling_$name"
done
