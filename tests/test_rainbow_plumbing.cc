// Rainbow's plumbing between the environment step and the weights, checked against values
// worked out by hand: the n-step return and its gamma^n bootstrap as the learner stores and
// uses them, the done mask (terminal vs truncated), the priorities an update writes back, the
// soft target update after an Adam step, and which maximum the importance weights are
// normalised by. The learners here have hand-set linear dueling heads (no hidden layer), so
// every Q value below is a dyadic number that float arithmetic reproduces exactly.
//
// how the sampled slots are known without reading the learner's private batch: with equal
// priorities (every new transition gets the max priority, 1 at the start) the stratified sampler
// cuts the total mass N into `batch` segments of equal width, and each segment holds whole
// slots, so batch == N samples every slot once and batch == N/2 one slot of each pair.
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "nn/mlp.h"
#include "rl/rainbow/rainbow.h"
#include "rl/replay.h"

using namespace superl;

namespace {

TaskInfo tiny_task(int nobs, int nact) {
  TaskInfo info;
  info.name = "tiny";
  info.nobs = nobs;
  info.nact = nact;
  info.discrete = true;
  info.obs_low.assign(nobs, -10.0f);
  info.obs_high.assign(nobs, 10.0f);
  info.max_steps = 100;
  return info;
}

// a learner on 2 observations and 2 actions whose network is one linear dueling layer
// (head [V, A0, A1]); updates run only when the test calls update()
RainbowConfig linear_config() {
  RainbowConfig c;
  c.hidden_layers = 0;
  c.dueling = true;
  c.double_q = true;
  c.capacity = 8;
  c.alpha = 1.0;                // tree leaf = raw priority, so priority(i) = |td| + eps
  c.priority_eps = 1.0 / 64.0;  // large enough to be seen, exact in binary
  c.warmup_steps = 1000000;     // observe() never updates by itself
  return c;
}

// writes a dueling head that computes Q_a(s) = q_w[a] . s exactly: V = mean_a(q_w[a]),
// A_a = q_w[a], so V + A_a - mean_b A_b = q_w[a]; biases 0.
// flat layout (Mlp): W (3, 2) column-major then b (3): [V_x A0_x A1_x V_y A0_y A1_y bV bA0 bA1]
void set_linear_q(Mlp& net, const float q_w[2][2]) {
  REQUIRE(net.nlayers() == 1);
  REQUIRE(net.nparams() == 9);
  std::fill(net.params(), net.params() + net.nparams(), 0.0f);
  MatrixMap w = net.weight(0, net.params());  // (3, 2)
  for (int c = 0; c < 2; ++c) {
    w(0, c) = 0.5f * (q_w[0][c] + q_w[1][c]);
    w(1, c) = q_w[0][c];
    w(2, c) = q_w[1][c];
  }
}

// online Q(s) = (s_x, s_y): a* = the larger coordinate.
// target Q(s) = (10 s_x, 2 s_y): at s = (1, 2) online picks a* = 1 (Q_target 4) while the
// target's own max is action 0 (10), so double DQN and plain max give different targets.
const float kOnlineQ[2][2] = {{1, 0}, {0, 1}};
const float kTargetQ[2][2] = {{10, 0}, {0, 2}};

void observe(RainbowLearner& learner, const float* s, int a, float r, const float* s1,
             bool terminal, bool truncated) {
  Transition t;
  t.obs = s;
  t.action = a;
  t.reward = r;
  t.next_obs = s1;
  t.terminal = terminal;
  t.truncated = truncated;
  learner.observe(t);
}

double stat(const RainbowLearner& learner, const std::string& name) {
  for (const auto& kv : learner.stats().values)
    if (kv.first == name) return kv.second;
  FAIL("no statistic " << name);
  return 0.0;
}

// the 3-step chain of items 1 and 4: states s0 = (1,0), s1 = (0,1), s2 = (1,1), s3 = (1,2);
// actions 0, 1, 0; rewards 1, 2, 4; gamma 0.9; nothing ends
void observe_three_steps(RainbowLearner& learner) {
  const float s[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, 2}};
  const int a[3] = {0, 1, 0};
  const float r[3] = {1, 2, 4};
  for (int t = 0; t < 3; ++t) observe(learner, s[t], a[t], r[t], s[t + 1], false, false);
}

}  // namespace

