// ERL's operators against their definitions (tournament selection's distribution, the
// mutation's shares and scale, row-wise crossover, the epoch's elitism) and one generation over
// a real learner and task: the population's steps in replay, the learner's actor synced in, the
// champion tested; a whole run's champion figures and its budget over every step
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "core/serial.h"
#include "evo/erl/erl.h"
#include "rl/ddpg/ddpg.h"
#include "run_helpers.h"
#include "sim/registry.h"

using namespace superl;
using namespace superl::test;
using Catch::Detail::Approx;

TEST_CASE("ERL's tournament: rank r of n wins with ((n-r)^3 - (n-r-1)^3) / n^3", "[erl]") {
  const std::vector<int> ranked = {4, 2, 0, 1, 3};  // member indices, best first
  const int n = 5, trials = 40000;
  Rng rng(1, Stream::kSelection);
  std::map<int, int> wins;
  for (int t = 0; t < trials; ++t) {
    const std::vector<int> w = erl_tournament(ranked, 1, 3, rng);
    REQUIRE(w.size() == 2u);  // one winner, odd: drawn again
    CHECK(w[0] == w[1]);
    ++wins[w[0]];
  }
  for (int r = 0; r < n; ++r) {
    const double p = (std::pow(n - r, 3) - std::pow(n - r - 1, 3)) / std::pow(n, 3);
    INFO("rank " << r << " (member " << ranked[r] << ")");
    CHECK(wins[ranked[r]] / double(trials) == Approx(p).margin(0.01));
  }
  // winners come back unique and sorted; an odd count gets one of them twice
  Rng more(2, Stream::kSelection);
  for (int t = 0; t < 100; ++t) {
    const std::vector<int> w = erl_tournament(ranked, 4, 3, more);
    CHECK(w.size() % 2 == 0);
    const std::set<int> unique(w.begin(), w.end());
    CHECK(unique.size() >= w.size() - 1);
    CHECK(std::is_sorted(w.begin(), w.end() - (unique.size() < w.size() ? 1 : 0)));
  }
  // tournaments as large as the draws make certain: the best alone, twice
  Rng big(3, Stream::kSelection);
  CHECK(erl_tournament(ranked, 10, 1000, big) == std::vector<int>({4, 4}));
}

TEST_CASE("ERL's mutation: 3/4 of the matrices, up to 10% of their weights, 5% super, 5% reset",
          "[erl]") {
  // one 50 x 20 layer: 1000 weights, all 1, biases 0
  const Mlp net({50, 20}, {Activation::kLinear});
  ErlConfig cfg;
  const int trials = 4000;
  Rng rng(4, Stream::kMutation);
  int mutated = 0;
  long changed = 0, far = 0;
  std::vector<double> near;
  for (int t = 0; t < trials; ++t) {
    std::vector<float> g(net.nparams(), 0.0f);
    std::fill(g.begin(), g.begin() + 1000, 1.0f);
    erl_mutate(g.data(), net, cfg, rng);
    int here = 0;
    for (int i = 0; i < 1000; ++i)
      if (g[i] != 1.0f) {
        ++here;
        if (std::abs(g[i] - 1.0) > 0.6) ++far;
        else near.push_back(g[i] - 1.0);
      }
    for (int i = 1000; i < net.nparams(); ++i) CHECK(g[i] == 0.0f);  // biases never
    mutated += here > 0;
    changed += here;
  }
  // a matrix is mutated with probability 3/4, with K ~ U{0..99} draws (K = 0 changes nothing)
  CHECK(mutated / double(trials) == Approx(0.75 * 0.99).margin(0.02));
  // K draws with replacement from 1000: E[distinct] = 1000 (1 - (1 - 1/1000)^K), K mean 49.5
  CHECK(changed / double(mutated) == Approx(48.3).margin(1.5));
  // super mutations (w + N(0, 10^2)) land within 0.6 of 1 with probability 0.048, resets
  // (N(0, 1)) with 0.290; a normal one (N(0, 0.1^2)) almost never beyond it
  const double far_share = far / double(changed);
  CHECK(far_share == Approx(0.05 * 0.952 + 0.05 * 0.710).margin(0.008));
  // the normal ones: w += N(0, (0.1 |w|)^2), a median absolute deviation of 0.6745 * 0.1
  std::vector<double> dev;
  for (double d : near) dev.push_back(std::abs(d));
  std::nth_element(dev.begin(), dev.begin() + dev.size() / 2, dev.end());
  CHECK(dev[dev.size() / 2] == Approx(0.06745).margin(0.006));
}

