// action distributions of stochastic policies: a diagonal Gaussian with a state-independent
// log-std (continuous PPO) and a categorical over softmax logits (discrete PPO). Densities,
// entropies and their derivatives in closed form; the learner writes its loss gradients with
// them. Sums are accumulated in double; all draws come from the caller's explicit Rng.
#pragma once
#include "core/rng.h"

namespace superl {

constexpr double kHalfLog2Pi = 0.91893853320467274178;  // 0.5 * log(2 pi)

// diagonal Gaussian N(mean, diag(exp(log_std)^2)) over n dimensions
// log p(x) = sum_i -0.5 * ((x_i - mean_i) / sigma_i)^2 - log_std_i - 0.5 * log(2 pi)
double gaussian_log_prob(const float* x, const float* mean, const float* log_std, int n);
// d log p(x) / d mean_i = (x_i - mean_i) / sigma_i^2                  -> dmean (n), if given
// d log p(x) / d log_std_i = ((x_i - mean_i) / sigma_i)^2 - 1        -> dlog_std (n), if given
void gaussian_log_prob_grad(const float* x, const float* mean, const float* log_std, int n,
                            float* dmean, float* dlog_std);
// H = sum_i log_std_i + 0.5 * log(2 pi e); d H / d log_std_i = 1
double gaussian_entropy(const float* log_std, int n);
// x (n) = mean + exp(log_std) * eps, eps ~ N(0, I) drawn from rng
void gaussian_sample(const float* mean, const float* log_std, int n, Rng& rng, float* x);

// categorical with p = softmax(logits)
// log_probs (n) = logits - logsumexp(logits); stable for any finite logits
void log_softmax(const float* logits, int n, float* log_probs);
// H = -sum_k p_k log p_k, from log-probabilities
double categorical_entropy(const float* log_probs, int n);
// d H / d logit_k = -p_k * (log p_k + H)                             -> dlogits (n)
void categorical_entropy_grad(const float* log_probs, int n, float* dlogits);
// d log p_a / d logit_k = [k == a] - p_k                              -> dlogits (n)
void categorical_log_prob_grad(const float* log_probs, int n, int a, float* dlogits);
// an index drawn with probability p_k (inverse CDF of one uniform from rng)
int categorical_sample(const float* log_probs, int n, Rng& rng);

// index of the largest value; the first one on ties
int argmax(const float* x, int n);

}  // namespace superl
