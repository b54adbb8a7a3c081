// the deep GA (evo/ga) against values chosen by the test: the ranking with ties, what a
// generation's members are made of (the elite unmodified, every child a top-T parent plus
// sigma * N(0, 1) on every weight), that it learns a one-step toy problem whose optimum is known,
// and a whole ga run: thread-count invariance, its rows and its checkpoint read back by eval.
#include <catch2/catch.hpp>

#include <cmath>
#include <memory>
#include <set>

#include "cli/policy.h"
#include "evo/ga/ga.h"
#include "run/trainer.h"
#include "run_helpers.h"
#include "sim/registry.h"

using namespace superl;

namespace {

// one control step: observation [1, 0.5], one action a in [-1, 1]; reward -(a - 0.3)^2, so the
// best return is 0 at a = 0.3; no success, fitness is the return
class TargetTask : public Task {
 public:
  TargetTask() {
    info_.name = "target";
    info_.nobs = 2;
    info_.nact = 1;
    info_.discrete = false;
    info_.obs_low = {0.0f, 0.0f};
    info_.obs_high = {1.0f, 1.0f};
    info_.action_names = {"a"};
    info_.max_steps = 1;
    info_.control_dt = 0.1;
    info_.has_success = false;
    info_.fitness = Fitness::kReturn;
  }
  const TaskInfo& info() const override { return info_; }
  void restart() override { steps_ = 0; }
  void reset(Rng&) override { steps_ = 0; }
  void observe(float* obs) const override {
    obs[0] = 1.0f;
    obs[1] = 0.5f;
  }
  StepResult step(const Action& a) override {
    StepResult r;
    const double d = a.values[0] - 0.3;
    r.reward = -d * d;
    r.terminal = Terminal::kTimeout;
    ++steps_;
    return r;
  }
  const mjModel* model() const override { return nullptr; }
  mjData* data() const override { return nullptr; }
  int steps() const override { return steps_; }
  long physics_steps() const override { return 0; }
  void save_state(Writer&) const override {}
  void load_state(Reader&) override {}

 private:
  TaskInfo info_;
  int steps_ = 0;
};

TaskSpec target_spec() {
  TaskSpec spec;
  spec.name = "target";
  spec.description = "one step towards a = 0.3 (tests/test_ga.cc)";
  spec.make = [](std::shared_ptr<const Scene>) -> std::unique_ptr<Task> {
    return std::make_unique<TargetTask>();
  };
  return spec;
}

MemberResult with_fitness(double f) {
  MemberResult m;
  m.fitness = f;
  return m;
}

}  // namespace

TEST_CASE("ga ranking: best first, ties to the lower index", "[ga]") {
  std::vector<MemberResult> members;
  for (double f : {2.0, 5.0, 2.0, -1.0, 5.0, 0.0}) members.push_back(with_fitness(f));
  CHECK(ga_ranking(members) == std::vector<int>{1, 4, 0, 2, 5, 3});
  // all equal: the order is the members' own (the elite, member 0, first)
  std::vector<MemberResult> same(4, with_fitness(3.0));
  CHECK(ga_ranking(same) == std::vector<int>{0, 1, 2, 3});
}

