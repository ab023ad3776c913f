// ozz-animation's SamplingJob + LocalToModelJob on the Fox's Run clip (converted by
// ozz's own gltf2ozz), for Tendon's sampling + FK beside it (../sampling). COUNT
// characters at staggered times, one thread: each tick samples every character's local
// pose and composes its model pose. Prints the median milliseconds per tick over REPS
// ticks; with --out, writes character 0's joint positions at time --at (joint names
// and x y z, one per line) for the Rust side to compare.
//   ozz_sampling_avx2 skeleton.ozz Run.ozz [--count 1000] [--reps 200] [--out F --at T]

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "ozz/animation/runtime/animation.h"
#include "ozz/animation/runtime/local_to_model_job.h"
#include "ozz/animation/runtime/sampling_job.h"
#include "ozz/animation/runtime/skeleton.h"
#include "ozz/base/io/archive.h"
#include "ozz/base/io/stream.h"
#include "ozz/base/maths/simd_math.h"
#include "ozz/base/maths/soa_transform.h"

#ifndef OZZ_FLAVOUR
#define OZZ_FLAVOUR "?"
#endif

template <typename T>
static bool load(const char* path, T* out) {
  ozz::io::File file(path, "rb");
  if (!file.opened()) return false;
  ozz::io::IArchive archive(&file);
  if (!archive.TestTag<T>()) return false;
  archive >> *out;
  return true;
}

struct Character {
  std::unique_ptr<ozz::animation::SamplingJob::Context> context;
  std::vector<ozz::math::SoaTransform> locals;
  std::vector<ozz::math::Float4x4> models;
};

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s skeleton.ozz animation.ozz [--count N] [--reps R] [--out F --at T]\n", argv[0]);
    return 2;
  }
  int count = 1000, reps = 200;
  const char* out = nullptr;
  float at = 0.5f;
  for (int i = 3; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--count")) count = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--reps")) reps = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--out")) out = argv[i + 1];
    if (!std::strcmp(argv[i], "--at")) at = std::strtof(argv[i + 1], nullptr);
  }
  ozz::animation::Skeleton skeleton;
  ozz::animation::Animation animation;
  if (!load(argv[1], &skeleton) || !load(argv[2], &animation)) {
    std::fprintf(stderr, "cannot read %s or %s\n", argv[1], argv[2]);
    return 1;
  }
  const int soa = skeleton.num_soa_joints(), joints = skeleton.num_joints();
  std::vector<Character> chars(count);
  for (auto& c : chars) {
    c.context = std::make_unique<ozz::animation::SamplingJob::Context>(animation.num_tracks());
    c.locals.resize(soa);
    c.models.resize(joints);
  }
  const float duration = animation.duration();
  auto tick = [&](float t) {
    for (int i = 0; i < count; ++i) {
      Character& c = chars[i];
      float local = std::fmod(t + i * 0.0137f, duration);
      ozz::animation::SamplingJob sampling;
      sampling.animation = &animation;
      sampling.context = c.context.get();
      sampling.ratio = local / duration;
      sampling.output = ozz::make_span(c.locals);
      if (!sampling.Run()) std::abort();
      ozz::animation::LocalToModelJob ltm;
      ltm.skeleton = &skeleton;
      ltm.input = ozz::make_span(c.locals);
      ltm.output = ozz::make_span(c.models);
      if (!ltm.Run()) std::abort();
    }
  };
  if (out) {
    // Character 0 at `at` exactly (its stagger is 0).
    tick(at);
    FILE* f = std::fopen(out, "w");
    for (int j = 0; j < joints; ++j) {
      float p[4];
      ozz::math::StorePtrU(chars[0].models[j].cols[3], p);
      std::fprintf(f, "%s %.7g %.7g %.7g\n", skeleton.joint_names()[j], p[0], p[1], p[2]);
    }
    std::fclose(f);
  }
  std::vector<double> ms;
  const float dt = 1.f / 60.f;
  float t = 0.f;
  tick(t);
  for (int r = 0; r < reps; ++r) {
    t += dt;
    auto s = std::chrono::steady_clock::now();
    tick(t);
    auto e = std::chrono::steady_clock::now();
    ms.push_back(std::chrono::duration<double, std::milli>(e - s).count());
  }
  std::sort(ms.begin(), ms.end());
  float sum = 0.f;
  for (auto& c : chars) {
    float p[4];
    ozz::math::StorePtrU(c.models[joints - 1].cols[3], p);
    sum += p[0] + p[1] + p[2];
  }
  std::printf("ozz %s sampling + local-to-model, %d characters x %d joints: %.3f ms a tick (median of %d; checksum %.3g)\n",
              OZZ_FLAVOUR, count, joints, ms[ms.size() / 2], reps, sum);
  return 0;
}
