// `superl bench`: physics, task and network throughput on this machine
#pragma once
#include <string>

namespace superl {

struct BenchOptions {
  double seconds = 1.0;       // wall time per measurement
  int threads = 0;            // 0: all cores
  std::string only_task;      // empty: every task
};

// prints a table to stdout
void run_bench(const BenchOptions& opt);

}  // namespace superl
