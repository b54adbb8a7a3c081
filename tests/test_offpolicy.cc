// TD3, DDPG and SAC: their targets and losses against hand-computed cases, the deterministic
// policy gradient against finite differences, the squashed Gaussian's gradient likewise, and
// each learner solving a small continuous problem within a test's budget
#include <catch2/catch.hpp>

#include <cmath>

#include "core/serial.h"
#include "rl/ddpg/ddpg.h"
#include "rl/sac/sac.h"
#include "rl/td3/td3.h"

using namespace superl;
using Catch::Detail::Approx;

namespace {

TaskInfo toy_info(int nobs, int nact) {
  TaskInfo info;
  info.name = "toy";
  info.nobs = nobs;
  info.nact = nact;
  info.discrete = false;
  info.max_steps = 10;
  info.has_success = false;
  info.fitness = Fitness::kReturn;
  return info;
}

OffPolicyConfig small_common(int learning_starts) {
  OffPolicyConfig c;
  c.buffer_size = 20000;
  c.batch_size = 64;
  c.hidden = 32;
  c.learning_starts = learning_starts;
  return c;
}

// a point on a line: x' = clip(x + 0.5 a, -2, 2), reward -x'^2, 10 steps then a time limit
// (truncated, never terminal). Starts uniform in [-1.5, 1.5]. The best policy heads for 0 at
// full speed and stays there; on the 50 starts of the check, standing still scores -7.8 and
// the best policy about -0.3
struct PointLine {
  static constexpr int kSteps = 10;
  static float next(float x, float a) { return std::clamp(x + 0.5f * a, -2.0f, 2.0f); }
};

// trains `learner` for `steps` environment steps of PointLine, then returns the mean return of
// its greedy policy over 50 fixed starts
double train_point_line(Learner& learner, int steps) {
  Rng env(3, Stream::kEpisode), act(3, Stream::kAction);
  float x = static_cast<float>(env.uniform(-1.5, 1.5));
  int t = 0;
  for (int s = 0; s < steps; ++s) {
    float a = 0.0f;
    int index = 0;
    learner.act(&x, act, &index, &a, 0);
    const float x2 = PointLine::next(x, a);
    Transition tr;
    tr.obs = &x;
    tr.values = &a;
    tr.reward = -x2 * x2;
    tr.next_obs = &x2;
    tr.truncated = ++t == PointLine::kSteps;
    learner.observe(tr);
    x = x2;
    if (tr.truncated) {
      learner.end_episode(false, 0.0, 0);
      x = static_cast<float>(env.uniform(-1.5, 1.5));
      t = 0;
    }
  }
  auto policy = learner.make_policy();
  double total = 0.0;
  for (int e = 0; e < 50; ++e) {
    float y = -1.5f + 3.0f * e / 49.0f;
    for (int k = 0; k < PointLine::kSteps; ++k) {
      float a = 0.0f;
      int index = 0;
      policy->act(&y, &index, &a);
      y = PointLine::next(y, a);
      total += -y * y;
    }
  }
  return total / 50;
}

// DDPG on toy sizes: 6-wide layers (CleanRL's form; ERL's critic keeps its own widths)
DdpgConfig tiny_ddpg(int learning_starts, int batch, const std::string& network) {
  DdpgConfig cfg;
  cfg.common = small_common(learning_starts);
  cfg.common.batch_size = batch;
  cfg.common.hidden = 6;
  cfg.network = network;
  return cfg;
}

// fills the learner's replay with n transitions of random actions, below learning_starts
void fill_replay(Learner& learner, int nobs, int nact, int n) {
  Rng rng(11, Stream::kTest);
  std::vector<float> s(nobs), s2(nobs), a(nact);
  for (int i = 0; i < n; ++i) {
    for (float& v : s) v = static_cast<float>(rng.uniform(-1, 1));
    for (float& v : s2) v = static_cast<float>(rng.uniform(-1, 1));
    int index = 0;
    learner.act(s.data(), rng, &index, a.data(), 0);
    Transition t;
    t.obs = s.data();
    t.values = a.data();
    t.reward = static_cast<float>(rng.uniform(-1, 1));
    t.next_obs = s2.data();
    t.terminal = i % 7 == 0;
    learner.observe(t);
  }
}

}  // namespace

