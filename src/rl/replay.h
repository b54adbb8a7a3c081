// experience replay: prioritized (Schaul et al. 2016, "proportional" variant) over a sum-tree
// or uniform (CleanRL's ReplayBuffer), with discrete or continuous actions, and the n-step
// accumulator that turns single environment steps into n-step transitions
// before they are stored.
//
// priorities: a transition with TD error td has raw priority p = |td| + eps; the tree stores
// p^alpha, so P(i) = p_i^alpha / sum_k p_k^alpha. New transitions get the largest raw priority
// seen so far (1 at the start), so that each is replayed at least about once.
// sampling: stratified, the total mass is cut into `batch` equal segments and one uniform draw
// is made in each, from the caller's Rng.
// importance weights: w_i = (N * P(i))^-beta / max_k w_k, the max taken over the whole buffer
// (as in OpenAI baselines, not over the batch), i.e. w_i = (p_i^alpha / min_k p_k^alpha)^-beta.
#pragma once
#include <cstdint>
#include <vector>

#include "core/rng.h"

namespace superl {

class Writer;
class Reader;

// a complete binary tree over `capacity` leaves: every inner node holds the sum and the minimum
// of its children. set() is O(log n), find() is a prefix-sum search, total() and min() O(1).
class SumTree {
 public:
  SumTree() = default;
  explicit SumTree(int capacity);

  int capacity() const { return capacity_; }
  // leaf i = value (value >= 0)
  void set(int i, double value);
  double get(int i) const { return sum_[leaves_ + i]; }
  double total() const { return sum_[1]; }
  // the smallest current value of the leaves set so far (unset leaves count as +inf)
  double min() const { return min_[1]; }
  // the leaf i with prefix(i) <= u < prefix(i) + leaf(i), prefix(i) = sum of the leaves before
  // i. Requires total() > 0; never returns a zero leaf, even for u >= total() (rounding).
  int find(double u) const;
  // leaves [0, n) = values, the rest unset; every inner node recomputed from its children, so
  // the tree equals one built by set() calls with the same leaves (checkpoints)
  void assign(const double* values, int n);

 private:
  int capacity_ = 0;
  int leaves_ = 0;           // a power of two >= capacity; leaf i is node leaves_ + i
  std::vector<double> sum_;  // (2 * leaves_) node 1 is the root; node k has children 2k, 2k+1
  std::vector<double> min_;  // (2 * leaves_)
};

// how a replay buffer draws its minibatches
enum class ReplaySampling : uint8_t {
  kPrioritized = 0,  // proportional to p^alpha, stratified, importance weights (Rainbow)
  kUniform = 1,      // independent uniform slots with replacement, weights 1 (TD3, DDPG, SAC)
};

// what a replay buffer stores and how it samples
struct ReplayConfig {
  int capacity = 0;     // slots: transitions kept before the oldest is overwritten
  int nobs = 0;         // floats per observation
  int action_size = 0;  // 0: discrete, one int32 action index per slot; n > 0: continuous,
                        // n floats per slot (the executed action, every component in [-1, 1])
  ReplaySampling sampling = ReplaySampling::kUniform;
  double alpha = 0.6;          // prioritized only: P(i) = p_i^alpha / sum_k p_k^alpha
  double priority_eps = 1e-6;  // prioritized only: p = |td| + eps, so no slot has probability 0
};

// a ring buffer of (n-step) transitions (s, a, R, s', done, n), with discrete or continuous
// actions, sampled by proportional priorities or uniformly.
//
// uniform sampling follows CleanRL's ReplayBuffer: `batch` independent slots, each uniform over
// the filled ones (with replacement), from the caller's Rng; every importance weight is 1.
// A uniform buffer keeps no priorities: update_priority() and the priority accessors are refused
// by an internal check (calling them is a wiring bug in the learner, not a no-op to hide).
//
// bytes per transition, on disk (a checkpoint writes only the filled slots) and in memory (the
// constructor allocates every slot of the capacity at once):
//   obs + next_obs 8 * nobs, action 4 * nact (continuous) or 4 (discrete), reward 4, done 1,
//   n-step count 1; prioritized adds a double priority (8) on disk and the sum-tree in memory
//   (two doubles per node, 2 * 2^ceil(log2 capacity) nodes: 32-64 bytes per slot).
//   continuous uniform = 8 * nobs + 4 * nact + 6:
//     Hopper  (nobs 11, nact 3):   106 bytes -> 1M transitions 106 MB (101 MiB)
//     Ant v5  (nobs 27, nact 8):   254 bytes -> 1M transitions 254 MB (contact forces off)
//     Ant v5  (nobs 105, nact 8):  878 bytes -> 1M transitions 878 MB (gymnasium's default,
//                                  include_cfrc_ext_in_observation=True)
//     Ant v4  (nobs 111, nact 8):  926 bytes -> 1M transitions 926 MB
//   discrete prioritized = 8 * nobs + 18 on disk (indoor, nobs 21: 186 bytes, 30000 slots 5.6 MB)
//   plus a fixed header of under 100 bytes (shape, ring position, the arrays' element counts).
class ReplayBuffer {
 public:
  ReplayBuffer() = default;
  explicit ReplayBuffer(const ReplayConfig& cfg);
  // Rainbow's buffer: discrete actions, prioritized with exponent alpha and |td| + priority_eps
  ReplayBuffer(int capacity, int nobs, double alpha, double priority_eps);

