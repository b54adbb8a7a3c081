#include "rl/replay.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "core/error.h"
#include "core/serial.h"

namespace superl {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}

// ---------------------------------------------------------------------------------------------
// sum-tree

SumTree::SumTree(int capacity) : capacity_(capacity) {
  SUPERL_CHECK(capacity > 0, "sum-tree capacity must be positive");
  leaves_ = 1;
  while (leaves_ < capacity) leaves_ *= 2;
  sum_.assign(2 * static_cast<size_t>(leaves_), 0.0);
  min_.assign(2 * static_cast<size_t>(leaves_), kInf);
}

void SumTree::set(int i, double value) {
  SUPERL_CHECK(i >= 0 && i < capacity_, "sum-tree leaf out of range");
  int k = leaves_ + i;
  sum_[k] = value;
  min_[k] = value;
  // parents are recomputed from their children (never incremented), so no rounding drift
  for (k /= 2; k >= 1; k /= 2) {
    sum_[k] = sum_[2 * k] + sum_[2 * k + 1];
    min_[k] = std::min(min_[2 * k], min_[2 * k + 1]);
  }
}

int SumTree::find(double u) const {
  int k = 1;
  while (k < leaves_) {
    const double left = sum_[2 * k];
    // go left when u falls in the left mass, or when the right side is empty: every step then
    // enters a child with positive mass, so the leaf reached is positive
    if (u < left || sum_[2 * k + 1] <= 0.0) {
      k = 2 * k;
    } else {
      u -= left;
      k = 2 * k + 1;
    }
  }
  return k - leaves_;
}

void SumTree::assign(const double* values, int n) {
  SUPERL_CHECK(n >= 0 && n <= capacity_, "sum-tree assign size");
  std::fill(sum_.begin(), sum_.end(), 0.0);
  std::fill(min_.begin(), min_.end(), kInf);
  for (int i = 0; i < n; ++i) sum_[leaves_ + i] = min_[leaves_ + i] = values[i];
  for (int k = leaves_ - 1; k >= 1; --k) {
    sum_[k] = sum_[2 * k] + sum_[2 * k + 1];
    min_[k] = std::min(min_[2 * k], min_[2 * k + 1]);
  }
}

// ---------------------------------------------------------------------------------------------
// replay buffer

ReplayBuffer::ReplayBuffer(const ReplayConfig& cfg)
    : capacity_(cfg.capacity), nobs_(cfg.nobs), action_size_(cfg.action_size),
      sampling_(cfg.sampling), alpha_(cfg.alpha), priority_eps_(cfg.priority_eps) {
  SUPERL_CHECK(cfg.capacity > 0 && cfg.nobs > 0 && cfg.action_size >= 0, "replay shape");
  SUPERL_CHECK(cfg.sampling == ReplaySampling::kPrioritized ||
                   cfg.sampling == ReplaySampling::kUniform,
               "replay sampling mode");
  if (prioritized()) {
    SUPERL_CHECK(cfg.priority_eps > 0.0, "replay priority eps must be positive");
    tree_ = SumTree(cfg.capacity);
  }
  obs_.assign(static_cast<size_t>(capacity_) * nobs_, 0.0f);
  next_obs_.assign(static_cast<size_t>(capacity_) * nobs_, 0.0f);
  if (discrete())
    action_.assign(capacity_, 0);
  else
    action_vector_.assign(static_cast<size_t>(capacity_) * action_size_, 0.0f);
  reward_.assign(capacity_, 0.0f);
  done_.assign(capacity_, 0);
  nsteps_.assign(capacity_, 0);
}

namespace {
ReplayConfig prioritized_discrete(int capacity, int nobs, double alpha, double priority_eps) {
  ReplayConfig cfg;
  cfg.capacity = capacity;
  cfg.nobs = nobs;
  cfg.action_size = 0;
  cfg.sampling = ReplaySampling::kPrioritized;
  cfg.alpha = alpha;
  cfg.priority_eps = priority_eps;
  return cfg;
}
}  // namespace

ReplayBuffer::ReplayBuffer(int capacity, int nobs, double alpha, double priority_eps)
    : ReplayBuffer(prioritized_discrete(capacity, nobs, alpha, priority_eps)) {}