TEST_CASE("a stored 3-step transition sums r0 + g r1 + g^2 r2 and bootstraps with g^3",
          "[rainbow-plumbing]") {
  RainbowConfig cfg = linear_config();
  cfg.n_step = 3;
  cfg.gamma = 0.9;
  cfg.batch = 1;
  RainbowLearner learner(tiny_task(2, 2), cfg, 1);
  set_linear_q(learner.online_net(), kOnlineQ);
  set_linear_q(learner.target_net(), kTargetQ);
  observe_three_steps(learner);

  // only the oldest step has its 3 rewards; the other two wait for more steps
  const PrioritizedReplay& replay = learner.replay();
  REQUIRE(replay.size() == 1);
  CHECK(replay.obs(0)[0] == 1.0f);
  CHECK(replay.obs(0)[1] == 0.0f);
  CHECK(replay.action(0) == 0);
  // R = 1 + 0.9*2 + 0.81*4 = 6.04 (float rounding of the double sum: relative 1e-6)
  CHECK(replay.reward(0) == Approx(6.04).epsilon(1e-6));
  CHECK(replay.next_obs(0)[0] == 1.0f);  // s3 = (1, 2)
  CHECK(replay.next_obs(0)[1] == 2.0f);
  CHECK(replay.nsteps(0) == 3);
  CHECK_FALSE(replay.done(0));

  // the update's TD error, seen through the priority it writes back (alpha 1: leaf = |td|+eps):
  //   Q_online(s0, 0) = 1
  //   a* = argmax Q_online(s3) = argmax (1, 2) = 1;  Q_target(s3, 1) = 2*2 = 4
  //   y = 6.04 + 0.9^3 * 4 = 6.04 + 2.916 = 8.956;  |td| = 7.956
  // (gamma^1 would give 8.64, gamma^2 8.28, the target's max 12.33, no bootstrap 5.04)
  learner.update();
  REQUIRE(learner.updates() == 1);
  const double eps = cfg.priority_eps;
  INFO("priority " << replay.priority(0));
  CHECK(replay.priority(0) == Approx(7.956 + eps).epsilon(1e-5));
  CHECK(replay.max_priority() == Approx(7.956 + eps).epsilon(1e-5));
  // the loss of the one sample (weight 1, |td| < huber_delta 10): 0.5 * 7.956^2 = 31.648968;
  // the mean Q of the taken action: 1
  CHECK(stat(learner, "losses/td_loss") == Approx(31.648968).epsilon(1e-5));
  CHECK(stat(learner, "charts/mean_q") == Approx(1.0).epsilon(1e-6));
}

TEST_CASE("terminal steps do not bootstrap, truncated ones do; n-step windows stop at the end",
          "[rainbow-plumbing]") {
  RainbowConfig cfg = linear_config();
  cfg.n_step = 3;
  cfg.gamma = 0.5;
  cfg.batch = 6;  // = the number of stored transitions: every slot is sampled once
  RainbowLearner learner(tiny_task(2, 2), cfg, 2);
  set_linear_q(learner.online_net(), kOnlineQ);
  set_linear_q(learner.target_net(), kTargetQ);

  // episode A, ends terminal (a collision or a success) at its 4th step; rewards 1, 2, 4, 8.
  // s4 = (3, 1) is the terminal state: bootstrapping from it by mistake would add
  // gamma^k * Q_target(s4, a* = 0) = gamma^k * 30, far off every value below.
  const float s[5][2] = {{0.5f, 0}, {0, 0.5f}, {0.25f, 0.25f}, {1, 2}, {3, 1}};
  const int a[4] = {0, 1, 0, 1};
  const float r[4] = {1, 2, 4, 8};
  for (int t = 0; t < 4; ++t) observe(learner, s[t], a[t], r[t], s[t + 1], t == 3, false);
  // episode B, truncated (timeout) at its 2nd step; rewards 1, 1; u2 = (1, 2) is not terminal
  const float u[3][2] = {{0, 1}, {1, 0}, {1, 2}};
  const int b[2] = {1, 0};
  for (int t = 0; t < 2; ++t) observe(learner, u[t], b[t], 1.0f, u[t + 1], false, t == 1);

  // the stored transitions (gamma 0.5, Q_target(1,2) at a* = 1 is 4):
  //   slot  obs  a  R                      next  n  done  y                     Q(s,a)  |td|
  //   0     s0   0  1 + 0.5*2 + 0.25*4 = 3  s3   3  no    3 + 0.125*4 = 3.5     0.5     3
  //   1     s1   1  2 + 0.5*4 + 0.25*8 = 6  s4   3  yes   6                     0.5     5.5
  //   2     s2   0  4 + 0.5*8 = 8           s4   2  yes   8  (window cut at s4) 0.25    7.75
  //   3     s3   1  8                       s4   1  yes   8                     2       6
  //   4     u0   1  1 + 0.5*1 = 1.5         u2   2  no    1.5 + 0.25*4 = 2.5    1       1.5
  //   5     u1   0  1                       u2   1  no    1 + 0.5*4 = 3         1       2
  struct Expect {
    float reward;
    int nsteps;
    bool done;
    float next_x;
    double td_abs;
  };
  const Expect expect[6] = {{3, 3, false, 1, 3.0},  {6, 3, true, 3, 5.5},
                            {8, 2, true, 3, 7.75},  {8, 1, true, 3, 6.0},
                            {1.5f, 2, false, 1, 1.5}, {1, 1, false, 1, 2.0}};
  const PrioritizedReplay& replay = learner.replay();
  REQUIRE(replay.size() == 6);
  for (int i = 0; i < 6; ++i) {
    INFO("slot " << i);
    CHECK(replay.reward(i) == expect[i].reward);  // exact: dyadic sums
    CHECK(replay.nsteps(i) == expect[i].nsteps);
    CHECK(replay.done(i) == expect[i].done);
    CHECK(replay.next_obs(i)[0] == expect[i].next_x);
  }

  learner.update();
  REQUIRE(learner.updates() == 1);
  const double eps = cfg.priority_eps;
  for (int i = 0; i < 6; ++i) {
    INFO("slot " << i << " priority " << replay.priority(i));
    // dyadic values throughout: 1e-6 relative covers the float rounding of the Q products
    CHECK(replay.priority(i) == Approx(expect[i].td_abs + eps).epsilon(1e-6));
  }
  // loss = mean_j 0.5 td_j^2 (weights 1, all |td| < 10) = 0.5 * 141.5625 / 6 = 11.796875
  CHECK(stat(learner, "losses/td_loss") == Approx(11.796875).epsilon(1e-6));
}

