// the state of a training run between episodes (counters, the success window, the exploration
// stream) and its encoding as the "TRAN" section of a checkpoint, with the population
// strategy's, the task's and the learner's own state; what a resumed run checks of its config
#pragma once
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "core/rng.h"
#include "core/serial.h"
#include "evo/strategy.h"
#include "rl/learner.h"
#include "run/algorithms.h"
#include "run/checkpoint.h"
#include "sim/rollout.h"
#include "sim/task.h"

namespace superl {

// the version of the numbers superl computes: raised by every change that moves a run's numbers
// on purpose (CHANGES.md), together with the golden values of tests/test_golden.cc. A
// checkpoint records it, and a run does not resume across a change of it
constexpr uint32_t kNumericsVersion = 3;

constexpr int kSuccessWindow = 100;  // episodes of the success rate (the paper's curves)

// success rate over the last `window` episodes, as a sum plus a count
class SuccessWindow {
 public:
  explicit SuccessWindow(int window) : window_(window) {}
  void push(bool s) {
    q_.push_back(s);
    sum_ += s;
    if (static_cast<int>(q_.size()) > window_) {
      sum_ -= q_.front();
      q_.pop_front();
    }
  }
  double rate() const { return q_.empty() ? 0.0 : static_cast<double>(sum_) / q_.size(); }
  int size() const { return static_cast<int>(q_.size()); }
  void save(Writer& w) const {
    std::vector<uint8_t> v(q_.begin(), q_.end());  // oldest first
    w.i32(window_);
    w.u64(v.size());
    for (uint8_t b : v) w.u8(b);
  }
  void load(Reader& r) {
    if (r.i32("success window length") != window_) r.fail("success window of another length");
    const uint64_t n = r.u64("success window size");
    if (n > static_cast<uint64_t>(window_)) r.fail("success window holds too many episodes");
    q_.clear();
    sum_ = 0;
    for (uint64_t i = 0; i < n; ++i) push(r.flag("success window"));
  }

 private:
  int window_;
  std::deque<bool> q_;
  int sum_ = 0;
};

// the mean return over the last `window` episodes: the values kept, the mean summed afresh
// each time (a running sum would depend on the whole history, a resumed one on its start)
class ReturnWindow {
 public:
  explicit ReturnWindow(int window) : window_(window) {}
  void push(double r) {
    q_.push_back(r);
    if (static_cast<int>(q_.size()) > window_) q_.pop_front();
  }
  double mean() const {
    double s = 0.0;
    for (double r : q_) s += r;
    return q_.empty() ? 0.0 : s / static_cast<double>(q_.size());
  }
  int size() const { return static_cast<int>(q_.size()); }
  void save(Writer& w) const {
    w.i32(window_);
    w.u64(q_.size());
    for (double r : q_) w.f64(r);  // oldest first
  }
  void load(Reader& r) {
    if (r.i32("return window length") != window_) r.fail("return window of another length");
    const uint64_t n = r.u64("return window size");
    if (n > static_cast<uint64_t>(window_)) r.fail("return window holds too many episodes");
    q_.clear();
    for (uint64_t i = 0; i < n; ++i) push(r.f64("return window"));
  }

