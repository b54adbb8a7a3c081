#include "evo/evaluator.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.h"

namespace superl {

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

Member Member::explicit_genome(std::vector<float> g) {
  Member m;
  m.genome = std::move(g);
  return m;
}

Member Member::mutated(int parent, const Mutation& mutation) {
  Member m;
  m.parent = parent;
  m.mutation = mutation;
  return m;
}

struct PopulationEvaluator::Worker {
  std::unique_ptr<Task> task;
  std::unique_ptr<Policy> policy;
  RolloutScratch scratch;
  explicit Worker(std::unique_ptr<Task> t) : task(std::move(t)), scratch(task->info()) {}
};

// the transitions of one (member, episode) item, flat
struct PopulationEvaluator::Recorded {
  std::vector<float> obs, next_obs, values;  // (steps, nobs), (steps, nobs), (steps, nact)
  std::vector<int> actions;                  // (steps)
  std::vector<float> rewards;                // (steps)
  std::vector<uint8_t> terminal, truncated;  // (steps)
  void clear() {
    obs.clear(), next_obs.clear(), values.clear(), actions.clear(), rewards.clear();
    terminal.clear(), truncated.clear();
  }
};

PopulationEvaluator::PopulationEvaluator(const TaskSpec& spec, std::shared_ptr<const Scene> scene,
                                         int threads)
    : spec_(spec), scene_(std::move(scene)), threads_(std::max(1, threads)) {
  for (int t = 0; t < threads_; ++t) workers_.push_back(std::make_unique<Worker>(spec_.make(scene_)));
  SUPERL_CHECK(info().has_success || info().fitness != Fitness::kSuccesses,
               "task " + info().name + " scores successes but has none");
}

PopulationEvaluator::~PopulationEvaluator() = default;

const TaskInfo& PopulationEvaluator::info() const { return workers_[0]->task->info(); }

void PopulationEvaluator::run_item(const EpisodeSet& set, int member, int episode, bool record,
                                   Evaluation& out) {
  Worker& w = *workers_[omp_get_thread_num()];
  const int gsize = genome_size_;
  const size_t item = static_cast<size_t>(member) * episodes_ + episode;
  const float* genome = genomes_.data() + static_cast<size_t>(member) * gsize;
  std::copy(genome, genome + gsize, w.policy->genome());
  Task& task = *w.task;
  const TaskInfo& info = task.info();
  Rng episode_rng(set.seed, Stream::kEvaluation, set.key, static_cast<uint64_t>(episode));
  task.restart();
  task.reset(episode_rng);
  Recorded* rec = record ? &recorded_[item] : nullptr;
  Policy& policy = *w.policy;
  out.items[item] = run_episode(
      task, w.scratch,
      [&](const float* obs, int* index, float* values) { policy.act(obs, index, values); },
      [&](const Transition& t, const StepResult&) {
        if (!rec) return;
        rec->obs.insert(rec->obs.end(), t.obs, t.obs + info.nobs);
        rec->next_obs.insert(rec->next_obs.end(), t.next_obs, t.next_obs + info.nobs);
        if (t.values) rec->values.insert(rec->values.end(), t.values, t.values + info.nact);
        rec->actions.push_back(t.action);
        rec->rewards.push_back(t.reward);
        rec->terminal.push_back(t.terminal);
        rec->truncated.push_back(t.truncated);
      });
  out.ran[item] = 1;
}

Evaluation PopulationEvaluator::evaluate(const Policy& prototype,
                                         const std::vector<const float*>& parents,
                                         const std::vector<Member>& members,
                                         const EpisodeSet& set, bool record,
                                         const EarlyExit& exit) {
  const int nmembers = static_cast<int>(members.size());
  const int gsize = prototype.genome_size();
  const int nepisodes = set.episodes;
  const int nitems = nmembers * nepisodes;
  // the members' genomes, made in member order before the parallel part
  genome_size_ = gsize;
  episodes_ = nepisodes;
  genomes_.resize(static_cast<size_t>(nmembers) * gsize);
  for (int m = 0; m < nmembers; ++m) {
    float* out = genomes_.data() + static_cast<size_t>(m) * gsize;
    const Member& member = members[m];
    if (member.parent < 0) {
      SUPERL_CHECK(static_cast<int>(member.genome.size()) == gsize, "member genome size");
      std::copy(member.genome.begin(), member.genome.end(), out);
    } else {
      SUPERL_CHECK(member.parent < static_cast<int>(parents.size()), "member parent index");
      const Mutation& mu = member.mutation;
      Rng rng(mu.seed, Stream::kMutation, mu.generation, mu.child);
      mutate(parents[member.parent], out, gsize, mu.mut_p, mu.mut_v, rng);
    }
  }
  // every worker's policy is the prototype's, all but the genome: what a policy holds beside
  // it (an observation normaliser's statistics) changes between evaluations
  for (auto& w : workers_) w->policy = prototype.clone();
  if (record) {
    recorded_.resize(nitems);
    for (Recorded& r : recorded_) r.clear();  // keeps capacity: later generations do not allocate
  }

  Evaluation out;
  out.episodes = nepisodes;
  out.items.assign(nitems, EpisodeStats{});
  out.ran.assign(nitems, 0);
  const bool early = exit.on && info().fitness == Fitness::kSuccesses && nmembers > 1;
  if (!early) {
#pragma omp parallel for num_threads(threads_) schedule(dynamic, 1)
    for (int item = 0; item < nitems; ++item)
      run_item(set, item / nepisodes, item % nepisodes, record, out);
  } else {
    SUPERL_CHECK(exit.reference >= 0 && exit.reference < nmembers, "early-exit reference");
    // the reference's episodes first, in parallel; then the others, one member per thread at a
    // time, each in episode order until it can no longer beat the reference
#pragma omp parallel for num_threads(threads_) schedule(dynamic, 1)
    for (int e = 0; e < nepisodes; ++e) run_item(set, exit.reference, e, record, out);
    int reference_successes = 0;
    for (int e = 0; e < nepisodes; ++e)
      reference_successes += out.items[static_cast<size_t>(exit.reference) * nepisodes + e].success();
#pragma omp parallel for num_threads(threads_) schedule(dynamic, 1)
    for (int m = 0; m < nmembers; ++m) {
      if (m == exit.reference) continue;
      int successes = 0;
      for (int e = 0; e < nepisodes; ++e) {
        if (successes + (nepisodes - e) <= reference_successes) break;
        run_item(set, m, e, record, out);
        successes += out.items[static_cast<size_t>(m) * nepisodes + e].success();
      }
    }
  }
  // combine in a fixed order
  out.members.assign(nmembers, MemberResult{});
  for (int item = 0; item < nitems; ++item) {
    if (!out.ran[item]) {
      ++out.skipped;
      continue;
    }
    MemberResult& m = out.members[item / nepisodes];
    const EpisodeStats& r = out.items[item];
    // a task without a notion of success never reports one (checked here, outside the
    // parallel part, where an exception can leave)
    SUPERL_CHECK(info().has_success || !r.success(), "a success from task " + info().name);
    m.successes += r.success() ? 1 : 0;
    m.reward += r.reward;
    m.dense_reward += r.dense_reward;
    m.steps += r.steps;
    m.diverged += r.diverged() ? 1 : 0;
    m.episodes += 1;
  }
  // the task's rule: targets reached, or the return summed over the episodes in episode order
  const Fitness rule = info().fitness;
  for (MemberResult& m : out.members)
    m.fitness = rule == Fitness::kSuccesses ? static_cast<double>(m.successes) : m.reward;
  return out;
}

const float* PopulationEvaluator::genome(int member) const {
  return genomes_.data() + static_cast<size_t>(member) * genome_size_;
}

std::vector<Transition> PopulationEvaluator::transitions(int member, int episode) const {
  const size_t item = static_cast<size_t>(member) * episodes_ + episode;
  SUPERL_CHECK(item < recorded_.size(), "transitions of an item that was not recorded");
  const Recorded& rec = recorded_[item];
  const TaskInfo& in = info();
  std::vector<Transition> out(rec.actions.size());
  for (size_t t = 0; t < out.size(); ++t) {
    Transition& tr = out[t];
    tr.obs = rec.obs.data() + t * in.nobs;
    tr.next_obs = rec.next_obs.data() + t * in.nobs;
    tr.action = rec.actions[t];
    tr.values = rec.values.empty() ? nullptr : rec.values.data() + t * in.nact;
    tr.reward = rec.rewards[t];
    tr.terminal = rec.terminal[t] != 0;
    tr.truncated = rec.truncated[t] != 0;
  }
  return out;
}

}  // namespace superl
