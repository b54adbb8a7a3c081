// CEM-TD3: the log-rank weights, the antithetic samples, the distribution's update by hand, and
// TD3's gradient phase raising the critic's value of the sample it trains
#include <catch2/catch.hpp>

#include <cmath>

#include "evo/cem/cem.h"
#include "sim/registry.h"

using namespace superl;
using Catch::Detail::Approx;

namespace {
CemConfig small_cem() {
  CemConfig c;
  c.population = 4;
  c.n_grad = 2;
  c.hidden = 16;
  c.batch_size = 32;
  c.buffer_size = 5000;
  return c;
}
}  // namespace

TEST_CASE("CEM's log-rank weights: log((K+1)/i) normalised", "[cem]") {
  // CEM-RL's K = 5: about 0.430, 0.263, 0.166, 0.097, 0.044
  const std::vector<double> w = cem_weights(5);
  const double s = std::log(6.0) + std::log(3.0) + std::log(2.0) + std::log(1.5) + std::log(1.2);
  CHECK(w[0] == Approx(std::log(6.0) / s));
  CHECK(w[4] == Approx(std::log(1.2) / s));
  CHECK(w[0] == Approx(0.430).margin(5e-4));
  CHECK(w[1] == Approx(0.263).margin(5e-4));
  CHECK(w[2] == Approx(0.166).margin(5e-4));
  CHECK(w[3] == Approx(0.097).margin(5e-4));
  CHECK(w[4] == Approx(0.044).margin(5e-4));
}

TEST_CASE("CEM's samples are antithetic with the variance's scale; its update by hand", "[cem]") {
  LoadedTask lt = load_task("aquatic");
  const CemConfig cfg = small_cem();
  Cem cem(task_spec("aquatic"), lt.scene, cfg, 3, 1);
  const std::vector<float> mu = cem.mu();
  const size_t n = mu.size();
  const std::vector<std::vector<float>> x = cem.ask(0);
  REQUIRE(x.size() == 4u);
  double sq = 0.0;
  for (size_t j = 0; j < n; ++j) {
    // x_i = mu + e, x_{i+2} = mu - e
    CHECK(x[0][j] + x[2][j] == Approx(2.0 * mu[j]).margin(1e-6));
    CHECK(x[1][j] + x[3][j] == Approx(2.0 * mu[j]).margin(1e-6));
    sq += (x[0][j] - mu[j]) * (x[0][j] - mu[j]) + (x[1][j] - mu[j]) * (x[1][j] - mu[j]);
  }
  CHECK(std::sqrt(sq / (2 * n)) == Approx(std::sqrt(cfg.sigma_init)).epsilon(0.05));
  CHECK(cem.ask(1) != x);  // each generation its own draws

  // fitness 1, 4, 3, 2: the top two are samples 1 and 2, weights log 3 / log 4.5 and
  // log 1.5 / log 4.5; damp = 0.95 * 1e-3 + 0.05 * 1e-5; cov = (1/2) sum w (x - mu_old)^2 + damp
  cem.tell(x, {1.0, 4.0, 3.0, 2.0});
  const double w0 = std::log(3.0) / std::log(4.5), w1 = std::log(1.5) / std::log(4.5);
  const double damp = 0.95e-3 + 0.05e-5;
  CHECK(cem.damp() == Approx(damp));
  for (size_t j = 0; j < n; j += 7) {
    CHECK(cem.mu()[j] == Approx(w0 * x[1][j] + w1 * x[2][j]).margin(1e-6));
    const double d1 = x[1][j] - mu[j], d2 = x[2][j] - mu[j];
    CHECK(cem.cov()[j] == Approx((w0 * d1 * d1 + w1 * d2 * d2) / 2 + damp).epsilon(1e-4));
  }
}

TEST_CASE("TD3's gradient phase for a CEM sample raises the critic's value of its actions",
          "[cem]") {
  LoadedTask lt = load_task("aquatic");
  CemConfig cfg = small_cem();
  Cem cem(task_spec("aquatic"), lt.scene, cfg, 4, 1);
  Td3Learner& td3 = cem.td3();
  // a replay of some steps: one generation's evaluation
  GenerationContext ctx;
  const GenerationReport g0 = cem.generation(nullptr, ctx);
  REQUIRE(td3.replay().size() > 100);
  std::vector<float> genome = cem.mu();
  // what the run reports: mu after the update, on its own test episodes, none in replay
  REQUIRE(g0.champion);
  CHECK(std::vector<float>(g0.champion->genome(),
                           g0.champion->genome() + g0.champion->genome_size()) == genome);
  CHECK(g0.champion_episodes.size() == static_cast<size_t>(cfg.test_episodes));
  long steps = 0;
  for (const MemberResult& m : g0.members) steps += m.steps;
  CHECK(td3.replay().size() == steps);
  // the critic's mean value of the sample's actions on the first 64 stored states
  auto value = [&](const std::vector<float>& g) {
    Mlp actor = td3.actor().net;
    std::copy(g.begin(), g.end(), actor.params());
    const int nobs = td3.replay().nobs(), nact = actor.nout();
    double sum = 0.0;
    for (int i = 0; i < 64; ++i) {
      std::vector<float> x(nobs + nact);
      std::copy(td3.replay().obs(i), td3.replay().obs(i) + nobs, x.begin());
      actor.forward(td3.replay().obs(i), x.data() + nobs);
      float q = 0.0f;
      td3.critics()[0].net.forward(x.data(), &q);
      sum += q;
    }
    return sum / 64;
  };
  // the critic first, then hold it: the actor steps alone must raise Q1
  td3.improve(genome.data(), 200, 0);
  const std::vector<float> critic(td3.critics()[0].net.params(),
                                  td3.critics()[0].net.params() + td3.critics()[0].net.nparams());
  const double before = value(genome);
  const long updates = td3.updates();
  td3.improve(genome.data(), 0, 200);
  CHECK(value(genome) > before);
  CHECK(td3.updates() == updates);  // no critic step
  CHECK(std::equal(critic.begin(), critic.end(), td3.critics()[0].net.params()));
  CHECK(genome != cem.mu());
}
