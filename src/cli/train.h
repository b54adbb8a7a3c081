// `superl train` on the command line: its flags, how they become TrainOptions, and the signals
// that stop a run cleanly. In the library (not main.cc) so that tests parse command lines
// in-process.
#pragma once
#include <atomic>
#include <string>
#include <vector>

#include "evo/evaluator.h"
#include "run/trainer.h"

namespace CLI {
class App;
class Option;
}  // namespace CLI

namespace superl {

struct TrainFlags {
  std::string task, algo, scene, config_file, out = "runs", resume;
  int seed = 1, episodes = 0, threads = 0;
  long steps = 0;
  std::vector<std::string> sets;
  bool quiet = false;
  int video_every = 0;
  int checkpoint_every = 100, keep_checkpoints = -1;
  std::string lcm_url, lcm_prefix;
  bool no_lcm = false;
  // which flags the command line gave
  CLI::Option *task_opt = nullptr, *algo_opt = nullptr, *seed_opt = nullptr,
              *episodes_opt = nullptr, *steps_opt = nullptr, *scene_opt = nullptr,
              *config_opt = nullptr,
              *set_opt = nullptr, *out_opt = nullptr, *lcm_opt = nullptr,
              *keep_opt = nullptr;
};

// every flag of `superl train` on cmd, bound to f
void add_train_flags(CLI::App* cmd, TrainFlags& f);

// the options of a parsed command line (sinks and stop are the caller's). A new run: defaults
// < algorithm defaults < --config file < --set < explicit flags. --resume RUN: the run's own
// config.toml, --episodes is the new total; --config, --set, --scene and --out are refused, and
// so are a --task, --algo or --seed other than the run's. Throws UsageError.
TrainOptions train_options(const TrainFlags& f);

// SIGINT and SIGTERM set the returned flag to the signal's number (training then finishes its
// episode, writes a checkpoint and returns); a second one of the same kind ends the process
// at once. Idempotent.
const std::atomic<int>* stop_on_signals();

// across the ranks of an `mpirun` train (core/cluster.h): how the run's policies travel (a
// checkpoint's policy section, rebuilt on the receiving rank with the run's settings), and a
// rank > 0's whole part: the run's task and scene loaded as rank 0 loads them, its evaluations
// served on --threads threads until rank 0 ends them; returns the exit status
PolicyCodec train_policy_codec(const TrainOptions& opt);
int serve_train_evaluations(const TrainOptions& opt);

}  // namespace superl
