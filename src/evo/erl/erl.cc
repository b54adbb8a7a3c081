#include "evo/erl/erl.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.h"
#include "core/serial.h"
#include "core/timer.h"

namespace superl {

void ErlConfig::bind(Config& c, const std::string& as) {
  section = as;
  const std::string p = as + ".";
  c.add(p + "population", &population, "actors in the population (ERL: 10)", 2, 1000);
  c.add(p + "elite_fraction", &elite_fraction,
        "share of the population kept as elites, at least one (ERL: 0.1-0.3 by task)", 0.0, 1.0);
  c.add(p + "eval_episodes", &eval_episodes, "episodes per member and generation", 1, 1000);
  c.add(p + "sync_period", &sync_period,
        "the learner's actor replaces the worst member every k generations", 1, 1000000);
  c.add(p + "every", &every, "training episodes between generations", 1, 1000000);
  c.add(p + "tournament", &tournament, "tournament size of the selection", 1, 1000);
  c.add(p + "crossover_prob", &crossover_prob, "crossover between pairs of offspring", 0.0, 1.0);
  c.add(p + "mutation_prob", &mutation_prob, "a member (not a cloned elite) is mutated with it",
        0.0, 1.0);
  c.add(p + "mutation_frac", &mutation_frac, "up to this fraction of a weight matrix mutated",
        0.0, 1.0);
  c.add(p + "mutation_strength", &mutation_strength,
        "normal mutation: w += N(0, (strength |w|)^2)", 0.0, 1e3);
  c.add(p + "super_mutation_prob", &super_mutation_prob, "share of super mutations", 0.0, 1.0);
  c.add(p + "super_mutation_strength", &super_mutation_strength,
        "super mutation: w += N(0, (strength |w|)^2)", 0.0, 1e6);
  c.add(p + "reset_prob", &reset_prob, "share of resets to N(0, 1)", 0.0, 1.0);
  c.add(p + "weight_clamp", &weight_clamp, "mutated weights are clamped to +-weight_clamp", 0.0,
        1e30);
  c.add(p + "train_ratio", &train_ratio,
        "learner training steps per population step (off-policy learners)", 0.0, 100.0);
  c.add(p + "test_episodes", &test_episodes,
        "the champion's test episodes per generation, in no replay (ERL: 5; 0: none)", 0, 1000);
}

void ErlConfig::validate() const {
  if (super_mutation_prob + reset_prob > 1.0)
    throw UsageError(section + ".super_mutation_prob + " + section +
                     ".reset_prob must not exceed 1 (got " +
                     std::to_string(super_mutation_prob + reset_prob) + ")");
  if (erl_elites(*this) >= population)
    throw UsageError(section + ".elite_fraction keeps every member of " + section +
                     ".population as an elite: nothing is left to evolve");
}

int erl_elites(const ErlConfig& cfg) {
  return std::max(1, static_cast<int>(cfg.elite_fraction * cfg.population));
}

std::vector<int> erl_tournament(const std::vector<int>& ranked, int count, int size, Rng& rng) {
  std::vector<int> winners;
  const uint64_t n = ranked.size();
  for (int t = 0; t < count; ++t) {
    uint64_t best = n;
    for (int k = 0; k < size; ++k) best = std::min(best, rng.below(n));
    winners.push_back(ranked[best]);
  }
  // Python's list(set(...)) of small ints: unique, in ascending order
  std::sort(winners.begin(), winners.end());
  winners.erase(std::unique(winners.begin(), winners.end()), winners.end());
  if (winners.size() % 2 == 1) winners.push_back(winners[rng.below(winners.size())]);
  return winners;
}

void erl_crossover(float* a, float* b, const Mlp& net, Rng& rng) {
  for (int l = 0; l < net.nlayers(); ++l) {
    const int rows = net.nout(l), cols = net.nin(l);
    float* wa = a + net.weight_offset(l);
    float* wb = b + net.weight_offset(l);
    // W_l is column-major (rows, cols): row r is r, r + rows, r + 2 rows, ...
    const uint64_t swaps = rng.below(static_cast<uint64_t>(2 * rows));
    for (uint64_t s = 0; s < swaps; ++s) {
      const int r = static_cast<int>(rng.below(rows));
      const bool a_to_b = rng.uniform() < 0.5;
      for (int c = 0; c < cols; ++c) {
        const size_t i = static_cast<size_t>(c) * rows + r;
        if (a_to_b) wb[i] = wa[i];
        else wa[i] = wb[i];
      }
    }
    float* ba = a + net.bias_offset(l);
    float* bb = b + net.bias_offset(l);
    const uint64_t moves = rng.below(static_cast<uint64_t>(rows));
    for (uint64_t s = 0; s < moves; ++s) {
      const int i = static_cast<int>(rng.below(rows));
      if (rng.uniform() < 0.5) bb[i] = ba[i];
      else ba[i] = bb[i];
    }
  }
}

void erl_mutate(float* genome, const Mlp& net, const ErlConfig& cfg, Rng& rng) {
  for (int l = 0; l < net.nlayers(); ++l) {
    // ERL draws u ~ U(0, 2) per tensor and mutates it when U(0, 1) < u: probability 3/4
    const double u = rng.uniform(0.0, 2.0);
    if (!(rng.uniform() < u)) continue;
    const long n = static_cast<long>(net.nin(l)) * net.nout(l);
    const long most = static_cast<long>(std::ceil(cfg.mutation_frac * n));
    const uint64_t k = most > 0 ? rng.below(static_cast<uint64_t>(most)) : 0;
    float* w = genome + net.weight_offset(l);
    for (uint64_t j = 0; j < k; ++j) {
      float& x = w[rng.below(static_cast<uint64_t>(n))];
      const double r = rng.uniform();
      double v = x;
      if (r < cfg.super_mutation_prob)
        v += rng.normal(0.0, cfg.super_mutation_strength * std::abs(v));
      else if (r < cfg.super_mutation_prob + cfg.reset_prob) v = rng.normal();
      else v += rng.normal(0.0, cfg.mutation_strength * std::abs(v));
      x = static_cast<float>(std::clamp(v, -cfg.weight_clamp, cfg.weight_clamp));
    }
  }
}

ErlSelection erl_select(const std::vector<double>& fitness, const ErlConfig& cfg, Rng& rng,
                        const std::function<void(int from, int to)>& clone) {
  const int k = static_cast<int>(fitness.size());
  ErlSelection s;
  s.ranked = rank_best_first(fitness);
  const int elites = std::min(erl_elites(cfg), k - 1);
  s.offspring = erl_tournament(s.ranked, k - elites, cfg.tournament, rng);
  // the slots neither elite nor chosen, shuffled (Fisher-Yates)
  for (int m = 0; m < k; ++m) {
    const auto elites_end = s.ranked.begin() + elites;
    const bool elite = std::find(s.ranked.begin(), elites_end, m) != elites_end;
    const bool chosen = std::find(s.offspring.begin(), s.offspring.end(), m) != s.offspring.end();
    if (!elite && !chosen) s.unselected.push_back(m);
  }
  for (int i = static_cast<int>(s.unselected.size()) - 1; i > 0; --i)
    std::swap(s.unselected[i], s.unselected[rng.below(static_cast<uint64_t>(i) + 1)]);
  // a clone may land on a later elite's own slot first, as ERL copies them one by one
  for (int e = 0; e < elites; ++e) {
    std::vector<int>& from = s.unselected.empty() ? s.offspring : s.unselected;
    const int slot = from.front();
    from.erase(from.begin());
    s.new_elites.push_back(slot);
    if (slot != s.ranked[e]) clone(s.ranked[e], slot);
  }
  return s;
}

void erl_refill(ErlSelection& s, std::vector<std::vector<float>>& population, const Mlp& net,
                Rng& rng, const std::function<void(int from, int to)>& copy) {
  std::vector<int>& u = s.unselected;
  if (u.size() % 2 == 1) u.push_back(u[rng.below(u.size())]);
  for (size_t i = 0; i + 1 < u.size(); i += 2) {
    const int ea = s.new_elites[rng.below(s.new_elites.size())];
    const int ob = s.offspring.empty() ? ea : s.offspring[rng.below(s.offspring.size())];
    copy(ea, u[i]);
    copy(ob, u[i + 1]);
    erl_crossover(population[u[i]].data(), population[u[i + 1]].data(), net, rng);
  }
}

void erl_offspring_crossover(const ErlSelection& s, std::vector<std::vector<float>>& population,
                             const Mlp& net, const ErlConfig& cfg, Rng& rng) {
  const std::vector<int>& o = s.offspring;
  for (size_t i = 0; i + 1 < o.size(); i += 2)
    if (rng.uniform() < cfg.crossover_prob)
      erl_crossover(population[o[i]].data(), population[o[i + 1]].data(), net, rng);
}

int erl_epoch(std::vector<std::vector<float>>& population, const std::vector<double>& fitness,
              const Mlp& net, const ErlConfig& cfg, Rng& rng) {
  SUPERL_CHECK(fitness.size() == population.size(), "erl_epoch: a fitness per member");
  auto copy = [&](int from, int to) { population[to] = population[from]; };
  ErlSelection s = erl_select(fitness, cfg, rng, copy);
  erl_refill(s, population, net, rng, copy);
  erl_offspring_crossover(s, population, net, cfg, rng);
  const std::vector<int>& new_elites = s.new_elites;
  // mutation of every member but the elites' clones
  const int k = static_cast<int>(population.size());
  for (int m = 0; m < k; ++m) {
    if (std::find(new_elites.begin(), new_elites.end(), m) != new_elites.end()) continue;
    if (rng.uniform() < cfg.mutation_prob) erl_mutate(population[m].data(), net, cfg, rng);
  }
  return new_elites.front();
}

// ---------------------------------------------------------------------------------------------

Erl::Erl(const TaskSpec& spec, std::shared_ptr<const Scene> scene, const ErlConfig& cfg,
         uint64_t seed, int threads, bool share)
    : cfg_(cfg), seed_(seed), share_(share), evaluator_(spec, std::move(scene), threads) {}

std::vector<std::string> Erl::columns() const {
  std::vector<std::string> c = {"generation",    "best_fitness",       "mean_fitness",
                                 "champion",      "synced",             "injection_best",
                                 "transitions_shared", "extra_updates", "test_fitness"};
  for (const std::string& e : extra_columns()) c.push_back(e);
  c.push_back("eval_wall_s");
  return c;
}

int Erl::epoch(Learner&, const Policy& prototype, const std::vector<double>& fitness, Rng& rng) {
  return erl_epoch(population_, fitness, *prototype.network(), cfg_, rng);
}

GenerationReport Erl::generation(Learner* learner, const GenerationContext& context) {
  SUPERL_CHECK(learner != nullptr, "ERL without a learner");
  Timer timer;
  const uint64_t g = static_cast<uint64_t>(context.generation);
  auto prototype = learner->make_policy();
  const Mlp* net = prototype->network();
  SUPERL_CHECK(net != nullptr, "ERL over a learner whose policy has no network");
  const int n = prototype->genome_size();
  SUPERL_CHECK(net->nparams() == n, "ERL over a learner whose genome is not its network");
  if (population_.empty()) {
    // generation 0: independently initialised actors of the learner's shape (ERL's population
    // actors take PyTorch's default init)
    for (int m = 0; m < cfg_.population; ++m) {
      Mlp fresh = *net;
      Rng init(seed_, Stream::kInit, 3, static_cast<uint64_t>(m));
      fresh.init_fan_in(init);
      population_.emplace_back(fresh.params(), fresh.params() + n);
    }
  }
  SUPERL_CHECK(static_cast<int>(population_.size()) == cfg_.population, "ERL population size");

  // 1. every member on the same episodes
  std::vector<Member> members;
  for (const auto& genome : population_) {
    if (static_cast<int>(genome.size()) != n)
      throw Error("the ERL population holds genomes of " + std::to_string(genome.size()) +
                  " floats, the learner's actor has " + std::to_string(n));
    members.push_back(Member::explicit_genome(genome));
  }
  const Evaluation ev =
      evaluator_.evaluate(*prototype, {}, members, {seed_, g, cfg_.eval_episodes}, records());
  const double eval_wall = timer.seconds();
  evaluated(ev);
  std::vector<double> fitness;
  for (const MemberResult& m : ev.members) fitness.push_back(m.fitness);
  // 2. their steps into replay, and as many extra training steps
  long shared = 0, extra = 0;
  double learner_seconds = 0.0;
  if (share_) {
    std::vector<Transition> all;
    for (int m = 0; m < cfg_.population; ++m)
      for (int e = 0; e < cfg_.eval_episodes; ++e) {
        const std::vector<Transition> t = evaluator_.transitions(m, e);
        all.insert(all.end(), t.begin(), t.end());
      }
    if (learner->add_experience(all)) {
      shared = static_cast<long>(all.size());
      Timer training;
      extra = learner->train_extra(static_cast<long>(std::llround(cfg_.train_ratio * shared)));
      learner_seconds = training.seconds();
    }
  }
  // 3. the epoch, from the generation's own stream
  const int worst = static_cast<int>(std::min_element(fitness.begin(), fitness.end()) -
                                     fitness.begin());
  const int champion = static_cast<int>(std::max_element(fitness.begin(), fitness.end()) -
                                        fitness.begin());
  // the learner's actor synced in last generation: whether it came out best now (the paper's
  // Figure 3 counts such successful injections; -1: none was made)
  const double injection_best =
      injected_ < 0 ? -1.0 : fitness[injected_] >= fitness[champion] ? 1.0 : 0.0;
  injected_ = -1;
  // the champion's test, before the epoch changes its slot
  GenerationReport r;
  const double test = test_champion(evaluator_, *prototype, population_[champion].data(), seed_,
                                    g, cfg_.test_episodes, r);
  Rng rng(seed_, Stream::kSelection, g);
  const int elite = epoch(*learner, *prototype, fitness, rng);
  // 4. the learner's actor into the slot that scored worst
  const bool sync = (context.generation + 1) % cfg_.sync_period == 0;
  if (sync && all_finite(learner->genome(), n)) {
    const int slot = sync_slot(worst, elite);
    population_[slot].assign(learner->genome(), learner->genome() + n);
    synced(slot);
    injected_ = slot;
  }

  r.members = ev.members;
  r.updated = false;  // ERL never moves the learner
  r.learner_seconds = learner_seconds;
  r.wall_seconds = timer.seconds();
  double mean = 0.0;
  for (double f : fitness) mean += f;
  mean /= cfg_.population;
  using F = MetricValue::Format;
  r.row = {{"generation", static_cast<double>(context.generation), F::kInteger},
           {"best_fitness", fitness[champion], F::kFitness},
           {"mean_fitness", mean, F::kFixed3},
           {"champion", static_cast<double>(champion), F::kInteger},
           {"synced", injected_ >= 0 ? 1.0 : 0.0, F::kInteger},
           {"injection_best", injection_best, F::kInteger},
           {"transitions_shared", static_cast<double>(shared), F::kInteger},
           {"extra_updates", static_cast<double>(extra), F::kInteger},
           {"test_fitness", test, F::kFixed3}};
  extra_row(r.row);
  r.row.push_back({"eval_wall_s", eval_wall, F::kFixed3});
  return r;
}

void Erl::save_state(Writer& w) const {
  w.u64(population_.size());
  w.u64(population_.empty() ? 0 : population_[0].size());
  for (const auto& g : population_) w.floats(g.data(), g.size());
  w.i32(injected_);
}

void Erl::load_state(Reader& r) {
  const uint64_t k = r.u64("ERL population");
  const uint64_t n = r.u64("ERL genome size");
  if (k != 0 && k != static_cast<uint64_t>(cfg_.population))
    r.fail("an ERL population of " + std::to_string(k) + ", erl.population is " +
           std::to_string(cfg_.population));
  if (n > (1u << 26)) r.fail("an ERL genome of " + std::to_string(n) + " floats");
  population_.assign(k, std::vector<float>(n));
  for (auto& g : population_) r.floats(g.data(), n, "ERL member");
  injected_ = r.i32("ERL injected slot");
  if (injected_ < -1 || injected_ >= static_cast<int>(k))
    r.fail("ERL injected slot " + std::to_string(injected_) + " outside the population");
}

}  // namespace superl
