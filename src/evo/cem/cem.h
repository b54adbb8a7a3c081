// CEM-TD3, the CEM-RL of Pourchot and Sigaud (2019), "CEM-RL: Combining evolutionary and
// gradient-based methods for policy search", as their es_grad.py runs it: a diagonal Gaussian
// over the actor's parameters (the cross-entropy method), half of whose samples first take TD3
// gradient steps through a critic that every sample's steps train.
//
// one generation (a standalone strategy: every environment step of the run is a member's):
//   1. ask: population samples of N(mu, diag(cov)), antithetic (mu + e sqrt(cov), then
//      mu - e sqrt(cov)) when the population is even
//   2. once the run has passed start_steps, the first n_grad samples (the "+e" half) each become
//      TD3's actor with a fresh Adam: S / n_grad critic steps, then S actor steps (-mean Q1),
//      S the environment steps of the previous generation; the sample is the trained actor
//   3. every sample runs eval_episodes greedy episodes; their steps go into TD3's replay
//   4. tell: the top K = population / 2 by return, weights w_i = log((K+1)/i) / sum_j
//      log((K+1)/j); damp = damp_tau damp + (1 - damp_tau) damp_limit (before it is used);
//      mu = sum w_i x_i; cov = (1/K) sum w_i (x_i - mu_old)^2 + damp (the code's extra 1/K)
// the run's policy is mu, and what the run reports (summary.json's "champion", genetic.csv's
// test_fitness): mu's test episodes after each tell, in no replay, as CEM-RL tests mu.
//
// differences from the published code, by design: the networks are this project's TD3 shapes
// (nobs-H-H-nact ReLU with a tanh output, critics over [s, a], 256-256 by default; CEM-RL has
// 400-300 tanh and leaky ReLU), and the critic's target action comes from the target actor,
// which during the critic steps equals the sample (CEM-RL passes the current actor: the same
// network at that point)
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/config.h"
#include "evo/evaluator.h"
#include "evo/strategy.h"
#include "rl/td3/td3.h"

namespace superl {

struct CemConfig {
  int population = 10;         // samples per generation (CEM-RL: 10)
  int n_grad = 5;              // samples that take gradient steps first (CEM-RL: 5)
  double sigma_init = 1e-3;    // the initial variance of every parameter (a variance: std 0.032)
  double damp = 1e-3;          // the noise added to the variance after every update ...
  double damp_limit = 1e-5;    // ... decaying towards this
  double damp_tau = 0.95;      //   by damp = damp_tau damp + (1 - damp_tau) damp_limit
  bool antithetic = true;      // mirrored samples when the population is even
  int eval_episodes = 1;       // episodes per sample and generation
  int start_steps = 10000;     // no gradient steps before the run has taken this many steps
  int test_episodes = 5;       // mu's test episodes per generation, in no replay (CEM-RL: 10
                               // every 10000 steps)
  // TD3 (CEM-RL's settings where they differ from CleanRL's: lr 1e-3, batch 100)
  int hidden = 256;            // width of the actor's and critics' two ReLU layers
  double learning_rate = 1e-3; // Adam step size of the actor and the critics
  int batch_size = 100;        // transitions per gradient step
  int buffer_size = 1000000;   // replay slots
  double gamma = 0.99;         // discount factor
  double tau = 0.005;          // Polyak rate of the target networks
  double policy_noise = 0.2;   // target smoothing noise std ...
  double noise_clip = 0.5;     //   clipped to +-noise_clip
  void bind(Config& c);
  void validate() const;  // UsageError naming the keys
  Td3Config td3() const;  // the TD3 settings these make
};

// the log-rank weights of the top k, best first: log((k+1)/i) / sum_j log((k+1)/j)
std::vector<double> cem_weights(int k);

class Cem : public PopulationStrategy {
 public:
  Cem(const TaskSpec& spec, std::shared_ptr<const Scene> scene, const CemConfig& cfg,
      uint64_t seed, int threads);
  // genetic.csv: generation, best_fitness, mean_fitness, grad_fitness, damp, mean_sigma,
  // critic_updates, test_fitness (mu's test fitness per episode), eval_wall_s
  std::vector<std::string> columns() const override;
  bool due(int, long, long) const override { return true; }
  bool reports_champion() const override { return true; }
  GenerationReport generation(Learner* learner, const GenerationContext& context) override;
  std::unique_ptr<Policy> policy() const override;  // mu
  // mu, cov, damp, the step counts and TD3's whole state (its replay buffer)
  void save_state(Writer& w) const override;
  void load_state(Reader& r) override;

  // the samples of generation g around mu (before any gradient step)
  std::vector<std::vector<float>> ask(uint64_t generation) const;
  // the distribution's update from samples and their fitness
  void tell(const std::vector<std::vector<float>>& samples, const std::vector<double>& fitness);
  const std::vector<float>& mu() const { return mu_; }
  const std::vector<float>& cov() const { return cov_; }
  double damp() const { return damp_; }
  Td3Learner& td3() { return *td3_; }

 private:
  CemConfig cfg_;
  uint64_t seed_;
  PopulationEvaluator evaluator_;
  std::unique_ptr<Td3Learner> td3_;  // the critic, its replay, the gradient steps
  std::vector<float> mu_, cov_;      // (genome size) the distribution
  double damp_ = 0.0;
  long total_steps_ = 0;             // environment steps of every generation so far
  long last_steps_ = 0;              // ... of the last one (the next gradient phase's S)
};

class CemSettings : public StrategySettings {
 public:
  CemConfig values;
  std::unique_ptr<StrategySettings> clone() const override {
    return std::make_unique<CemSettings>(*this);
  }
  void bind(Config& c) override { values.bind(c); }
  void validate() const override { values.validate(); }
  std::unique_ptr<PopulationStrategy> make(const TaskSpec& spec,
                                           std::shared_ptr<const Scene> scene, uint64_t seed,
                                           int threads) const override {
    return std::make_unique<Cem>(spec, std::move(scene), values, seed, threads);
  }
  bool standalone() const override { return true; }
  void validate(const TaskInfo& info) const override;
  PolicyHead head(const TaskInfo& info) const override;
  void apply_head(const PolicyHead& recorded, const TaskInfo& info) override;
  void apply_hidden(const std::vector<int>& sizes, const std::vector<Activation>& acts,
                    const TaskInfo& info) override;
  std::unique_ptr<Policy> make_policy(const TaskInfo& info, uint64_t seed) const override;
  int kept_checkpoints() const override { return 1; }  // each holds TD3's replay buffer
};

}  // namespace superl