TEST_CASE("TD3's clipped double-Q target with clipped smoothing noise, by hand", "[offpolicy]") {
  // mu' = (0.9, -0.2, 0.3), z = (3, -1, -4), policy_noise 0.2, noise_clip 0.5:
  //   eps = clip(0.6, +-0.5) = 0.5, clip(-0.2) = -0.2, clip(-0.8) = -0.5
  //   a'  = clip(1.4, +-1) = 1, -0.4, -0.2
  const float mu[3] = {0.9f, -0.2f, 0.3f}, z[3] = {3.0f, -1.0f, -4.0f};
  float a[3];
  td3_target_action(mu, z, 3, 0.2, 0.5, a);
  CHECK(a[0] == 1.0f);
  CHECK(a[1] == Approx(-0.4));
  CHECK(a[2] == Approx(-0.2));
  // y = r + gamma (1 - done) min(q1, q2)
  CHECK(td3_target(1.0, 0.0, 0.99, 2.0, 3.0) == Approx(1.0 + 0.99 * 2.0));
  CHECK(td3_target(1.0, 0.0, 0.99, 3.0, -2.0) == Approx(1.0 - 0.99 * 2.0));
  CHECK(td3_target(1.0, 1.0, 0.99, 2.0, 3.0) == 1.0);  // a terminal state does not bootstrap
}

TEST_CASE("SAC's squashed Gaussian draw, entropy-adjusted target and temperature loss, by hand",
          "[offpolicy]") {
  // one dimension: m = 0.3, r = 0 -> log_std = -5 + 3.5 (tanh 0 + 1) = -1.5, e = 0.5:
  //   u = 0.3 + exp(-1.5) 0.5, a = tanh u,
  //   log pi = -e^2/2 - log_std - log(2 pi)/2 - log(1 - a^2 + 1e-6)
  const float out[2] = {0.3f, 0.0f}, e[1] = {0.5f};
  float a = 0.0f;
  const double logp = squashed_sample(out, e, 1, &a);
  const double u = 0.3 + std::exp(-1.5) * 0.5;
  CHECK(a == Approx(std::tanh(u)));
  CHECK(logp == Approx(-0.125 + 1.5 - 0.5 * std::log(2 * M_PI) -
                       std::log(1 - std::tanh(u) * std::tanh(u) + 1e-6)));
  // the log-std parameter is squashed into (-5, 2): r = +-20 sits at the bounds
  const float high[2] = {0.0f, 20.0f}, low[2] = {0.0f, -20.0f}, zero[1] = {0.0f};
  const double at_zero = -0.5 * std::log(2 * M_PI) - std::log(1 + 1e-6);  // e = 0, a = 0
  CHECK(squashed_sample(high, zero, 1, &a) == Approx(-2.0 + at_zero));
  CHECK(squashed_sample(low, zero, 1, &a) == Approx(5.0 + at_zero));

  // y = r + gamma (1 - done) (min(q1, q2) - alpha log pi): 1 + 0.99 (2 + 0.5)
  CHECK(sac_target(1.0, 0.0, 0.99, 2.0, 3.0, 0.5, -1.0) == Approx(3.475));
  CHECK(sac_target(1.0, 1.0, 0.99, 2.0, 3.0, 0.5, -1.0) == 1.0);
  // L_alpha = -exp(log_alpha) mean(log pi + target_entropy): log pi = -1, -2, target -3,
  // alpha = 1 -> -(1)(-4.5) = 4.5, and so is its derivative by log_alpha
  const float lp[2] = {-1.0f, -2.0f};
  double grad = 0.0;
  CHECK(sac_alpha_loss(lp, 2, 0.0, -3.0, &grad) == Approx(4.5));
  CHECK(grad == Approx(4.5));
  // alpha = e^-1: both scale by it; an entropy below the target (log pi = 4 > 3) turns the sign
  const float low_entropy[2] = {4.0f, 4.0f};
  CHECK(sac_alpha_loss(low_entropy, 2, -1.0, -3.0, &grad) == Approx(-std::exp(-1.0)));
  CHECK(grad == Approx(-std::exp(-1.0)));
}

