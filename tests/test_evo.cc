// the genetic layer: mutation statistics, thread-count independence of the evaluation
#include <catch2/catch.hpp>
#include <cmath>
#include <memory>
#include <vector>

#include "evo/supe_rl/supe_rl.h"
#include "nn/mlp.h"
#include "rl/ppo/ppo.h"
#include "rl/rainbow/rainbow.h"
#include "sim/registry.h"

using namespace superl;

namespace {
// a plain MLP policy: argmax for discrete tasks, the tanh outputs for continuous ones
class MlpPolicy : public Policy {
 public:
  MlpPolicy(Mlp net, bool discrete) : net_(std::move(net)), discrete_(discrete) {}
  int genome_size() const override { return net_.nparams(); }
  float* genome() override { return net_.params(); }
  const float* genome() const override { return net_.params(); }
  void scores(const float* obs, float* out) override { net_.forward(obs, out); }
  void act(const float* obs, int* index, float* values) override {
    float out[16];
    net_.forward(obs, out);
    if (discrete_) {
      int best = 0;
      for (int i = 1; i < net_.nout(); ++i)
        if (out[i] > out[best]) best = i;
      *index = best;
    } else {
      for (int i = 0; i < net_.nout(); ++i) values[i] = out[i];
    }
  }
  std::unique_ptr<Policy> clone() const override { return std::make_unique<MlpPolicy>(*this); }
  const Mlp* network() const override { return &net_; }
  PolicyHead output_head() const override {
    PolicyHead h;  // direct: the outputs are the scores
    h.nact = net_.nout();
    h.scores = discrete_ ? "logits" : "mean actions";
    return h;
  }

 private:
  Mlp net_;
  bool discrete_;
};

MlpPolicy make_policy(const TaskInfo& info, uint64_t seed) {
  Mlp net({info.nobs, 16, info.nact},
          {Activation::kTanh, info.discrete ? Activation::kLinear : Activation::kTanh});
  Rng rng(seed, Stream::kInit);
  net.init(rng);
  return MlpPolicy(std::move(net), info.discrete);
}
}  // namespace

TEST_CASE("mutation touches the expected fraction of weights with the expected spread", "[evo]") {
  const int n = 20000;
  std::vector<float> parent(n), child(n);
  for (int i = 0; i < n; ++i) parent[i] = 0.001f * (i % 100);
  for (double mut_p : {0.75, 0.4, 0.1}) {
    Rng rng(5, Stream::kMutation, static_cast<uint64_t>(mut_p * 100));
    mutate(parent.data(), child.data(), n, mut_p, 0.1, rng);
    int changed = 0;
    double s2 = 0;
    for (int i = 0; i < n; ++i) {
      double d = child[i] - parent[i];
      if (d != 0.0) ++changed, s2 += d * d;
    }
    // exactly round(mut_p * n) distinct weights (a zero draw is measure-zero)
    CHECK(changed == static_cast<int>(std::lround(mut_p * n)));
    // std of the added noise within 3% of mut_v (sampling error ~ 1/sqrt(2k) < 1.6%)
    CHECK(std::sqrt(s2 / changed) == Approx(0.1).epsilon(0.03));
  }
  // same stream -> same child; another stream -> another child
  std::vector<float> a(n), b(n), c(n);
  Rng r1(1, Stream::kMutation, 3), r2(1, Stream::kMutation, 3), r3(1, Stream::kMutation, 4);
  mutate(parent.data(), a.data(), n, 0.4, 0.1, r1);
  mutate(parent.data(), b.data(), n, 0.4, 0.1, r2);
  mutate(parent.data(), c.data(), n, 0.4, 0.1, r3);
  CHECK(a == b);
  CHECK(a != c);
}

TEST_CASE("mut_p follows the success-rate thresholds", "[evo]") {
  // the paper's mut_p = {0.75, 0.4, 0.1}; our default thresholds at success rates 0.3 and 0.7
  // (genetic.sr_mid, genetic.sr_high), each threshold belonging to the band above it
  GeneticConfig g;
  CHECK(g.mut_p(0.0) == 0.75);
  CHECK(g.mut_p(0.29) == 0.75);
  CHECK(g.mut_p(0.3) == 0.4);
  CHECK(g.mut_p(0.69) == 0.4);
  CHECK(g.mut_p(0.7) == 0.1);
  CHECK(g.mut_p(1.0) == 0.1);
}

