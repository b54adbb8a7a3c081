// optimizers over flat buffers: params (n), grad (n), and their own moment buffers (n each)
#pragma once
#include <cstdint>
#include <functional>
#include <vector>

namespace superl {

class Writer;
class Reader;

// a learning-rate schedule: lr as a function of the update count (starting at 0)
using LrSchedule = std::function<double(int64_t step)>;

struct AdamConfig {
  double lr = 1e-3;      // step size
  double beta1 = 0.9;    // first-moment decay
  double beta2 = 0.999;  // second-moment decay
  double eps = 1e-8;     // denominator guard
};

class Adam {
 public:
  Adam() = default;
  Adam(int n, AdamConfig cfg) : cfg_(cfg), m_(n, 0.0f), v_(n, 0.0f) {}
  // params -= lr * mhat / (sqrt(vhat) + eps)
  void step(float* params, const float* grad);
  void set_lr(double lr) { cfg_.lr = lr; }
  double lr() const { return cfg_.lr; }
  void set_schedule(LrSchedule s) { schedule_ = std::move(s); }
  // forget the moments and the step count (after the weights jump, e.g. a genetic copy)
  void reset();
  int64_t steps() const { return t_; }
  int size() const { return static_cast<int>(m_.size()); }
  // state for checkpoints: moments, step count and the current lr (the schedule itself is
  // code, set again by the owner)
  void save(Writer& w) const;
  void load(Reader& r);
  std::vector<float>& first_moment() { return m_; }
  std::vector<float>& second_moment() { return v_; }
  int64_t& step_count() { return t_; }

 private:
  AdamConfig cfg_;
  std::vector<float> m_, v_;
  int64_t t_ = 0;
  LrSchedule schedule_;
};

class Sgd {
 public:
  Sgd() = default;
  Sgd(int n, double lr, double momentum = 0.0) : lr_(lr), momentum_(momentum), vel_(n, 0.0f) {}
  // vel = momentum * vel + grad; params -= lr * vel
  void step(float* params, const float* grad);
  void set_lr(double lr) { lr_ = lr; }
  double lr() const { return lr_; }
  void set_schedule(LrSchedule s) { schedule_ = std::move(s); }
  void reset();
  int64_t steps() const { return t_; }
  // velocity, step count and the current lr, for checkpoints
  void save(Writer& w) const;
  void load(Reader& r);
  std::vector<float>& velocity() { return vel_; }
  int64_t& step_count() { return t_; }

 private:
  double lr_ = 1e-2, momentum_ = 0.0;
  std::vector<float> vel_;
  int64_t t_ = 0;
  LrSchedule schedule_;
};

}  // namespace superl