TEST_CASE("SAC's actor gradient through the squash matches finite differences", "[offpolicy]") {
  // L(out) = scale (alpha log pi(a(out, e)) - w . a(out, e)) for a linear critic Q = w . a
  const int nact = 3;
  const double alpha = 0.7, scale = 0.25;
  const float e[nact] = {0.4f, -1.3f, 0.8f}, w[nact] = {1.5f, -0.6f, 0.2f};
  float out[2 * nact] = {0.2f, -0.7f, 1.1f, 0.3f, -0.9f, 0.05f};
  auto loss = [&](const float* o) {
    float a[nact];
    const double logp = squashed_sample(o, e, nact, a);
    double q = 0.0;
    for (int i = 0; i < nact; ++i) q += w[i] * a[i];
    return scale * (alpha * logp - q);
  };
  float dout[2 * nact];
  squashed_actor_grad(out, e, w, nact, alpha, scale, dout);
  for (int k = 0; k < 2 * nact; ++k) {
    const float keep = out[k], h = 1e-2f;
    out[k] = keep + h;
    const double up = loss(out);
    out[k] = keep - h;
    const double down = loss(out);
    out[k] = keep;
    INFO("output " << k);
    CHECK(dout[k] == Approx((up - down) / (2 * h)).margin(2e-4).epsilon(2e-3));
  }
}

TEST_CASE("DDPG's deterministic policy gradient through the critic matches finite differences",
          "[offpolicy]") {
  const int nobs = 3, nact = 2;
  // CleanRL's networks, and ERL's: the gradient then goes through the critic's ELU branches
  // and layer norm into the action, and through the actor's layer norms into its weights
  const DdpgConfig cfg = tiny_ddpg(1000, 8, GENERATE(std::string("cleanrl"), std::string("erl")));
  INFO(cfg.network);
  DdpgLearner learner(toy_info(nobs, nact), cfg, 5);
  fill_replay(learner, nobs, nact, 50);
  learner.sample_batch();
  // the gradient: L = -mean_j Q(s_j, actor(s_j)), Adam at lr 0 leaves the actor as it was
  DeterministicActor& actor = learner.actor();
  actor.opt.set_lr(0.0);
  Critic& q = learner.critics()[0];
  const std::vector<float> obs = learner.batch_obs();
  auto loss = [&]() {
    double sum = 0.0;
    for (int j = 0; j < 8; ++j) {
      float x[nobs + nact], a[nact], v = 0.0f;
      actor.net.forward(obs.data() + j * nobs, a);
      std::copy(obs.data() + j * nobs, obs.data() + (j + 1) * nobs, x);
      std::copy(a, a + nact, x + nobs);
      q.net.forward(x, &v);
      sum -= v;
    }
    return sum / 8;
  };
  const std::vector<float> critic_before(q.net.params(), q.net.params() + q.net.nparams());
  const std::vector<float> critic_grad(q.grad.begin(), q.grad.end());
  const double l = learner.deterministic_policy_step(actor, learner.critics());
  CHECK(l == Approx(loss()).epsilon(1e-5));
  // the step trains the actor only: the critic it goes through keeps its weights and gradient
  CHECK(std::equal(critic_before.begin(), critic_before.end(), q.net.params()));
  CHECK(std::equal(critic_grad.begin(), critic_grad.end(), q.grad.begin()));
  float* theta = actor.net.params();
  int checked = 0;
  for (int k = 0; k < actor.net.nparams(); k += 3) {
    const float keep = theta[k], h = 1e-3f;
    theta[k] = keep + h;
    const double up = loss();
    theta[k] = keep - h;
    const double down = loss();
    theta[k] = keep;
    INFO("parameter " << k);
    CHECK(actor.grad[k] == Approx((up - down) / (2 * h)).margin(1e-4).epsilon(1e-2));
    ++checked;
  }
  CHECK(checked > 10);
}

