// Supe-RL's genetic layer (paper section 3, Algorithms 1-2), a population strategy over any
// Learner:
// every `every` episodes, N children are mutated from the agent's genome, the agent and the
// children run the same evaluation episodes in parallel (one thread, one mjData each, greedy
// actions), and if a child reaches more targets than the agent, the learner moves towards it.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/config.h"
#include "evo/evaluator.h"
#include "evo/strategy.h"
#include "rl/learner.h"
#include "sim/registry.h"

namespace superl {

struct GeneticConfig {
  int every = 10;              // GE: training episodes between genetic evaluations
  int every_steps = 0;         // or training steps between them (locomotion); 0: by episodes
  int population = 10;         // N: children per evaluation (paper appendix D)
  int eval_episodes = 10;      // evaluation episodes per member, the same for all (paper: 10-20)
  double mut_v = 0.1;          // mutation noise: each chosen weight += N(0, mut_v) (std dev)
  double mut_p_low = 0.75;     // fraction of weights mutated while success rate < sr_mid
  double mut_p_mid = 0.4;      // ... while sr_mid <= success rate < sr_high
  double mut_p_high = 0.1;     // ... once success rate >= sr_high
  double sr_mid = 0.3;         // success-rate threshold between mut_p_low and mut_p_mid
  double sr_high = 0.7;        // success-rate threshold between mut_p_mid and mut_p_high
  double tau = 0.3;            // tau': theta = tau'*theta + (1-tau')*theta_best
  std::string rule = "soft_both";  // soft_both | copy_agent_soft_target | soft_agent_copy_target
  bool share_experience = true;    // value-based: push the winner's evaluation transitions
  double trans_p = 0.1;        // fraction of the winner's evaluation transitions pushed
  // the agent runs its episodes first; a child stops once it can no longer beat it (exact:
  // the same winner, update and shared transitions; evo/evaluator.h EarlyExit)
  bool early_exit = true;
  void bind(Config& c);
  double mut_p(double success_rate) const;
  GeneticRule genetic_rule() const;
};

// what one Supe-RL generation did (its metrics row is made from it)
struct SupeRlOutcome {
  int generation = 0;
  double mut_p = 0.0;
  std::vector<MemberResult> members;  // [0] is the agent, [1..N] the children
  int winner = 0;                     // index into members; 0 when the agent keeps its place
  bool updated = false;               // the learner moved towards a member
  int transitions_shared = 0;         // transitions the learner took from the evaluation
  long episodes_skipped = 0;          // children's episodes the early exit skipped
  double wall_seconds = 0.0;
};

// Supe-RL's periodical genetic evaluation over the shared population evaluator: members are
// the agent (an explicit genome) and N children (the agent plus a keyed mutation each)
class SupeRl : public PopulationStrategy {
 public:
  SupeRl(const TaskSpec& spec, std::shared_ptr<const Scene> scene, const GeneticConfig& cfg,
         uint64_t seed, int threads);
  // genetic.csv: generation, mut_p, agent_fitness, best_fitness, winner, updated,
  // cumulative_updates, transitions_shared, eval_wall_s
  std::vector<std::string> columns() const override;
  // every `every` episodes, or each time the training steps pass a multiple of every_steps
  bool due(int episode, long steps_before, long steps_after) const override {
    if (cfg_.every_steps > 0)
      return steps_after / cfg_.every_steps > steps_before / cfg_.every_steps;
    return episode % cfg_.every == 0;
  }
  GenerationReport generation(Learner* learner, const GenerationContext& context) override;
  // the whole step: children, parallel evaluation, selection, genetic update of `learner`
  SupeRlOutcome step(Learner& learner, double success_rate, int generation);
  // the generation's report: its members and its row of columns()
  static GenerationReport report(const SupeRlOutcome& o, int updates_so_far);
  // Supe-RL keeps nothing between generations: every evaluation episode restarts its task and
  // is keyed by (generation, member, episode), and the children by (generation, child)
  void save_state(Writer& w) const override {}
  void load_state(Reader& r) override {}

  // nmembers explicit genomes (each genome_size floats, back to back) on the episode set
  // Rng(seed, kEvaluation, episode_key, e), e < nepisodes
  std::vector<MemberResult> evaluate(const Policy& prototype, const std::vector<float>& genomes,
                                     int nmembers, int nepisodes, uint64_t episode_key,
                                     bool record);
  int threads() const { return evaluator_.threads(); }

 private:
  GeneticConfig cfg_;
  uint64_t seed_;
  PopulationEvaluator evaluator_;
};

// its registry row's settings: GeneticConfig bound as [genetic]; experience is shared by
// default only with an off-policy learner (paper 3.1.2: PPO cannot learn from it)
class SupeRlSettings : public StrategySettings {
 public:
  GeneticConfig values;
  std::unique_ptr<StrategySettings> clone() const override {
    return std::make_unique<SupeRlSettings>(*this);
  }
  void bind(Config& c) override { values.bind(c); }
  void adapt_to(const LearnerSpec& learner) override {
    values.share_experience = learner.off_policy;
  }
  void validate() const override;
  std::unique_ptr<PopulationStrategy> make(const TaskSpec& spec,
                                           std::shared_ptr<const Scene> scene, uint64_t seed,
                                           int threads) const override {
    return std::make_unique<SupeRl>(spec, std::move(scene), values, seed, threads);
  }
};

}  // namespace superl
