#include "rl/normalizer.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/serial.h"

namespace superl {

// ---------------------------------------------------------------------------------------------
// running moments: a batch of one sample x combined with (mean, var, count) as gymnasium's
// RunningMeanStd.update_from_moments does with batch_mean = x, batch_var = 0, batch_count = 1

void RunningMeanStd::update(const float* x) {
  const double total = count + 1.0;
  for (int i = 0; i < size(); ++i) {
    const double delta = static_cast<double>(x[i]) - mean[i];
    mean[i] += delta / total;
    var[i] = (var[i] * count + delta * delta * count / total) / total;
  }
  count = total;
}

void RunningMeanStd::update(double x) {
  SUPERL_CHECK(size() == 1, "a scalar update of a vector stream");
  const double total = count + 1.0;
  const double delta = x - mean[0];
  mean[0] += delta / total;
  var[0] = (var[0] * count + delta * delta * count / total) / total;
  count = total;
}

void RunningMeanStd::save(Writer& w) const {
  w.i32(size());
  w.f64(count);
  w.doubles(mean.data(), mean.size());
  w.doubles(var.data(), var.size());
}

void RunningMeanStd::load(Reader& r, int n, const char* what) {
  const int have = r.i32(what);
  if (have != n)
    r.fail(std::string(what) + " of " + std::to_string(have) + " values, this learner keeps " +
           std::to_string(n));
  const double c = r.f64(what);
  std::vector<double> m(n), v(n);
  r.doubles(m.data(), m.size(), what);
  r.doubles(v.data(), v.size(), what);
  if (!(c > 0.0) || !std::isfinite(c)) r.fail(std::string(what) + ": count " + std::to_string(c));
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(m[i]) || !std::isfinite(v[i]) || v[i] < 0.0)
      r.fail(std::string(what) + ": value " + std::to_string(i) + " is not a finite mean and "
             "variance");
  count = c;
  mean = std::move(m);
  var = std::move(v);
}

// ---------------------------------------------------------------------------------------------
// the frozen transform

double ObsNormalizer::scale(int i) const { return 1.0 / std::sqrt(var[i] + epsilon); }
double ObsNormalizer::shift(int i) const { return -mean[i] * scale(i); }

void ObsNormalizer::apply(const float* x, float* out) const {
  for (int i = 0; i < size(); ++i) {
    const double z = (static_cast<double>(x[i]) - mean[i]) / std::sqrt(var[i] + epsilon);
    out[i] = static_cast<float>(std::clamp(z, -clip, clip));
  }
}

std::string ObsNormalizer::problem() const {
  if (mean.size() != var.size()) return "means and variances of different sizes";
  if (!(epsilon > 0.0) || !std::isfinite(epsilon)) return "epsilon is not positive";
  if (!(clip > 0.0) || std::isnan(clip)) return "clip is not positive";
  for (int i = 0; i < size(); ++i)
    if (!std::isfinite(mean[i]) || !std::isfinite(var[i]) || var[i] < 0.0)
      return "input " + std::to_string(i) + " has no finite mean and variance";
  return "";
}

// ---------------------------------------------------------------------------------------------
// reward scaling

double RewardScaler::scale(double reward, bool terminated, int env) {
  double& g = accumulated_.at(static_cast<size_t>(env));
  g = g * gamma_ * (terminated ? 0.0 : 1.0) + reward;
  stats_.update(g);
  return std::clamp(reward / std(), -clip_, clip_);
}

double RewardScaler::std() const { return std::sqrt(stats_.var[0] + epsilon_); }

void RewardScaler::save(Writer& w) const {
  stats_.save(w);
  for (double g : accumulated_) w.f64(g);
}

void RewardScaler::load(Reader& r) {
  stats_.load(r, 1, "reward scale statistics");
  std::vector<double> acc(accumulated_.size());
  for (double& g : acc) {
    g = r.f64("reward scale accumulator");
    if (!std::isfinite(g)) r.fail("reward scale accumulator is not finite");
  }
  accumulated_ = std::move(acc);
}

// ---------------------------------------------------------------------------------------------
// the policy behind its normaliser

NormalizedPolicy::NormalizedPolicy(std::unique_ptr<Policy> inner, ObsNormalizer norm)
    : inner_(std::move(inner)), norm_(std::move(norm)), x_(norm_.size(), 0.0f) {
  SUPERL_CHECK(inner_ && norm_.problem().empty(), "a normalised policy needs a policy and a "
               "well-formed normaliser");
}

void NormalizedPolicy::act(const float* obs, int* index, float* values) {
  norm_.apply(obs, x_.data());
  inner_->act(x_.data(), index, values);
}

void NormalizedPolicy::scores(const float* obs, float* out) {
  norm_.apply(obs, x_.data());
  inner_->scores(x_.data(), out);
}

std::unique_ptr<Policy> NormalizedPolicy::clone() const {
  return std::make_unique<NormalizedPolicy>(inner_->clone(), norm_);
}

}  // namespace superl
