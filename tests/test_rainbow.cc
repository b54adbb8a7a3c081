// Rainbow and prioritized replay: the sum-tree against naive sums, n-step returns, double +
// dueling targets and the C51 projection against hand computations, the dueling fold, small
// learning runs on a corridor written here, the genetic update rules and determinism.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "core/config.h"
#include "core/error.h"
#include "rl/rainbow/rainbow.h"
#include "rl/replay.h"

using namespace superl;

namespace {

// a 1-D corridor of `length` cells: start at `start`; actions 0 left, 1 right, 2 stay.
// The right end gives +1 and ends the episode (success), the left end -1 (terminal failure);
// after max_steps the episode is truncated. Observation: the one-hot cell (length floats).
struct Corridor {
  int length = 10, start = 2, max_steps = 40;
  int pos = 2, steps = 0;
  TaskInfo info() const {
    TaskInfo i;
    i.name = "corridor";
    i.nobs = length;
    i.nact = 3;
    i.discrete = true;
    i.obs_low.assign(length, 0.0f);
    i.obs_high.assign(length, 1.0f);
    i.max_steps = max_steps;
    return i;
  }
  void reset() {
    pos = start;
    steps = 0;
  }
  void observe(float* obs) const {
    for (int i = 0; i < length; ++i) obs[i] = i == pos ? 1.0f : 0.0f;
  }
  // returns the reward; sets terminal (a wall end), truncated (timeout), success
  float step(int action, bool* terminal, bool* truncated, bool* success) {
    pos += action == 0 ? -1 : action == 1 ? 1 : 0;
    ++steps;
    *success = pos == length - 1;
    *terminal = pos == 0 || *success;
    *truncated = !*terminal && steps >= max_steps;
    return *success ? 1.0f : pos == 0 ? -1.0f : 0.0f;
  }
};

// the greedy policy walks from the start to the right end within length steps
bool greedy_solves(const Learner& learner, Corridor env) {
  auto policy = learner.make_policy();
  env.reset();
  std::vector<float> obs(env.length);
  for (int t = 0; t < env.length; ++t) {
    env.observe(obs.data());
    int a = 0;
    policy->act(obs.data(), &a, nullptr);
    bool terminal, truncated, success;
    env.step(a, &terminal, &truncated, &success);
    if (success) return true;
    if (terminal) return false;
  }
  return false;
}

struct TrainOutcome {
  long steps = 0;
  int episodes = 0;
  bool solved = false;
};

// trains episode by episode; every `check_every` episodes the greedy policy is tried and the
// run stops once it solves the corridor (or after max_episodes)
TrainOutcome train_corridor(Learner& learner, Corridor env, int max_episodes, uint64_t seed,
                            int check_every = 5) {
  TrainOutcome out;
  Rng rng(seed, Stream::kAction);
  std::vector<float> obs(env.length), next(env.length);
  int successes = 0;
  for (int ep = 0; ep < max_episodes; ++ep) {
    env.reset();
    env.observe(obs.data());
    bool success = false;
    for (;;) {
      int a = 0;
      learner.act(obs.data(), rng, &a, nullptr, 0);
      bool terminal, truncated;
      Transition t;
      t.obs = obs.data();
      t.action = a;
      t.reward = env.step(a, &terminal, &truncated, &success);
      env.observe(next.data());
      t.next_obs = next.data();
      t.terminal = terminal;
      t.truncated = truncated;
      learner.observe(t);
      ++out.steps;
      obs = next;
      if (terminal || truncated) break;
    }
    successes += success ? 1 : 0;
    learner.end_episode(success, static_cast<double>(successes) / (ep + 1), 0);
    ++out.episodes;
    if ((ep + 1) % check_every == 0 && greedy_solves(learner, env)) {
      out.solved = true;
      break;
    }
  }
  return out;
}

// a small, fast configuration for the corridor
RainbowConfig corridor_config() {
  RainbowConfig c;
  c.hidden_size = 32;
  c.capacity = 5000;
  c.batch = 32;
  c.warmup_steps = 200;
  c.lr = 1e-3;
  c.epsilon_decay = 0.95;
  c.epsilon_min = 0.05;
  return c;
}

RainbowLearner& as_rainbow(std::unique_ptr<Learner>& l) {
  auto* r = dynamic_cast<RainbowLearner*>(l.get());
  REQUIRE(r != nullptr);
  return *r;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// prioritized replay

TEST_CASE("sum-tree keeps total, min and prefix search equal to naive sums", "[rainbow]") {
  const int cap = 37;  // not a power of two: padded leaves must stay empty
  SumTree tree(cap);
  std::vector<double> naive(cap, 0.0);
  std::vector<bool> set(cap, false);
  Rng rng(5, Stream::kTest);
  for (int it = 0; it < 2000; ++it) {
    const int i = static_cast<int>(rng.below(cap));
    const double v = rng.uniform(0.01, 5.0);
    tree.set(i, v);
    naive[i] = v;
    set[i] = true;
    double total = 0.0, mn = std::numeric_limits<double>::infinity();
    for (int k = 0; k < cap; ++k) {
      total += naive[k];
      if (set[k]) mn = std::min(mn, naive[k]);
    }
    // relative 1e-12: parents are recomputed from children, so only summation order differs
    REQUIRE(tree.total() == Approx(total).epsilon(1e-12));
    REQUIRE(tree.min() == mn);
    // prefix search: the leaf whose cumulative interval holds u
    const double u = rng.uniform() * total;
    int expect = 0;
    double acc = 0.0;
    for (int k = 0; k < cap; ++k) {
      if (naive[k] > 0.0 && u >= acc && u < acc + naive[k]) expect = k;
      acc += naive[k];
    }
    // at an interval edge rounding may pick the neighbour; accept only that
    const int got = tree.find(u);
    INFO("u " << u << " expect " << expect << " got " << got);
    REQUIRE(naive[got] > 0.0);
    REQUIRE(std::abs(got - expect) <= 1);
  }
  // a u beyond the total (rounding) still lands on a positive leaf
  const int last = tree.find(tree.total() * (1.0 + 1e-9));
  CHECK(naive[last] > 0.0);
}

TEST_CASE("replay samples in proportion to priority^alpha", "[rainbow]") {
  // alpha 1 and priorities 1..5, 15: P(i) = p_i / 30
  const double eps = 1e-9;
  PrioritizedReplay replay(8, 1, 1.0, eps);
  const double td[6] = {1, 2, 3, 4, 5, 15};
  for (int i = 0; i < 6; ++i) {
    float x = static_cast<float>(i);
    replay.push(&x, 0, 0.0f, &x, false, 1);
  }
  for (int i = 0; i < 6; ++i) replay.update_priority(i, td[i]);
  CHECK(replay.total_priority() == Approx(30.0 + 6 * eps));

  const int batch = 30, rounds = 5000;
  std::vector<int> index(batch);
  std::vector<float> weight(batch);
  std::vector<double> count(6, 0.0);
  Rng rng(9, Stream::kReplay);
  for (int r = 0; r < rounds; ++r) {
    replay.sample(batch, 0.4, rng, index.data(), weight.data());
    for (int j = 0; j < batch; ++j) {
      REQUIRE(index[j] >= 0);
      REQUIRE(index[j] < 6);
      count[index[j]] += 1.0;
    }
  }
  // chi-square over 6 cells (5 dof): 20.5 is the 0.1% tail for independent draws; stratified
  // draws vary less, so a correct sampler stays far below. Uniform sampling would give ~30000.
  double chi2 = 0.0;
  const double n = static_cast<double>(batch) * rounds;
  for (int i = 0; i < 6; ++i) {
    const double expect = n * td[i] / 30.0;
    chi2 += (count[i] - expect) * (count[i] - expect) / expect;
  }
  INFO("chi2 " << chi2);
  CHECK(chi2 < 20.5);
}

TEST_CASE("replay sampling is stratified: one draw per equal-mass segment", "[rainbow]") {
  // 8 equal priorities and a batch of 8: each segment is exactly one slot, so every slot comes
  // once, in order. Independent draws would do this with probability 8!/8^8 = 0.24%.
  PrioritizedReplay replay(8, 1, 0.6, 1e-6);
  for (int i = 0; i < 8; ++i) {
    float x = static_cast<float>(i);
    replay.push(&x, 0, 0.0f, &x, false, 1);
  }
  std::vector<int> index(8);
  std::vector<float> weight(8);
  Rng rng(2, Stream::kReplay);
  for (int round = 0; round < 20; ++round) {
    replay.sample(8, 0.4, rng, index.data(), weight.data());
    for (int j = 0; j < 8; ++j) REQUIRE(index[j] == j);
  }
}

TEST_CASE("importance weights equal (N P(i))^-beta / max w by hand", "[rainbow]") {
  // raw priorities 1, 4, 9, 16 with alpha 0.5 -> p^alpha 1, 2, 3, 4, P = 0.1 .. 0.4, N = 4.
  // w_i = (N P_i)^-beta / (N P_min)^-beta = (P_i / 0.1)^-beta, beta = 0.4:
  //   1, 2^-0.4 = 0.757858, 3^-0.4 = 0.644394, 4^-0.4 = 0.574349
  PrioritizedReplay replay(4, 1, 0.5, 1e-9);
  const double raw[4] = {1, 4, 9, 16};
  for (int i = 0; i < 4; ++i) {
    float x = static_cast<float>(i);
    replay.push(&x, 0, 0.0f, &x, false, 1);
    replay.update_priority(i, raw[i]);
  }
  const double expect[4] = {1.0, 0.757858, 0.644394, 0.574349};
  std::vector<int> index(10);
  std::vector<float> weight(10);
  Rng rng(3, Stream::kReplay);
  replay.sample(10, 0.4, rng, index.data(), weight.data());
  std::vector<bool> seen(4, false);
  for (int j = 0; j < 10; ++j) {
    CHECK(weight[j] == Approx(expect[index[j]]).epsilon(1e-5));
    seen[index[j]] = true;
  }
  // 10 stratified draws over masses 1,2,3,4 (segment width 1) hit every slot
  for (int i = 0; i < 4; ++i) CHECK(seen[i]);
  // beta 0: all weights 1
  replay.sample(10, 0.0, rng, index.data(), weight.data());
  for (int j = 0; j < 10; ++j) CHECK(weight[j] == 1.0f);
}

TEST_CASE("replay overwrites the oldest slot and gives new transitions the max priority",
          "[rainbow]") {
  PrioritizedReplay replay(3, 2, 0.6, 1e-6);
  float o[2], n[2];
  for (int i = 0; i < 5; ++i) {
    o[0] = o[1] = static_cast<float>(i);
    n[0] = n[1] = static_cast<float>(i + 100);
    replay.push(o, i % 2, static_cast<float>(i), n, i == 4, 1);
  }
  CHECK(replay.size() == 3);
  CHECK(replay.obs(0)[1] == 3.0f);  // slot 0 was overwritten by push 3, slot 1 by push 4
  CHECK(replay.next_obs(1)[0] == 104.0f);
  CHECK(replay.reward(2) == 2.0f);
  CHECK(replay.done(1));
  CHECK_FALSE(replay.done(0));
  replay.update_priority(2, 7.0);
  CHECK(replay.max_priority() == Approx(7.0 + 1e-6));
  o[0] = o[1] = 9.0f;
  const int slot = replay.push(o, 0, 0.0f, o, false, 1);
  CHECK(slot == 2);
  CHECK(replay.priority(slot) == Approx(std::pow(7.0 + 1e-6, 0.6)));
}

TEST_CASE("n-step accumulator matches a hand-computed sequence", "[rainbow]") {
  // n = 3, gamma = 0.5. Episode 1: rewards 1, 2, 4, 8, 16, terminal at the 5th step.
  //   t0: 1 + 0.5*2 + 0.25*4 = 3,   next s3, n 3
  //   t1: 2 + 0.5*4 + 0.25*8 = 6,   next s4, n 3
  //   t2: 4 + 0.5*8 + 0.25*16 = 12, next s5, n 3, done (its window ends at the terminal)
  //   t3: 8 + 0.5*16 = 16,          next s5, n 2, done
  //   t4: 16,                        next s5, n 1, done
  // Episode 2 (states 10, 11, 12): rewards 1, 1, truncated at the 2nd step (bootstrapped):
  //   t0: 1 + 0.5 = 1.5, next 12, n 2, not done;  t1: 1, next 12, n 1, not done
  PrioritizedReplay replay(16, 1, 0.6, 1e-6);
  NStepAccumulator acc(3, 0.5, 1);
  const float rewards[5] = {1, 2, 4, 8, 16};
  for (int t = 0; t < 5; ++t) {
    float s = static_cast<float>(t), s1 = static_cast<float>(t + 1);
    acc.add(&s, t % 3, rewards[t], &s1, t == 4, false, replay);
  }
  CHECK(acc.pending() == 0);
  for (int t = 0; t < 2; ++t) {
    float s = static_cast<float>(10 + t), s1 = static_cast<float>(11 + t);
    acc.add(&s, 1, 1.0f, &s1, false, t == 1, replay);
  }
  REQUIRE(replay.size() == 7);
  struct Expect {
    float obs, reward, next;
    int action, nsteps;
    bool done;
  };
  const Expect expect[7] = {{0, 3, 3, 0, 3, false},     {1, 6, 4, 1, 3, false},
                            {2, 12, 5, 2, 3, true},     {3, 16, 5, 0, 2, true},
                            {4, 16, 5, 1, 1, true},     {10, 1.5f, 12, 1, 2, false},
                            {11, 1, 12, 1, 1, false}};
  for (int i = 0; i < 7; ++i) {
    INFO("slot " << i);
    CHECK(replay.obs(i)[0] == expect[i].obs);
    CHECK(replay.action(i) == expect[i].action);
    CHECK(replay.reward(i) == expect[i].reward);
    CHECK(replay.next_obs(i)[0] == expect[i].next);
    CHECK(replay.nsteps(i) == expect[i].nsteps);
    CHECK(replay.done(i) == expect[i].done);
  }
  // n = 1 passes each step straight through
  NStepAccumulator one(1, 0.5, 1);
  float s = 0, s1 = 1;
  one.add(&s, 2, 5.0f, &s1, false, false, replay);
  CHECK(one.pending() == 0);
  CHECK(replay.size() == 8);
  CHECK(replay.reward(7) == 5.0f);
  CHECK(replay.nsteps(7) == 1);
}

// ---------------------------------------------------------------------------------------------
// heads and targets

TEST_CASE("double + dueling TD targets match a hand computation", "[rainbow]") {
  // nobs 1, nact 2, one hidden layer of 2 ReLU units, head [V, A0, A1]
  TaskInfo info;
  info.name = "tiny";
  info.nobs = 1;
  info.nact = 2;
  info.discrete = true;
  RainbowConfig cfg;
  cfg.hidden_layers = 1;
  cfg.hidden_size = 2;
  cfg.capacity = 8;
  cfg.batch = 2;
  auto set_net = [](Mlp& net, const float w1[3][2], const float b1[3]) {
    // hidden: h = relu([1, -1] x)
    std::fill(net.params(), net.params() + net.nparams(), 0.0f);
    MatrixMap w0 = net.weight(0, net.params());
    w0(0, 0) = 1.0f;
    w0(1, 0) = -1.0f;
    MatrixMap w = net.weight(1, net.params());
    VectorMap b = net.bias(1, net.params());
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 2; ++c) w(r, c) = w1[r][c];
      b(r) = b1[r];
    }
  };
  // online: x=2 -> h=[2,0] -> V=1, A=[2,0.5], Q=[1.75,0.25] (a*=0); x=1 -> Q=[0.75,0.25]
  const float online_w[3][2] = {{0.5f, 0}, {1, 0}, {0, 0}};
  const float online_b[3] = {0, 0, 0.5f};
  // target: x=2 -> V=2, A=[0,2], Q=[1,3]
  const float target_w[3][2] = {{1, 0}, {0, 0}, {1, 0}};
  const float target_b[3] = {0, 0, 0};
  const float obs[2] = {1, 1}, next[2] = {2, 2}, reward[2] = {0.5f, 0.5f};
  const float discount[2] = {0.99f, 0.0f};
  const int action[2] = {1, 0};
  float q[2], y[2];

