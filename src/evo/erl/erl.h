// ERL, Khadka and Tumer (2018), "Evolution-Guided Policy Gradient in Reinforcement Learning":
// a population of actors evolved by a genetic algorithm beside a gradient learner, sharing its
// replay buffer. The facts come from the paper's code (branch neurips_paper_2018, run_erl.py and
// core/mod_neuro_evo.py); what differs here is said where it does.
//
// one generation (after every `erl.every` training episodes of the learner, ERL's one RL episode
// per generation; the learner trains on its own steps as it always does):
//   1. every member runs the same erl.eval_episodes seeded episodes, greedy (no noise); fitness
//      is the task's (targets reached, or the summed return; ERL: the mean return)
//   2. every step of them goes into the learner's replay (add_experience), and the learner takes
//      as many extra training steps (train_extra): ERL's one gradient step per population step
//   3. the epoch (SSNE): rank by fitness; the top elite_fraction (at least 1) are cloned into
//      free slots; tournaments of 3 choose the offspring; the other slots are refilled in pairs,
//      an elite and an offspring, crossed over; every member but the cloned elites is mutated
//      with probability mutation_prob
//   4. every sync_period generations the learner's actor replaces the member that scored worst
//      in step 1 (ERL copies the RL actor into pop[worst], computed before the epoch)
// and before the epoch, the champion (the member that scored best in step 1) plays
// erl.test_episodes test episodes of its own, in no replay: what ERL reports ("test_score",
// the champion's mean over 5 episodes). The run reports it too: its policy in checkpoints,
// videos, eval and verify is the champion, and summary.json's "champion" holds the success
// and return over its last 100 test episodes; episodes.csv stays the learner's own episodes
// the learner is never moved by the population: ERL's information flows through replay only.
//
// differences from the published code, by design:
//   - the learner is this project's (ddpg in CleanRL's form by default: 256-256, no LayerNorm,
//     Gaussian noise instead of OU); so are the members' networks (the learner's actor shape,
//     with PyTorch's default init, as ERL's population actors have)
//   - ERL's crossover and mutation treat "2-D weight tensors" and "1-D biases" apart: here the
//     weights W_l of the flat genome are the matrices and the biases b_l the vectors
//   - sync_period counts generations; ERL counts episodes (num_games), which for population 10
//     and one episode per member comes to the same every 10, or every 1
//   - a run's budget (--steps) counts the learner's own steps, as for every algorithm here; the
//     population's are in summary.json's eval_env_steps. ERL's budgets (2M-8M frames) count
//     both: compare runs by the sum
//   - the learner explores at random until its buffer holds ddpg.learning_starts transitions,
//     its own and the population's (ERL's OU noise starts at once; with ERL's 640 the first
//     generation's steps end the random phase), and trains from then on (ERL: 640)
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/config.h"
#include "core/rng.h"
#include "evo/evaluator.h"
#include "evo/strategy.h"
#include "nn/mlp.h"