TEST_CASE("ERL's crossover moves whole rows of the weights, and single biases", "[erl]") {
  const Mlp net({6, 5, 3}, {Activation::kRelu, Activation::kLinear});
  int moved = 0;
  for (uint64_t seed = 0; seed < 50; ++seed) {
    std::vector<float> a(net.nparams(), 1.0f), b(net.nparams(), 2.0f);
    Rng rng(seed, Stream::kSelection);
    erl_crossover(a.data(), b.data(), net, rng);
    for (int l = 0; l < net.nlayers(); ++l) {
      const int rows = net.nout(l), cols = net.nin(l);
      for (int r = 0; r < rows; ++r) {
        // a row is one neuron's incoming weights: all from one parent, in both children
        const float first_a = a[net.weight_offset(l) + r], first_b = b[net.weight_offset(l) + r];
        for (int c = 0; c < cols; ++c) {
          CHECK(a[net.weight_offset(l) + c * rows + r] == first_a);
          CHECK(b[net.weight_offset(l) + c * rows + r] == first_b);
        }
        // copied one way or the other, never swapped
        CHECK(!(first_a == 2.0f && first_b == 1.0f));
        moved += first_a != 1.0f || first_b != 2.0f;
      }
      for (int i = 0; i < rows; ++i) {
        const float x = a[net.bias_offset(l) + i], y = b[net.bias_offset(l) + i];
        CHECK(!(x == 2.0f && y == 1.0f));
      }
    }
  }
  CHECK(moved > 50);
}

TEST_CASE("ERL's epoch: the best cloned intact, every slot from the old population", "[erl]") {
  const Mlp net({3, 4, 2}, {Activation::kTanh, Activation::kTanh});
  ErlConfig cfg;
  cfg.population = 6;
  cfg.elite_fraction = 0.34;  // two elites
  cfg.mutation_prob = 0.0;    // the selection and crossover alone
  int refilled = 0, second_cloned = 0;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    std::vector<std::vector<float>> pop;
    for (int m = 0; m < cfg.population; ++m) pop.emplace_back(net.nparams(), float(m));
    const std::vector<double> fitness = {3, 9, 1, 7, 5, 0};  // best 1, then 3
    Rng rng(seed, Stream::kSelection);
    const int slot = erl_epoch(pop, fitness, net, cfg, rng);
    CHECK(pop[slot] == std::vector<float>(net.nparams(), 1.0f));
    // the worst (member 5) wins a tournament only when all three draws are its rank (1/216):
    // its slot is almost always refilled; the second elite's clone lands in a slot of its own
    refilled += pop[5] != std::vector<float>(net.nparams(), 5.0f);
    for (int m = 0; m < cfg.population; ++m)
      if (m != 3 && pop[m] == std::vector<float>(net.nparams(), 3.0f)) {
        ++second_cloned;
        break;
      }
    for (const auto& g : pop)
      for (float v : g) CHECK((v >= 0.0f && v <= 5.0f && v == std::floor(v)));
  }
  CHECK(refilled >= 18);
  CHECK(second_cloned >= 18);
  // with mutation, the best's clone stays intact
  cfg.mutation_prob = 1.0;
  std::vector<std::vector<float>> pop;
  for (int m = 0; m < cfg.population; ++m) pop.emplace_back(net.nparams(), 0.5f + m);
  Rng rng(7, Stream::kSelection);
  const int slot = erl_epoch(pop, {3, 9, 1, 7, 5, 0}, net, cfg, rng);
  CHECK(pop[slot] == std::vector<float>(net.nparams(), 1.5f));
}

