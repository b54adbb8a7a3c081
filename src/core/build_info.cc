#include "core/build_info.h"

#include <mujoco/mujoco.h>
#include <omp.h>

#include <Eigen/Core>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

// written by the Makefile on every build (SUPERL_VERSION, SUPERL_CXX_FLAGS)
#include "superl_build.h"

namespace superl {

namespace {

std::string compiled_isa() {
  std::string s;
  auto add = [&](const char* name) { s += (s.empty() ? "" : " ") + std::string(name); };
#ifdef __SSE4_2__
  add("sse4.2");
#endif
#ifdef __AVX__
  add("avx");
#endif
#ifdef __AVX2__
  add("avx2");
#endif
#ifdef __FMA__
  add("fma");
#endif
#ifdef __AVX512F__
  add("avx512f");
#endif
#ifdef __ARM_NEON
  add("neon");
#endif
  return s.empty() ? "baseline" : s;
}

}  // namespace

const BuildInfo& build_info() {
  static const BuildInfo info = [] {
    BuildInfo b;
    b.version = SUPERL_VERSION;
#if defined(__clang__)
    b.compiler = std::string("clang++ ") + __clang_version__;
#elif defined(__GNUC__)
    b.compiler = std::string("g++ ") + __VERSION__;
#else
    b.compiler = "unknown";
#endif
    b.flags = SUPERL_CXX_FLAGS;
    b.isa = compiled_isa();
    b.eigen = std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) +
              "." + std::to_string(EIGEN_MINOR_VERSION);
    // mj_version(): 222 for 2.2.2
    const int v = mj_version();
    b.mujoco = std::to_string(v / 100) + "." + std::to_string(v / 10 % 10) + "." +
               std::to_string(v % 10);
    return b;
  }();
  return info;
}

MachineInfo machine_info() {
  MachineInfo m;
  m.cpu = "unknown";
  m.cores = omp_get_num_procs();
  std::ifstream in("/proc/cpuinfo");
  std::set<std::string> flags;
  for (std::string line; std::getline(in, line);) {
    const size_t colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::string key = line.substr(0, colon);
    while (!key.empty() && (key.back() == ' ' || key.back() == '\t')) key.pop_back();
    const std::string value = colon + 2 <= line.size() ? line.substr(colon + 2) : "";
    if (key == "model name" && m.cpu == "unknown") m.cpu = value;
    if ((key == "flags" || key == "Features") && flags.empty()) {
      std::istringstream words(value);
      for (std::string w; words >> w;) flags.insert(w);
    }
  }
  for (const char* f : {"sse4_2", "avx", "avx2", "fma", "avx512f", "avx512vl", "neon", "asimd"})
    if (flags.count(f)) m.extensions += (m.extensions.empty() ? "" : " ") + std::string(f);
  return m;
}

}  // namespace superl
