// what a run's numbers depend on besides its config: the build (version, compiler, flags, the
// instruction set it was compiled for, library versions) and the machine it runs on. A run
// records all of it in summary.json; the golden-value test compares the build part with the
// build its values were taken on.
#pragma once
#include <string>

namespace superl {

struct BuildInfo {
  std::string version;   // `git describe --always --dirty` at build time, "unknown" outside git
  std::string compiler;  // e.g. "g++ 12.2.0"
  std::string flags;     // CXXFLAGS and EXTRA of the build, e.g. "-O3 -march=x86-64-v3 ..."
  std::string isa;       // vector extensions compiled in: "sse4.2 avx avx2 fma" (not the CPU's)
  std::string eigen;     // Eigen's version, e.g. "3.4.0"
  std::string mujoco;    // MuJoCo's version: the library's, e.g. "2.2.2"
};
const BuildInfo& build_info();

struct MachineInfo {
  std::string cpu;         // /proc/cpuinfo "model name", or "unknown"
  std::string extensions;  // the CPU's vector extensions among sse4_2 avx avx2 fma avx512f ...
  int cores = 0;           // processors OpenMP sees
};
MachineInfo machine_info();

}  // namespace superl
