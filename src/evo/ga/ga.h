// the deep GA of Such et al. (2017), "Deep Neuroevolution: Genetic Algorithms Are a Competitive
// Alternative for Training Deep Neural Networks for Reinforcement Learning": a population
// strategy without a learner and without gradients.
//
// Generation 0 is N independently initialised networks. Every later generation is the elite of
// the one before, unmodified, and N-1 children, each a parent drawn uniformly from the previous
// generation's top T (truncation selection) plus sigma * N(0, I) on every weight. Every member
// runs the same seeded episodes (fitness as the task defines it: targets reached, or the
// return); the top C are then run again on more episodes and the best of them on those becomes
// the elite (Such et al. re-evaluate the top 10 on 30 episodes, so that a lucky episode does not
// make the elite). Such et al. keep a genome as its list of mutation seeds; here the parents
// are kept as floats, and a child travels as (parent, keyed mutation) like Supe-RL's children.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/config.h"
#include "evo/evaluator.h"
#include "evo/strategy.h"
#include "nn/mlp.h"

namespace superl {

struct GaConfig {
  // Such et al. use N = 1000, T = 20, sigma = 0.002 on Atari's 4M-weight networks, N = 12500,
  // T = 625, sigma = 0.00224 on Humanoid; the defaults here are a laptop's population for the
  // paper's small networks (a few thousand weights, where one sigma moves the outputs far more)
  int population = 50;         // N: members per generation, the elite included
  int truncation = 10;         // T: the top T are the parents of the next generation
  double sigma = 0.02;         // mutation: child = parent + sigma * N(0, I) on every weight
  int eval_episodes = 1;       // episodes per member and generation (Such et al.: 1)
  int elite_candidates = 3;    // C: the top C of a generation are run again (Such et al.: 10)
  int elite_episodes = 10;     // on this many more episodes (Such et al.: 30)
  int test_episodes = 5;       // the elite's test episodes, apart from the run's (what it reports)
  // the members' network: the paper's shapes, as PPO's actor (continuous: nobs-32-32-nact,
  // tanh) and the discrete nets (nobs-64-64-nact, ReLU, linear outputs)
  int continuous_hidden = 32;
  int discrete_hidden = 64;
  void bind(Config& c);
};

// a member's network: greedy by construction (no noise, no sampling). Discrete tasks take the
// argmax of the outputs, continuous ones the tanh outputs as the action
class GaPolicy final : public Policy {
 public:
  GaPolicy(Mlp net, bool discrete);
  int genome_size() const override { return net_.nparams(); }
  float* genome() override { return net_.params(); }
  const float* genome() const override { return net_.params(); }
  void act(const float* obs, int* index, float* values) override;
  void scores(const float* obs, float* out) override { net_.forward(obs, out); }
  std::unique_ptr<Policy> clone() const override;
  const Mlp* network() const override { return &net_; }
  PolicyHead output_head() const override;

 private:
  Mlp net_;
  bool discrete_;
  std::vector<float> out_;  // (nact) scores scratch
};

// the members' network on a task with the config's widths: member `member` of generation 0,
// its weights initialised from Rng(seed, kInit, 2, member) (member 0 is a run's initial policy)
Mlp ga_network(const GaConfig& cfg, const TaskInfo& info, uint64_t seed, int member);

// member indices by fitness, best first; ties go to the lower index (so the elite, member 0,
// keeps its place against an equal child, and the order never depends on sorting details)
std::vector<int> ga_ranking(const std::vector<MemberResult>& members);

class Ga : public PopulationStrategy {
 public:
  Ga(const TaskSpec& spec, std::shared_ptr<const Scene> scene, const GaConfig& cfg,
     uint64_t seed, int threads);
  // genetic.csv: generation, sigma, best_fitness, mean_fitness, elite, elite_fitness,
  // test_fitness (the elite's test episodes: Such et al. report the elite), eval_wall_s
  std::vector<std::string> columns() const override;
  bool due(int, long, long) const override { return true; }
  bool reports_champion() const override { return true; }
  // learner: unused (null); the report's episodes are every episode the generation played
  GenerationReport generation(Learner* learner, const GenerationContext& context) override;
  std::unique_ptr<Policy> policy() const override;
  // the parents of the next generation and the elite
  void save_state(Writer& w) const override;
  void load_state(Reader& r) override;

  // the top T of the last generation, best first (empty before generation 0)
  const std::vector<std::vector<float>>& parents() const { return parents_; }
  // the last generation's members, in their order ([0]: the elite before it, from generation 1)
  const std::vector<std::vector<float>>& members() const { return members_; }
  const std::vector<float>& elite() const { return elite_; }

 private:
  GaConfig cfg_;
  uint64_t seed_;
  PopulationEvaluator evaluator_;
  std::unique_ptr<GaPolicy> prototype_;
  std::vector<std::vector<float>> parents_;  // (T) genomes, best first
  std::vector<float> elite_;                 // the best member so far (the run's policy)
  std::vector<std::vector<float>> members_;  // (N) of the last generation, for tests
};

class GaSettings : public StrategySettings {
 public:
  GaConfig values;
  std::unique_ptr<StrategySettings> clone() const override {
    return std::make_unique<GaSettings>(*this);
  }
  void bind(Config& c) override { values.bind(c); }
  void validate() const override;
  std::unique_ptr<PopulationStrategy> make(const TaskSpec& spec,
                                           std::shared_ptr<const Scene> scene, uint64_t seed,
                                           int threads) const override {
    return std::make_unique<Ga>(spec, std::move(scene), values, seed, threads);
  }
  bool standalone() const override { return true; }
  void validate(const TaskInfo& info) const override;
  PolicyHead head(const TaskInfo& info) const override;
  void apply_head(const PolicyHead& recorded, const TaskInfo& info) override;
  void apply_hidden(const std::vector<int>& sizes, const std::vector<Activation>& acts,
                    const TaskInfo& info) override;
  std::unique_ptr<Policy> make_policy(const TaskInfo& info, uint64_t seed) const override;
};

}  // namespace superl