  int capacity() const { return capacity_; }
  int size() const { return size_; }
  int nobs() const { return nobs_; }
  bool discrete() const { return action_size_ == 0; }
  int action_size() const { return action_size_; }  // 0 for discrete
  bool prioritized() const { return sampling_ == ReplaySampling::kPrioritized; }
  ReplaySampling sampling() const { return sampling_; }

  // stores one (n-step) transition, overwriting the oldest when full (prioritized: with the
  // maximal priority); done: next_obs is terminal (no bootstrap); nsteps: the number of rewards
  // summed in `reward`, the bootstrap discount is gamma^nsteps. Returns the slot.
  // discrete buffers take an action index, continuous ones action_size floats in [-1, 1].
  int push(const float* obs, int action, float reward, const float* next_obs, bool done,
           int nsteps);
  int push(const float* obs, const float* action, float reward, const float* next_obs, bool done,
           int nsteps);

  // `batch` slots (size() > 0) into index (batch) and importance weights into weight (batch).
  // prioritized: stratified proportional draws, weights normalised for exponent beta;
  // uniform: rng.below(size()) per slot, weights 1, beta unused
  void sample(int batch, double beta, Rng& rng, int* index, float* weight) const;
  // prioritized only: raw priority of slot i becomes |td| + priority_eps
  void update_priority(int i, double td_abs);

  // the stored transition in slot i
  const float* obs(int i) const { return obs_.data() + static_cast<size_t>(i) * nobs_; }
  const float* next_obs(int i) const { return next_obs_.data() + static_cast<size_t>(i) * nobs_; }
  int action(int i) const { return action_[i]; }  // discrete only
  // continuous only: the action_size floats of slot i
  const float* action_vector(int i) const {
    return action_vector_.data() + static_cast<size_t>(i) * action_size_;
  }
  float reward(int i) const { return reward_[i]; }
  bool done(int i) const { return done_[i] != 0; }
  int nsteps(int i) const { return nsteps_[i]; }

  // prioritized only: p_i^alpha as stored in the tree, their sum, the largest raw priority seen
  double priority(int i) const;
  double total_priority() const;
  double max_priority() const;
  double alpha() const { return alpha_; }