int ReplayBuffer::push(const float* obs, int action, float reward, const float* next_obs,
                       bool done, int nsteps) {
  SUPERL_CHECK(discrete(), "an action index pushed into a continuous replay");
  action_[next_] = action;
  return finish_push(obs, reward, next_obs, done, nsteps);
}

int ReplayBuffer::push(const float* obs, const float* action, float reward, const float* next_obs,
                       bool done, int nsteps) {
  SUPERL_CHECK(!discrete(), "an action vector pushed into a discrete replay");
  // the executed action: a learner clips (or squashes) before the task sees it
  for (int k = 0; k < action_size_; ++k)
    SUPERL_CHECK(action[k] >= -1.0f && action[k] <= 1.0f, "replay action outside [-1, 1]");
  std::memcpy(action_vector_.data() + static_cast<size_t>(next_) * action_size_, action,
              sizeof(float) * action_size_);
  return finish_push(obs, reward, next_obs, done, nsteps);
}

int ReplayBuffer::finish_push(const float* obs, float reward, const float* next_obs, bool done,
                              int nsteps) {
  SUPERL_CHECK(nsteps >= 1 && nsteps <= 255, "replay nsteps out of range");
  const int i = next_;
  std::memcpy(obs_.data() + static_cast<size_t>(i) * nobs_, obs, sizeof(float) * nobs_);
  std::memcpy(next_obs_.data() + static_cast<size_t>(i) * nobs_, next_obs, sizeof(float) * nobs_);
  reward_[i] = reward;
  done_[i] = done ? 1 : 0;
  nsteps_[i] = static_cast<uint8_t>(nsteps);
  if (prioritized()) tree_.set(i, std::pow(max_priority_, alpha_));
  next_ = (next_ + 1) % capacity_;
  size_ = std::min(size_ + 1, capacity_);
  return i;
}

void ReplayBuffer::sample(int batch, double beta, Rng& rng, int* index, float* weight) const {
  SUPERL_CHECK(size_ > 0 && batch > 0, "sampling an empty replay");
  if (!prioritized()) {
    // independent uniform slots with replacement: one rng.below(size) per draw, in order
    for (int j = 0; j < batch; ++j) {
      index[j] = static_cast<int>(rng.below(static_cast<uint64_t>(size_)));
      weight[j] = 1.0f;
    }
    return;
  }
  const double total = tree_.total();
  const double segment = total / batch;
  // max_k w_k belongs to the smallest priority: w_i / w_max = (p_i^alpha / p_min^alpha)^-beta
  const double p_min = tree_.min();
  for (int j = 0; j < batch; ++j) {
    // one uniform draw inside segment j: u in [j, j+1) * total / batch
    const double u = (j + rng.uniform()) * segment;
    const int i = tree_.find(u);
    index[j] = i;
    weight[j] = static_cast<float>(std::pow(tree_.get(i) / p_min, -beta));
  }
}

void ReplayBuffer::update_priority(int i, double td_abs) {
  SUPERL_CHECK(prioritized(), "priority update on a uniform replay");
  SUPERL_CHECK(i >= 0 && i < size_, "replay priority update out of range");
  const double p = std::abs(td_abs) + priority_eps_;
  max_priority_ = std::max(max_priority_, p);
  tree_.set(i, std::pow(p, alpha_));
}

double ReplayBuffer::priority(int i) const {
  SUPERL_CHECK(prioritized(), "priority of a uniform replay");
  return tree_.get(i);
}

double ReplayBuffer::total_priority() const {
  SUPERL_CHECK(prioritized(), "priority of a uniform replay");
  return tree_.total();
}

double ReplayBuffer::max_priority() const {
  SUPERL_CHECK(prioritized(), "priority of a uniform replay");
  return max_priority_;
}

namespace {
// Rainbow's layout (checkpoint formats 2 and 3) has no action-size and sampling fields
bool legacy_layout(bool discrete, bool prioritized) { return discrete && prioritized; }

const char* sampling_name(int sampling) {
  return sampling == static_cast<int>(ReplaySampling::kPrioritized) ? "prioritized"
         : sampling == static_cast<int>(ReplaySampling::kUniform)   ? "uniform"
                                                                     : "unknown";
}
}  // namespace

