// PPO's plumbing against hand-computed values: what observe() stores and finish_rollout()
// bootstraps for a scripted rollout with a success, a collision, a timeout and a diverged step
// (trainer.cc never observes a diverged step), the advantage normalisation convention, the
// gradient-norm clip as seen in Adam's first step, and the number of gradient steps with and
// without the target_kl stop. The GAE formula itself is tested on raw arrays in test_ppo.cc;
// here the learner gathers the arrays itself.
#include <catch2/catch.hpp>
#include <cmath>
#include <string>
#include <vector>

#include "rl/ppo/ppo.h"

using namespace superl;

namespace {

// a continuous task of 2 observations and 1 action; no physics: the tests script every step
TaskInfo scripted_info() {
  TaskInfo info;
  info.name = "scripted";
  info.nobs = 2;
  info.nact = 1;
  info.discrete = false;
  info.obs_low = {-2.0f, -2.0f};
  info.obs_high = {2.0f, 2.0f};
  info.max_steps = 100;
  return info;
}

// the scripted states s_i, i in [0, 40]: distinct, inside the declared range
std::vector<float> state(int i) {
  return {-0.9f + 0.045f * static_cast<float>(i), 0.6f * std::cos(0.9f * static_cast<float>(i))};
}

double critic_value(PpoLearner& learner, int i) {
  const std::vector<float> s = state(i);
  float v = 0.0f;
  learner.critic().forward(s.data(), &v);
  return v;
}

// one step the way trainer.cc feeds it: act() on s_from, then observe() of its executed action
void act_and_observe(PpoLearner& learner, Rng& rng, int from, int to, float reward, bool terminal,
                     bool truncated) {
  const std::vector<float> s = state(from), next = state(to);
  float values[1] = {0.0f};
  int index = 0;
  learner.act(s.data(), rng, &index, values, 0);
  Transition t;
  t.obs = s.data();
  t.action = index;
  t.values = values;
  t.reward = reward;
  t.next_obs = next.data();
  t.terminal = terminal;
  t.truncated = truncated;
  learner.observe(t);
}

// a scripted step with a given action (not sampled by act()): the learner scores it itself
void observe_scripted(PpoLearner& learner, int from, int to, float action, float reward,
                      bool terminal) {
  const std::vector<float> s = state(from), next = state(to);
  const float values[1] = {action};
  Transition t;
  t.obs = s.data();
  t.values = values;
  t.reward = reward;
  t.next_obs = next.data();
  t.terminal = terminal;
  learner.observe(t);
}

// 16 steps of one episode with a success at step 7 (so advantages differ in sign)
void feed_sixteen(PpoLearner& learner) {
  for (int t = 0; t < 16; ++t) {
    const bool success = t == 7;
    const float action = 0.9f * std::sin(1.7f * static_cast<float>(t));
    const float reward = success ? 1.0f : 0.05f * static_cast<float>((t % 5) - 2);
    // after the success the next episode starts at a new state (t + 20), as after a reset
    const int from = t > 7 ? t + 20 : t, to = success ? 40 : from + 1;
    observe_scripted(learner, from, to, action, reward, success);
  }
}

double stat(const Learner& learner, const std::string& key) {
  for (const auto& [name, value] : learner.stats().values)
    if (name == key) return value;
  FAIL("no statistic " << key);
  return 0.0;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

TEST_CASE("PPO rollout: success, collision, timeout and a diverged step give hand GAE",
          "[ppo-math]") {
  const double gamma = 0.9, lambda = 0.8, gl = gamma * lambda;
  // the script, states s0..s15 (the success's s3 is never valued):
  //   row  0: s0 -> s1    r  0.1
  //   row  1: s1 -> s2    r -0.2
  //   row  2: s2 -> s3    r  1.0   success (terminal: no bootstrap)
  //   row  3: s4 -> s5    r  0.05
  //   row  4: s5 -> s6    r  0.3   timeout (truncated: bootstrap V(s6), segment cut)
  //   row  5: s6 -> s7    r  0.2   the next episode starts at s6 itself: only the truncation
  //   row  6: s7 -> s8    r -0.1     flag, not a state mismatch, can cut rows 4 | 5
  //           s8: act(), then the step diverges: trainer.cc does not observe it
  //   row  7: s9 -> s10   r -1.0   collision (terminal)
  //   row  8: s11 -> s12  r  0.4
  //   row  9: s12 -> s13  r -0.3
  //   row 10: s13 -> s14  r  0.5
  //   row 11: s14 -> s15  r  0.25  the rollout's last row: bootstrap V(s15)
  const float r[12] = {0.1f, -0.2f, 1.0f, 0.05f, 0.3f, 0.2f, -0.1f, -1.0f, 0.4f, -0.3f, 0.5f, 0.25f};

  for (bool normalize : {false, true}) {
    INFO("normalize_advantages = " << normalize);
    PpoConfig cfg;
    cfg.horizon = 12;
    cfg.minibatch = 4;
    cfg.epochs = 2;
    cfg.gamma = gamma;
    cfg.gae_lambda = lambda;
    cfg.normalize_advantages = normalize;
    PpoLearner learner(scripted_info(), cfg, 11);

    // V(s_i) of the critic before any update (the update at row 11 changes it afterwards)
    double V[16];
    for (int i = 0; i < 16; ++i) V[i] = critic_value(learner, i);

    Rng rng(11, Stream::kAction);
    act_and_observe(learner, rng, 0, 1, r[0], false, false);
    act_and_observe(learner, rng, 1, 2, r[1], false, false);
    act_and_observe(learner, rng, 2, 3, r[2], true, false);  // success
    learner.end_episode(true, 0.0, 0);
    act_and_observe(learner, rng, 4, 5, r[3], false, false);
    act_and_observe(learner, rng, 5, 6, r[4], false, true);  // timeout
    learner.end_episode(false, 0.0, 0);
    act_and_observe(learner, rng, 6, 7, r[5], false, false);
    act_and_observe(learner, rng, 7, 8, r[6], false, false);
    {
      // the diverged step: act() on s8, and no observe() (trainer.cc, Terminal::kDiverged)
      const std::vector<float> s8 = state(8);
      float values[1];
      int index = 0;
      learner.act(s8.data(), rng, &index, values, 0);
      learner.end_episode(false, 0.0, 0);
    }
    REQUIRE(learner.rollout_size() == 7);
    act_and_observe(learner, rng, 9, 10, r[7], true, false);  // collision
    learner.end_episode(false, 0.0, 0);
    act_and_observe(learner, rng, 11, 12, r[8], false, false);
    act_and_observe(learner, rng, 12, 13, r[9], false, false);
    act_and_observe(learner, rng, 13, 14, r[10], false, false);
    REQUIRE(learner.rollout_size() == 11);
    REQUIRE(learner.updates() == 0);
    act_and_observe(learner, rng, 14, 15, r[11], false, false);  // row 11: the update runs
    // the update consumed the rollout: epochs * (horizon / minibatch) = 2 * 3 gradient steps
    REQUIRE(learner.rollout_size() == 0);
    REQUIRE(learner.updates() == 6);
    REQUIRE(learner.skipped_updates() == 0);
    REQUIRE(learner.rejected_steps() == 0);

    // TD errors delta_t = r_t + gamma * V(s_{t+1}) * (1 - terminal_t) - V(s_t), by hand
    const double d[12] = {
        r[0] + gamma * V[1] - V[0],    // row 0
        r[1] + gamma * V[2] - V[1],    // row 1
        r[2] - V[2],                   // row 2, success: no bootstrap
        r[3] + gamma * V[5] - V[4],    // row 3
        r[4] + gamma * V[6] - V[5],    // row 4, timeout: bootstrap V(s6)
        r[5] + gamma * V[7] - V[6],    // row 5
        r[6] + gamma * V[8] - V[7],    // row 6, before the diverged step: bootstrap V(s8)
        r[7] - V[9],                   // row 7, collision: no bootstrap
        r[8] + gamma * V[12] - V[11],  // row 8
        r[9] + gamma * V[13] - V[12],  // row 9
        r[10] + gamma * V[14] - V[13], // row 10
        r[11] + gamma * V[15] - V[14], // row 11, rollout end: bootstrap V(s15)
    };
    // GAE written out per segment: {0,1,2} | {3,4} | {5,6} | {7} | {8,9,10,11}
    const double A[12] = {
        d[0] + gl * d[1] + gl * gl * d[2],
        d[1] + gl * d[2],
        d[2],
        d[3] + gl * d[4],
        d[4],
        d[5] + gl * d[6],
        d[6],
        d[7],
        d[8] + gl * d[9] + gl * gl * d[10] + gl * gl * gl * d[11],
        d[9] + gl * d[10] + gl * gl * d[11],
        d[10] + gl * d[11],
        d[11],
    };
    const int state_of_row[12] = {0, 1, 2, 4, 5, 6, 7, 9, 11, 12, 13, 14};

    const std::vector<float>& adv = learner.advantages();
    const std::vector<float>& ret = learner.returns();
    REQUIRE(adv.size() >= 12);
    REQUIRE(ret.size() >= 12);
    const double tol = 1e-5;  // float storage of O(1) values computed in double
    // the value targets use the raw advantages, normalised or not: R_t = A_t + V(s_t)
    for (int t = 0; t < 12; ++t) {
      INFO("row " << t << ": return " << ret[t] << ", hand " << A[t] + V[state_of_row[t]]);
      CHECK(std::abs(ret[t] - (A[t] + V[state_of_row[t]])) < tol);
    }

    if (!normalize) {
      for (int t = 0; t < 12; ++t) {
        INFO("row " << t << ": advantage " << adv[t] << ", hand " << A[t]);
        CHECK(std::abs(adv[t] - A[t]) < tol);
      }
    } else {
      // the code's convention: population std (divide by n, not n-1), and 1e-8 in the divisor
      //   A'_t = (A_t - mean) / (sqrt(sum (A_t - mean)^2 / n) + 1e-8)
      double mean = 0.0;
      for (double a : A) mean += a / 12.0;
      double ss = 0.0;
      for (double a : A) ss += (a - mean) * (a - mean);
      const double pop_sd = std::sqrt(ss / 12.0), sample_sd = std::sqrt(ss / 11.0);
      REQUIRE(pop_sd > 0.05);  // the hand advantages are spread: the check below can fail
      for (int t = 0; t < 12; ++t) {
        const double expected = (A[t] - mean) / (pop_sd + 1e-8);
        INFO("row " << t << ": normalised " << adv[t] << ", hand " << expected
                    << " (with the sample std it would be " << (A[t] - mean) / sample_sd << ")");
        CHECK(std::abs(adv[t] - expected) < tol);
      }
      // and the stored advantages have zero mean and unit population std
      double m = 0.0, s2 = 0.0;
      for (int t = 0; t < 12; ++t) m += adv[t] / 12.0;
      for (int t = 0; t < 12; ++t) s2 += (adv[t] - m) * (adv[t] - m) / 12.0;
      CHECK(std::abs(m) < 1e-6);
      CHECK(std::abs(std::sqrt(s2) - 1.0) < 1e-5);
    }

    // explained variance of the old values on the returns, 1 - mean((R - V)^2) / var(R), where
    // R - V = A (raw): the same hand numbers seen through stats()
    double mean_r = 0.0, var_r = 0.0, mean_a2 = 0.0;
    for (int t = 0; t < 12; ++t) mean_r += (A[t] + V[state_of_row[t]]) / 12.0;
    for (int t = 0; t < 12; ++t) {
      const double e = A[t] + V[state_of_row[t]] - mean_r;
      var_r += e * e / 12.0;
      mean_a2 += A[t] * A[t] / 12.0;
    }
    CHECK(std::abs(stat(learner, "losses/explained_variance") - (1.0 - mean_a2 / var_r)) < 1e-4);
  }
}

TEST_CASE("PPO gradient-norm clip: Adam's first step follows the clipped gradient",
          "[ppo-math]") {
  // one rollout of 16 steps, one minibatch of all 16, one epoch: exactly one Adam step. At
  // Adam's first step m_hat = g and v_hat = g^2, so each parameter moves by
  //   delta_i = -lr * g_i / (|g_i| + eps)
  // with g the gradient after the clip: g * max_norm / (norm + 1e-6) when norm > max_norm, norm
  // over the actor with its log-std (one policy) and over the critic separately.
  // A large eps (1e-3) keeps small gradients in the linear part of that map, so the clip shows.
  const double lr = 1e-2, eps = 1e-3;
  PpoConfig cfg;
  cfg.horizon = 16;
  cfg.minibatch = 16;
  cfg.epochs = 1;
  cfg.actor_lr = lr;
  cfg.critic_lr = lr;
  cfg.adam_eps = eps;

  // the gradient of that step, from a twin (same seed, same steps) whose horizon is one longer,
  // so that it never updates: finish_rollout() and the full minibatch by hand. The learner's
  // minibatch is a shuffled order of the same 16 rows: the same sum up to float rounding.
  PpoConfig probe_cfg = cfg;
  probe_cfg.horizon = 17;
  PpoLearner probe(scripted_info(), probe_cfg, 21);
  feed_sixteen(probe);
  REQUIRE(probe.rollout_size() == 16);
  probe.finish_rollout();
  std::vector<int> all(16);
  for (int j = 0; j < 16; ++j) all[j] = j;
  probe.minibatch_gradients(all.data(), 16);
  std::vector<double> g_policy, g_critic;  // (actor nparams + nact), (critic nparams)
  for (float g : probe.actor_grad()) g_policy.push_back(g);
  for (float g : probe.log_std_grad()) g_policy.push_back(g);
  for (float g : probe.critic_grad()) g_critic.push_back(g);
  auto norm_of = [](const std::vector<double>& x) {
    double s = 0.0;
    for (double v : x) s += v * v;
    return std::sqrt(s);
  };
  const double policy_norm = norm_of(g_policy), critic_norm = norm_of(g_critic);
  INFO("unclipped gradient norms: policy " << policy_norm << ", critic " << critic_norm);
  REQUIRE(policy_norm > 1e-2);  // the tiny clip below must bind on both networks
  REQUIRE(critic_norm > 1e-2);

  // the step one run takes: parameters after minus before, (actor, log-std) and critic
  struct Step {
    std::vector<double> policy, critic;
  };
  auto run = [&](double max_grad_norm) {
    PpoConfig c = cfg;
    c.max_grad_norm = max_grad_norm;
    PpoLearner learner(scripted_info(), c, 21);
    const std::vector<float> actor0(learner.actor().params(),
                                    learner.actor().params() + learner.actor().nparams());
    const std::vector<float> log_std0 = learner.log_std();
    const std::vector<float> critic0(learner.critic().params(),
                                     learner.critic().params() + learner.critic().nparams());
    feed_sixteen(learner);
    REQUIRE(learner.updates() == 1);
    REQUIRE(learner.skipped_updates() == 0);
    Step s;
    for (size_t i = 0; i < actor0.size(); ++i)
      s.policy.push_back(static_cast<double>(learner.actor().params()[i]) - actor0[i]);
    for (size_t i = 0; i < log_std0.size(); ++i)
      s.policy.push_back(static_cast<double>(learner.log_std()[i]) - log_std0[i]);
    for (size_t i = 0; i < critic0.size(); ++i)
      s.critic.push_back(static_cast<double>(learner.critic().params()[i]) - critic0[i]);
    return s;
  };
  // the hand prediction of Adam's first step on the gradient clipped to max_norm
  auto predicted = [&](const std::vector<double>& g, double norm, double max_norm) {
    const double scale = norm > max_norm ? max_norm / (norm + 1e-6) : 1.0;
    std::vector<double> d;
    for (double gi : g) d.push_back(-lr * scale * gi / (std::abs(scale * gi) + eps));
    return d;
  };
  // relative L2 distance of two steps
  auto distance = [&](const std::vector<double>& a, const std::vector<double>& b) {
    REQUIRE(a.size() == b.size());
    double e = 0.0;
    for (size_t i = 0; i < a.size(); ++i) e += (a[i] - b[i]) * (a[i] - b[i]);
    return std::sqrt(e) / norm_of(b);
  };
  // float parameters O(0.1-1) moved by ~1e-4..1e-2, and a reordered float gradient sum
  const double rel_tol = 1e-3;

  const double tiny = 1e-3, huge = 1e6;
  const Step clipped = run(tiny), unclipped = run(huge);
  const std::vector<double> policy_clipped = predicted(g_policy, policy_norm, tiny),
                            critic_clipped = predicted(g_critic, critic_norm, tiny),
                            policy_free = predicted(g_policy, policy_norm, huge),
                            critic_free = predicted(g_critic, critic_norm, huge);
  INFO("step norms: policy clipped " << norm_of(clipped.policy) << " unclipped " << norm_of(unclipped.policy)
       << ", critic clipped " << norm_of(clipped.critic) << " unclipped " << norm_of(unclipped.critic));
  CHECK(distance(clipped.policy, policy_clipped) < rel_tol);
  CHECK(distance(clipped.critic, critic_clipped) < rel_tol);
  CHECK(distance(unclipped.policy, policy_free) < rel_tol);
  CHECK(distance(unclipped.critic, critic_free) < rel_tol);
  // the bound the clip implies: |delta_i| <= lr |g_i| / eps, so |delta| <= lr * max_norm / eps
  const double bound = lr * tiny / eps;
  CHECK(norm_of(clipped.policy) <= bound * (1.0 + 1e-4));
  CHECK(norm_of(clipped.critic) <= bound * (1.0 + 1e-4));
  // and the unclipped run breaks that bound, so the clip is what held the first run to it
  CHECK(norm_of(unclipped.policy) > 3.0 * bound);
  CHECK(norm_of(unclipped.critic) > 3.0 * bound);
}

TEST_CASE("PPO target_kl stops an update after its first epoch; gradient steps by hand",
          "[ppo-math]") {
  // update(): floor(horizon / minibatch) steps per epoch (the shuffled remainder waits), and
  // with target_kl > 0 the epochs stop once an epoch's mean approx KL exceeds it. The first
  // minibatch of an update has ratio 1 (KL ~ 0); the later ones follow Adam steps, so with a
  // target of 1e-12 the first epoch's mean exceeds it and the update stops there.
  struct Case {
    int horizon, minibatch, epochs;
    double target_kl;
    long steps_per_update;  // by hand
  };
  const Case cases[] = {
      {32, 8, 5, 0.0, 5 * 4},    // off: epochs * horizon / minibatch
      {32, 8, 5, 100.0, 5 * 4},  // never exceeded: all epochs
      {32, 8, 5, 1e-12, 4},      // exceeded in the first epoch: its 4 steps only
      {30, 8, 5, 0.0, 5 * 3},    // 30 / 8 = 3 minibatches, 6 rows left out per epoch
      {30, 8, 5, 1e-12, 3},
  };
  for (const Case& c : cases) {
    INFO("horizon " << c.horizon << ", minibatch " << c.minibatch << ", epochs " << c.epochs
                    << ", target_kl " << c.target_kl);
    PpoConfig cfg;
    cfg.horizon = c.horizon;
    cfg.minibatch = c.minibatch;
    cfg.epochs = c.epochs;
    cfg.target_kl = c.target_kl;
    PpoLearner learner(scripted_info(), cfg, 31);
    // two rollouts of a scripted walk, episodes of 10 steps ending in a timeout
    for (int k = 0; k < 2 * c.horizon; ++k) {
      const std::vector<float> s = state(k % 40), next = state(k % 40 + 1);
      const float values[1] = {0.8f * std::sin(0.7f * static_cast<float>(k))};
      Transition t;
      t.obs = s.data();
      t.values = values;
      t.reward = 0.1f * static_cast<float>((k % 7) - 3);
      t.next_obs = next.data();
      t.truncated = k % 10 == 9;
      learner.observe(t);
      if (k == c.horizon - 1) {
        // after the first update: its count, and (when stopped) the reason in the stats
        CHECK(learner.updates() == c.steps_per_update);
        if (c.target_kl > 0.0 && c.steps_per_update < c.epochs * (c.horizon / c.minibatch))
          CHECK(stat(learner, "losses/approx_kl") > c.target_kl);
      }
    }
    // the stop is per update: the second rollout counts the same again
    CHECK(learner.updates() == 2 * c.steps_per_update);
    CHECK(learner.skipped_updates() == 0);
    CHECK(learner.rollout_size() == 0);
  }
}

TEST_CASE("PPO with several environments: interleaved rows get each environment's own GAE",
          "[ppo-math]") {
  // two environments in lockstep, each a chain of scripted states with a terminal in the
  // middle of one: the advantages of the interleaved rollout equal those of each chain alone,
  // bit for bit (the rows link by environment, not by position)
  PpoConfig cfg;
  cfg.horizon = 64;  // no update: finish_rollout() is called by hand
  cfg.minibatch = 4;
  cfg.gamma = 0.9;
  cfg.gae_lambda = 0.8;
  cfg.normalize_advantages = false;
  auto reward = [](int env, int k) { return 0.1f * static_cast<float>(((k + 3 * env) % 5) - 2); };
  // env 0 walks s0 -> s1 -> ... ; env 1 walks s20 -> s21 -> ..., a collision at its step 4
  auto feed = [&](PpoLearner& learner, int env, int k, int as_env) {
    const int from = env * 20 + k;
    const std::vector<float> s = state(from), next = state(from + 1);
    const float values[1] = {0.3f * std::sin(static_cast<float>(from))};
    Transition t;
    t.obs = s.data();
    t.values = values;
    t.reward = reward(env, k);
    t.next_obs = next.data();
    t.terminal = env == 1 && k == 4;
    t.env = as_env;
    learner.observe(t);
  };
  const int steps = 9;
  std::vector<std::vector<float>> alone;
  for (int env = 0; env < 2; ++env) {
    PpoLearner one(scripted_info(), cfg, 11);
    for (int k = 0; k < steps; ++k) {
      if (env == 1 && k == 5) one.end_episode(false, 0.0, 0);
      feed(one, env, k, 0);
    }
    one.finish_rollout();
    alone.push_back(one.advantages());
  }
  cfg.envs = 2;
  PpoLearner both(scripted_info(), cfg, 11);
  for (int k = 0; k < steps; ++k)
    for (int env = 0; env < 2; ++env) {
      if (env == 1 && k == 5) both.end_episode(false, 0.0, 1);
      feed(both, env, k, env);
    }
  REQUIRE(both.rollout_size() == 2 * steps);
  both.finish_rollout();
  for (int k = 0; k < steps; ++k)
    for (int env = 0; env < 2; ++env) {
      INFO("env " << env << " step " << k);
      CHECK(both.advantages()[2 * k + env] == alone[env][k]);
    }
}

TEST_CASE("PPO advantage_norm = minibatch standardises each minibatch's advantages",
          "[ppo-math]") {
  // at the parameters that sampled the rollout every ratio is 1, so the surrogate loss of a
  // minibatch is minus the mean of its advantages as the loss sees them: 0 when each minibatch
  // is standardised on its own (CleanRL), not 0 when the rollout was standardised once
  auto policy_loss = [](const std::string& scope) {
    PpoConfig cfg;
    cfg.horizon = 64;
    cfg.minibatch = 8;
    cfg.advantage_norm = scope;
    PpoLearner learner(scripted_info(), cfg, 5);
    Rng rng(5, Stream::kAction);
    for (int k = 0; k < 24; ++k)
      act_and_observe(learner, rng, k, k + 1, 0.1f * static_cast<float>((k * 7) % 5) - 0.2f,
                      k == 11, false);
    learner.finish_rollout();
    const int idx[8] = {0, 3, 5, 8, 13, 17, 20, 22};
    return learner.minibatch_gradients(idx, 8).policy_loss;
  };
  CHECK(std::abs(policy_loss("minibatch")) < 1e-6);
  CHECK(std::abs(policy_loss("rollout")) > 1e-3);
}