  // every stored transition, its priority and the ring position (checkpoints); load() checks
  // the shape against this buffer's, the actions against nact (discrete; continuous: finite
  // and in [-1, 1]) and the n-step counts against max_nsteps. Layout:
  //   i32 capacity, i32 nobs,
  //   [all but discrete prioritized: i32 action_size, u8 sampling],
  //   i32 size, i32 next, [prioritized: f64 max_priority],
  //   obs (size * nobs floats), next_obs (size * nobs floats),
  //   actions (discrete: size ints; continuous: size * action_size floats),
  //   rewards (size floats), done (size bytes), n-step counts (size bytes),
  //   [prioritized: p^alpha (size doubles)]
  // Rainbow's discrete prioritized buffer writes no action size or sampling byte: its layout
  // is the one of checkpoint formats 2 and 3, which must keep loading.
  void save(Writer& w) const;
  void load(Reader& r, int nact, int max_nsteps);

 private:
  // the common part of both push() overloads, after the action is stored in slot next_
  int finish_push(const float* obs, float reward, const float* next_obs, bool done, int nsteps);

  int capacity_ = 0, nobs_ = 0;
  int action_size_ = 0;  // 0: discrete
  ReplaySampling sampling_ = ReplaySampling::kPrioritized;
  int size_ = 0;  // slots filled
  int next_ = 0;  // slot the next push writes
  double alpha_ = 0.6, priority_eps_ = 1e-6;
  double max_priority_ = 1.0;  // prioritized: largest raw priority |td| + eps so far (before ^alpha)
  SumTree tree_;                // prioritized: leaves p_i^alpha; uniform: empty
  std::vector<float> obs_;            // (capacity, nobs) s_t
  std::vector<float> next_obs_;       // (capacity, nobs) s_{t+n}
  std::vector<int32_t> action_;       // (capacity) a_t, discrete; empty when continuous
  std::vector<float> action_vector_;  // (capacity, action_size) a_t, continuous; empty when discrete
  std::vector<float> reward_;         // (capacity) sum_{k<n} gamma^k r_{t+k}
  std::vector<uint8_t> done_;         // (capacity) s_{t+n} is terminal
  std::vector<uint8_t> nsteps_;       // (capacity) n actually summed (< n_step near an episode end)
};

// Rainbow's name for its buffer (discrete, prioritized)
using PrioritizedReplay = ReplayBuffer;

// turns the steps of one episode into n-step transitions (discrete actions only):
//   (s_t, a_t, sum_{k<n} gamma^k r_{t+k}, s_{t+n}, done, n)
// A step that ends the episode (terminal or truncated) flushes every pending step with the
// rewards up to the end and the last next state: terminal ones with done (no bootstrap),
// truncated ones bootstrapping from the last state after gamma^k, k = the rewards summed.
// n = 1 passes every step straight through.
class NStepAccumulator {
 public:
  NStepAccumulator() = default;
  NStepAccumulator(int n, double gamma, int nobs);

  int n() const { return n_; }
  int pending() const { return count_; }
  // one environment step; completed transitions go into replay
  void add(const float* obs, int action, float reward, const float* next_obs, bool terminal,
           bool truncated, PrioritizedReplay& replay);
  // emits every pending step (bootstrapping from the last next state unless terminal)
  void flush(bool terminal, PrioritizedReplay& replay);
  // the pending steps, oldest first (checkpoints)
  void save(Writer& w) const;
  void load(Reader& r, int nact);

 private:
  // emits the oldest pending step with the rewards of the `count_` pending steps
  void emit_oldest(bool terminal, PrioritizedReplay& replay);

  int n_ = 1, nobs_ = 0;
  double gamma_ = 0.99;
  int head_ = 0;   // ring index of the oldest pending step
  int count_ = 0;  // pending steps
  std::vector<float> obs_;        // (n, nobs) ring of s_t
  std::vector<int32_t> action_;   // (n) ring of a_t
  std::vector<float> reward_;     // (n) ring of r_t
  std::vector<float> next_obs_;   // (nobs) the latest s_{t+1}
};

}  // namespace superl
