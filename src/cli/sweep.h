// `superl sweep PLAN.toml`: whole training runs from a plan file, the format scripts/sweep.py
// and scripts/reproduce.py write and read:
//
//     out = "runs/sweep"                 # parent of every run's folder (--out overrides it)
//     [[run]]
//     id = "indoor/rainbow/seed1"        # unique; the run lives in OUT/ID/<its run folder>
//     task = "indoor"
//     algo = "rainbow"
//     seed = 1
//     episodes = 2000                    # optional: --episodes
//     steps = 300000                     # optional: --steps
//     scene = "model/indoor.xml"         # optional: --scene (relative: to the current folder)
//     set = ["rainbow.lr=1e-3"]          # optional: --set each
//     threads = 1                        # optional: --threads (1 by default)
//
// A run whose folder holds summary.json is finished and kept; one whose folder lacks it goes on
// from its newest checkpoint (`train --resume`), so a sweep killed and started again goes on
// where it stopped. Each run is `superl train` in this process, quiet, without LCM.
//
// On one process the runs go one after the other. Under `mpirun -np K` (core/cluster.h) rank 0
// keeps the queue and ranks 1..K-1 take the runs from it one at a time as they come free (rank
// 0 waits without spinning); each run's numbers are those of the same run made alone. A failed
// run is reported with its message and the others go on; the exit status is then 1.
#pragma once
#include <string>
#include <vector>

namespace superl {

struct PlannedRun {
  std::string id, task, algo, scene;
  int seed = 1, episodes = 0, threads = 1;
  long steps = 0;
  std::vector<std::string> sets;
};

struct Plan {
  std::string out = "runs/sweep";
  std::vector<PlannedRun> runs;
};

// the plan file; UsageError naming the file, the run and the key when it does not fit
Plan read_plan(const std::string& path);

// runs the plan (out: --out, else the plan's); returns the exit status
int run_sweep(const std::string& plan_path, const std::string& out_flag);

}  // namespace superl