void ReplayBuffer::save(Writer& w) const {
  const size_t rows = static_cast<size_t>(size_) * nobs_;
  w.i32(capacity_);
  w.i32(nobs_);
  if (!legacy_layout(discrete(), prioritized())) {
    w.i32(action_size_);
    w.u8(static_cast<uint8_t>(sampling_));
  }
  w.i32(size_);
  w.i32(next_);
  if (prioritized()) w.f64(max_priority_);
  w.floats(obs_.data(), rows);
  w.floats(next_obs_.data(), rows);
  if (discrete())
    w.ints(action_.data(), size_);
  else
    w.floats(action_vector_.data(), static_cast<size_t>(size_) * action_size_);
  w.floats(reward_.data(), size_);
  w.bytes(done_.data(), size_);
  w.bytes(nsteps_.data(), size_);
  if (prioritized()) {
    std::vector<double> leaves(size_);
    for (int i = 0; i < size_; ++i) leaves[i] = tree_.get(i);
    w.doubles(leaves.data(), leaves.size());
  }
}

void ReplayBuffer::load(Reader& r, int nact, int max_nsteps) {
  const int capacity = r.i32("replay capacity"), nobs = r.i32("replay observation size");
  if (capacity != capacity_ || nobs != nobs_)
    r.fail("replay of " + std::to_string(capacity) + " slots of " + std::to_string(nobs) +
           " observations, the run's config has " + std::to_string(capacity_) + " of " +
           std::to_string(nobs_));
  if (!legacy_layout(discrete(), prioritized())) {
    const int action_size = r.i32("replay action size");
    if (action_size != action_size_)
      r.fail("replay action size " + std::to_string(action_size) + ", the run's config has " +
             std::to_string(action_size_) + " (0: discrete)");
    const int sampling = r.u8("replay sampling");
    if (sampling != static_cast<int>(sampling_))
      r.fail(std::string("replay sampling is ") + sampling_name(sampling) + " (" +
             std::to_string(sampling) + "), the run's config has " +
             sampling_name(static_cast<int>(sampling_)));
  }
  const int size = r.i32("replay size"), next = r.i32("replay position");
  if (size < 0 || size > capacity_ || next < 0 || next >= capacity_ ||
      (size < capacity_ && next != size))
    r.fail("replay size " + std::to_string(size) + " and position " + std::to_string(next) +
           " do not fit its " + std::to_string(capacity_) + " slots");
  double max_priority = 1.0;
  if (prioritized()) {
    max_priority = r.f64("replay max priority");
    if (!(max_priority > 0.0) || !std::isfinite(max_priority))
      r.fail("replay max priority is not positive");
  }
  // read into the buffer's own arrays (a failed load leaves a buffer the caller discards)
  const size_t rows = static_cast<size_t>(size) * nobs_;
  r.floats(obs_.data(), rows, "replay observations");
  r.floats(next_obs_.data(), rows, "replay next observations");
  if (discrete())
    r.ints(action_.data(), size, "replay actions");
  else
    r.floats(action_vector_.data(), static_cast<size_t>(size) * action_size_, "replay actions");
  r.floats(reward_.data(), size, "replay rewards");
  r.bytes(done_.data(), size, "replay done flags");
  r.bytes(nsteps_.data(), size, "replay n-step counts");
  std::vector<double> leaves;
  if (prioritized()) {
    leaves.resize(size);
    r.doubles(leaves.data(), leaves.size(), "replay priorities");
  }
  // the message is built only on failure: a full buffer has a million slots
  const auto slot = [](int i) { return "replay slot " + std::to_string(i) + ": "; };
  for (int i = 0; i < size; ++i) {
    if (discrete()) {
      if (action_[i] < 0 || action_[i] >= nact)
        r.fail(slot(i) + "action " + std::to_string(action_[i]) + " outside [0, " +
               std::to_string(nact) + ")");
    } else {
      const float* a = action_vector(i);
      for (int k = 0; k < action_size_; ++k)
        // also refuses NaN: every comparison with it is false
        if (!(a[k] >= -1.0f && a[k] <= 1.0f))
          r.fail(slot(i) + "action component " + std::to_string(k) + " is " + std::to_string(a[k]) +
                 ", outside [-1, 1]");
    }
    if (done_[i] > 1) r.fail(slot(i) + "done flag " + std::to_string(done_[i]) + " is not 0 or 1");
    if (nsteps_[i] < 1 || nsteps_[i] > max_nsteps)
      r.fail(slot(i) + "n-step count " + std::to_string(nsteps_[i]) + " outside [1, " +
             std::to_string(max_nsteps) + "]");
    if (prioritized() && (!(leaves[i] > 0.0) || !std::isfinite(leaves[i])))
      r.fail(slot(i) + "priority is not positive and finite");
  }
  size_ = size;
  next_ = next;
  max_priority_ = max_priority;
  if (prioritized()) tree_.assign(leaves.data(), size);
}