  SECTION("double DQN values the online net's a* with the target net") {
    RainbowLearner learner(info, cfg, 1);
    set_net(learner.online_net(), online_w, online_b);
    set_net(learner.target_net(), target_w, target_b);
    learner.compute_td(obs, action, reward, next, discount, 2, q, y);
    CHECK(q[0] == Approx(0.25f));  // Q_online(1, a=1)
    CHECK(q[1] == Approx(0.75f));  // Q_online(1, a=0)
    CHECK(y[0] == Approx(0.5f + 0.99f * 1.0f));  // Q_target(2, a*=0) = 1, not max 3
    CHECK(y[1] == Approx(0.5f));                 // terminal: no bootstrap
  }
  SECTION("without double DQN the target net's own max is used") {
    cfg.double_q = false;
    RainbowLearner learner(info, cfg, 1);
    set_net(learner.online_net(), online_w, online_b);
    set_net(learner.target_net(), target_w, target_b);
    learner.compute_td(obs, action, reward, next, discount, 2, q, y);
    CHECK(y[0] == Approx(0.5f + 0.99f * 3.0f));
  }
}

TEST_CASE("the folded dueling network equals the dueling forward", "[rainbow]") {
  Corridor env;
  for (bool c51 : {false, true}) {
    RainbowConfig cfg;
    cfg.c51 = c51;
    cfg.atoms = 11;
    RainbowLearner learner(env.info(), cfg, 17);
    Mlp& net = learner.online_net();
    // non-zero head biases so that the bias path is folded too
    for (int i = 0; i < net.nout(); ++i)
      net.params()[net.bias_offset(net.nlayers() - 1) + i] = 0.05f * (i % 5 - 2);
    const QHead& head = learner.head();
    Mlp folded = fold_dueling(net, head);
    CHECK(folded.nout() == head.nout());
    CHECK(folded.nparams() == net.nparams() - (head.nhead() - head.nout()) * (net.nin(net.nlayers() - 1) + 1));
    Rng rng(4, Stream::kTest);
    std::vector<float> x(env.length), raw(head.nhead()), combined(head.nout()), direct(head.nout());
    float worst = 0.0f;
    for (int trial = 0; trial < 50; ++trial) {
      for (auto& v : x) v = static_cast<float>(rng.uniform(-1, 1));
      net.forward(x.data(), raw.data());
      head.combine(raw.data(), combined.data());
      folded.forward(x.data(), direct.data());
      for (int o = 0; o < head.nout(); ++o) worst = std::max(worst, std::abs(combined[o] - direct[o]));
    }
    // float rounding of a re-associated sum of three terms
    INFO("c51 " << c51 << " max diff " << worst);
    CHECK(worst < 1e-5f);
    // and the policy's q_network() is the same fold
    RainbowPolicy policy(net, head);
    CHECK(policy.q_network().nout() == head.nout());
    CHECK(policy.network() != nullptr);
  }
}

