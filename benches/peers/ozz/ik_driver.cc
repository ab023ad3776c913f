// ozz-animation's half of the two-bone IK comparison (see ../README.md): reads the
// chains `tendon_peer_ik write` made, solves each with ozz::animation::IKTwoBoneJob on
// one thread, and prints the minimum and median ns per solve over the runs; with
// --out it writes each chain's two corrections (x, y, z, w) and whether it reached.
//
//   ozz_ik WORKLOAD [--reps R] [--out FILE]
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "ozz/animation/runtime/ik_two_bone_job.h"
#include "ozz/base/maths/simd_math.h"
#include "ozz/base/maths/simd_quaternion.h"

namespace {

struct Chain {
  ozz::math::Float4x4 start, mid, end;
  ozz::math::SimdFloat4 target, pole, mid_axis;
  float twist, soften, weight;
};

ozz::math::Float4x4 read_affine(const float* f) {
  ozz::math::Float4x4 m;
  for (int c = 0; c < 4; ++c) {
    m.cols[c] = ozz::math::simd_float4::Load(f[c * 3], f[c * 3 + 1], f[c * 3 + 2],
                                             c == 3 ? 1.f : 0.f);
  }
  return m;
}

bool read_workload(const char* path, std::vector<Chain>* chains) {
  FILE* f = std::fopen(path, "rb");
  if (!f) return false;
  char magic[4];
  uint32_t n = 0;
  bool ok = std::fread(magic, 1, 4, f) == 4 && std::memcmp(magic, "TIK2", 4) == 0 &&
            std::fread(&n, 4, 1, f) == 1;
  std::vector<float> v(48);
  for (uint32_t i = 0; ok && i < n; ++i) {
    ok = std::fread(v.data(), 4, 48, f) == 48;
    Chain c;
    c.start = read_affine(&v[0]);
    c.mid = read_affine(&v[12]);
    c.end = read_affine(&v[24]);
    c.target = ozz::math::simd_float4::Load(v[36], v[37], v[38], 1.f);
    c.pole = ozz::math::simd_float4::Load(v[39], v[40], v[41], 0.f);
    c.mid_axis = ozz::math::simd_float4::Load(v[42], v[43], v[44], 0.f);
    c.twist = v[45];
    c.soften = v[46];
    c.weight = v[47];
    chains->push_back(c);
  }
  std::fclose(f);
  return ok;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: ozz_ik WORKLOAD [--reps R] [--out FILE]\n");
    return 2;
  }
  int reps = 50;
  const char* out = nullptr;
  for (int i = 2; i + 1 < argc; i += 2) {
    if (std::string(argv[i]) == "--reps") reps = std::max(1, std::atoi(argv[i + 1]));
    if (std::string(argv[i]) == "--out") out = argv[i + 1];
  }
  std::vector<Chain> chains;
  if (!read_workload(argv[1], &chains) || chains.empty()) {
    std::fprintf(stderr, "cannot read %s\n", argv[1]);
    return 1;
  }
  const size_t n = chains.size();
  std::vector<ozz::math::SimdQuaternion> start_c(n), mid_c(n);
  std::vector<char> reached(n);
  std::vector<double> times;
  size_t failed = 0;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    for (size_t i = 0; i < n; ++i) {
      const Chain& c = chains[i];
      ozz::animation::IKTwoBoneJob job;
      job.target = c.target;
      job.pole_vector = c.pole;
      job.mid_axis = c.mid_axis;
      job.twist_angle = c.twist;
      job.soften = c.soften;
      job.weight = c.weight;
      job.start_joint = &c.start;
      job.mid_joint = &c.mid;
      job.end_joint = &c.end;
      job.start_joint_correction = &start_c[i];
      job.mid_joint_correction = &mid_c[i];
      bool hit = false;
      job.reached = &hit;
      if (!job.Run()) ++failed;
      reached[i] = hit;
    }
    const auto t1 = std::chrono::steady_clock::now();
    times.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / n);
  }
  std::sort(times.begin(), times.end());
  std::printf("ozz IKTwoBoneJob (%s): %zu chains, min %.1f ns, median %.1f ns per solve%s\n",
              OZZ_FLAVOUR, n, times.front(), times[times.size() / 2],
              failed ? " (some runs failed validation)" : "");
  if (out) {
    FILE* f = std::fopen(out, "wb");
    if (!f) return 1;
    for (size_t i = 0; i < n; ++i) {
      float q[9];
      ozz::math::StorePtrU(start_c[i].xyzw, q);
      ozz::math::StorePtrU(mid_c[i].xyzw, q + 4);
      q[8] = reached[i] ? 1.f : 0.f;
      std::fwrite(q, 4, 9, f);
    }
    std::fclose(f);
  }
  return 0;
}
