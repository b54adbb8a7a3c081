// what a training run reports, and the sinks that receive it (CSV files, LCM, ...)
#pragma once
#include <string>

#include "evo/strategy.h"
#include "rl/learner.h"

namespace superl {

struct RunInfo {
  std::string run_id;   // the run folder's name
  std::string folder;   // the run folder
  std::string task, algo;
  int seed = 0;
  int episodes = 0;     // planned
};

struct EpisodeRecord {
  int episode = 0;             // 1-based
  long env_steps = 0;          // cumulative control steps of training
  int steps = 0;               // control steps of this episode
  double reward = 0.0;         // summed training reward
  double dense_reward = 0.0;   // summed dense term
  bool success = false;
  std::string reason;          // success | collision | timeout | diverged
  double success_rate = 0.0;   // over the last 100 episodes
  double exploration = 0.0;    // epsilon or policy std
  double wall_s = 0.0;         // since the run started
  double steps_per_s = 0.0;    // env steps / wall_s
};

// one generation of the population strategy (genetic.csv, SUPERL_GENETIC)
struct GeneticRecord {
  std::string strategy;        // its registry name: supe_rl
  int episode = 0;             // the training episode it followed
  int generation = 0;          // 0-based
  int cumulative_updates = 0;  // generations so far that moved the learner, this one included
  int evaluations = 0;         // generations so far, this one included
  GenerationReport report;
};

class MetricsSink {
 public:
  virtual ~MetricsSink() = default;
  virtual void begin(const RunInfo& run) {}
  virtual void episode(const EpisodeRecord& e) = 0;
  virtual void genetic(const GeneticRecord& g) {}
  virtual void learner(int episode, long updates, const LearnerStats& s) {}
  virtual void end() {}
};

}  // namespace superl
