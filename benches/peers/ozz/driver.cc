// ozz-animation's half of the skinning comparison (see ../README.md): reads the
// workload `skin write` made, skins it with ozz::geometry::SkinningJob on one or more
// threads (each thread one contiguous range of vertices) and prints the minimum and
// median of the runs. ozz reads influences - 1 weights per vertex (it restores the
// last from their sum), so it gets its own three-weight copy of Tendon's four.
//
//   ozz_skin_avx2 WORKLOAD [--threads T] [--reps R] [--out FILE]
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "ozz/base/maths/simd_math.h"
#include "ozz/geometry/runtime/skinning_job.h"

namespace {

struct Workload {
  uint32_t vertices = 0, joints = 0;
  std::vector<ozz::math::Float4x4> palette;
  std::vector<uint16_t> indices;  // 4 per vertex
  std::vector<float> weights;     // 3 per vertex
  std::vector<float> positions, normals;
};

bool read_workload(const char* path, Workload* w) {
  FILE* f = std::fopen(path, "rb");
  if (!f) return false;
  char magic[4];
  bool ok = std::fread(magic, 1, 4, f) == 4 && std::memcmp(magic, "TSKN", 4) == 0 &&
            std::fread(&w->vertices, 4, 1, f) == 1 && std::fread(&w->joints, 4, 1, f) == 1;
  std::vector<float> cols(12);
  for (uint32_t j = 0; ok && j < w->joints; ++j) {
    ok = std::fread(cols.data(), 4, 12, f) == 12;
    ozz::math::Float4x4 m;
    for (int c = 0; c < 4; ++c) {
      m.cols[c] = ozz::math::simd_float4::Load(cols[c * 3], cols[c * 3 + 1], cols[c * 3 + 2],
                                               c == 3 ? 1.f : 0.f);
    }
    w->palette.push_back(m);
  }
  const size_t n = w->vertices;
  w->indices.resize(n * 4);
  std::vector<float> four(n * 4);
  w->positions.resize(n * 3);
  w->normals.resize(n * 3);
  ok = ok && std::fread(w->indices.data(), 2, n * 4, f) == n * 4 &&
       std::fread(four.data(), 4, n * 4, f) == n * 4 &&
       std::fread(w->positions.data(), 4, n * 3, f) == n * 3 &&
       std::fread(w->normals.data(), 4, n * 3, f) == n * 3;
  std::fclose(f);
  w->weights.resize(n * 3);
  for (size_t v = 0; v < n; ++v) {
    for (int k = 0; k < 3; ++k) w->weights[v * 3 + k] = four[v * 4 + k];
  }
  return ok;
}

// One job over vertices [first, first + count).
ozz::geometry::SkinningJob job_of(const Workload& w, float* out_p, float* out_n, size_t first,
                                  size_t count) {
  ozz::geometry::SkinningJob job;
  job.vertex_count = static_cast<int>(count);
  job.influences_count = 4;
  job.joint_matrices = {w.palette.data(), w.palette.size()};
  job.joint_indices = {w.indices.data() + first * 4, count * 4};
  job.joint_indices_stride = 4 * sizeof(uint16_t);
  job.joint_weights = {w.weights.data() + first * 3, count * 3};
  job.joint_weights_stride = 3 * sizeof(float);
  job.in_positions = {w.positions.data() + first * 3, count * 3};
  job.in_positions_stride = 3 * sizeof(float);
  job.in_normals = {w.normals.data() + first * 3, count * 3};
  job.in_normals_stride = 3 * sizeof(float);
  job.out_positions = {out_p + first * 3, count * 3};
  job.out_positions_stride = 3 * sizeof(float);
  job.out_normals = {out_n + first * 3, count * 3};
  job.out_normals_stride = 3 * sizeof(float);
  return job;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s WORKLOAD [--threads T] [--reps R] [--out FILE]\n", argv[0]);
    return 2;
  }
  int threads = 1, reps = 50;
  const char* out_path = nullptr;
  for (int i = 2; i + 1 < argc; i += 2) {
    std::string a = argv[i];
    if (a == "--threads") threads = std::max(1, std::atoi(argv[i + 1]));
    else if (a == "--reps") reps = std::max(1, std::atoi(argv[i + 1]));
    else if (a == "--out") out_path = argv[i + 1];
  }
  Workload w;
  if (!read_workload(argv[1], &w)) {
    std::fprintf(stderr, "%s: not a workload from `skin write`\n", argv[1]);
    return 1;
  }
  const size_t n = w.vertices;
  std::vector<float> out_p(n * 3), out_n(n * 3);
  std::vector<ozz::geometry::SkinningJob> jobs;
  for (int t = 0; t < threads; ++t) {
    size_t first = n * t / threads, last = n * (t + 1) / threads;
    jobs.push_back(job_of(w, out_p.data(), out_n.data(), first, last - first));
    if (!jobs.back().Validate()) {
      std::fprintf(stderr, "ozz refused the job\n");
      return 1;
    }
  }
  auto run = [&] {
    if (threads == 1) {
      jobs[0].Run();
      return;
    }
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back([&jobs, t] { jobs[t].Run(); });
    jobs[0].Run();
    for (auto& th : pool) th.join();
  };
  run();
  std::vector<double> ms;
  for (int r = 0; r < reps; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    run();
    auto t1 = std::chrono::steady_clock::now();
    ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  std::printf("ozz %-6s %d thread(s), %zu vertices: min %.3f ms, median %.3f ms\n", OZZ_FLAVOUR,
              threads, n, ms[0], ms[ms.size() / 2]);
  if (out_path) {
    FILE* f = std::fopen(out_path, "wb");
    if (!f || std::fwrite(out_p.data(), 4, n * 3, f) != n * 3 ||
        std::fwrite(out_n.data(), 4, n * 3, f) != n * 3) {
      std::fprintf(stderr, "%s: could not write\n", out_path);
      return 1;
    }
    std::fclose(f);
  }
  return 0;
}
