// Supe-RL's genetic layer (paper section 3, Algorithms 1-2), a wrapper over any Learner:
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
#include "rl/learner.h"
#include "sim/registry.h"

namespace superl {

struct GeneticConfig {
  int every = 10;              // GE: training episodes between genetic evaluations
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
  void bind(Config& c);
  double mut_p(double success_rate) const;
  GeneticRule genetic_rule() const;
};

struct GeneticOutcome {
  int generation = 0;
  double mut_p = 0.0;
  std::vector<MemberResult> members;  // (N+1): [0] is the agent, [1..N] the children
  int winner = 0;                     // index into members; 0 when the agent keeps its place
  bool updated = false;
  int transitions_shared = 0;
  double wall_seconds = 0.0;
};

// Supe-RL's periodical genetic evaluation over the shared population evaluator: members are
// the agent (an explicit genome) and N children (the agent plus a keyed mutation each)
class GeneticEvaluator {
 public:
  GeneticEvaluator(const TaskSpec& spec, std::shared_ptr<const Scene> scene,
                   const GeneticConfig& cfg, uint64_t seed, int threads);
  // the whole step: children, parallel evaluation, selection, genetic update of `learner`
  GeneticOutcome run(Learner& learner, double success_rate, int generation);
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

}  // namespace superl