TEST_CASE("ERL's networks: a LayerNorm-tanh actor, a critic whose two branches stay apart",
          "[offpolicy]") {
  const int nobs = 3, nact = 2;
  DdpgConfig cfg = tiny_ddpg(40, 16, "erl");
  cfg.critic_max_grad_norm = 10.0;
  DdpgLearner learner(toy_info(nobs, nact), cfg, 5);
  const Mlp& actor = learner.actor().net;
  const Mlp& q = learner.critics()[0].net;
  CHECK(actor.describe() == "3-6-6-2 layernorm-tanh,layernorm-tanh,tanh");
  CHECK(q.describe() == "5-400-300-1 elu,layernorm-elu,linear");
  // the output layers start at 0.1 of nn.Linear's draw: within 0.1 / sqrt(fan-in)
  CHECK(actor.weight(2).cwiseAbs().maxCoeff() <= 0.1f / std::sqrt(6.0f));
  CHECK(q.weight(2).cwiseAbs().maxCoeff() <= 0.1f / std::sqrt(300.0f));
  // each branch drawn within its own fan-in: the state's 1/sqrt(3), the action's 1/sqrt(2)
  auto w0 = [&](const Mlp& net) { return net.weight(0); };
  CHECK(w0(q).block(0, 0, 200, nobs).cwiseAbs().maxCoeff() <= 1.0f / std::sqrt(3.0f));
  CHECK(w0(q).block(200, nobs, 200, nact).cwiseAbs().maxCoeff() > 1.0f / std::sqrt(3.0f));
  auto apart = [&](const Mlp& net) {
    return w0(net).block(0, nobs, 200, nact).isZero(0.0) &&
           w0(net).block(200, 0, 200, nobs).isZero(0.0);
  };
  CHECK(apart(q));
  fill_replay(learner, nobs, nact, 200);  // 159 training steps
  CHECK(learner.updates() == 159);
  // trained, the state rows still read no action and the action rows no state, in the critic
  // and in its target
  CHECK_FALSE(w0(q).block(0, 0, 200, nobs).isApprox(w0(learner.critics()[0].target)
                                                          .block(0, 0, 200, nobs)));
  CHECK(apart(q));
  CHECK(apart(learner.critics()[0].target));
  // the clip: a gradient of norm 40 leaves at norm 10
  Critic& c = learner.critics()[0];
  std::fill(c.grad.begin(), c.grad.end(), 0.0f);
  c.grad[c.net.bias_offset(1)] = 40.0f;
  c.finish_gradient();
  CHECK(c.grad[c.net.bias_offset(1)] == Approx(10.0).epsilon(1e-6));
}

TEST_CASE("TD3, DDPG and SAC each solve a point on a line in 4000 steps", "[offpolicy]") {
  const TaskInfo info = toy_info(1, 1);
  // on these starts a policy that stands still scores -7.8, the best one about -0.3
  SECTION("td3") {
    Td3Config cfg;
    cfg.common = small_common(500);
    Td3Learner l(info, cfg, 1);
    const double r = train_point_line(l, 4000);
    CHECK(r > -1.5);
    CHECK(l.updates() == 4000 - 501);
    CHECK(l.actor_updates() == 1749);  // the even steps of 501..3999
  }
  SECTION("ddpg") {
    DdpgConfig cfg;
    cfg.common = small_common(500);
    DdpgLearner l(info, cfg, 1);
    const double r = train_point_line(l, 4000);
    CHECK(r > -1.5);
  }
  SECTION("ddpg with ERL's networks and clips") {
    DdpgConfig cfg;
    cfg.common = small_common(500);
    cfg.network = "erl";
    cfg.critic_max_grad_norm = 10.0;
    cfg.actor_max_grad_norm = 10.0;
    DdpgLearner l(info, cfg, 1);
    const double r = train_point_line(l, 4000);
    CHECK(r > -1.5);
  }
  SECTION("sac") {
    SacConfig cfg;
    cfg.common = small_common(500);
    SacLearner l(info, cfg, 1);
    const double r = train_point_line(l, 4000);
    CHECK(r > -1.5);
    // the temperature fell from 1 (log_alpha 0) as the policy's entropy passed its target
    CHECK(l.alpha() < 1.0);
    CHECK(l.actor_updates() == 2 * 1749);  // two on each even step
  }
}