TEST_CASE("the dueling backward is the adjoint of the dueling combination", "[rainbow]") {
  // <combine(h), d> == <h, combine_backward(d)> for a linear map; checked for K = 1 and K = 7
  Rng rng(6, Stream::kTest);
  for (int natoms : {1, 7}) {
    QHead head(4, true, natoms > 1, natoms, -1.0, 1.0);
    std::vector<float> h(head.nhead()), d(head.nout()), out(head.nout()), back(head.nhead());
    for (auto& v : h) v = static_cast<float>(rng.uniform(-1, 1));
    for (auto& v : d) v = static_cast<float>(rng.uniform(-1, 1));
    head.combine(h.data(), out.data());
    head.combine_backward(d.data(), back.data());
    double lhs = 0.0, rhs = 0.0;
    for (int i = 0; i < head.nout(); ++i) lhs += static_cast<double>(out[i]) * d[i];
    for (int i = 0; i < head.nhead(); ++i) rhs += static_cast<double>(h[i]) * back[i];
    INFO("natoms " << natoms);
    CHECK(lhs == Approx(rhs).epsilon(1e-5));
    // the advantages' mean is removed: shifting every A_{.,z} by c leaves the output unchanged
    std::vector<float> shifted = h, out2(head.nout());
    for (int a = 0; a < 4; ++a)
      for (int z = 0; z < natoms; ++z) shifted[natoms * (1 + a) + z] += 0.5f;
    head.combine(shifted.data(), out2.data());
    for (int i = 0; i < head.nout(); ++i) CHECK(out2[i] == Approx(out[i]).margin(1e-6));
  }
}