namespace superl {

struct ErlConfig {
  int population = 10;           // k (ERL: 10 on every task)
  double elite_fraction = 0.1;   // psi: the elites, int(psi k) and at least 1 (ERL: 0.1-0.3)
  int eval_episodes = 1;         // episodes per member and generation (ERL num_evals: 1-5)
  int sync_period = 10;          // omega: the learner's actor joins every omega generations
  int every = 1;                 // training episodes between generations
  int tournament = 3;            // tournament size
  double crossover_prob = 0.0;   // crossover between offspring pairs (ERL: 0)
  double mutation_prob = 0.9;    // a member (not a cloned elite) is mutated with it
  double mutation_frac = 0.1;    // up to this fraction of a weight matrix mutated
  double mutation_strength = 0.1;   // normal mutation: w += N(0, (strength |w|)^2)
  double super_mutation_prob = 0.05;      // a mutation is a super mutation with it ...
  double super_mutation_strength = 10.0;  //   w += N(0, (10 |w|)^2)
  double reset_prob = 0.05;      // ... or a reset to N(0, 1)
  double weight_clamp = 1e6;     // every mutated weight is clamped to +-weight_clamp
  double train_ratio = 1.0;      // learner steps per population step (ERL frac_frames_train)
  int test_episodes = 5;         // the champion's test episodes per generation (ERL: 5)
  std::string section = "erl";   // the keys' section (PDERL binds the same keys as [pderl])
  void bind(Config& c, const std::string& as = "erl");
  void validate() const;  // UsageError naming the keys
};

// the elites of a population: int(elite_fraction * population), at least 1
int erl_elites(const ErlConfig& cfg);
// `count` tournaments of `size` over ranked (member indices, best first): each draws `size`
// rank positions uniformly with replacement and the best of them wins; the winners with
// duplicates removed in ascending index order, then, if odd, one of them again at random
std::vector<int> erl_tournament(const std::vector<int>& ranked, int count, int size, Rng& rng);
// ERL's crossover of a and b in place: for each weight matrix of `net`'s layout, n ~ U{0 ..
// 2 rows - 1} times a random row (one neuron's incoming weights) is copied, a to b or b to a
// with equal chance; for each bias vector n ~ U{0 .. len - 1} times one element likewise
void erl_crossover(float* a, float* b, const Mlp& net, Rng& rng);
// ERL's mutation in place: each weight matrix with probability 0.75 (u < U(0, 2)); in it
// K ~ U{0 .. ceil(frac N) - 1} weights drawn with replacement, each a super mutation, a reset
// or a normal one; biases are not mutated (ERL's code passes over 1-D tensors)
void erl_mutate(float* genome, const Mlp& net, const ErlConfig& cfg, Rng& rng);
// the selection half of an epoch, ERL's and PDERL's (evo/pderl): rank by fitness, best first
// (ties to the higher index, as ERL sorts ascending, stably, and reverses); tournaments for the
// offspring; the slots neither elite nor chosen, shuffled; the elites cloned, one after the
// other, into free slots (or, with none left, into an offspring's) by clone(from, to), which
// is not called for a clone onto the elite's own slot
struct ErlSelection {
  std::vector<int> ranked;      // every member, best first
  std::vector<int> offspring;   // the tournaments' winners, less any slot an elite took
  std::vector<int> unselected;  // the free slots left after the elites' clones
  std::vector<int> new_elites;  // the slots holding the elites' clones, best first
};
ErlSelection erl_select(const std::vector<double>& fitness, const ErlConfig& cfg, Rng& rng,
                        const std::function<void(int from, int to)>& clone);
// the rest of the variation, after erl_select: the free slots filled in pairs, an elite's clone
// and an offspring's (copy(from, to) makes each), crossed over (ERL's refill; an odd count
// takes one free slot twice); then the offspring crossed over in pairs with crossover_prob
void erl_refill(ErlSelection& s, std::vector<std::vector<float>>& population, const Mlp& net,
                Rng& rng, const std::function<void(int from, int to)>& copy);
void erl_offspring_crossover(const ErlSelection& s, std::vector<std::vector<float>>& population,
                             const Mlp& net, const ErlConfig& cfg, Rng& rng);
// one epoch over the population (genomes of net's layout) by their fitness; returns the slot
// of the best member's clone. Random draws come from rng only
int erl_epoch(std::vector<std::vector<float>>& population, const std::vector<double>& fitness,
              const Mlp& net, const ErlConfig& cfg, Rng& rng);

class Erl : public PopulationStrategy {
 public:
  Erl(const TaskSpec& spec, std::shared_ptr<const Scene> scene, const ErlConfig& cfg,
      uint64_t seed, int threads, bool share);
  // genetic.csv: generation, best_fitness, mean_fitness, champion, synced, injection_best (the
  // actor synced in last generation scored best in this one: 1, 0; -1 without one),
  // transitions_shared, extra_updates, test_fitness (the champion's test fitness per episode:
  // a success rate, or a mean return), a variant's own (extra_columns()), eval_wall_s (of the
  // evaluation alone)
  std::vector<std::string> columns() const override;
  bool due(int episode, long, long) const override { return episode % cfg_.every == 0; }
  bool reports_champion() const override { return true; }
  GenerationReport generation(Learner* learner, const GenerationContext& context) override;
  // the population's genomes (none before generation 0), the slot injected last
  void save_state(Writer& w) const override;
  void load_state(Reader& r) override;

  const std::vector<std::vector<float>>& population() const { return population_; }

 protected:
  // what a variant of ERL (PDERL) changes, called in this order each generation:
  // whether it needs every member's evaluation steps even when the learner takes none
  virtual bool records() const { return share_; }
  // after the evaluation, with its transitions readable from evaluator_
  virtual void evaluated(const Evaluation& ev) {}
  // the epoch over population_ by fitness, drawing from rng; returns the best member's slot
  virtual int epoch(Learner& learner, const Policy& prototype, const std::vector<double>& fitness,
                    Rng& rng);
  // the slot the learner's actor replaces, from the worst member before the epoch and the slot
  // the epoch put the best one in (ERL: the worst, even when it now holds the elite)
  virtual int sync_slot(int worst, int elite) const { return worst; }
  // after the learner's actor was copied into `slot`
  virtual void synced(int slot) {}
  virtual std::vector<std::string> extra_columns() const { return {}; }
  virtual void extra_row(std::vector<MetricValue>& row) const {}

  ErlConfig cfg_;
  uint64_t seed_;
  bool share_;  // the learner takes the population's steps (off-policy)
  PopulationEvaluator evaluator_;
  std::vector<std::vector<float>> population_;  // (k) genomes of the learner's actor shape
  int injected_ = -1;  // the slot the learner's actor took last generation, -1 for none
};

// the settings of ERL and of a variant of it (PDERL): its values, bound to a Config, and whether
// the learner takes the population's steps (off-policy ones do)
template <class Values, class Strategy>
class ErlFamilySettings : public StrategySettings {
 public:
  Values values;
  bool share = true;
  std::unique_ptr<StrategySettings> clone() const override {
    return std::make_unique<ErlFamilySettings>(*this);
  }
  void bind(Config& c) override { values.bind(c); }
  void adapt_to(const LearnerSpec& learner) override { share = learner.off_policy; }
  void validate() const override { values.validate(); }
  std::unique_ptr<PopulationStrategy> make(const TaskSpec& spec,
                                           std::shared_ptr<const Scene> scene, uint64_t seed,
                                           int threads) const override {
    return std::make_unique<Strategy>(spec, std::move(scene), values, seed, threads, share);
  }
};
using ErlSettings = ErlFamilySettings<ErlConfig, Erl>;

}  // namespace superl