TEST_CASE("the off-policy learners: random actions before learning_starts, none after",
          "[offpolicy]") {
  Td3Config cfg;
  cfg.common = small_common(20);
  Td3Learner l(toy_info(2, 2), cfg, 4);
  fill_replay(l, 2, 2, 21);
  CHECK(l.updates() == 0);  // step 20 = learning_starts is stored, trains at 21 onwards
  CHECK(l.replay().size() == 21);
  fill_replay(l, 2, 2, 1);
  CHECK(l.updates() == 1);
  // before learning_starts the actions are uniform in [-1, 1], whatever the actor says
  Td3Learner fresh(toy_info(2, 2), cfg, 4);
  Rng draws(2, Stream::kAction);
  const float at[2] = {0.1f, 0.1f};
  double sum = 0.0, sq = 0.0;
  for (int i = 0; i < 2000; ++i) {
    float v[2];
    int k = 0;
    fresh.act(at, draws, &k, v, 0);
    for (float x : v) {
      CHECK(std::abs(x) <= 1.0f);
      sum += x;
      sq += x * x;
    }
  }
  CHECK(sum / 4000 == Approx(0.0).margin(0.03));
  CHECK(sq / 4000 == Approx(1.0 / 3.0).margin(0.02));  // the variance of U(-1, 1)
  // the actor's action plus N(0, 0.1): within a few tenths of the greedy one
  const float s[2] = {0.3f, -0.2f};
  float greedy[2], explored[2];
  int index = 0;
  l.make_policy()->act(s, &index, greedy);
  Rng rng(1, Stream::kAction);
  l.act(s, rng, &index, explored, 0);
  for (int i = 0; i < 2; ++i) CHECK(std::abs(explored[i] - greedy[i]) < 0.6);
  // a non-finite transition is not stored
  const float bad[2] = {NAN, 0.0f};
  Transition t;
  t.obs = bad;
  t.values = s;
  t.next_obs = s;
  l.add_experience({t});
  CHECK(l.replay().size() == 22);
}

TEST_CASE("handed-over transitions count towards the learning start (ERL's learner)",
          "[offpolicy][erl]") {
  // ERL's learner plays one episode per generation beside the population's ten: its own steps
  // alone would keep it acting at random, and untrained on its own steps, for the whole run
  DdpgConfig cfg;
  cfg.common = small_common(20);
  DdpgLearner l(toy_info(2, 2), cfg, 4);
  std::vector<float> obs(2 * 20), act(2 * 20, 0.5f);
  Rng rng(3, Stream::kTest);
  for (float& v : obs) v = static_cast<float>(rng.uniform(-1, 1));
  std::vector<Transition> handed(20);
  for (int i = 0; i < 20; ++i) {
    handed[i].obs = handed[i].next_obs = &obs[2 * i];
    handed[i].values = &act[2 * i];
    handed[i].reward = 1.0f;
  }
  // one transition short of the start: still uniform draws, the same as a fresh learner's
  l.add_experience(std::vector<Transition>(handed.begin(), handed.begin() + 19));
  DdpgLearner fresh(toy_info(2, 2), cfg, 4);
  const float s[2] = {0.3f, -0.2f};
  float a[2], b[2];
  int index = 0;
  Rng r1(5, Stream::kAction), r2(5, Stream::kAction);
  l.act(s, r1, &index, a, 0);
  fresh.act(s, r2, &index, b, 0);
  CHECK(a[0] == b[0]);
  CHECK(a[1] == b[1]);
  // the 20th: the actor acts, with N(0, 0.1) noise, from the learner's first own step
  l.add_experience({handed[19]});
  CHECK(l.steps() == 0);
  float greedy[2];
  l.make_policy()->act(s, &index, greedy);
  double far = 0.0;  // uniform draws are 2/3 away on average, the noise's 0.08
  Rng r3(6, Stream::kAction);
  for (int i = 0; i < 200; ++i) {
    l.act(s, r3, &index, a, 0);
    far += std::abs(a[0] - greedy[0]) + std::abs(a[1] - greedy[1]);
  }
  CHECK(far / 400 < 0.15);
  // its own steps are the 21st and 22nd transitions: the 22nd trains, as step
  // learning_starts + 1 does for a learner alone
  fill_replay(l, 2, 2, 1);
  CHECK(l.updates() == 0);
  fill_replay(l, 2, 2, 1);
  CHECK(l.steps() == 2);
  CHECK(l.updates() == 1);
}

