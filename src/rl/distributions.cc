#include "rl/distributions.h"

#include <cmath>

namespace superl {

double gaussian_log_prob(const float* x, const float* mean, const float* log_std, int n) {
  double s = 0.0;
  for (int i = 0; i < n; ++i) {
    const double z = (static_cast<double>(x[i]) - mean[i]) * std::exp(-static_cast<double>(log_std[i]));
    s += -0.5 * z * z - log_std[i] - kHalfLog2Pi;
  }
  return s;
}

void gaussian_log_prob_grad(const float* x, const float* mean, const float* log_std, int n,
                            float* dmean, float* dlog_std) {
  for (int i = 0; i < n; ++i) {
    const double inv_sigma = std::exp(-static_cast<double>(log_std[i]));
    const double z = (static_cast<double>(x[i]) - mean[i]) * inv_sigma;
    if (dmean) dmean[i] = static_cast<float>(z * inv_sigma);
    if (dlog_std) dlog_std[i] = static_cast<float>(z * z - 1.0);
  }
}

double gaussian_entropy(const float* log_std, int n) {
  // 0.5 * log(2 pi e) = 0.5 * log(2 pi) + 0.5
  double s = 0.0;
  for (int i = 0; i < n; ++i) s += log_std[i] + kHalfLog2Pi + 0.5;
  return s;
}

void gaussian_sample(const float* mean, const float* log_std, int n, Rng& rng, float* x) {
  for (int i = 0; i < n; ++i)
    x[i] = static_cast<float>(mean[i] + std::exp(static_cast<double>(log_std[i])) * rng.normal());
}

void log_softmax(const float* logits, int n, float* log_probs) {
  double max = logits[0];
  for (int k = 1; k < n; ++k) max = logits[k] > max ? logits[k] : max;
  double sum = 0.0;
  for (int k = 0; k < n; ++k) sum += std::exp(logits[k] - max);
  const double lse = max + std::log(sum);
  for (int k = 0; k < n; ++k) log_probs[k] = static_cast<float>(logits[k] - lse);
}

double categorical_entropy(const float* log_probs, int n) {
  double h = 0.0;
  for (int k = 0; k < n; ++k) h -= std::exp(static_cast<double>(log_probs[k])) * log_probs[k];
  return h;
}

void categorical_entropy_grad(const float* log_probs, int n, float* dlogits) {
  const double h = categorical_entropy(log_probs, n);
  for (int k = 0; k < n; ++k)
    dlogits[k] = static_cast<float>(-std::exp(static_cast<double>(log_probs[k])) * (log_probs[k] + h));
}

void categorical_log_prob_grad(const float* log_probs, int n, int a, float* dlogits) {
  for (int k = 0; k < n; ++k)
    dlogits[k] = static_cast<float>((k == a ? 1.0 : 0.0) - std::exp(static_cast<double>(log_probs[k])));
}

int categorical_sample(const float* log_probs, int n, Rng& rng) {
  const double u = rng.uniform();
  double cumulative = 0.0;
  for (int k = 0; k < n; ++k) {
    cumulative += std::exp(static_cast<double>(log_probs[k]));
    if (u < cumulative) return k;
  }
  // rounding left the total a hair below 1: the last action with non-zero probability
  for (int k = n - 1; k > 0; --k)
    if (std::exp(static_cast<double>(log_probs[k])) > 0.0) return k;
  return 0;
}

int argmax(const float* x, int n) {
  int best = 0;
  for (int k = 1; k < n; ++k)
    if (x[k] > x[best]) best = k;
  return best;
}

}  // namespace superl
