#include "evo/genetic.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.h"
#include "core/timer.h"
#include "nn/mlp.h"

namespace superl {

void GeneticConfig::bind(Config& c) {
  c.add("genetic.every", &every, "GE: training episodes between genetic evaluations", 1, 1000000);
  c.add("genetic.population", &population, "N: mutated children per evaluation", 1, 1000);
  c.add("genetic.eval_episodes", &eval_episodes,
        "evaluation episodes per member, the same seeds for every member", 1, 10000);
  c.add("genetic.mut_v", &mut_v, "std dev of the noise added to a mutated weight", 0.0, 100.0);
  c.add("genetic.mut_p_low", &mut_p_low, "fraction of weights mutated while success < sr_mid",
        0.0, 1.0);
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
}

double GeneticConfig::mut_p(double success_rate) const {
  if (success_rate >= sr_high) return mut_p_high;
  if (success_rate >= sr_mid) return mut_p_mid;
  return mut_p_low;
}

GeneticRule GeneticConfig::genetic_rule() const {
  if (rule == "copy_agent_soft_target") return GeneticRule::kCopyAgentSoftTarget;
  if (rule == "soft_agent_copy_target") return GeneticRule::kSoftAgentCopyTarget;
  return GeneticRule::kSoftBoth;
}

void mutate(const float* parent, float* child, int n, double mut_p, double mut_v, Rng& rng) {
  std::copy(parent, parent + n, child);
  const int k = static_cast<int>(std::lround(mut_p * n));
  if (k <= 0) return;
  // partial Fisher-Yates: the first k entries of a random permutation are the mutated indices
  thread_local std::vector<int> order;
  order.resize(n);
  std::iota(order.begin(), order.end(), 0);
  for (int i = 0; i < k; ++i) {
    const int j = i + static_cast<int>(rng.below(static_cast<uint64_t>(n - i)));
    std::swap(order[i], order[j]);
    child[order[i]] += static_cast<float>(rng.normal(0.0, mut_v));
  }
}

struct GeneticEvaluator::Worker {
  std::unique_ptr<Task> task;
  std::unique_ptr<Policy> policy;
  std::vector<float> obs, next_obs, values;
};

GeneticEvaluator::GeneticEvaluator(const TaskSpec& spec, std::shared_ptr<const Scene> scene,
                                   const GeneticConfig& cfg, uint64_t seed, int threads)
    : spec_(spec), scene_(std::move(scene)), cfg_(cfg), seed_(seed), threads_(std::max(1, threads)) {
  for (int t = 0; t < threads_; ++t) {
    auto w = std::make_unique<Worker>();
    w->task = spec_.make(scene_);
    const TaskInfo& info = w->task->info();
    w->obs.resize(info.nobs);
    w->next_obs.resize(info.nobs);
    w->values.resize(std::max(1, info.discrete ? 1 : info.nact));
    workers_.push_back(std::move(w));
  }
}

GeneticEvaluator::~GeneticEvaluator() = default;

std::vector<MemberResult> GeneticEvaluator::evaluate(const Policy& prototype,
                                                     const std::vector<float>& genomes,
                                                     int nmembers, int nepisodes,
                                                     uint64_t episode_key, bool record) {
  const int nitems = nmembers * nepisodes;
  const int gsize = prototype.genome_size();
  SUPERL_CHECK(static_cast<int>(genomes.size()) == nmembers * gsize, "genome buffer size");
  for (auto& w : workers_)
    if (!w->policy) w->policy = prototype.clone();
  if (record) recorded_.resize(nitems);

  // one item = (member, episode); every item is independent: the task restarts, then the
  // episode seed (the same for every member) sets target, start and waves
  struct ItemResult {
    bool success = false;
    double reward = 0, dense = 0;
    long steps = 0;
    bool diverged = false;
  };
  std::vector<ItemResult> items(nitems);
#pragma omp parallel for num_threads(threads_) schedule(dynamic, 1)
  for (int item = 0; item < nitems; ++item) {
    Worker& w = *workers_[omp_get_thread_num()];
    const int member = item / nepisodes, episode = item % nepisodes;
    std::copy(genomes.begin() + static_cast<long>(member) * gsize,
              genomes.begin() + static_cast<long>(member + 1) * gsize, w.policy->genome());
    Task& task = *w.task;
    const TaskInfo& info = task.info();
    Rng episode_rng(seed_, Stream::kEvaluation, episode_key, episode);
    task.restart();
    task.reset(episode_rng);
    Recorded* rec = record ? &recorded_[item] : nullptr;
    if (rec) rec->clear();  // keeps capacity: later generations do not allocate
    ItemResult& r = items[item];
    task.observe(w.obs.data());
    for (;;) {
      int index = 0;
      w.policy->act(w.obs.data(), &index, w.values.data());
      Action a = info.discrete ? Action::discrete(index) : Action::continuous(w.values.data());
      const bool finite = action_finite(info.discrete, index, w.values.data(), info.nact);
      StepResult s;
      if (finite) {
        s = task.step(a);
      } else {
        s.terminal = Terminal::kDiverged;  // a NaN action never reaches the physics
      }
      task.observe(w.next_obs.data());
      r.reward += s.reward;
      r.dense += s.dense_reward;
      ++r.steps;
      if (rec && finite && s.terminal != Terminal::kDiverged) {
        rec->obs.insert(rec->obs.end(), w.obs.begin(), w.obs.end());
        rec->next_obs.insert(rec->next_obs.end(), w.next_obs.begin(), w.next_obs.end());
        if (!info.discrete) rec->values.insert(rec->values.end(), w.values.begin(), w.values.begin() + info.nact);
        rec->actions.push_back(index);
        rec->rewards.push_back(static_cast<float>(s.reward));
        rec->terminal.push_back(ends_mdp(s.terminal));
        rec->truncated.push_back(s.terminal == Terminal::kTimeout);
      }
      if (s.terminal != Terminal::kNone) {
        r.success = s.terminal == Terminal::kSuccess;
        r.diverged = s.terminal == Terminal::kDiverged;
        break;
      }
      std::swap(w.obs, w.next_obs);
    }
  }
  // combine in a fixed order
  std::vector<MemberResult> out(nmembers);
  for (int item = 0; item < nitems; ++item) {
    MemberResult& m = out[item / nepisodes];
    const ItemResult& r = items[item];
    m.fitness += r.success ? 1 : 0;
    m.reward += r.reward;
    m.dense_reward += r.dense;
    m.steps += r.steps;
    m.diverged += r.diverged ? 1 : 0;
  }
  return out;
}

GeneticOutcome GeneticEvaluator::run(Learner& learner, double success_rate, int generation) {
  Timer timer;
  GeneticOutcome out;
  out.generation = generation;
  out.mut_p = cfg_.mut_p(success_rate);
  const int n = learner.genome_size();
  const int nmembers = cfg_.population + 1;
  // members[0] = the agent, members[1..N] = children (Algorithm 2)
  std::vector<float> genomes(static_cast<size_t>(nmembers) * n);
  std::copy(learner.genome(), learner.genome() + n, genomes.begin());
  for (int c = 1; c < nmembers; ++c) {
    Rng rng(seed_, Stream::kMutation, generation, c);
    mutate(learner.genome(), genomes.data() + static_cast<size_t>(c) * n, n, out.mut_p, cfg_.mut_v,
           rng);
  }
  auto prototype = learner.make_policy();
  const bool want_experience = cfg_.share_experience && cfg_.trans_p > 0.0;
  out.members = evaluate(*prototype, genomes, nmembers, cfg_.eval_episodes, generation,
                         want_experience);

  // selection: the most targets; ties keep the agent; among children ties go to the higher
  // summed reward, then the lower index
  int best = 0;
  for (int c = 1; c < nmembers; ++c) {
    const MemberResult& m = out.members[c];
    const MemberResult& b = out.members[best];
    if (m.fitness > b.fitness || (best != 0 && m.fitness == b.fitness && m.reward > b.reward))
      best = c;
  }
  out.winner = best;
  if (best != 0) {
    const float* theta_best = genomes.data() + static_cast<size_t>(best) * n;
    if (all_finite(theta_best, n)) {
      learner.genetic_update(theta_best, cfg_.genetic_rule(), cfg_.tau);
      out.updated = true;
    }
    if (out.updated && want_experience) {
      // a random trans_p of the winner's transitions, drawn from a keyed stream
      Rng pick(seed_, Stream::kEvaluation, generation, 0xE1u);
      std::vector<Transition> batch;
      for (int e = 0; e < cfg_.eval_episodes; ++e) {
        const Recorded& rec = recorded_[static_cast<size_t>(best) * cfg_.eval_episodes + e];
        const int nobs = workers_[0]->task->info().nobs;
        const int nact = workers_[0]->task->info().nact;
        for (size_t t = 0; t < rec.actions.size(); ++t) {
          if (pick.uniform() >= cfg_.trans_p) continue;
          Transition tr;
          tr.obs = rec.obs.data() + t * nobs;
          tr.next_obs = rec.next_obs.data() + t * nobs;
          tr.action = rec.actions[t];
          tr.values = rec.values.empty() ? nullptr : rec.values.data() + t * nact;
          tr.reward = rec.rewards[t];
          tr.terminal = rec.terminal[t] != 0;
          tr.truncated = rec.truncated[t] != 0;
          batch.push_back(tr);
        }
      }
      if (learner.add_experience(batch)) out.transitions_shared = static_cast<int>(batch.size());
    }
  }
  out.wall_seconds = timer.seconds();
  return out;
}

}  // namespace superl