TEST_CASE("the genetic update moves TD3's actor and target actor, SAC's actor; critics stay",
          "[offpolicy][genetic]") {
  const TaskInfo info = toy_info(2, 2);
  Td3Config cfg;
  cfg.common = small_common(10);
  Td3Learner l(info, cfg, 2);
  fill_replay(l, 2, 2, 40);  // trained a little: actor and target differ
  DeterministicActor& a = l.actor();
  const int n = a.net.nparams();
  const Mlp& q2 = l.critics()[1].net;
  const std::vector<float> theta(a.net.params(), a.net.params() + n),
      target(a.target.params(), a.target.params() + n),
      critic(q2.params(), q2.params() + q2.nparams());
  std::vector<float> best(n, 0.5f);
  l.genetic_update(best.data(), GeneticRule::kSoftBoth, 0.3);
  for (int i = 0; i < n; i += 17) {
    CHECK(a.net.params()[i] == Approx(0.3 * theta[i] + 0.7 * 0.5));
    CHECK(a.target.params()[i] == Approx(0.3 * target[i] + 0.7 * 0.5));
  }
  CHECK(std::equal(critic.begin(), critic.end(), l.critics()[1].net.params()));
  CHECK(l.genetic_updates() == 1);
  best[3] = NAN;  // a broken genome never gets in
  l.genetic_update(best.data(), GeneticRule::kSoftBoth, 0.3);
  CHECK(l.genetic_updates() == 1);

  SacConfig scfg;
  scfg.common = small_common(10);
  SacLearner s(info, scfg, 2);
  const std::vector<float> before(s.actor().params(), s.actor().params() + s.actor().nparams());
  std::vector<float> sbest(s.actor().nparams(), -0.25f);
  s.genetic_update(sbest.data(), GeneticRule::kCopyAgentSoftTarget, 0.3);
  CHECK(std::equal(sbest.begin(), sbest.end(), s.actor().params()));
  CHECK(s.make_policy()->output_head().kind == PolicyHead::Kind::kSquashedGaussian);
  CHECK(s.make_policy()->output_head().nout() == 4);
}

TEST_CASE("an off-policy learner's state re-encodes byte for byte and refuses another's",
          "[offpolicy][checkpoint]") {
  const TaskInfo info = toy_info(2, 2);
  SacConfig cfg;
  cfg.common = small_common(10);
  SacLearner a(info, cfg, 3);
  fill_replay(a, 2, 2, 60);
  Writer w;
  a.save_state(w);
  const std::string bytes = w.data();
  SacLearner b(info, cfg, 99);
  Reader r(bytes, "sac state");
  b.load_state(r);
  r.finish();
  Writer w2;
  b.save_state(w2);
  CHECK(w2.data() == bytes);
  // the same steps from both give the same networks
  fill_replay(a, 2, 2, 5);
  fill_replay(b, 2, 2, 5);
  CHECK(std::equal(a.genome(), a.genome() + a.genome_size(), b.genome()));

  Td3Config tcfg;
  tcfg.common = small_common(10);
  Td3Learner t(info, tcfg, 3);
  Reader other(bytes, "sac state");
  CHECK_THROWS_WITH(t.load_state(other), Catch::Contains("holds a sac learner, not td3"));
}
