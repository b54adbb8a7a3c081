#include "rl/replay.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "core/error.h"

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

// ---------------------------------------------------------------------------------------------
// prioritized replay

PrioritizedReplay::PrioritizedReplay(int capacity, int nobs, double alpha, double priority_eps)
    : capacity_(capacity), nobs_(nobs), alpha_(alpha), priority_eps_(priority_eps),
      tree_(capacity) {
  SUPERL_CHECK(capacity > 0 && nobs > 0, "replay shape");
  SUPERL_CHECK(priority_eps > 0.0, "replay priority eps must be positive");
  obs_.assign(static_cast<size_t>(capacity) * nobs, 0.0f);
  next_obs_.assign(static_cast<size_t>(capacity) * nobs, 0.0f);
  action_.assign(capacity, 0);
  reward_.assign(capacity, 0.0f);
  done_.assign(capacity, 0);
  nsteps_.assign(capacity, 0);
}

int PrioritizedReplay::push(const float* obs, int action, float reward, const float* next_obs,
                            bool done, int nsteps) {
  SUPERL_CHECK(nsteps >= 1 && nsteps <= 255, "replay nsteps out of range");
  const int i = next_;
  std::memcpy(obs_.data() + static_cast<size_t>(i) * nobs_, obs, sizeof(float) * nobs_);
  std::memcpy(next_obs_.data() + static_cast<size_t>(i) * nobs_, next_obs, sizeof(float) * nobs_);
  action_[i] = action;
  reward_[i] = reward;
  done_[i] = done ? 1 : 0;
  nsteps_[i] = static_cast<uint8_t>(nsteps);
  tree_.set(i, std::pow(max_priority_, alpha_));
  next_ = (next_ + 1) % capacity_;
  size_ = std::min(size_ + 1, capacity_);
  return i;
}

void PrioritizedReplay::sample(int batch, double beta, Rng& rng, int* index, float* weight) const {
  SUPERL_CHECK(size_ > 0 && batch > 0, "sampling an empty replay");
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

void PrioritizedReplay::update_priority(int i, double td_abs) {
  SUPERL_CHECK(i >= 0 && i < size_, "replay priority update out of range");
  const double p = std::abs(td_abs) + priority_eps_;
  max_priority_ = std::max(max_priority_, p);
  tree_.set(i, std::pow(p, alpha_));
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

void NStepAccumulator::flush(bool terminal, PrioritizedReplay& replay) {
  while (count_ > 0) emit_oldest(terminal, replay);
  head_ = 0;
}

}  // namespace superl