// ---------------------------------------------------------------------------------------------
// n-step accumulator

NStepAccumulator::NStepAccumulator(int n, double gamma, int nobs)
    : n_(n), nobs_(nobs), gamma_(gamma) {
  SUPERL_CHECK(n >= 1 && n <= 255 && nobs > 0, "n-step accumulator shape");
  obs_.assign(static_cast<size_t>(n) * nobs, 0.0f);
  action_.assign(n, 0);
  reward_.assign(n, 0.0f);
  next_obs_.assign(nobs, 0.0f);
}

void NStepAccumulator::emit_oldest(bool terminal, PrioritizedReplay& replay) {
  // R = sum_{k < count} gamma^k r_{t+k}, summed in double in a fixed order
  double ret = 0.0, discount = 1.0;
  for (int k = 0; k < count_; ++k) {
    ret += discount * reward_[(head_ + k) % n_];
    discount *= gamma_;
  }
  replay.push(obs_.data() + static_cast<size_t>(head_) * nobs_, action_[head_],
              static_cast<float>(ret), next_obs_.data(), terminal, count_);
  head_ = (head_ + 1) % n_;
  --count_;
}

void NStepAccumulator::add(const float* obs, int action, float reward, const float* next_obs,
                           bool terminal, bool truncated, PrioritizedReplay& replay) {
  const int slot = (head_ + count_) % n_;
  std::memcpy(obs_.data() + static_cast<size_t>(slot) * nobs_, obs, sizeof(float) * nobs_);
  action_[slot] = action;
  reward_[slot] = reward;
  std::memcpy(next_obs_.data(), next_obs, sizeof(float) * nobs_);
  ++count_;
  // the oldest step now has its n rewards; a terminal step ends it with done
  if (count_ == n_) emit_oldest(terminal, replay);
  if (terminal || truncated) flush(terminal, replay);
}

void NStepAccumulator::save(Writer& w) const {
  // oldest first, so that the ring's position is not part of the state
  w.i32(count_);
  std::vector<float> obs(static_cast<size_t>(count_) * nobs_), reward(count_);
  std::vector<int32_t> action(count_);
  for (int k = 0; k < count_; ++k) {
    const int slot = (head_ + k) % n_;
    std::memcpy(obs.data() + static_cast<size_t>(k) * nobs_,
                obs_.data() + static_cast<size_t>(slot) * nobs_, sizeof(float) * nobs_);
    action[k] = action_[slot];
    reward[k] = reward_[slot];
  }
  w.floats(obs.data(), obs.size());
  w.ints(action.data(), action.size());
  w.floats(reward.data(), reward.size());
  w.floats(next_obs_);
}

void NStepAccumulator::load(Reader& r, int nact) {
  const int count = r.i32("n-step pending count");
  if (count < 0 || count >= n_)
    r.fail("n-step queue of " + std::to_string(count) + " steps, n_step is " + std::to_string(n_));
  r.floats(obs_.data(), static_cast<size_t>(count) * nobs_, "n-step observations");
  r.ints(action_.data(), count, "n-step actions");
  r.floats(reward_.data(), count, "n-step rewards");
  r.floats(next_obs_, "n-step next observation");
  for (int k = 0; k < count; ++k)
    if (action_[k] < 0 || action_[k] >= nact) r.fail("n-step action out of range");
  head_ = 0;
  count_ = count;
}

void NStepAccumulator::flush(bool terminal, PrioritizedReplay& replay) {
  while (count_ > 0) emit_oldest(terminal, replay);
  head_ = 0;
}

}  // namespace superl
