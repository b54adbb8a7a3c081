// prioritized experience replay (Schaul et al. 2016, "proportional" variant) over a sum-tree,
// and the n-step accumulator that turns single environment steps into n-step transitions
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

// a ring buffer of transitions with proportional priorities
class PrioritizedReplay {
 public:
  PrioritizedReplay() = default;
  // capacity slots of observations of nobs floats; alpha: priority exponent; priority_eps: the
  // constant added to |td| so that no transition has zero probability
  PrioritizedReplay(int capacity, int nobs, double alpha, double priority_eps);

  int capacity() const { return capacity_; }
  int size() const { return size_; }
  int nobs() const { return nobs_; }

  // stores one (n-step) transition with the maximal priority, overwriting the oldest when full;
  // done: next_obs is terminal (no bootstrap); nsteps: the number of rewards summed in
  // `reward`, the bootstrap discount is gamma^nsteps. Returns the slot.
  int push(const float* obs, int action, float reward, const float* next_obs, bool done,
           int nsteps);

  // stratified proportional sample of `batch` slots (size() > 0): index (batch) gets the slots,
  // weight (batch) the normalised importance weights for exponent beta
  void sample(int batch, double beta, Rng& rng, int* index, float* weight) const;
  // raw priority of slot i becomes |td| + priority_eps
  void update_priority(int i, double td_abs);

  // the stored transition in slot i
  const float* obs(int i) const { return obs_.data() + static_cast<size_t>(i) * nobs_; }
  const float* next_obs(int i) const { return next_obs_.data() + static_cast<size_t>(i) * nobs_; }
  int action(int i) const { return action_[i]; }
  float reward(int i) const { return reward_[i]; }
  bool done(int i) const { return done_[i] != 0; }
  int nsteps(int i) const { return nsteps_[i]; }

  // p_i^alpha as stored in the tree, their sum, and the largest raw priority seen
  double priority(int i) const { return tree_.get(i); }
  double total_priority() const { return tree_.total(); }
  double max_priority() const { return max_priority_; }
  double alpha() const { return alpha_; }

  // every stored transition, its priority and the ring position (checkpoints); load() checks
  // the shape against this buffer's and the actions and n-step counts against nact, max_nsteps
  void save(Writer& w) const;
  void load(Reader& r, int nact, int max_nsteps);

 private:
  int capacity_ = 0, nobs_ = 0;
  int size_ = 0;  // slots filled
  int next_ = 0;  // slot the next push writes
  double alpha_ = 0.6, priority_eps_ = 1e-6;
  double max_priority_ = 1.0;  // largest raw priority |td| + eps so far (before ^alpha)
  SumTree tree_;                // leaves: p_i^alpha
  std::vector<float> obs_;       // (capacity, nobs) s_t
  std::vector<float> next_obs_;  // (capacity, nobs) s_{t+n}
  std::vector<int32_t> action_;  // (capacity) a_t
  std::vector<float> reward_;    // (capacity) sum_{k<n} gamma^k r_{t+k}
  std::vector<uint8_t> done_;    // (capacity) s_{t+n} is terminal
  std::vector<uint8_t> nsteps_;  // (capacity) n actually summed (< n_step near an episode end)
};

// turns the steps of one episode into n-step transitions:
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