 private:
  int window_;
  std::deque<double> q_;
};

// a training environment between two lockstep steps: the episode it plays, if any (the
// learner's environments step together, so when one episode ends the others are in theirs)
struct EnvProgress {
  bool running = false;     // in an episode; else its next step begins one
  int64_t episode = 0;      // the running episode's key: its seed, the count of episodes begun
  EpisodeStats stats;       // the running episode so far
  std::vector<float> obs;   // (nobs) the observation the next act() reads
};

// the test episodes of a strategy's champion (PopulationStrategy::reports_champion), counted
// apart from the training episodes: what summary.json's "champion" reports
struct ChampionTests {
  long episodes = 0;
  SuccessWindow window{kSuccessWindow};
  ReturnWindow returns{kSuccessWindow};
  double best_full_window = 0.0;       // best success rate over full windows
  double best_full_return = -1e300;    // best mean return over full windows
  int episode_at_threshold = -1;       // the training episode whose generation's tests first
                                       // filled a window that reached the task's threshold
  long steps = 0;                      // their environment steps (format 8 on; a run resumed
                                       // from format 7 counts from 0)
};

// a policy the run may hand over as checkpoints/best.ckpt (RunSettings::best_every): the run's
// policy after `episode`, with its greedy score on the selection episodes
struct BestCandidate {
  int episode = 0;
  double fitness = 0.0;  // the task's rule (TaskInfo::fitness) summed over the episodes
  double reward = 0.0;   // their summed return: the tie-break
  PolicyCheckpoint policy;
};

// candidate a scores above b: higher fitness, then higher return, then the later episode
inline bool scores_above(const BestCandidate& a, const BestCandidate& b) {
  if (a.fitness != b.fitness) return a.fitness > b.fitness;
  if (a.reward != b.reward) return a.reward > b.reward;
  return a.episode > b.episode;
}

// everything of the training loop that decides what comes next; with the task's and the
// learner's state it is the "TRAN" section of a checkpoint
struct RunState {
  int episode = 0;               // training episodes done
  long env_steps = 0;
  int diverged = 0;
  double best_full_window = 0.0; // best success rate over full windows
  int episode_at_threshold = -1;
  SuccessWindow window{kSuccessWindow};
  ReturnWindow returns{kSuccessWindow};  // training episodes' returns, the same window
  double best_full_return = -1e300;      // best mean return over full windows
  long eval_steps = 0;                   // environment steps of the genetic evaluations of a
                                         // learner (a standalone strategy's are env_steps)
                                         // and of every champion's tests
  Rng action_rng;                // one exploration stream for the whole run
  int64_t begun = 0;             // training episodes begun (each one's key: its seed)
  std::vector<EnvProgress> envs; // the learner's environments (one for a standalone strategy)
  // the genetic layer's counters; the evaluator itself keeps nothing between generations
  // (every evaluation episode restarts its task and is keyed by generation, member, episode)
  int generation = 0, evaluations = 0, genetic_updates = 0;
  // rows of episodes.csv and genetic.csv written (one per episode, one per evaluation)
  long episode_rows = 0, genetic_rows = 0;
  ChampionTests champion;  // format 7 on
  // the best-scoring policies so far, best first (format 8 on: a run resumed from an older
  // checkpoint has none from before it)
  std::vector<BestCandidate> best;
};

// what a run's numbers depend on in its config: every key it reads but the episode target, as
// sorted "key = value" lines (free of comments and field order). A checkpoint keeps them, and a
// resumed run must have the same values
std::string run_config_values(const RunConfig& config);

// what a resumed run checks of the config it continues with (see encode_state)
struct ResumeCheck {
  uint32_t format = 0;        // the checkpoint's format version
  std::string values;         // run_config_values() of the config now
};

// the trainer section, format 3: task, algo, seed, the numerics version and the config values
// (run_config_values) the run depends on, then the counters; from format 5 on the return
// window, the best full window's mean return and the evaluation steps follow, from format 6
// on the episodes begun, from format 7 on the champion's tests, and from format 8 on their
// steps. Format 2 had a u64 hash of the config.toml text where the numerics version and the
// values now are; its numbers are version 1, which this superl does not resume. `tasks` are
// the environments' (st.envs), the first in section TASK; from format 6 on section ENVS holds
// every environment's progress and the other tasks' states (before it, a run had one
// environment, between episodes); from format 8 on section BEST holds the candidates for
// best.ckpt
std::string encode_state(const RunSettings& rs, const std::string& values, const RunState& st,
                         const PopulationStrategy* strategy, const std::vector<Task*>& tasks,
                         const Learner* learner);
// reads what encode_state wrote (or format 2's layout) into st, the strategy, the tasks (as
// many as st.envs, which it keeps) and the learner; throws superl::Error naming the
// checkpoint, the section and the field
void decode_state(const std::string& bytes, const std::string& path, const RunSettings& rs,
                  const ResumeCheck& check, int64_t header_episode, RunState& st,
                  PopulationStrategy* strategy, const std::vector<Task*>& tasks,
                  Learner* learner);

}  // namespace superl