TEST_CASE("C51 projection matches hand cases", "[rainbow]") {
  // support z = -1, 0, 1
  const float p[3] = {0.2f, 0.5f, 0.3f};
  float m[3];
  // r + 0.5 z = 0, 0.5, 1: atom 0 -> z=0; atom 1 splits half/half between 0 and 1; atom 2 -> 1
  c51_project(p, 3, -1.0, 1.0, 0.5f, 0.5f, m);
  CHECK(m[0] == Approx(0.0f).margin(1e-7));
  CHECK(m[1] == Approx(0.45f));
  CHECK(m[2] == Approx(0.55f));
  // everything beyond vmax is clamped onto the last atom
  c51_project(p, 3, -1.0, 1.0, 2.0f, 1.0f, m);
  CHECK(m[2] == Approx(1.0f));
  CHECK(m[0] + m[1] == Approx(0.0f).margin(1e-7));
  // terminal (discount 0): all the mass at r = -0.25, split 0.25 / 0.75 between z=-1 and z=0
  c51_project(p, 3, -1.0, 1.0, -0.25f, 0.0f, m);
  CHECK(m[0] == Approx(0.25f));
  CHECK(m[1] == Approx(0.75f));
  CHECK(m[2] == Approx(0.0f).margin(1e-7));
  // mass is conserved on a wider support
  std::vector<float> q(51, 1.0f / 51), out(51);
  c51_project(q.data(), 51, -10.0, 10.0, 0.37f, 0.99f, out.data());
  double s = 0.0;
  for (float v : out) s += v;
  CHECK(s == Approx(1.0).epsilon(1e-5));
}

