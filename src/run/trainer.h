// `superl train`: one run, read top to bottom in train()
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "io/video.h"
#include "rl/algos.h"
#include "run/metrics.h"

namespace superl {

struct TrainOptions {
  RunConfig config;             // resolved hyper-parameters (and task, algo, seed, episodes)
  std::string config_text;      // the resolved config.toml
  std::string out = "runs";     // parent folder of run folders
  int threads = 0;              // genetic evaluation threads; 0: all cores
  bool quiet = false;           // no progress lines
  std::vector<MetricsSink*> sinks;  // extra sinks (LCM); CSVs are always written
  int video_every = 0;          // every K training episodes: videos/episode_K.mp4; 0: none
  VideoOptions video;           // size, fps, speed, camera of those videos
};

struct TrainResult {
  std::string folder;
  double final_success_rate = 0.0;
  double best_success_rate = 0.0;
  long env_steps = 0;
  double wall_seconds = 0.0;
  int genetic_updates = 0;
  int evaluations = 0;
  int episodes = 0;
  int diverged = 0;
  int episode_at_threshold = -1;   // first episode with success_rate >= threshold
  double wall_at_threshold = -1.0;
};

TrainResult train(const TrainOptions& opt);

// `superl eval`: the greedy policy on a fixed seeded set of episodes (paper Table 1)
struct EvalResult {
  int episodes = 0;
  double success_rate = 0.0;
  double mean_dense_reward = 0.0;
  double mean_reward = 0.0;
  double mean_steps = 0.0;
  double mean_sim_seconds = 0.0;
  int diverged = 0;
};
EvalResult evaluate_policy(const TaskSpec& spec, std::shared_ptr<const Scene> scene,
                           const Policy& policy, int episodes, uint64_t seed, int threads);

}  // namespace superl
