#include "evo/supe_rl/supe_rl.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.h"
#include "core/timer.h"
#include "nn/mlp.h"

namespace superl {

void GeneticConfig::bind(Config& c) {
  c.add("genetic.every", &every, "GE: training episodes between genetic evaluations", 1, 1000000);
  c.add("genetic.every_steps", &every_steps,
        "or training steps between them (0: by episodes); the evaluation follows the episode that "
        "passes each multiple", 0, 1000000000);
  c.add("genetic.population", &population, "N: mutated children per evaluation", 1, 1000);
  c.add("genetic.eval_episodes", &eval_episodes,
        "evaluation episodes per member, the same seeds for every member", 1, 10000);
  c.add("genetic.mut_v", &mut_v, "std dev of the noise added to a mutated weight", 0.0, 100.0);
  c.add("genetic.mut_p_low", &mut_p_low,
        "fraction of weights mutated while success < sr_mid (without success: the return's "
        "progress to the task's threshold)", 0.0, 1.0);
  c.add("genetic.mut_p_mid", &mut_p_mid, "fraction mutated while sr_mid <= success < sr_high",
        0.0, 1.0);
  c.add("genetic.mut_p_high", &mut_p_high, "fraction mutated once success >= sr_high", 0.0, 1.0);
  c.add("genetic.sr_mid", &sr_mid, "success rate where mut_p drops from low to mid", 0.0, 1.0);
  c.add("genetic.sr_high", &sr_high, "success rate where mut_p drops from mid to high", 0.0, 1.0);
  c.add("genetic.tau", &tau, "tau': theta = tau'*theta + (1-tau')*theta_best", 0.0, 1.0);
  c.add("genetic.rule", &rule, "how the agent moves towards the best child",
        {"soft_both", "copy_agent_soft_target", "soft_agent_copy_target"});
  c.add("genetic.share_experience", &share_experience,
        "value-based: push a fraction of the winner's evaluation transitions into replay");
  c.add("genetic.trans_p", &trans_p, "fraction of the winner's evaluation transitions pushed", 0.0,
        1.0);
  c.add("genetic.early_exit", &early_exit,
        "a child stops its episodes once it can no longer beat the agent (same results)");
}

double GeneticConfig::mut_p(double success_rate) const {
  if (success_rate >= sr_high) return mut_p_high;
  if (success_rate >= sr_mid) return mut_p_mid;
  return mut_p_low;
}

void SupeRlSettings::validate() const {
  if (!(values.sr_mid <= values.sr_high))
    throw UsageError("genetic.sr_mid (" + std::to_string(values.sr_mid) +
                     ") must not exceed genetic.sr_high (" + std::to_string(values.sr_high) + ")");
}

GeneticRule GeneticConfig::genetic_rule() const {
  if (rule == "copy_agent_soft_target") return GeneticRule::kCopyAgentSoftTarget;
  if (rule == "soft_agent_copy_target") return GeneticRule::kSoftAgentCopyTarget;
  return GeneticRule::kSoftBoth;
}

SupeRl::SupeRl(const TaskSpec& spec, std::shared_ptr<const Scene> scene,
                                   const GeneticConfig& cfg, uint64_t seed, int threads)
    : cfg_(cfg), seed_(seed), evaluator_(spec, std::move(scene), threads) {}

std::vector<MemberResult> SupeRl::evaluate(const Policy& prototype,
                                                     const std::vector<float>& genomes,
                                                     int nmembers, int nepisodes,
                                                     uint64_t episode_key, bool record) {
  const int gsize = prototype.genome_size();
  SUPERL_CHECK(static_cast<int>(genomes.size()) == nmembers * gsize, "genome buffer size");
  std::vector<Member> members;
  for (int m = 0; m < nmembers; ++m)
    members.push_back(Member::explicit_genome(
        std::vector<float>(genomes.begin() + static_cast<long>(m) * gsize,
                           genomes.begin() + static_cast<long>(m + 1) * gsize)));
  return evaluator_.evaluate(prototype, {}, members, {seed_, episode_key, nepisodes}, record)
      .members;
}

std::vector<std::string> SupeRl::columns() const {
  return {"generation", "mut_p",  "agent_fitness",      "best_fitness", "winner",
          "updated",    "cumulative_updates", "transitions_shared", "eval_wall_s"};
}

GenerationReport SupeRl::generation(Learner* learner, const GenerationContext& context) {
  SUPERL_CHECK(learner != nullptr, "Supe-RL without a learner");
  return report(step(*learner, context.success_rate, context.generation), context.updates_so_far);
}

GenerationReport SupeRl::report(const SupeRlOutcome& o, int updates_so_far) {
  GenerationReport r;
  r.members = o.members;
  r.updated = o.updated;
  r.wall_seconds = o.wall_seconds;
  r.episodes_skipped = o.episodes_skipped;
  // the best member's fitness (a return may be negative: the maximum over members, not over 0).
  // A child an early exit stopped counts the targets of the episodes it ran, at most the
  // agent's: the maximum is the same as with every episode run
  double best = o.members.empty() ? 0.0 : o.members[0].fitness;
  for (const MemberResult& m : o.members) best = std::max(best, m.fitness);
  using F = MetricValue::Format;
  r.row = {{"generation", static_cast<double>(o.generation), F::kInteger},
           {"mut_p", o.mut_p, F::kFixed3},
           {"agent_fitness", o.members.empty() ? 0.0 : o.members[0].fitness, F::kFitness},
           {"best_fitness", best, F::kFitness},
           {"winner", static_cast<double>(o.winner), F::kInteger},
           {"updated", o.updated ? 1.0 : 0.0, F::kInteger},
           {"cumulative_updates", static_cast<double>(updates_so_far + o.updated),
            F::kInteger},
           {"transitions_shared", static_cast<double>(o.transitions_shared), F::kInteger},
           {"eval_wall_s", o.wall_seconds, F::kFixed3}};
  return r;
}

SupeRlOutcome SupeRl::step(Learner& learner, double success_rate, int generation) {
  Timer timer;
  SupeRlOutcome out;
  out.generation = generation;
  out.mut_p = cfg_.mut_p(success_rate);
  const int n = learner.genome_size();
  const int nmembers = cfg_.population + 1;
  // members[0] = the agent, members[1..N] = children of it (Algorithm 2)
  std::vector<Member> members;
  members.push_back(Member::explicit_genome(std::vector<float>(learner.genome(), learner.genome() + n)));
  for (int c = 1; c < nmembers; ++c)
    members.push_back(Member::mutated(
        0, Mutation{seed_, static_cast<uint64_t>(generation), static_cast<uint64_t>(c), out.mut_p,
                    cfg_.mut_v}));
  auto prototype = learner.make_policy();
  const bool want_experience = cfg_.share_experience && cfg_.trans_p > 0.0;
  const EpisodeSet set{seed_, static_cast<uint64_t>(generation), cfg_.eval_episodes};
  // the agent (member 0) first: with early_exit a child stops once it cannot beat it
  const Evaluation ev = evaluator_.evaluate(*prototype, {learner.genome()}, members, set,
                                            want_experience, EarlyExit{cfg_.early_exit, 0});
  out.members = ev.members;
  out.episodes_skipped = ev.skipped;

  // selection: the highest fitness (the task's rule: targets reached, or the summed return);
  // ties keep the agent; among children ties go to the higher summed reward, then the lower
  // index
  int best = 0;
  for (int c = 1; c < nmembers; ++c) {
    const MemberResult& m = out.members[c];
    const MemberResult& b = out.members[best];
    if (m.fitness > b.fitness || (best != 0 && m.fitness == b.fitness && m.reward > b.reward))
      best = c;
  }
  out.winner = best;
  if (best != 0) {
    const float* theta_best = evaluator_.genome(best);
    if (all_finite(theta_best, n)) {
      learner.genetic_update(theta_best, cfg_.genetic_rule(), cfg_.tau);
      out.updated = true;
    }
    if (out.updated && want_experience) {
      // a random trans_p of the winner's transitions, drawn from a keyed stream
      Rng pick(seed_, Stream::kEvaluation, generation, 0xE1u);
      std::vector<Transition> batch;
      for (int e = 0; e < cfg_.eval_episodes; ++e)
        for (const Transition& t : evaluator_.transitions(best, e))
          if (pick.uniform() < cfg_.trans_p) batch.push_back(t);
      if (learner.add_experience(batch)) out.transitions_shared = static_cast<int>(batch.size());
    }
  }
  out.wall_seconds = timer.seconds();
  return out;
}

}  // namespace superl