TEST_CASE("an update writes |td| + eps back to exactly the sampled slots (double DQN by hand)",
          "[rainbow-plumbing]") {
  // a default-shaped dueling net (2 hidden ReLU layers) with its own random weights; the TD
  // errors are recomputed here from the networks' forward passes: online argmax at s', target
  // value of that action, gamma^1 or 0, eps, alpha
  RainbowConfig cfg;
  cfg.hidden_layers = 2;
  cfg.hidden_size = 16;
  cfg.capacity = 8;
  cfg.batch = 4;  // 8 equal priorities, 4 segments of width 2: one slot of each pair {2k, 2k+1}
  cfg.alpha = 0.6;
  cfg.priority_eps = 0.05;
  cfg.gamma = 0.9;
  cfg.n_step = 1;
  cfg.warmup_steps = 1000000;
  const int nobs = 3, nact = 3, nslots = 8;
  RainbowLearner learner(tiny_task(nobs, nact), cfg, 3);
  // a target net unlike the online one, so that its argmax often differs from the online one's
  Rng init(99, Stream::kTest);
  learner.target_net().init(init);

  Rng rng(4, Stream::kTest);
  std::vector<float> obs(nslots * nobs), next(nslots * nobs);
  for (auto& v : obs) v = static_cast<float>(rng.uniform(-1, 1));
  for (auto& v : next) v = static_cast<float>(rng.uniform(-1, 1));
  for (int i = 0; i < nslots; ++i) {
    // slots 2 and 5 terminal, 6 truncated, the rest plain steps
    observe(learner, &obs[i * nobs], i % nact, 0.25f * i - 1.0f, &next[i * nobs], i == 2 || i == 5,
            i == 6);
  }
  const PrioritizedReplay& replay = learner.replay();
  REQUIRE(replay.size() == nslots);
  for (int i = 0; i < nslots; ++i) REQUIRE(replay.priority(i) == 1.0);  // 1^alpha

  // hand TD errors from the networks before the update
  const QHead& head = learner.head();
  auto q_of = [&](const Mlp& net, const float* s, std::vector<float>& q) {
    std::vector<float> out(head.nhead()), combined(head.nout());
    net.forward(s, out.data());
    head.combine(out.data(), combined.data());
    q.assign(nact, 0.0f);
    head.q_values(combined.data(), q.data());
  };
  std::vector<double> want(nslots), want_max_target(nslots);
  for (int i = 0; i < nslots; ++i) {
    std::vector<float> q_s, q_next_online, q_next_target;
    q_of(learner.online_net(), &obs[i * nobs], q_s);
    q_of(learner.online_net(), &next[i * nobs], q_next_online);
    q_of(learner.target_net(), &next[i * nobs], q_next_target);
    const int best = static_cast<int>(
        std::max_element(q_next_online.begin(), q_next_online.end()) - q_next_online.begin());
    const double discount = replay.done(i) ? 0.0 : cfg.gamma;  // truncated slot 6 bootstraps
    const double r = replay.reward(i);
    const double y = r + discount * q_next_target[best];
    const double y_max =
        r + discount * *std::max_element(q_next_target.begin(), q_next_target.end());
    const double q_taken = q_s[i % nact];
    want[i] = std::pow(std::abs(q_taken - y) + cfg.priority_eps, cfg.alpha);
    want_max_target[i] = std::pow(std::abs(q_taken - y_max) + cfg.priority_eps, cfg.alpha);
  }

  learner.update();
  REQUIRE(learner.updates() == 1);
  // each slot is either untouched (still exactly 1) or holds (|td| + eps)^alpha; exactly one
  // slot of each pair was sampled
  int double_differs = 0;
  double max_raw = 1.0;
  for (int k = 0; k < nslots / 2; ++k) {
    int sampled = 0;
    for (int i = 2 * k; i < 2 * k + 2; ++i) {
      const double p = replay.priority(i);
      INFO("slot " << i << " priority " << p << " hand " << want[i]);
      if (p == 1.0) continue;
      ++sampled;
      // relative 1e-5: the Q values are float, the code forms y and td in float
      CHECK(p == Approx(want[i]).epsilon(1e-5));
      if (std::abs(want_max_target[i] - want[i]) > 1e-3) ++double_differs;
      max_raw = std::max(max_raw, std::pow(want[i], 1.0 / cfg.alpha));
    }
    INFO("pair " << k);
    CHECK(sampled == 1);
  }
  // the largest raw priority seen: max(1, |td| + eps of the sampled slots)
  CHECK(replay.max_priority() == Approx(max_raw).epsilon(1e-5));
  // the test can tell double DQN from the target's own max on at least one sampled slot
  CHECK(double_differs >= 1);
}