TEST_CASE("the loss gradient equals central finite differences", "[rainbow]") {
  // a small net (3-8-8-head) on a random batch with importance weights; for each variant the
  // analytic gradient of the weighted loss (Huber or C51 KL, through the dueling head, and for
  // noisy layers d/dmu and d/dsigma at a fixed noise sample) against central differences.
  // tolerance: float forward passes (rounding ~1e-7/h) and rare ReLU kinks inside +-h, so
  // |fd - g| < 2e-3 + 2e-2 |g| on every checked coordinate
  TaskInfo info;
  info.name = "fd";
  info.nobs = 3;
  info.nact = 3;
  info.discrete = true;
  const int batch = 6;
  Rng rng(31, Stream::kTest);
  std::vector<float> obs(batch * 3), next(batch * 3), reward(batch), discount(batch), weight(batch);
  std::vector<int> action(batch);
  for (auto& v : obs) v = static_cast<float>(rng.uniform(-1, 1));
  for (auto& v : next) v = static_cast<float>(rng.uniform(-1, 1));
  for (int j = 0; j < batch; ++j) {
    reward[j] = static_cast<float>(rng.uniform(-1, 1));
    discount[j] = j % 3 == 0 ? 0.0f : 0.99f;
    weight[j] = static_cast<float>(rng.uniform(0.3, 1.0));
    action[j] = static_cast<int>(rng.below(3));
  }
  struct Variant {
    const char* name;
    bool c51, noisy;
    double huber_delta;
  };
  // huber_delta 0.3 puts some samples on the linear part of the Huber loss
  for (Variant v : {Variant{"dqn", false, false, 0.3}, Variant{"c51", true, false, 1.0},
                    Variant{"noisy", false, true, 1.0}, Variant{"noisy c51", true, true, 1.0}}) {
    RainbowConfig cfg;
    cfg.hidden_size = 8;
    cfg.capacity = 16;
    cfg.batch = batch;
    cfg.c51 = v.c51;
    cfg.atoms = 11;
    cfg.vmin = -3.0;
    cfg.vmax = 3.0;
    cfg.noisy = v.noisy;
    cfg.huber_delta = v.huber_delta;
    RainbowLearner learner(info, cfg, 5);
    // a target net different from the online one, so the targets are not trivial
    Mlp& target = learner.target_net();
    for (int i = 0; i < target.nparams(); ++i)
      target.params()[i] += static_cast<float>(rng.uniform(-0.2, 0.2));
    auto loss = [&](bool keep) {
      return learner.loss_and_gradient(obs.data(), action.data(), reward.data(), next.data(),
                                        discount.data(), weight.data(), batch, keep);
    };
    const double l0 = loss(false);
    REQUIRE(std::isfinite(l0));
    const int n = learner.genome_size();
    const std::vector<float> g(learner.gradient(), learner.gradient() + n);
    std::vector<float> gs;
    if (v.noisy) gs.assign(learner.sigma_gradient(), learner.sigma_gradient() + n);
    const float h = 1e-3f;
    int checked = 0, failed = 0;
    auto check = [&](float* p, float analytic) {
      const float saved = *p;
      *p = saved + h;
      const double plus = loss(true);
      *p = saved - h;
      const double minus = loss(true);
      *p = saved;
      const double fd = (plus - minus) / (2.0 * h);
      ++checked;
      if (std::abs(fd - analytic) > 2e-3 + 2e-2 * std::abs(fd)) {
        ++failed;
        UNSCOPED_INFO(v.name << ": fd " << fd << " analytic " << analytic);
      }
    };
    float* mu = learner.online_net().params();
    for (int i = 0; i < n; i += 3) check(mu + i, g[i]);
    if (v.noisy)
      for (int i = 1; i < n; i += 3) check(learner.sigma().data() + i, gs[i]);
    INFO(v.name << ": " << failed << " of " << checked << " coordinates off");
    CHECK(checked > 40);
    CHECK(failed == 0);
  }
}

