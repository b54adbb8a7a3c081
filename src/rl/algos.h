// the algorithms (`--algo` values): a base learner, optionally wrapped by Supe-RL's genetic layer
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "core/config.h"
#include "evo/genetic.h"
#include "rl/learner.h"
#include "rl/ppo.h"
#include "rl/rainbow.h"

namespace superl {

struct AlgoSpec {
  std::string name;         // "sgrainbow"
  std::string base;         // "ppo" | "rainbow"
  bool genetic = false;     // wrapped by the genetic layer
  bool needs_discrete = false;
  std::string description;  // one line for `superl list`
};

const std::vector<AlgoSpec>& algo_specs();
const AlgoSpec& algo_spec(const std::string& name);  // throws UsageError listing valid names
std::string algo_names();

// every hyper-parameter of a run, bound to one Config (the resolved config.toml)
struct RunSettings {
  std::string task = "aquatic";  // task registry name
  std::string algo = "gppo";     // algorithm
  std::string scene;             // MJCF file; empty: the task's own scene
  int seed = 1;                  // the run's seed: every RNG stream is keyed by it
  int episodes = 0;              // training episodes; 0: the algorithm's default for the task
  int progress_every = 0;        // 0: progress by time; else every K episodes
};

struct RunConfig {
  RunSettings run;
  PpoConfig ppo;
  RainbowConfig rainbow;
  GeneticConfig genetic;
  // the defaults of an algorithm on a task (GRainbow's SGD, tau'=0.1, ...)
  void apply_algo_defaults(const AlgoSpec& algo, const TaskInfo& info);
  // the [run] keys and the sections run.algo reads (its learner's, and [genetic] for a genetic
  // algo); the other algorithms' sections are ignored by files and refused by --set
  void bind(Config& c);
  // the [run] keys alone, every algorithm's section ignored: to read run.algo from a file
  // before knowing which sections it has
  void bind_run(Config& c);
};

// the config sections of an algorithm, "run" first
std::vector<std::string> algo_sections(const AlgoSpec& algo);

// a config file (config.toml of a run folder, --config) read for the algo it names: its
// [run] table first, then the sections of that algo; sections of other algorithms, which
// config.toml files of earlier versions wrote for every run, are skipped. Throws UsageError.
RunConfig load_run_config_file(const std::string& path);

// default training episodes of an algorithm on a task: enough to reach the thresholds
int default_episodes(const std::string& task, const std::string& algo);

std::unique_ptr<Learner> make_learner(const AlgoSpec& algo, const TaskInfo& info,
                                      const RunConfig& cfg);

// every check the learner of `algo` makes of `cfg` on a task, before anything is written: a
// network wider than the MLP allows, crossed bounds, ... Throws UsageError naming the key.
void validate_run_config(const AlgoSpec& algo, const TaskInfo& info, const RunConfig& cfg);

}  // namespace superl
