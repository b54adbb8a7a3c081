// `superl train`: one run, read top to bottom in train()
#pragma once
#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "run/algorithms.h"
#include "run/metrics.h"
#include "run/run_folder.h"
#include "run/run_state.h"

namespace superl {

// the videos a run makes while it trains (io/video.h renders them; the trainer knows no
// renderer). Each is a greedy copy of the agent on a task of its own, so training goes on
// exactly as without videos
class EpisodeVideos {
 public:
  virtual ~EpisodeVideos() = default;
  // before the run folder exists: throws UsageError for options the scene cannot take, Error
  // for a missing tool
  virtual void check(const Scene& scene) const = 0;
  // one episode of `policy` as an MP4 at `path`; throws superl::Error when rendering fails
  virtual void render(const TaskSpec& spec, std::shared_ptr<const Scene> scene, Policy& policy,
                      uint64_t seed, const std::string& path, const std::string& label) = 0;
};

struct TrainOptions {
  RunConfig config;             // resolved hyper-parameters (and task, algo, seed, episodes)
  std::string config_text;      // the resolved config.toml
  // the compiled scene of config.run.scene when the caller has it (the CLI compiled it to read
  // the task's sizes), so that a run compiles its scene once; null: train() loads it
  std::shared_ptr<const Scene> scene;
  std::string out = "runs";     // parent folder of run folders
  // resume: continue this run folder from its newest checkpoint, with the hyper-parameters of
  // its config.toml (config, config_text and out are then not used), truncating its CSVs back
  // to the checkpoint and appending; the result is the same as one uninterrupted run
  std::string resume;
  int episodes = 0;             // with resume: the new total of episodes; 0: the run's own
  long steps = 0;               // with resume: the new total of training steps; 0: the run's own
  int checkpoint_every = 100;   // full-state checkpoints/epNNNNNN.ckpt every K episodes; 0: none
  // periodic checkpoints kept, the newest (0: all); -1: the learner's default
  // (LearnerSpec::kept_checkpoints: 3, or 1 where each holds a replay buffer of up to 1M steps)
  int keep_checkpoints = -1;
  // polled after every episode: once non-zero (a signal number), the run writes a checkpoint
  // and returns with TrainResult::interrupted set
  const std::atomic<int>* stop = nullptr;
  int threads = 0;              // genetic evaluation threads; 0: all cores
  bool quiet = false;           // no progress lines
  std::vector<MetricsSink*> sinks;  // extra sinks (LCM); CSVs are always written
  int video_every = 0;          // every K training episodes: videos/episode_K.mp4; 0: none
  EpisodeVideos* videos = nullptr;  // who renders them (io/video.h); needed when video_every > 0
};

// where a run's time went, in seconds of this process (from its start, or from the resume):
// the parts add up to `wall` with `other` (CSV and LCM rows, progress, set-up)
struct TimeAccount {
  double wall = 0.0;
  double cpu = 0.0;           // the process's CPU time, all threads (beside wall: the machine's
                              // speed varies between runs)
  double env = 0.0;           // training episodes: physics, sensing, acting (greedy or not)
  double acting = 0.0;        //   of which the learner's act(): its networks' forward passes
  double physics = 0.0;       //   of which the environments' steps: physics and sensing (in
                              //   parallel with several environments: the wall time of all)
  double learner = 0.0;       // the learner's observe() and end_episode(): storing, updates;
                              //   and the gradient steps inside generations (ERL's, PDERL's
                              //   learner on the population's steps, CEM-TD3's)
  double genetic = 0.0;       // the population strategy's generations, but those steps
  double checkpoints = 0.0;
  double videos = 0.0;
  double selection = 0.0;     // the greedy scorings for best.ckpt (RunSettings::best_every)
  double other() const {
    return wall - env - learner - genetic - checkpoints - videos - selection;
  }
};

struct TrainResult {
  std::string folder;
  double final_success_rate = 0.0;
  double best_success_rate = 0.0;
  long env_steps = 0;              // training steps
  long eval_env_steps = 0;         // steps of a learner's genetic evaluations, beside them
  double final_return = 0.0;       // mean return of the last 100 training episodes
  double best_return = 0.0;        // best such mean over full windows (or the last one)
  double wall_seconds = 0.0;
  int genetic_updates = 0;
  int evaluations = 0;
  int episodes = 0;
  int diverged = 0;
  // first episode whose window of 100 reached the task's threshold: the success rate's, or on
  // a task without success the mean return's (TaskSpec::return_threshold)
  int episode_at_threshold = -1;
  double wall_at_threshold = -1.0;
  // a strategy that reports a champion (ERL, PDERL, CEM-TD3, the GA): its test episodes' figures over
  // the last 100 of them, and the first training episode after which they reached the threshold
  bool champion = false;
  long champion_episodes = 0;
  long champion_steps = 0;         // their environment steps (in eval_env_steps)
  double champion_success_rate = 0.0, champion_best_success_rate = 0.0;
  double champion_return = 0.0, champion_best_return = 0.0;
  int champion_episode_at_threshold = -1;
  double champion_wall_at_threshold = -1.0;
  // checkpoints/best.ckpt (RunSettings::best_every; kept false when it is 0 or the run was
  // stopped): the training episodes after which its policy was taken, the candidates scored
  // while training, and on the held-out episodes (rescore_episodes; 0 when the final policy
  // was the only candidate, so nothing was chosen) its figures and the final policy's
  struct Best {
    bool kept = false;
    int episode = 0;
    int candidates = 0;
    int rescore_episodes = 0;
    double success_rate = 0.0, mean_return = 0.0;
    double final_success_rate = 0.0, final_return = 0.0;
  } best;
  int start_episode = 0;           // episodes done before this call (resume), else 0
  int interrupted = 0;             // the stop value that ended the run early, else 0
  TimeAccount time;                // this process's part of the run
  long eval_episodes_skipped = 0;  // evaluation episodes an exact early exit skipped (this
                                   // process's part of the run)
  std::string checkpoint;          // the last checkpoint written, relative to the folder
};

TrainResult train(const TrainOptions& opt);

// the key of `superl eval`'s episode set (evaluate_policy, with its --seed), apart from every
// training generation's (keyed by generation)
constexpr uint64_t kEvalKey = 1ull << 40;
// the episode sets of best.ckpt (RunSettings::best_every), with the run's seed: the selection
// set every scoring plays, and the held-out set of the final choice; keyed apart from every
// generation's evaluation, the champions' tests (kChampionTestKey + g) and kEvalKey
constexpr uint64_t kBestSelectionKey = 1ull << 42;
constexpr uint64_t kBestRescoreKey = kBestSelectionKey + 1;

// `superl eval`: the greedy policy on a fixed seeded set of episodes (paper Table 1)
struct EvalResult {
  int episodes = 0;
  double success_rate = 0.0;
  double mean_dense_reward = 0.0;
  double mean_reward = 0.0;
  double mean_steps = 0.0;
  double mean_sim_seconds = 0.0;
  int diverged = 0;
  std::vector<EpisodeStats> per_episode;  // (episodes) in the set's order
};
EvalResult evaluate_policy(const TaskSpec& spec, std::shared_ptr<const Scene> scene,
                           const Policy& policy, int episodes, uint64_t seed, int threads);

}  // namespace superl