// ---------------------------------------------------------------------------------------------
// learning

TEST_CASE("double dueling DQN solves a corridor", "[rainbow]") {
  Corridor env;
  auto learner = make_rainbow(env.info(), corridor_config(), 1);
  CHECK_FALSE(greedy_solves(*learner, env));
  TrainOutcome out = train_corridor(*learner, env, 300, 1);
  INFO("episodes " << out.episodes << " steps " << out.steps << " updates " << learner->updates());
  CHECK(out.solved);
  CHECK(learner->updates() > 0);
  CHECK(as_rainbow(learner).skipped_updates() == 0);
  // the schedules moved, by hand: beta = 0.4 + 0.0005 per update (to 1), and epsilon =
  // 0.95^episodes from 1 (corridor_config's decay, floor 0.05); repeated products round
  // differently from pow by ~1e-16 per step
  CHECK(as_rainbow(learner).beta() ==
        Approx(std::min(1.0, 0.4 + 0.0005 * learner->updates())).margin(1e-9));
  CHECK(learner->exploration() ==
        Approx(std::max(0.05, std::pow(0.95, out.episodes))).margin(1e-12));
}

TEST_CASE("C51 and noisy-net learners each solve the corridor", "[rainbow]") {
  Corridor env;
  SECTION("c51") {
    RainbowConfig cfg = corridor_config();
    cfg.c51 = true;
    cfg.atoms = 21;
    cfg.vmin = -2.0;
    cfg.vmax = 2.0;
    // an untrained network's greedy action is nearly the same in every cell, so about one
    // init in three walks right and solves the corridor untaught: six seeds, each must solve it
    // after training, and most must not have solved it before
    int untaught = 0;
    for (uint64_t seed = 1; seed <= 6; ++seed) {
      auto learner = make_rainbow(env.info(), cfg, seed);
      untaught += greedy_solves(*learner, env);
      TrainOutcome out = train_corridor(*learner, env, 300, 2);
      INFO("seed " << seed << ": episodes " << out.episodes << " steps " << out.steps);
      CHECK(out.solved);
      CHECK(as_rainbow(learner).skipped_updates() == 0);
    }
    CHECK(untaught <= 2);
  }
  SECTION("noisy") {
    RainbowConfig cfg = corridor_config();
    cfg.noisy = true;
    auto learner = make_rainbow(env.info(), cfg, 6);
    CHECK(learner->exploration() == 0.0);  // noise replaces epsilon
    CHECK_FALSE(greedy_solves(*learner, env));
    TrainOutcome out = train_corridor(*learner, env, 300, 6);
    INFO("episodes " << out.episodes << " steps " << out.steps);
    CHECK(out.solved);
    CHECK(as_rainbow(learner).skipped_updates() == 0);
  }
  SECTION("n-step 3 with SGD, lr by success rate") {
    // the loss is a batch mean: plain SGD on this toy needs a larger step than the paper's 0.1
    RainbowConfig cfg = corridor_config();
    cfg.n_step = 3;
    cfg.optimizer = "sgd";
    cfg.sgd_lr_max = 0.5;
    cfg.sgd_lr_min = 0.005;
    auto learner = make_rainbow(env.info(), cfg, 5);
    CHECK_FALSE(greedy_solves(*learner, env));
    TrainOutcome out = train_corridor(*learner, env, 300, 5);
    INFO("episodes " << out.episodes << " steps " << out.steps);
    CHECK(out.solved);
  }
}

