// PPO: GAE and the clipped losses against hand-computed cases, distributions against closed
// forms, hand-written gradients against finite differences, learning on tiny problems,
// determinism and the genetic soft update
#include <algorithm>
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <cstring>
#include <vector>

#include "core/config.h"
#include "core/error.h"
#include "rl/distributions.h"
#include "rl/ppo/ppo.h"

using namespace superl;

namespace {

// ---- a 1-D "move to the target" toy: obs = target offset, the action moves a point ----------
// continuous: a in [-1,1] moves by kMove * a; discrete: actions {left, stay, right} move by
// -kMove, 0, +kMove. +1 on reaching within kRadius (terminal), -0.01 per other step, a
// truncation after kMaxSteps. Targets are 0.3..1.0 away on either side, so the initial
// (near-zero mean, near-uniform) policy almost never reaches them greedily.
struct PointToy {
  static constexpr float kMove = 0.2f, kRadius = 0.1f, kStepPenalty = -0.01f;
  static constexpr int kMaxSteps = 30;
  float x = 0.0f, goal = 0.0f;
  int steps = 0;
  void reset(Rng& rng) {
    x = 0.0f;
    const double side = rng.uniform() < 0.5 ? -1.0 : 1.0;
    goal = static_cast<float>(side * rng.uniform(0.3, 1.0));
    steps = 0;
  }
  void observe(float* obs) const { obs[0] = goal - x; }
  // returns the reward; sets terminal (reached) or truncated (timeout)
  float step(float move, bool* terminal, bool* truncated) {
    x += kMove * move;
    ++steps;
    *terminal = std::abs(goal - x) < kRadius;
    *truncated = !*terminal && steps >= kMaxSteps;
    return *terminal ? 1.0f : kStepPenalty;
  }
};

TaskInfo toy_info(bool discrete) {
  TaskInfo info;
  info.name = discrete ? "toy_discrete" : "toy_continuous";
  info.nobs = 1;
  info.nact = discrete ? 3 : 1;
  info.discrete = discrete;
  info.obs_low = {-2.0f};
  info.obs_high = {2.0f};
  info.max_steps = PointToy::kMaxSteps;
  return info;
}

float move_of(bool discrete, int index, const float* values) {
  return discrete ? static_cast<float>(index - 1) : values[0];
}

// fraction of `episodes` fixed evaluation episodes the greedy policy solves
double greedy_success(const Learner& learner, bool discrete, int episodes) {
  auto policy = learner.make_policy();
  int solved = 0;
  for (int e = 0; e < episodes; ++e) {
    Rng episode_rng(1234, Stream::kEvaluation, e);
    PointToy env;
    env.reset(episode_rng);
    bool terminal = false, truncated = false;
    while (!terminal && !truncated) {
      float obs[1], values[1] = {0.0f};
      int index = 0;
      env.observe(obs);
      policy->act(obs, &index, values);
      env.step(move_of(discrete, index, values), &terminal, &truncated);
    }
    solved += terminal ? 1 : 0;
  }
  return static_cast<double>(solved) / episodes;
}

// trains for `steps` environment steps with explicit streams; returns training episodes run
int train_toy(Learner& learner, bool discrete, int steps, uint64_t seed) {
  Rng action_rng(seed, Stream::kAction, 0);
  PointToy env;
  int episode = 0;
  Rng episode_rng(seed, Stream::kEpisode, episode);
  env.reset(episode_rng);
  float obs[1], next_obs[1], values[1];
  for (int s = 0; s < steps; ++s) {
    int index = 0;
    env.observe(obs);
    learner.act(obs, action_rng, &index, values, 0);
    bool terminal = false, truncated = false;
    const float reward = env.step(move_of(discrete, index, values), &terminal, &truncated);
    env.observe(next_obs);
    Transition t;
    t.obs = obs;
    t.action = index;
    t.values = discrete ? nullptr : values;
    t.reward = reward;
    t.next_obs = next_obs;
    t.terminal = terminal;
    t.truncated = truncated;
    learner.observe(t);
    if (terminal || truncated) {
      learner.end_episode(terminal, 0.0, 0);
      ++episode;
      episode_rng = Rng(seed, Stream::kEpisode, episode);
      env.reset(episode_rng);
    }
  }
  return episode;
}

// the categorical policy's entropy over log(nact), by hand from the actor's logits (softmax
// shifted by the largest logit), averaged over target offsets +-0.3 .. +-1.0 (where the toy's
// targets start), 0.1 apart
double normalised_entropy(PpoLearner& learner) {
  Mlp& actor = learner.actor();
  const int nact = actor.nout();
  std::vector<float> logits(nact);
  double sum = 0.0;
  int n = 0;
  for (int k = 3; k <= 10; ++k)
    for (int side : {-1, 1}) {
      const float obs[1] = {0.1f * side * k};
      actor.forward(obs, logits.data());
      const double top = *std::max_element(logits.begin(), logits.end());
      double z = 0.0, h = 0.0;
      for (float l : logits) z += std::exp(l - top);
      for (float l : logits) {
        const double p = std::exp(l - top) / z;
        if (p > 0.0) h -= p * std::log(p);
      }
      sum += h / std::log(static_cast<double>(nact));
      ++n;
    }
  return sum / n;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

// ---------------------------------------------------------------------------------------------

TEST_CASE("GAE matches a hand-computed sequence with a terminal and a truncation", "[ppo]") {
  // t:            0     1 (terminal)  2     3 (truncated)  4 (rollout end)
  const float rewards[] = {1.0f, 0.0f, 2.0f, 0.0f, 1.0f};
  const float values[] = {0.5f, 1.0f, 0.2f, 0.4f, 0.3f};
  // V(s_{t+1}); the 7 at the terminal must be ignored; the 5 at the truncation is V of the
  // state the timeout cut off, which is not the next row's state
  const float next_values[] = {1.0f, 7.0f, 0.4f, 5.0f, 0.6f};
  const uint8_t terminal[] = {0, 1, 0, 0, 0};
  const uint8_t truncated[] = {0, 0, 0, 1, 0};
  float adv[5], ret[5];
  compute_gae(adv, ret, rewards, values, next_values, terminal, truncated, 5, 0.9, 0.8);
  // by hand, gamma = 0.9, gamma*lambda = 0.72:
  //   A4 = 1 + 0.9*0.6 - 0.3            = 1.24   (bootstrap at the rollout end)
  //   A3 = 0 + 0.9*5.0 - 0.4            = 4.1    (bootstrap, segment cut)
  //   A2 = 2 + 0.9*0.4 - 0.2 + 0.72*4.1 = 5.112
  //   A1 = 0 + 0       - 1.0            = -1.0   (terminal: no bootstrap, segment cut)
  //   A0 = 1 + 0.9*1.0 - 0.5 + 0.72*-1  = 0.68
  const float expected_adv[] = {0.68f, -1.0f, 5.112f, 4.1f, 1.24f};
  const float tol = 1e-5f;  // float storage of double arithmetic
  for (int t = 0; t < 5; ++t) {
    INFO("t = " << t);
    CHECK(std::abs(adv[t] - expected_adv[t]) < tol);
    CHECK(std::abs(ret[t] - (expected_adv[t] + values[t])) < tol);
  }
}

TEST_CASE("clipped surrogate loss and gradient match hand-computed cases", "[ppo]") {
  const double clip = 0.2, tol = 1e-12;
  struct Case {
    double ratio, advantage, loss, grad;
    bool clipped;
  };
  const Case cases[] = {
      {1.1, 2.0, -2.2, -2.2, false},  // inside the range, A > 0: -r A, d/dlogp = -A r
      {1.5, 2.0, -2.4, 0.0, true},    // above 1+eps, A > 0: clipped to -(1.2)*2, no gradient
      {1.5, -1.0, 1.5, 1.5, false},   // above 1+eps, A < 0: the unclipped term is the min
      {0.5, -1.0, 0.8, 0.0, true},    // below 1-eps, A < 0: clipped to -(0.8)*(-1)
      {0.5, 2.0, -1.0, -1.0, false},  // below 1-eps, A > 0: unclipped, -A r
      {0.9, -3.0, 2.7, 2.7, false},   // inside, A < 0
  };
  for (const Case& c : cases) {
    INFO("ratio " << c.ratio << " advantage " << c.advantage);
    const double logp_old = -1.3;
    const SurrogateTerm s = clipped_surrogate(logp_old + std::log(c.ratio), logp_old, c.advantage, clip);
    CHECK(std::abs(s.ratio - c.ratio) < tol);
    CHECK(std::abs(s.loss - c.loss) < tol);
    CHECK(std::abs(s.dloss_dlogp - c.grad) < tol);
    CHECK(s.clipped == c.clipped);
    // and the gradient is the derivative of the loss (central differences in log space)
    const double h = 1e-6;
    const double fd = (clipped_surrogate(logp_old + std::log(c.ratio) + h, logp_old, c.advantage, clip).loss -
                       clipped_surrogate(logp_old + std::log(c.ratio) - h, logp_old, c.advantage, clip).loss) /
                      (2 * h);
    CHECK(std::abs(fd - s.dloss_dlogp) < 1e-6);
  }
}

TEST_CASE("value loss with and without clipping matches hand-computed cases", "[ppo]") {
  const double clip = 0.2, tol = 1e-12;
  // v moved 0.5 from v_old towards... away from R: v_clip = 0.7 is worse (1.69 > 1): its loss, no grad
  ValueTerm a = value_loss(1.0, 0.5, 2.0, clip, true);
  CHECK(std::abs(a.loss - 0.5 * 1.69) < tol);
  CHECK(std::abs(a.dloss_dvalue) < tol);
  // v moved 0.1 (inside the clip): plain 0.5 (v-R)^2
  ValueTerm b = value_loss(1.0, 0.9, 2.0, clip, true);
  CHECK(std::abs(b.loss - 0.5) < tol);
  CHECK(std::abs(b.dloss_dvalue + 1.0) < tol);
  // v moved 0.5 but the unclipped loss is the larger: it counts, with its gradient
  ValueTerm c = value_loss(1.0, 0.5, 0.0, clip, true);
  CHECK(std::abs(c.loss - 0.5) < tol);
  CHECK(std::abs(c.dloss_dvalue - 1.0) < tol);
  // no clipping
  ValueTerm d = value_loss(1.0, 0.5, 3.0, clip, false);
  CHECK(std::abs(d.loss - 2.0) < tol);
  CHECK(std::abs(d.dloss_dvalue + 2.0) < tol);
}

TEST_CASE("Gaussian and categorical helpers match closed forms", "[ppo]") {
  const float x[] = {0.3f, -1.0f}, mean[] = {0.1f, 0.5f}, log_std[] = {-0.5f, 0.2f};
  const double pi = 3.14159265358979323846, e = 2.71828182845904523536;
  // log of the product of the two 1-D densities exp(-(x-m)^2 / (2 s^2)) / (s sqrt(2 pi))
  double density = 1.0, entropy = 0.0;
  for (int i = 0; i < 2; ++i) {
    const double s = std::exp(static_cast<double>(log_std[i]));
    const double d = static_cast<double>(x[i]) - mean[i];
    density *= std::exp(-d * d / (2 * s * s)) / (s * std::sqrt(2 * pi));
    entropy += 0.5 * std::log(2 * pi * e * s * s);
  }
  CHECK(gaussian_log_prob(x, mean, log_std, 2) == Approx(std::log(density)).epsilon(1e-6));
  CHECK(gaussian_entropy(log_std, 2) == Approx(entropy).epsilon(1e-6));

  // derivatives against central differences of the log-density
  float dmean[2], dls[2];
  gaussian_log_prob_grad(x, mean, log_std, 2, dmean, dls);
  const float h = 1e-3f;
  for (int i = 0; i < 2; ++i) {
    float mp[2] = {mean[0], mean[1]}, mm[2] = {mean[0], mean[1]};
    mp[i] += h, mm[i] -= h;
    float lp[2] = {log_std[0], log_std[1]}, lm[2] = {log_std[0], log_std[1]};
    lp[i] += h, lm[i] -= h;
    const double fd_mean = (gaussian_log_prob(x, mp, log_std, 2) - gaussian_log_prob(x, mm, log_std, 2)) / (2 * h);
    const double fd_ls = (gaussian_log_prob(x, mean, lp, 2) - gaussian_log_prob(x, mean, lm, 2)) / (2 * h);
    CHECK(dmean[i] == Approx(fd_mean).epsilon(1e-3));
    CHECK(dls[i] == Approx(fd_ls).epsilon(1e-3));
  }

  // samples: moments and E[-log p] = H (Monte Carlo, 40000 draws: 5 sigma ~ 0.025 std units)
  Rng rng(5, Stream::kTest);
  const int n = 40000;
  double sum[2] = {0, 0}, sq[2] = {0, 0}, neg_logp = 0.0;
  float sample[2];
  for (int k = 0; k < n; ++k) {
    gaussian_sample(mean, log_std, 2, rng, sample);
    for (int i = 0; i < 2; ++i) sum[i] += sample[i], sq[i] += sample[i] * sample[i];
    neg_logp -= gaussian_log_prob(sample, mean, log_std, 2);
  }
  for (int i = 0; i < 2; ++i) {
    const double s = std::exp(static_cast<double>(log_std[i]));
    const double m = sum[i] / n, sd = std::sqrt(sq[i] / n - m * m);
    CHECK(std::abs(m - mean[i]) < 0.025 * s);
    CHECK(std::abs(sd - s) < 0.025 * s);
  }
  CHECK(std::abs(neg_logp / n - entropy) < 0.02);

  // categorical: softmax, entropy, gradients, sampling frequencies
  const float logits[] = {1.0f, -0.5f, 2.0f, 0.0f};
  double z = 0.0;
  for (float l : logits) z += std::exp(static_cast<double>(l));
  float logp[4];
  log_softmax(logits, 4, logp);
  double h_direct = 0.0;
  for (int k = 0; k < 4; ++k) {
    const double p = std::exp(static_cast<double>(logits[k])) / z;
    CHECK(logp[k] == Approx(std::log(p)).epsilon(1e-6));
    h_direct -= p * std::log(p);
  }
  CHECK(categorical_entropy(logp, 4) == Approx(h_direct).epsilon(1e-6));
  float dh[4], dlp[4];
  categorical_entropy_grad(logp, 4, dh);
  categorical_log_prob_grad(logp, 4, 2, dlp);
  for (int k = 0; k < 4; ++k) {
    float up[4], dn[4], lup[4], ldn[4];
    std::memcpy(up, logits, sizeof up), std::memcpy(dn, logits, sizeof dn);
    up[k] += h, dn[k] -= h;
    log_softmax(up, 4, lup), log_softmax(dn, 4, ldn);
    CHECK(dh[k] == Approx((categorical_entropy(lup, 4) - categorical_entropy(ldn, 4)) / (2 * h)).margin(1e-3));
    CHECK(dlp[k] == Approx((lup[2] - ldn[2]) / (2 * h)).margin(1e-3));
  }
  int counts[4] = {0, 0, 0, 0};
  for (int k = 0; k < n; ++k) ++counts[categorical_sample(logp, 4, rng)];
  for (int k = 0; k < 4; ++k) {
    const double p = std::exp(static_cast<double>(logp[k]));
    CHECK(std::abs(counts[k] / static_cast<double>(n) - p) < 5 * std::sqrt(p * (1 - p) / n));
  }
  CHECK(argmax(logits, 4) == 2);
}

TEST_CASE("PPO minibatch gradients equal finite differences of its loss", "[ppo]") {
  for (bool discrete : {false, true}) {
    INFO((discrete ? "categorical" : "Gaussian"));
    PpoConfig cfg;
    cfg.horizon = 128;  // larger than the steps fed: no update runs
    cfg.minibatch = 32;
    cfg.entropy_coef = 0.05;  // exercise the entropy terms of both policies
    cfg.entropy_coef_discrete = 0.05;
    PpoLearner learner(toy_info(discrete), cfg, 17);
    train_toy(learner, discrete, 100, 3);
    REQUIRE(learner.rollout_size() == 100);
    learner.finish_rollout();
    // move the networks away from the behaviour policy so ratios and value clips are not trivial
    Rng noise(9, Stream::kTest);
    for (int i = 0; i < learner.actor().nparams(); ++i)
      learner.actor().params()[i] += static_cast<float>(noise.uniform(-0.05, 0.05));
    for (int i = 0; i < learner.critic().nparams(); ++i)
      learner.critic().params()[i] += static_cast<float>(noise.uniform(-0.05, 0.05));
    for (float& l : learner.log_std()) l += 0.1f;
    std::vector<int> idx(cfg.minibatch);
    for (int j = 0; j < cfg.minibatch; ++j) idx[j] = (j * 3) % 100;

    const PpoMinibatchStats base = learner.minibatch_gradients(idx.data(), cfg.minibatch);
    const std::vector<float> ga(learner.actor_grad().begin(), learner.actor_grad().end()),
        gl(learner.log_std_grad().begin(), learner.log_std_grad().end()),
        gc(learner.critic_grad().begin(), learner.critic_grad().end());
    auto loss = [&]() { return learner.minibatch_gradients(idx.data(), cfg.minibatch).total_loss; };
    // relative L2 error over a whole buffer; the loss has kinks (clip), so compare vectors,
    // not single elements that may straddle one
    auto check = [&](float* params, const std::vector<float>& g, int n, const char* what) {
      const float h = 1e-3f;
      double err = 0.0, norm = 0.0;
      const int stride = std::max(1, n / 150);  // ~150 weights per network keep the test fast
      for (int i = 0; i < n; i += stride) {
        const float keep = params[i];
        params[i] = keep + h;
        const double up = loss();
        params[i] = keep - h;
        const double dn = loss();
        params[i] = keep;
        const double fd = (up - dn) / (2 * h);
        err += (fd - g[i]) * (fd - g[i]);
        norm += fd * fd;
      }
      INFO(what << ": relative error " << std::sqrt(err / norm) << " of |g| " << std::sqrt(norm));
      CHECK(norm > 1e-8);
      CHECK(std::sqrt(err / norm) < 2e-2);  // float forward passes, h = 1e-3
    };
    check(learner.actor().params(), ga, learner.actor().nparams(), "actor");
    check(learner.critic().params(), gc, learner.critic().nparams(), "critic");
    if (!discrete) check(learner.log_std().data(), gl, 1, "log_std");
    CHECK(std::isfinite(base.total_loss));
  }
}

TEST_CASE("PPO learns a 1-D continuous move-to-target toy", "[ppo]") {
  const auto t0 = std::chrono::steady_clock::now();
  PpoConfig cfg;
  PpoLearner learner(toy_info(false), cfg, 1);
  const double before = greedy_success(learner, false, 50);
  const double std_before = learner.exploration();
  train_toy(learner, false, 12000, 1);
  const double after = greedy_success(learner, false, 50);
  const double secs = seconds_since(t0);
  INFO("greedy success " << before << " -> " << after << ", std " << std_before << " -> "
       << learner.exploration() << ", " << learner.updates() << " gradient steps, " << secs << " s");
  CHECK(before < 0.2);
  CHECK(after >= 0.9);
  CHECK(learner.updates() == 12000 / cfg.horizon * cfg.epochs * (cfg.horizon / cfg.minibatch));
  CHECK(learner.skipped_updates() == 0);
  const LearnerStats s = learner.stats();
  bool has_std = false;
  for (const auto& [key, value] : s.values) {
    CHECK(std::isfinite(value));
    has_std = has_std || key == "charts/policy_std";
  }
  CHECK(has_std);
}

TEST_CASE("PPO learns the discrete toy with a categorical policy", "[ppo]") {
  const auto t0 = std::chrono::steady_clock::now();
  PpoConfig cfg;
  PpoLearner learner(toy_info(true), cfg, 2);
  const double before = greedy_success(learner, true, 50);
  const double entropy_before = normalised_entropy(learner);
  train_toy(learner, true, 12000, 2);
  const double after = greedy_success(learner, true, 50);
  const double entropy_after = normalised_entropy(learner);
  const double secs = seconds_since(t0);
  INFO("greedy success " << before << " -> " << after << ", normalised entropy (by hand) "
       << entropy_before << " -> " << entropy_after << ", last update's " << learner.exploration()
       << ", " << secs << " s");
  // the near-uniform initial logits make the greedy action whatever argmax ties to: < 60%
  CHECK(before < 0.6);
  CHECK(after >= 0.9);
  // near-zero initial logits: entropy 1 - O(logit^2) of the uniform policy's (measured 0.999999)
  CHECK(entropy_before == Approx(1.0).margin(0.01));
  // trained, the policy moves the right way from every start offset with p > 0.98: below
  // H(0.98, 0.01, 0.01) / log 3 = 0.102 (measured 0.0002); the learner's own metric, the last
  // update's mean over its minibatch states, says the same
  CHECK(entropy_after < 0.1);
  CHECK(learner.exploration() >= 0.0);
  CHECK(learner.exploration() < 0.1);
}

TEST_CASE("PPO is bit-identical for the same seed", "[ppo]") {
  for (bool discrete : {false, true}) {
    auto a = make_ppo(toy_info(discrete), PpoConfig{}, 7);
    auto b = make_ppo(toy_info(discrete), PpoConfig{}, 7);
    auto c = make_ppo(toy_info(discrete), PpoConfig{}, 8);
    train_toy(*a, discrete, 2000, 7);
    train_toy(*b, discrete, 2000, 7);
    train_toy(*c, discrete, 2000, 8);
    REQUIRE(a->updates() > 0);
    REQUIRE(a->genome_size() == b->genome_size());
    CHECK(std::memcmp(a->genome(), b->genome(), sizeof(float) * a->genome_size()) == 0);
    CHECK(a->exploration() == b->exploration());
    CHECK(std::memcmp(a->genome(), c->genome(), sizeof(float) * a->genome_size()) != 0);
  }
}

TEST_CASE("PPO genome, policy and genetic soft update", "[ppo]") {
  PpoConfig cfg;
  PpoLearner learner(toy_info(false), cfg, 3);
  // the genome is the paper's actor shape on this task: 1-32-32-1 tanh
  CHECK(learner.genome_size() == (1 * 32 + 32) + (32 * 32 + 32) + (32 * 1 + 1));
  CHECK(learner.genome() == learner.actor().params());
  CHECK_FALSE(learner.add_experience({}));
  train_toy(learner, false, 600, 3);  // some training so that Adam has moments

  // the greedy policy is the actor mean
  auto policy = learner.make_policy();
  REQUIRE(policy->genome_size() == learner.genome_size());
  REQUIRE(policy->network() != nullptr);
  CHECK(policy->network()->same_shape(learner.actor()));
  CHECK(policy->network()->params() == policy->genome());
  const float obs[1] = {0.4f};
  float mean[1], act[1];
  learner.actor().forward(obs, mean);
  policy->act(obs, nullptr, act);
  CHECK(act[0] == mean[0]);

  // theta = tau*theta + (1-tau)*best for every rule; critic and log-std stay
  const int n = learner.genome_size();
  std::vector<float> theta(learner.genome(), learner.genome() + n), best(n);
  Rng rng(4, Stream::kTest);
  for (auto& w : best) w = static_cast<float>(rng.uniform(-1, 1));
  const std::vector<float> critic(learner.critic().params(),
                                  learner.critic().params() + learner.critic().nparams());
  const std::vector<float> log_std = learner.log_std();
  const float tau = 0.3f;
  learner.genetic_update(best.data(), GeneticRule::kSoftBoth, tau);
  for (int i = 0; i < n; ++i) {
    const float expected = tau * theta[i] + (1.0f - tau) * best[i];
    REQUIRE(learner.genome()[i] == Approx(expected).margin(1e-6));
  }
  CHECK(std::memcmp(critic.data(), learner.critic().params(), sizeof(float) * critic.size()) == 0);
  CHECK(learner.log_std() == log_std);
  CHECK(learner.genetic_updates() == 1);
  // the copy rule is the same soft update for PPO (no target network)
  std::vector<float> theta2(learner.genome(), learner.genome() + n);
  learner.genetic_update(best.data(), GeneticRule::kCopyAgentSoftTarget, 0.5);
  for (int i = 0; i < n; ++i)
    REQUIRE(learner.genome()[i] == Approx(0.5f * theta2[i] + 0.5f * best[i]).margin(1e-6));
  // the policy made earlier kept its own copy
  CHECK(std::memcmp(policy->genome(), theta.data(), sizeof(float) * n) == 0);
  // a non-finite genome is refused, counted, and leaves the actor alone
  std::vector<float> theta3(learner.genome(), learner.genome() + n);
  best[5] = NAN;
  learner.genetic_update(best.data(), GeneticRule::kSoftBoth, tau);
  CHECK(std::memcmp(theta3.data(), learner.genome(), sizeof(float) * n) == 0);
  CHECK(learner.skipped_updates() == 1);
  // and training goes on from the updated actor
  const long before = learner.updates();
  train_toy(learner, false, 512, 4);
  CHECK(learner.updates() > before);
  CHECK(all_finite(learner.genome(), n));
}

TEST_CASE("PPO rejects non-finite steps and keeps training finite", "[ppo]") {
  PpoConfig cfg;
  PpoLearner learner(toy_info(false), cfg, 5);
  Rng rng(5, Stream::kAction);
  const float bad[1] = {NAN};
  float values[1] = {0.5f};
  learner.act(bad, rng, nullptr, values, 0);
  CHECK(values[0] == 0.0f);  // a neutral action, not NaN
  Transition t;
  t.obs = bad;
  t.next_obs = bad;
  t.values = values;
  learner.observe(t);
  CHECK(learner.rollout_size() == 0);
  CHECK(learner.rejected_steps() == 2);
  train_toy(learner, false, 1024, 5);
  CHECK(learner.skipped_updates() == 0);
  CHECK(all_finite(learner.genome(), learner.genome_size()));
}

TEST_CASE("PPO config binds every field under ppo. and rejects bad values", "[ppo]") {
  PpoConfig cfg;
  Config c;
  cfg.bind(c);
  for (const char* key : {"ppo.horizon", "ppo.minibatch", "ppo.epochs", "ppo.gamma", "ppo.gae_lambda",
                          "ppo.clip", "ppo.clip_value", "ppo.value_coef", "ppo.entropy_coef",
                          "ppo.actor_lr", "ppo.critic_lr", "ppo.max_grad_norm", "ppo.init_log_std",
                          "ppo.normalize_advantages", "ppo.actor_hidden", "ppo.critic_hidden"})
    CHECK(c.has(key));
  for (const auto& key : c.keys()) CHECK(key.rfind("ppo.", 0) == 0);
  CHECK(c.keys().size() == 34);  // a new field must be bound (and counted here)
  c.set("ppo.clip=0.1");
  CHECK(cfg.clip == 0.1);
  CHECK_THROWS_AS(c.set("ppo.clip=-1"), UsageError);
  CHECK_THROWS_AS(c.set("ppo.gamma=1.5"), UsageError);
  CHECK_THROWS_AS(c.set("ppo.horizon=0"), UsageError);
  CHECK_THROWS_AS(c.set("ppo.minibatch=abc"), UsageError);
  c.set("ppo.minibatch=512");  // in range, but larger than the horizon: make_ppo refuses
  CHECK_THROWS_AS(make_ppo(toy_info(false), cfg, 1), UsageError);
  PpoConfig bad_std;
  bad_std.init_log_std = 2.0;  // above max_log_std
  CHECK_THROWS_AS(make_ppo(toy_info(false), bad_std, 1), UsageError);
}
