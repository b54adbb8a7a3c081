// observation normalisation and reward scaling, as the published PPO implementations on MuJoCo
// locomotion have them (CleanRL's ppo_continuous_action.py wraps the environment in gymnasium's
// NormalizeObservation, clip 10, NormalizeReward, clip 10; Stable-Baselines3's VecNormalize does
// the same). Here they are part of the learner and of its policy instead of the environment:
//
//   RunningMeanStd   running mean and variance of a stream, gymnasium's update (Chan et al.'s
//                    parallel combination of moments, for batches of one), initial mean 0,
//                    variance 1, count 1e-4
//   ObsNormalizer    the frozen transform a policy applies to its input,
//                    clip((x - mean) / sqrt(var + epsilon), -clip, clip)
//   RewardScaler     r / sqrt(var(G) + epsilon), clipped, where G is the discounted return
//                    accumulator G = gamma * G * (1 - terminated) + r (gymnasium's NormalizeReward)
//   NormalizedPolicy any policy with an ObsNormalizer in front of it: what eval, render, videos
//                    and the genetic evaluation run, so every member of a population sees the
//                    agent's statistics frozen at the generation's start (they are not genome)
//
// checkpoints keep the transform (run/checkpoint.h, section NORM) and the learner's running
// state (its TRAN section); `verify` folds the transform into the network's first layer.
#pragma once
#include <memory>
#include <vector>

#include "rl/learner.h"

namespace superl {

class Writer;
class Reader;

struct RunningMeanStd {
  std::vector<double> mean, var;  // (n)
  double count = 1e-4;            // gymnasium's initial count: the first sample dominates at once

  RunningMeanStd() = default;
  explicit RunningMeanStd(int n) : mean(n, 0.0), var(n, 1.0) {}
  int size() const { return static_cast<int>(mean.size()); }
  // one sample x (n): the moments of {previous samples, x}
  void update(const float* x);
  void update(double x);  // n = 1
  void save(Writer& w) const;
  void load(Reader& r, int n, const char* what);  // a stream of n, or fails naming `what`
};

struct ObsNormalizer {
  std::vector<double> mean, var;  // (n)
  double epsilon = 1e-8;          // inside the square root (gymnasium's)
  double clip = 10.0;             // normalised values are clipped to [-clip, clip]

  int size() const { return static_cast<int>(mean.size()); }
  // out (n) = clip((x - mean) / sqrt(var + epsilon), -clip, clip); out may be x
  void apply(const float* x, float* out) const;
  // per input i: out = clip(scale_i * x + shift_i); for folding into a linear layer
  double scale(int i) const;
  double shift(int i) const;
  // "" when the fields fit (sizes equal, variances >= 0, epsilon > 0, clip > 0, all finite),
  // else the reason
  std::string problem() const;
  bool operator==(const ObsNormalizer& o) const {
    return mean == o.mean && var == o.var && epsilon == o.epsilon && clip == o.clip;
  }
  bool operator!=(const ObsNormalizer& o) const { return !(*this == o); }
};

class RewardScaler {
 public:
  RewardScaler() = default;
  // one accumulator per environment (gymnasium's vector form keeps one per sub-environment),
  // one statistics stream over all of them
  RewardScaler(double gamma, double epsilon, double clip, int envs = 1)
      : gamma_(gamma), epsilon_(epsilon), clip_(clip), stats_(1), accumulated_(envs, 0.0) {}
  // the scaled reward of one step of environment env; `terminated` resets its accumulator
  // after this step's reward is added, as gymnasium does (its flag of the current step
  // multiplies the old accumulator)
  double scale(double reward, bool terminated, int env = 0);
  double std() const;  // sqrt(var(G) + epsilon), the divisor now
  void save(Writer& w) const;
  void load(Reader& r);

 private:
  double gamma_ = 0.99, epsilon_ = 1e-8, clip_ = 10.0;
  RunningMeanStd stats_;
  std::vector<double> accumulated_ = {0.0};  // G of each environment
};

class NormalizedPolicy final : public Policy {
 public:
  NormalizedPolicy(std::unique_ptr<Policy> inner, ObsNormalizer norm);
  int genome_size() const override { return inner_->genome_size(); }
  float* genome() override { return inner_->genome(); }
  const float* genome() const override { return inner_->genome(); }
  void act(const float* obs, int* index, float* values) override;
  void scores(const float* obs, float* out) override;
  std::unique_ptr<Policy> clone() const override;
  const Mlp* network() const override { return inner_->network(); }
  PolicyHead output_head() const override { return inner_->output_head(); }
  const ObsNormalizer* input_normalizer() const override { return &norm_; }
  ObsNormalizer* input_normalizer() override { return &norm_; }

 private:
  std::unique_ptr<Policy> inner_;
  ObsNormalizer norm_;
  std::vector<float> x_;  // (n) the normalised observation
};

}  // namespace superl