// ---------------------------------------------------------------------------------------------
// the genetic interface, schedules, determinism, errors

TEST_CASE("genetic_update implements each rule's formula", "[rainbow]") {
  Corridor env;
  RainbowConfig cfg = corridor_config();
  cfg.warmup_steps = 50;
  const double tau = 0.3;
  const GeneticRule rules[3] = {GeneticRule::kSoftBoth, GeneticRule::kCopyAgentSoftTarget,
                                GeneticRule::kSoftAgentCopyTarget};
  for (GeneticRule rule : rules) {
    auto learner = make_rainbow(env.info(), cfg, 8);
    RainbowLearner& r = as_rainbow(learner);
    train_corridor(*learner, env, 10, 8, 1000);  // some updates: target != online, Adam moving
    REQUIRE(r.adam().steps() > 0);
    const int n = learner->genome_size();
    std::vector<float> online(learner->genome(), learner->genome() + n);
    std::vector<float> target(r.target_net().params(), r.target_net().params() + n);
    REQUIRE(online != target);
    std::vector<float> best(n);
    Rng rng(12, Stream::kTest);
    for (auto& v : best) v = static_cast<float>(rng.uniform(-1, 1));
    const long adam_steps = r.adam().steps();
    learner->genetic_update(best.data(), rule, tau);
    const float t = static_cast<float>(tau);
    float worst_online = 0.0f, worst_target = 0.0f;
    for (int i = 0; i < n; ++i) {
      // expected: theta = tau*theta + (1-tau)*best (soft) or best (copy)
      const float soft_online = t * online[i] + (1.0f - t) * best[i];
      const float soft_target = t * target[i] + (1.0f - t) * best[i];
      const float want_online = rule == GeneticRule::kCopyAgentSoftTarget ? best[i] : soft_online;
      const float want_target = rule == GeneticRule::kSoftAgentCopyTarget ? best[i] : soft_target;
      worst_online = std::max(worst_online, std::abs(learner->genome()[i] - want_online));
      worst_target = std::max(worst_target, std::abs(r.target_net().params()[i] - want_target));
    }
    INFO("rule " << static_cast<int>(rule));
    CHECK(worst_online < 1e-6f);
    CHECK(worst_target < 1e-6f);
    // a copy forgets Adam's moments, a soft update keeps them
    if (rule == GeneticRule::kCopyAgentSoftTarget)
      CHECK(r.adam().steps() == 0);
    else
      CHECK(r.adam().steps() == adam_steps);
    // the policy carries the new genome
    auto policy = learner->make_policy();
    CHECK(std::memcmp(policy->genome(), learner->genome(), sizeof(float) * n) == 0);
  }
}

TEST_CASE("same seed gives a bit-identical genome; another seed does not", "[rainbow]") {
  Corridor env;
  for (bool noisy : {false, true}) {
    RainbowConfig cfg = corridor_config();
    cfg.noisy = noisy;
    cfg.n_step = 2;
    auto a = make_rainbow(env.info(), cfg, 21);
    auto b = make_rainbow(env.info(), cfg, 21);
    auto c = make_rainbow(env.info(), cfg, 22);
    train_corridor(*a, env, 20, 21, 1000);
    train_corridor(*b, env, 20, 21, 1000);
    train_corridor(*c, env, 20, 21, 1000);
    const int n = a->genome_size();
    INFO("noisy " << noisy);
    REQUIRE(a->updates() > 0);
    CHECK(a->updates() == b->updates());
    CHECK(std::memcmp(a->genome(), b->genome(), sizeof(float) * n) == 0);
    CHECK(std::memcmp(a->genome(), c->genome(), sizeof(float) * n) != 0);
  }
}

