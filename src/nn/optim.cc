#include "nn/optim.h"

#include <algorithm>
#include <cmath>

#include "core/serial.h"

namespace superl {

void Adam::step(float* params, const float* grad) {
  if (schedule_) cfg_.lr = schedule_(t_);
  ++t_;
  const float b1 = static_cast<float>(cfg_.beta1), b2 = static_cast<float>(cfg_.beta2);
  // bias corrections folded into the step size: lr_t = lr * sqrt(1 - b2^t) / (1 - b1^t)
  const double c1 = 1.0 - std::pow(cfg_.beta1, static_cast<double>(t_));
  const double c2 = 1.0 - std::pow(cfg_.beta2, static_cast<double>(t_));
  const float lr_t = static_cast<float>(cfg_.lr * std::sqrt(c2) / c1);
  const float eps_t = static_cast<float>(cfg_.eps * std::sqrt(c2));
  const int n = size();
  for (int i = 0; i < n; ++i) {
    m_[i] = b1 * m_[i] + (1.0f - b1) * grad[i];
    v_[i] = b2 * v_[i] + (1.0f - b2) * grad[i] * grad[i];
    params[i] -= lr_t * m_[i] / (std::sqrt(v_[i]) + eps_t);
  }
}

void Adam::reset() {
  std::fill(m_.begin(), m_.end(), 0.0f);
  std::fill(v_.begin(), v_.end(), 0.0f);
  t_ = 0;
}

void Adam::save(Writer& w) const {
  w.floats(m_);
  w.floats(v_);
  w.i64(t_);
  w.f64(cfg_.lr);
}

void Adam::load(Reader& r) {
  r.floats(m_, "adam first moment");
  r.floats(v_, "adam second moment");
  t_ = r.i64("adam step count");
  cfg_.lr = r.f64("adam lr");
  if (t_ < 0) r.fail("adam step count " + std::to_string(t_) + " is negative");
}

void Sgd::save(Writer& w) const {
  w.floats(vel_);
  w.i64(t_);
  w.f64(lr_);
}

void Sgd::load(Reader& r) {
  r.floats(vel_, "sgd velocity");
  t_ = r.i64("sgd step count");
  lr_ = r.f64("sgd lr");
  if (t_ < 0) r.fail("sgd step count " + std::to_string(t_) + " is negative");
}

void Sgd::step(float* params, const float* grad) {
  if (schedule_) lr_ = schedule_(t_);
  ++t_;
  const float lr = static_cast<float>(lr_), mu = static_cast<float>(momentum_);
  const int n = static_cast<int>(vel_.size());
  for (int i = 0; i < n; ++i) {
    vel_[i] = mu * vel_[i] + grad[i];
    params[i] -= lr * vel_[i];
  }
}

void Sgd::reset() {
  std::fill(vel_.begin(), vel_.end(), 0.0f);
  t_ = 0;
}

}  // namespace superl