TEST_CASE("a genetic evaluation gives identical fitness on 1 and 2 threads", "[evo]") {
  for (const TaskSpec& spec : task_specs()) {
    DYNAMIC_SECTION(spec.name) {
      auto scene = Scene::load(default_scene_path(spec));
      GeneticConfig cfg;
      cfg.eval_episodes = 3;
      auto probe = spec.make(scene);
      const TaskInfo& info = probe->info();
      MlpPolicy policy = make_policy(info, 11);
      const int n = policy.genome_size(), nmembers = 4;
      std::vector<float> genomes(static_cast<size_t>(n) * nmembers);
      std::copy(policy.genome(), policy.genome() + n, genomes.begin());
      for (int c = 1; c < nmembers; ++c) {
        Rng rng(3, Stream::kMutation, 0, c);
        mutate(policy.genome(), genomes.data() + c * n, n, 0.75, 0.5, rng);
      }
      SupeRl one(spec, scene, cfg, 99, 1), two(spec, scene, cfg, 99, 2);
      auto r1 = one.evaluate(policy, genomes, nmembers, cfg.eval_episodes, 0, true);
      auto r2 = two.evaluate(policy, genomes, nmembers, cfg.eval_episodes, 0, true);
      REQUIRE(r1.size() == r2.size());
      bool members_differ = false;
      for (int m = 0; m < nmembers; ++m) {
        CHECK(r1[m].fitness == r2[m].fitness);
        CHECK(r1[m].reward == r2[m].reward);  // bitwise: same episodes, same order of sums
        CHECK(r1[m].steps == r2[m].steps);
        members_differ |= r1[m].steps != r1[0].steps || r1[m].dense_reward != r1[0].dense_reward;
        CHECK(r1[m].dense_reward == r2[m].dense_reward);
      }
      CHECK(members_differ);  // the children really are different policies
    }
  }
}

TEST_CASE("a NaN genome: every evaluation episode ends as diverged, no action reaches the physics",
          "[evo]") {
  // discrete policies (Rainbow's Q values, PPO's logits) and the continuous PPO mean alike
  struct Case {
    const char* task;
    bool rainbow;
  };
  for (const Case& c : {Case{"indoor", true}, Case{"indoor", false}, Case{"aquatic", false}}) {
    DYNAMIC_SECTION(c.task << (c.rainbow ? " rainbow" : " ppo")) {
      const TaskSpec& spec = task_spec(c.task);
      auto scene = Scene::load(default_scene_path(spec));
      const TaskInfo info = spec.make(scene)->info();
      std::unique_ptr<Learner> learner =
          c.rainbow ? make_rainbow(info, RainbowConfig{}, 5) : make_ppo(info, PpoConfig{}, 5);
      std::unique_ptr<Policy> policy = learner->make_policy();
      const int n = policy->genome_size();
      std::vector<float> genomes(policy->genome(), policy->genome() + n);
      // the output layer's last bias (a ReLU hidden layer would swallow a NaN weight: max(0, NaN)
      // is 0 there, and the output stays finite)
      genomes[n - 1] = std::nanf("");
      // the greedy action of the broken network is flagged, not a valid index or value
      std::copy(genomes.begin(), genomes.end(), policy->genome());
      std::vector<float> obs(info.nobs, 0.5f), values(info.nact, 0.0f);
      int index = 0;
      policy->act(obs.data(), &index, values.data());
      CHECK_FALSE(action_finite(info.discrete, index, values.data(), info.nact));
      GeneticConfig cfg;
      cfg.eval_episodes = 3;
      SupeRl ev(spec, scene, cfg, 99, 1);
      auto r = ev.evaluate(*policy, genomes, 1, cfg.eval_episodes, 0, true);
      REQUIRE(r.size() == 1);
      CHECK(r[0].fitness == 0);
      CHECK(r[0].diverged == cfg.eval_episodes);
      CHECK(r[0].steps == cfg.eval_episodes);  // one step each: the first action is refused
      CHECK(std::isfinite(r[0].reward));
    }
  }
}