TEST_CASE("after an update target = tau*online + (1-tau)*target_before, by hand",
          "[rainbow-plumbing]") {
  // the 3-step transition of the first test case: td = Q - y = 1 - 8.956 = -7.956, so
  // dL/dQ_0(s0) = -7.956 (Huber, batch 1, weight 1) and with Q_0 = V + A0 - (A0 + A1)/2 at
  // s0 = (1, 0):  dL/dV_x = dL/db_V = -7.956, dL/dA0_x = dL/db_A0 = -3.978,
  //              dL/dA1_x = dL/db_A1 = +3.978, every s_y weight 0.
  // Adam's first step moves each parameter by -lr * sign(g) (m_hat/sqrt(v_hat) = sign g; the
  // norm clip rescales g and leaves the signs), so with lr 0.01:
  //   online_before = [0.5  1     0     0.5 0 1  0     0     0    ]
  //   online_after  = [0.51 1.01 -0.01  0.5 0 1  0.01  0.01 -0.01 ]
  //   target_before = [5    10    0     1   0 2  0     0     0    ]
  // tau 0.25: target_after = 0.25 online_after + 0.75 target_before
  //                        = [3.8775 7.7525 -0.0025 0.875 0 1.75 0.0025 0.0025 -0.0025]
  RainbowConfig cfg = linear_config();
  cfg.n_step = 3;
  cfg.gamma = 0.9;
  cfg.batch = 1;
  cfg.lr = 0.01;
  cfg.tau = 0.25;
  RainbowLearner learner(tiny_task(2, 2), cfg, 1);
  set_linear_q(learner.online_net(), kOnlineQ);
  set_linear_q(learner.target_net(), kTargetQ);
  const std::vector<float> online_before(learner.online_net().params(),
                                         learner.online_net().params() + 9);
  const std::vector<float> target_before(learner.target_net().params(),
                                         learner.target_net().params() + 9);
  REQUIRE(online_before == std::vector<float>({0.5f, 1, 0, 0.5f, 0, 1, 0, 0, 0}));
  REQUIRE(target_before == std::vector<float>({5, 10, 0, 1, 0, 2, 0, 0, 0}));
  observe_three_steps(learner);
  learner.update();
  REQUIRE(learner.updates() == 1);

  const float want_online[9] = {0.51f, 1.01f, -0.01f, 0.5f, 0, 1, 0.01f, 0.01f, -0.01f};
  const float want_target[9] = {3.8775f, 7.7525f, -0.0025f, 0.875f, 0, 1.75f,
                                0.0025f, 0.0025f, -0.0025f};
  const float* online = learner.online_net().params();
  const float* target = learner.target_net().params();
  // absolute 1e-6: Adam's step is lr (1 - ~1e-8) plus float rounding of ~1e-7
  double wrong_order = 0.0, wrong_weights = 0.0;
  for (int i = 0; i < 9; ++i) {
    INFO("parameter " << i << " online " << online[i] << " target " << target[i]);
    CHECK(online[i] == Approx(want_online[i]).margin(1e-6));
    CHECK(target[i] == Approx(want_target[i]).margin(1e-6));
    // the formulas the check rules out: the target moved towards the online net before its
    // step, or tau and 1 - tau swapped
    wrong_order = std::max(wrong_order,
                           std::abs(0.25 * online_before[i] + 0.75 * target_before[i] - target[i]));
    wrong_weights =
        std::max(wrong_weights, std::abs(0.75 * online[i] + 0.25 * target_before[i] - target[i]));
  }
  CHECK(wrong_order > 2e-3);   // 0.25 * lr = 0.0025 on the moved parameters
  CHECK(wrong_weights > 1.0);  // 0.5 * |online - target| = 2.245 on V_x
}