TEST_CASE("schedules: epsilon per episode, beta per update, SGD lr by success rate",
          "[rainbow]") {
  Corridor env;
  RainbowConfig cfg = corridor_config();
  cfg.epsilon_decay = 0.99;
  cfg.epsilon_min = 0.02;
  cfg.optimizer = "sgd";
  auto learner = make_rainbow(env.info(), cfg, 1);
  RainbowLearner& r = as_rainbow(learner);
  CHECK(learner->exploration() == 1.0);
  CHECK(r.lr() == Approx(0.1));
  learner->end_episode(false, 0.5, 0);
  CHECK(learner->exploration() == Approx(0.99));
  CHECK(r.lr() == Approx(0.01));  // 0.1 * (0.001/0.1)^0.5
  learner->end_episode(true, 1.0, 0);
  CHECK(r.lr() == Approx(0.001));
  for (int i = 0; i < 1000; ++i) learner->end_episode(false, 0.0, 0);
  CHECK(learner->exploration() == Approx(0.02));
  CHECK(r.lr() == Approx(0.1));
  // beta: +0.0005 per update from 0.4
  train_corridor(*learner, env, 5, 1, 1000);
  CHECK(r.beta() == Approx(std::min(1.0, 0.4 + 0.0005 * learner->updates())));
  // stats carry the namespaced names
  LearnerStats s = learner->stats();
  std::vector<std::string> names;
  for (auto& kv : s.values) names.push_back(kv.first);
  for (const char* want : {"losses/td_loss", "charts/mean_q", "charts/beta", "charts/epsilon",
                           "charts/lr"})
    CHECK(std::find(names.begin(), names.end(), want) != names.end());
}

TEST_CASE("non-finite transitions and updates are skipped and counted", "[rainbow]") {
  Corridor env;
  RainbowConfig cfg = corridor_config();
  cfg.warmup_steps = 0;
  cfg.batch = 4;
  auto learner = make_rainbow(env.info(), cfg, 1);
  RainbowLearner& r = as_rainbow(learner);
  std::vector<float> obs(env.length, 0.0f), next(env.length, 0.0f);
  obs[2] = next[3] = 1.0f;
  Transition t;
  t.obs = obs.data();
  t.next_obs = next.data();
  t.action = 1;
  t.reward = std::numeric_limits<float>::quiet_NaN();
  learner->observe(t);
  CHECK(r.skipped_transitions() == 1);
  CHECK(r.replay().size() == 0);
  // a NaN target network poisons the targets: the update is skipped, the genome untouched
  std::fill(r.target_net().params(), r.target_net().params() + r.target_net().nparams(),
            std::numeric_limits<float>::quiet_NaN());
  const std::vector<float> before(learner->genome(), learner->genome() + learner->genome_size());
  t.reward = 0.0f;
  for (int i = 0; i < 6; ++i) learner->observe(t);
  CHECK(r.skipped_updates() > 0);
  CHECK(learner->updates() == 0);
  CHECK(std::memcmp(before.data(), learner->genome(), sizeof(float) * before.size()) == 0);
}

TEST_CASE("add_experience stores the evaluation's transitions", "[rainbow]") {
  Corridor env;
  auto learner = make_rainbow(env.info(), corridor_config(), 1);
  RainbowLearner& r = as_rainbow(learner);
  std::vector<float> obs(env.length, 0.0f), next(env.length, 0.0f);
  obs[7] = next[8] = 1.0f;
  std::vector<Transition> batch(3);
  for (int i = 0; i < 3; ++i) {
    batch[i].obs = obs.data();
    batch[i].next_obs = next.data();
    batch[i].action = i;
    batch[i].reward = 0.5f * i;
    batch[i].terminal = i == 2;
  }
  CHECK(learner->add_experience(batch));
  REQUIRE(r.replay().size() == 3);
  CHECK(r.replay().action(2) == 2);
  CHECK(r.replay().done(2));
  CHECK(r.replay().nsteps(0) == 1);
  // no update has run (warm-up), so the largest priority is still the initial 1: every stored
  // transition has priority 1^alpha = 1
  CHECK(learner->updates() == 0);
  for (int i = 0; i < 3; ++i) CHECK(r.replay().priority(i) == Approx(1.0).margin(1e-12));
}

TEST_CASE("rainbow rejects continuous tasks and bad configs; bind registers every field",
          "[rainbow]") {
  TaskInfo cont;
  cont.name = "aquatic";
  cont.nobs = 3;
  cont.nact = 2;
  cont.discrete = false;
  RainbowConfig cfg;
  try {
    make_rainbow(cont, cfg, 1);
    FAIL("no error for a continuous task");
  } catch (const UsageError& e) {
    CHECK(std::string(e.what()).find("rainbow needs a discrete-action task") != std::string::npos);
  }
  Corridor env;
  cfg.batch = 100;
  cfg.capacity = 50;
  CHECK_THROWS_AS(make_rainbow(env.info(), cfg, 1), UsageError);

  Config c;
  RainbowConfig bound;
  bound.bind(c);
  const auto keys = c.keys();
  CHECK(keys.size() == 33);
  for (const auto& k : keys) CHECK(k.rfind("rainbow.", 0) == 0);
  c.set("rainbow.n_step=3");
  CHECK(bound.n_step == 3);
  CHECK_THROWS_AS(c.set("rainbow.batch=0"), UsageError);
  CHECK_THROWS_AS(c.set("rainbow.optimizer=rmsprop"), UsageError);
}