TEST_CASE("an ERL generation: the population's steps in replay, the learner's actor synced in",
          "[erl]") {
  LoadedTask lt = load_task("aquatic");
  const TaskInfo info = lt.task->info();
  DdpgLearner learner(info, test::small_ddpg(), 1);
  // a few own steps past learning_starts, so that the learner trains on the population's
  Rng rng(1, Stream::kAction);
  std::vector<float> s(info.nobs, 0.1f), a(info.nact);
  for (int i = 0; i < 12; ++i) {
    int index = 0;
    learner.act(s.data(), rng, &index, a.data(), 0);
    Transition t;
    t.obs = s.data();
    t.values = a.data();
    t.next_obs = s.data();
    learner.observe(t);
  }
  const long own = learner.replay().size(), updates = learner.updates();
  ErlConfig cfg;
  cfg.population = 4;
  cfg.sync_period = 2;
  Erl erl(task_spec("aquatic"), lt.scene, cfg, 5, 2, true);
  GenerationContext ctx;
  GenerationReport g0 = erl.generation(&learner, ctx);
  long steps = 0;
  for (const MemberResult& m : g0.members) steps += m.steps;
  CHECK(g0.members.size() == 4u);
  CHECK(learner.replay().size() == own + steps);
  CHECK(learner.updates() == updates + steps);  // one training step per population step
  // their time is the learner's, inside the generation's
  CHECK(g0.learner_seconds > 0.0);
  CHECK(g0.learner_seconds < g0.wall_seconds);
  CHECK(!g0.updated);
  CHECK(g0.row[4].name == "synced");
  CHECK(g0.row[4].value == 0.0);  // generation 0 of period 2: not yet
  // generation 1 syncs: the learner's actor is in the slot that scored worst
  ctx.generation = 1;
  const std::vector<std::vector<float>> before = erl.population();
  GenerationReport g1 = erl.generation(&learner, ctx);
  // the champion: the member that scored best, as it was before the epoch, played on its own
  // test episodes (keyed apart from the evaluation's), and test_fitness their mean
  int champion = 0;
  for (int m = 1; m < 4; ++m)
    if (g1.members[m].fitness > g1.members[champion].fitness) champion = m;
  REQUIRE(g1.champion);
  CHECK(std::vector<float>(g1.champion->genome(),
                           g1.champion->genome() + g1.champion->genome_size()) ==
        before[champion]);
  REQUIRE(g1.champion_episodes.size() == static_cast<size_t>(cfg.test_episodes));
  {
    PopulationEvaluator check(task_spec("aquatic"), lt.scene, 1);
    const Evaluation t = check.evaluate(*g1.champion, {}, {Member::explicit_genome(before[champion])},
                                        {5, kChampionTestKey + 1, cfg.test_episodes}, false);
    for (int e = 0; e < cfg.test_episodes; ++e) {
      CHECK(t.items[e].reward == g1.champion_episodes[e].reward);
      CHECK(t.items[e].steps == g1.champion_episodes[e].steps);
    }
    const double fitness = t.members[0].fitness / cfg.test_episodes;
    CHECK(g1.row[8].name == "test_fitness");
    CHECK(g1.row[8].value == fitness);
  }
  CHECK(g1.row[4].value == 1.0);
  int worst = 0;
  for (int m = 1; m < 4; ++m)
    if (g1.members[m].fitness < g1.members[worst].fitness) worst = m;
  const std::vector<float> actor(learner.genome(), learner.genome() + learner.genome_size());
  CHECK(erl.population()[worst] == actor);
  CHECK(g0.row[5].name == "injection_best");
  CHECK(g0.row[5].value == -1.0);  // no injection before generation 0
  CHECK(g1.row[5].value == -1.0);  // nor before generation 1

  // the state re-encodes, and a population of another size is refused
  Writer w;
  erl.save_state(w);
  Erl again(task_spec("aquatic"), lt.scene, cfg, 5, 1, true);
  Reader r(w.data(), "erl");
  again.load_state(r);
  CHECK(again.population() == erl.population());
  ErlConfig other = cfg;
  other.population = 5;
  Erl wrong(task_spec("aquatic"), lt.scene, other, 5, 1, true);
  Reader r2(w.data(), "erl");
  CHECK_THROWS_WITH(wrong.load_state(r2), Catch::Contains("erl.population is 5"));

  // generation 2 judges the injection: 1 when the injected member scores best
  ctx.generation = 2;
  GenerationReport g2 = erl.generation(&learner, ctx);
  double best = g2.members[0].fitness;
  for (const MemberResult& m : g2.members) best = std::max(best, m.fitness);
  CHECK(g2.row[5].value == (g2.members[worst].fitness >= best ? 1.0 : 0.0));
  CHECK(g2.row[4].value == 0.0);  // period 2: generation 2 does not sync
}

TEST_CASE("an ERL run reports its champion; run.budget = all counts the population's steps",
          "[erl][train]") {
  TempRoot tmp;
  TrainOptions opt = tiny_run("hopper", "erl", 0, tmp.path + "/training");
  set_keys(opt, "run.episodes=0,run.steps=400");
  const TrainResult training = train(opt);
  // the learner's own steps end it: the population's are beside them
  CHECK(training.env_steps >= 400);
  CHECK(training.eval_env_steps > 0);
  // the champion: its tests (5 per generation), in summary.json and genetic.csv
  REQUIRE(training.champion);
  CHECK(training.champion_episodes == 5L * training.evaluations);
  const std::string summary = read_file(training.folder + "/summary.json");
  CHECK_THAT(summary, Catch::Contains("\"champion\": {\"test_episodes\": " +
                                      std::to_string(training.champion_episodes)));
  const auto rows = lines_of(training.folder + "/genetic.csv");
  REQUIRE(rows.size() == static_cast<size_t>(training.evaluations) + 1);
  CHECK_THAT(rows[0], Catch::EndsWith(
                          "test_fitness,eval_wall_s,champion_tests,champion_success_rate,"
                          "champion_return"));
  // the last row's window is the summary's
  char ret[32];
  std::snprintf(ret, sizeof ret, "%.3f", training.champion_return);
  CHECK_THAT(rows.back(), Catch::EndsWith("," + std::string(ret)));

  TrainOptions all = tiny_run("hopper", "erl", 0, tmp.path + "/all");
  set_keys(all, "run.episodes=0,run.steps=400,run.budget=all");
  const TrainResult counted = train(all);
  // the champion's tests are in the evaluation's steps but not in the budget
  CHECK(counted.champion_steps > 0);
  CHECK(counted.champion_steps < counted.eval_env_steps);
  CHECK(counted.env_steps + counted.eval_env_steps - counted.champion_steps >= 400);
  CHECK(counted.env_steps < training.env_steps);
  // the same run up to there: the same episodes, fewer of them
  const auto a = csv_rows(counted.folder + "/episodes.csv");
  const auto b = csv_rows(training.folder + "/episodes.csv");
  REQUIRE(a.size() < b.size());
  for (size_t i = 1; i < a.size(); ++i) CHECK(a[i].substr(0, a[i].rfind(',')) ==
                                              b[i].substr(0, b[i].rfind(',')));
}