TEST_CASE("importance weights are normalised by the buffer's min-priority weight, not the batch's",
          "[rainbow-plumbing]") {
  // replay.h: w_i = (N P(i))^-beta / max_k w_k with the max over the whole buffer (OpenAI
  // baselines), i.e. w_i = (p_i^alpha / min_k p_k^alpha)^-beta.
  // alpha 0.5, raw priorities 0.01, 4, 9, 16 (eps 1e-9) -> p^alpha 0.1, 2, 3, 4; total 9.1; N 4.
  // The min-priority slot 0 holds 0.1 of the 9.1 mass: a batch of 2 (segments [0, 4.55) and
  // [4.55, 9.1)) usually leaves it out. beta 0.5:
  //   buffer normalisation: w_1 = (2/0.1)^-0.5 = 20^-0.5 = 0.2236068, w_2 = 30^-0.5 = 0.1825742,
  //                         w_3 = 40^-0.5 = 0.1581139  (every w < 1: slot 0 is the one with 1)
  //   batch normalisation:  the batch's smallest priority gets w = 1, e.g. {1, 3} -> 1, 0.7071068
  PrioritizedReplay replay(4, 1, 0.5, 1e-9);
  const double raw[4] = {0.01, 4, 9, 16};
  for (int i = 0; i < 4; ++i) {
    const float x = static_cast<float>(i);
    replay.push(&x, 0, 0.0f, &x, false, 1);
    replay.update_priority(i, raw[i]);
  }
  REQUIRE(replay.total_priority() == Approx(9.1).epsilon(1e-8));
  const double buffer_w[4] = {1.0, 0.2236068, 0.1825742, 0.1581139};

  // the first batch (fixed seed) that misses slot 0; each batch misses it with probability
  // 1 - 0.1/4.55 = 97.8%, so one of 20 does unless sampling is broken
  int index[2] = {0, 0};
  float weight[2] = {0, 0};
  Rng rng(6, Stream::kReplay);
  bool found = false;
  for (int round = 0; round < 20 && !found; ++round) {
    replay.sample(2, 0.5, rng, index, weight);
    found = index[0] != 0 && index[1] != 0;
  }
  REQUIRE(found);
  // the documented normalisation, by hand (relative 1e-6: the weights are floats)
  for (int j = 0; j < 2; ++j) {
    INFO("draw " << j << " slot " << index[j] << " weight " << weight[j]);
    CHECK(weight[j] == Approx(buffer_w[index[j]]).epsilon(1e-6));
  }
  // batch normalisation would give the batch's largest weight exactly 1; the code's stays at
  // most 20^-0.5 = 0.2236 here
  const double batch_max = std::max(buffer_w[index[0]], buffer_w[index[1]]);
  for (int j = 0; j < 2; ++j) {
    const double batch_normalised = buffer_w[index[j]] / batch_max;
    INFO("slot " << index[j] << " batch-normalised " << batch_normalised);
    CHECK(std::abs(weight[j] - batch_normalised) > 0.5);
  }
  CHECK(std::max(weight[0], weight[1]) < 0.224f);
}
