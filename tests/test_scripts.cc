// the scripts' own self-checks, run as part of the suite so that CI runs them: the sweep and
// reproduction scripts on tiny real runs of the binary under test, and the plotting script on
// synthetic run folders, and `mpirun` trains against one process. Each prints its failure; the
// test shows that output
#include <catch2/catch.hpp>

#include <string>

#include "run_helpers.h"

using superl::test::run_command;
using superl::test::superl_binary;

TEST_CASE("scripts/sweep.py and scripts/reproduce.py: plans, resume, reports, statistics",
          "[scripts]") {
  const auto [out, status] =
      run_command("SUPERL_BIN='" + superl_binary() + "' sh scripts/test_sweep.sh 2>&1");
  INFO(out);
  CHECK(status == 0);
  CHECK(out.find("test_sweep: all checks passed") != std::string::npos);
}

TEST_CASE("scripts/plot_curves.py: figures, table, fallbacks, errors", "[scripts]") {
  const auto [out, status] = run_command("sh scripts/test_plot_curves.sh 2>&1");
  INFO(out);
  CHECK(status == 0);
  CHECK(out.find("ok: plot_curves.py") != std::string::npos);
}

TEST_CASE("mpirun -np 1|2|3 ./superl train equals one process; a killed rank, then resume",
          "[scripts][mpi]") {
  const auto [out, status] =
      run_command("SUPERL_BIN='" + superl_binary() + "' sh scripts/test_mpi.sh 2>&1");
  INFO(out);
  CHECK(status == 0);
  if (out.find("test_mpi: skipped") != std::string::npos) {
    WARN(out);
    return;
  }
  CHECK(out.find("test_mpi: all checks passed") != std::string::npos);
}