TEST_CASE("ga generation: the elite unmodified, children a top-T parent plus sigma noise on "
          "every weight", "[ga]") {
  const TaskSpec spec = target_spec();
  GaConfig cfg;
  cfg.population = 12;
  cfg.truncation = 3;
  cfg.sigma = 0.05;
  cfg.eval_episodes = 1;
  cfg.elite_candidates = 2;
  cfg.elite_episodes = 2;
  cfg.continuous_hidden = 8;
  Ga ga(spec, nullptr, cfg, 11, 2);
  const GenerationReport g0 = ga.generation(nullptr, {0, 0.0, 0});
  REQUIRE(g0.members.size() == 12u);
  // every episode it played, first run then the candidates' second: 12 x 1 + 2 x 2
  CHECK(g0.episodes.size() == 16u);
  REQUIRE(ga.parents().size() == 3u);
  // the parents are the three best members, best first, as the fitness says
  const std::vector<int> order = ga_ranking(g0.members);
  for (int i = 0; i < 3; ++i) CHECK(ga.parents()[i] == ga.members()[order[i]]);
  // the elite is one of the two candidates (the top 2)
  const std::vector<float> elite = ga.elite();
  CHECK((elite == ga.members()[order[0]] || elite == ga.members()[order[1]]));
  // what the run reports: the elite, on its test episodes
  REQUIRE(g0.champion);
  CHECK(std::vector<float>(g0.champion->genome(),
                           g0.champion->genome() + g0.champion->genome_size()) == elite);
  CHECK(g0.champion_episodes.size() == static_cast<size_t>(cfg.test_episodes));
  // generation 0: independently initialised networks, all different
  std::set<std::vector<float>> distinct(ga.members().begin(), ga.members().end());
  CHECK(distinct.size() == 12u);

  const std::vector<std::vector<float>> parents = ga.parents();
  const GenerationReport g1 = ga.generation(nullptr, {1, 0.0, 0});
  REQUIRE(ga.members().size() == 12u);
  CHECK(ga.members()[0] == elite);  // member 0 is the elite, not mutated
  // each child: exactly one parent within a few sigma on every weight; the differences over
  // all children are N(0, sigma^2): mean within 4 standard errors of 0, std within 3%
  double sum = 0.0, sum2 = 0.0;
  long n = 0;
  for (int c = 1; c < 12; ++c) {
    const std::vector<float>& child = ga.members()[c];
    int close = 0, which = -1;
    for (int p = 0; p < 3; ++p) {
      double worst = 0.0;
      for (size_t i = 0; i < child.size(); ++i)
        worst = std::max(worst, std::fabs(double(child[i]) - parents[p][i]));
      if (worst < 6 * cfg.sigma) ++close, which = p;
    }
    INFO("child " << c);
    REQUIRE(close == 1);
    for (size_t i = 0; i < child.size(); ++i) {
      const double d = double(child[i]) - parents[which][i];
      CHECK(d != 0.0);  // every weight moved (a zero draw has probability 0)
      sum += d;
      sum2 += d * d;
      ++n;
    }
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  CHECK(std::fabs(mean) < 4 * cfg.sigma / std::sqrt(double(n)));
  CHECK(sd == Approx(cfg.sigma).epsilon(0.03));
  // the row names its columns as genetic.csv's header
  REQUIRE(g1.row.size() == ga.columns().size());
  for (size_t i = 0; i < g1.row.size(); ++i) CHECK(g1.row[i].name == ga.columns()[i]);
  CHECK(g1.row[0].value == 1.0);   // generation
  CHECK(g1.row[1].value == 0.05);  // sigma
}

TEST_CASE("ga learns a one-step target: the elite's return rises to near its optimum 0",
          "[ga]") {
  const TaskSpec spec = target_spec();
  GaConfig cfg;
  cfg.population = 20;
  cfg.truncation = 5;
  cfg.sigma = 0.05;
  cfg.elite_candidates = 3;
  cfg.elite_episodes = 1;
  cfg.continuous_hidden = 8;
  Ga ga(spec, nullptr, cfg, 3, 1);
  double first_mean = 0.0, last_best = -1e9;
  for (int g = 0; g < 40; ++g) {
    const GenerationReport r = ga.generation(nullptr, {g, 0.0, 0});
    double mean = 0.0;
    for (const MemberResult& m : r.members) mean += m.fitness;
    mean /= r.members.size();
    if (g == 0) first_mean = mean;
    last_best = r.members[ga_ranking(r.members)[0]].fitness;
  }
  // the elite's action: tanh(net(obs)) near 0.3 (return -(a-0.3)^2 > -1e-3: |a - 0.3| < 0.032)
  auto policy = ga.policy();
  const float obs[2] = {1.0f, 0.5f};
  float a = 0.0f;
  int index = 0;
  policy->act(obs, &index, &a);
  INFO("first generation's mean return " << first_mean << ", elite action " << a);
  CHECK(last_best > -1e-3);
  CHECK(std::fabs(a - 0.3f) < 0.032f);
  CHECK(first_mean < -0.01);  // random networks start well away from it
}

TEST_CASE("a ga run: 1 and 2 threads agree, every episode is a row, eval reads its checkpoint",
          "[ga]") {
  test::TempRoot tmp;
  auto run = [&](int threads, const std::string& out) {
    TrainOptions o = test::tiny_run("aquatic", "ga", 20, tmp.path + out, 7, threads);
    return train(o);
  };
  const TrainResult one = run(1, "/one"), two = run(2, "/two");
  // 8 episodes a generation (tiny_run's ga settings): 20 needs 3 generations, 24 episodes
  CHECK(one.episodes == 24);
  CHECK(one.evaluations == 3);
  CHECK(one.genetic_updates == 0);
  CHECK(test::csv_rows(one.folder + "/episodes.csv") == test::csv_rows(two.folder + "/episodes.csv"));
  CHECK(test::csv_rows(one.folder + "/genetic.csv") == test::csv_rows(two.folder + "/genetic.csv"));
  CHECK(read_file(one.folder + "/checkpoints/final.ckpt") ==
        read_file(two.folder + "/checkpoints/final.ckpt"));
  const auto rows = test::lines_of(one.folder + "/episodes.csv");
  CHECK(rows.size() == 25u);  // header + 24
  const auto genetic = test::lines_of(one.folder + "/genetic.csv");
  REQUIRE(genetic.size() == 4u);
  CHECK(genetic[0] == "episode,generation,sigma,best_fitness,mean_fitness,elite,elite_fitness,"
                      "test_fitness,eval_wall_s,champion_tests,champion_success_rate,"
                      "champion_return");
  // the elite's tests are apart from the run's episodes: 5 a generation
  CHECK(one.champion_episodes == 15);
  CHECK(genetic[1].rfind("8,0,0.020,", 0) == 0);
  CHECK(genetic[3].rfind("24,2,0.020,", 0) == 0);
  // the checkpoint's policy is the GA's network, read back bare (no config.toml)
  const LoadedPolicy bare = load_policy("eval", "", one.folder + "/checkpoints/final.ckpt", "");
  CHECK(bare.policy->network()->describe() == "3-32-32-2 tanh,tanh,tanh");
  CHECK(bare.policy->output_head().scores == "actions");
}
