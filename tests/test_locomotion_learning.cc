// what PPO on locomotion adds (rl/normalizer.h, rl/ppo/ppo.h): running statistics and reward
// scaling against hand-computed values, the normaliser as part of the policy (checkpoints, eval,
// verify, the genetic members), orthogonal init, the annealed learning rate, the tasks' presets
// and step budgets
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>

#include "cli/policy.h"
#include "cli/verify.h"
#include "core/serial.h"
#include "rl/normalizer.h"
#include "rl/ppo/ppo.h"
#include "run/checkpoint.h"
#include "run_helpers.h"

using namespace superl;
using namespace superl::test;

namespace {

// gymnasium's RunningMeanStd after one sample x from (mean 0, var 1, count 1e-4), by hand
void first_sample(double x, double* mean, double* var) {
  const double count = 1e-4, total = count + 1.0;
  *mean = x / total;
  *var = (1.0 * count + x * x * count / total) / total;
}

TaskInfo toy_info(int nobs, int nact) {
  TaskInfo info;
  info.name = "toy";
  info.nobs = nobs;
  info.nact = nact;
  info.discrete = false;
  info.obs_low.assign(nobs, -5.0f);
  info.obs_high.assign(nobs, 5.0f);
  info.max_steps = 20;
  return info;
}

PpoConfig normalising_config() {
  PpoConfig cfg;
  cfg.horizon = 32;
  cfg.minibatch = 16;
  cfg.epochs = 2;
  cfg.normalize_obs = true;
  cfg.normalize_reward = true;
  cfg.actor_output = "linear";
  cfg.init = "orthogonal";
  return cfg;
}

// a few episodes of a toy with offset observations: the learner sees obs (s_0 in act, then
// every next_obs in observe); returns the observations the environment emitted, in order
std::vector<std::vector<float>> drive(PpoLearner& learner, int episodes, int steps_each,
                                      uint64_t seed) {
  std::vector<std::vector<float>> emitted;
  Rng env(seed, Stream::kEpisode, 0), act(seed, Stream::kAction, 0);
  const int n = learner.obs_stats().size();
  std::vector<float> obs(n), next(n), values(learner.actor().nout());
  for (int e = 0; e < episodes; ++e) {
    for (int i = 0; i < n; ++i) obs[i] = static_cast<float>(3.0 + 2.0 * env.normal() + i);
    emitted.push_back(obs);
    for (int t = 0; t < steps_each; ++t) {
      int index = 0;
      learner.act(obs.data(), act, &index, values.data(), 0);
      for (int i = 0; i < n; ++i)
        next[i] = obs[i] + 0.5f * values[0] + 0.1f * static_cast<float>(env.normal());
      Transition tr;
      tr.obs = obs.data();
      tr.values = values.data();
      tr.reward = static_cast<float>(100.0 * env.normal());
      tr.next_obs = next.data();
      tr.terminal = t == steps_each - 1 && e % 2 == 0;
      tr.truncated = t == steps_each - 1 && e % 2 == 1;
      learner.observe(tr);
      emitted.push_back(next);
      obs = next;
    }
    learner.end_episode(false, 0.0, 0);
  }
  return emitted;
}

}  // namespace

TEST_CASE("running statistics: gymnasium's update, by hand and on a long stream",
          "[normalizer]") {
  RunningMeanStd s(2);
  const float x[2] = {2.0f, -4.0f};
  s.update(x);
  double m = 0.0, v = 0.0;
  first_sample(2.0, &m, &v);
  CHECK(s.mean[0] == Approx(m).epsilon(1e-14));
  CHECK(s.var[0] == Approx(v).epsilon(1e-14));
  first_sample(-4.0, &m, &v);
  CHECK(s.mean[1] == Approx(m).epsilon(1e-14));
  CHECK(s.var[1] == Approx(v).epsilon(1e-14));
  CHECK(s.count == Approx(1.0001));
  // a second sample: the moments of {x1, x2} weighted by their counts (1.0001 and 1)
  const float y[2] = {4.0f, 0.0f};
  s.update(y);
  const double total = 2.0001, mean1 = 2.0 / 1.0001;
  const double delta = 4.0 - mean1;
  const double var1 = (1e-4 + 4.0 * 1e-4 / 1.0001) / 1.0001;
  CHECK(s.mean[0] == Approx(mean1 + delta / total).epsilon(1e-14));
  const double var2 = (var1 * 1.0001 + delta * delta * 1.0001 / total) / total;
  CHECK(s.var[0] == Approx(var2).epsilon(1e-14));

  // the sample mean and the population variance of a long stream
  RunningMeanStd long_run(1);
  Rng rng(5, Stream::kEvaluation, 0);
  double sum = 0.0, sq = 0.0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const float z = static_cast<float>(3.0 + 2.0 * rng.normal());
    long_run.update(&z);
    sum += z;
    sq += static_cast<double>(z) * z;
  }
  const double mean = sum / n, var = sq / n - mean * mean;
  CHECK(long_run.mean[0] == Approx(mean).epsilon(1e-6));
  CHECK(long_run.var[0] == Approx(var).epsilon(1e-4));
  CHECK(long_run.mean[0] == Approx(3.0).margin(0.05));
  CHECK(long_run.var[0] == Approx(4.0).margin(0.15));
}

TEST_CASE("the observation normaliser: (x - mean) / sqrt(var + eps), clipped", "[normalizer]") {
  ObsNormalizer n;
  n.mean = {1.0, -2.0};
  n.var = {4.0, 0.25};
  n.clip = 10.0;
  const float x[2] = {5.0f, -2.0f};
  float out[2];
  n.apply(x, out);
  CHECK(out[0] == Approx(4.0 / std::sqrt(4.0 + 1e-8)));
  CHECK(out[1] == 0.0f);
  const float far[2] = {1000.0f, -1000.0f};
  n.apply(far, out);
  CHECK(out[0] == 10.0f);
  CHECK(out[1] == -10.0f);
  CHECK(n.scale(0) * 5.0 + n.shift(0) == Approx(4.0 / std::sqrt(4.0 + 1e-8)));
  CHECK(n.problem().empty());
  ObsNormalizer bad = n;
  bad.var[1] = -1.0;
  CHECK_THAT(bad.problem(), Catch::Contains("input 1"));
  bad = n;
  bad.var.pop_back();
  CHECK_THAT(bad.problem(), Catch::Contains("different sizes"));
}

TEST_CASE("reward scaling: r / sqrt(var(G) + eps) with G reset by termination, clipped",
          "[normalizer]") {
  RewardScaler s(0.5, 1e-8, 10.0);
  // step 1: G = 1
  double m = 0.0, v = 0.0;
  first_sample(1.0, &m, &v);
  CHECK(s.scale(1.0, false) == Approx(std::min(10.0, 1.0 / std::sqrt(v + 1e-8))));
  // step 2, terminated: G = 0.5 * 1 * 0 + 1 = 1 (this step's flag multiplies the old G)
  double mean = m, var = v, count = 1.0001;
  auto update = [&](double g) {
    const double total = count + 1.0, delta = g - mean;
    mean += delta / total;
    var = (var * count + delta * delta * count / total) / total;
    count = total;
  };
  update(1.0);
  CHECK(s.scale(1.0, true) == Approx(std::clamp(1.0 / std::sqrt(var + 1e-8), -10.0, 10.0)));
  // step 3: G = 0.5 * 1 + 2 = 2.5
  update(2.5);
  CHECK(s.scale(2.0, false) == Approx(std::clamp(2.0 / std::sqrt(var + 1e-8), -10.0, 10.0)));
  CHECK(s.std() == Approx(std::sqrt(var + 1e-8)));
  // the first rewards of a stream, divided by a tiny std, are clipped
  RewardScaler tight(0.99, 1e-8, 0.5);
  CHECK(tight.scale(1.0, false) == 0.5);
  CHECK(tight.scale(-3.0, false) == -0.5);
  // save and load: the same next values
  Writer w;
  s.save(w);
  RewardScaler back(0.5, 1e-8, 10.0);
  const std::string saved = w.take();
  Reader r(saved, "test");
  back.load(r);
  CHECK(back.scale(3.0, false) == s.scale(3.0, false));
}

TEST_CASE("orthogonal init: orthonormal rows or columns times the gain, zero biases",
          "[normalizer][nn]") {
  Mlp net({17, 64, 64, 6}, {Activation::kTanh, Activation::kTanh, Activation::kLinear});
  Rng rng(3, Stream::kInit, 0);
  net.init_orthogonal(rng, {std::sqrt(2.0), std::sqrt(2.0), 0.01});
  const double gains[3] = {std::sqrt(2.0), std::sqrt(2.0), 0.01};
  for (int l = 0; l < 3; ++l) {
    const Eigen::MatrixXd w = net.weight(l).cast<double>();
    // the smaller side is orthonormal: W^T W (tall) or W W^T (wide) is gain^2 I
    const Eigen::MatrixXd g = w.rows() >= w.cols() ? Eigen::MatrixXd(w.transpose() * w)
                                                   : Eigen::MatrixXd(w * w.transpose());
    const Eigen::MatrixXd want =
        gains[l] * gains[l] * Eigen::MatrixXd::Identity(g.rows(), g.cols());
    CHECK((g - want).cwiseAbs().maxCoeff() < 1e-5 * gains[l] * gains[l] + 1e-7);
    CHECK(net.bias(l).cwiseAbs().maxCoeff() == 0.0f);
  }
  // the same stream, the same weights
  Mlp again = Mlp(net.sizes(), net.activations());
  Rng rng2(3, Stream::kInit, 0);
  again.init_orthogonal(rng2, {std::sqrt(2.0), std::sqrt(2.0), 0.01});
  CHECK(std::memcmp(again.params(), net.params(), sizeof(float) * net.nparams()) == 0);
}

TEST_CASE("PPO normalises what the environment emits, once each, and freezes it in its policy",
          "[normalizer][ppo]") {
  const TaskInfo info = toy_info(3, 1);
  PpoLearner learner(info, normalising_config(), 11);
  const auto emitted = drive(learner, 5, 9, 4);
  // every observation the environment emitted counted once: the episodes' first ones by act(),
  // every next one by observe()
  RunningMeanStd want(3);
  for (const auto& o : emitted) want.update(o.data());
  CHECK(learner.obs_stats().count == Approx(want.count));
  for (int i = 0; i < 3; ++i) {
    CHECK(learner.obs_stats().mean[i] == want.mean[i]);
    CHECK(learner.obs_stats().var[i] == want.var[i]);
  }
  CHECK(learner.updates() > 0);  // 45 steps: one rollout of 32 trained

  // the policy applies the statistics as they were when it was made
  auto policy = learner.make_policy();
  REQUIRE(policy->input_normalizer() != nullptr);
  CHECK(*policy->input_normalizer() == learner.obs_normalizer());
  const float obs[3] = {4.0f, 1.0f, 9.0f};
  float z[3], want_action[1], got[1];
  learner.obs_normalizer().apply(obs, z);
  learner.actor().forward(z, want_action);
  want_action[0] = std::clamp(want_action[0], -1.0f, 1.0f);
  int index = 0;
  policy->act(obs, &index, got);
  CHECK(got[0] == want_action[0]);
  // more training moves the learner's statistics, not the policy's; its clone keeps them
  const ObsNormalizer frozen = *policy->input_normalizer();
  drive(learner, 2, 5, 9);
  CHECK(learner.obs_normalizer() != frozen);
  CHECK(*policy->input_normalizer() == frozen);
  CHECK(*policy->clone()->input_normalizer() == frozen);
  // the genome is the actor alone: a genetic update leaves the statistics
  const ObsNormalizer before = learner.obs_normalizer();
  std::vector<float> best(learner.genome(), learner.genome() + learner.genome_size());
  for (float& w : best) w += 0.01f;
  learner.genetic_update(best.data(), GeneticRule::kSoftBoth, 0.5);
  CHECK(learner.obs_normalizer() == before);
}

TEST_CASE("PPO's normalisers and annealed rate survive save and load exactly",
          "[normalizer][ppo]") {
  const TaskInfo info = toy_info(2, 1);
  PpoConfig cfg = normalising_config();
  cfg.anneal_lr = true;
  PpoLearner first(info, cfg, 5);
  first.set_budget(32 * 6, 0);
  drive(first, 3, 10, 2);
  Writer w;
  first.save_state(w);
  PpoLearner resumed(info, cfg, 99);  // another seed: everything must come from the state
  resumed.set_budget(32 * 6, 0);
  const std::string state = w.take();
  Reader r(state, "state");
  resumed.load_state(r);
  r.finish();
  // both go on with the same steps: the same networks, statistics, rate and state
  drive(first, 3, 10, 8);
  drive(resumed, 3, 10, 8);
  CHECK(std::memcmp(resumed.genome(), first.genome(), sizeof(float) * first.genome_size()) == 0);
  CHECK(resumed.obs_normalizer() == first.obs_normalizer());
  CHECK(resumed.actor_lr_now() == first.actor_lr_now());
  CHECK(first.actor_lr_now() < cfg.actor_lr);
  Writer a, b;
  resumed.save_state(a);
  first.save_state(b);
  CHECK(a.take() == b.take());
  // a state without the statistics (saved with normalize_obs off) does not load
  PpoConfig off = cfg;
  off.normalize_obs = false;
  off.normalize_reward = false;
  PpoLearner plain(info, off, 5);
  Writer pw;
  plain.save_state(pw);
  const std::string plain_state = pw.take();
  Reader pr(plain_state, "state");
  CHECK_THROWS(resumed.load_state(pr));
}

TEST_CASE("PPO's annealed learning rate falls linearly over the step budget to 0",
          "[normalizer][ppo]") {
  const TaskInfo info = toy_info(2, 1);
  PpoConfig cfg = normalising_config();
  cfg.anneal_lr = true;
  cfg.actor_lr = 4e-4;
  PpoLearner learner(info, cfg, 5);
  learner.set_budget(4 * 32, 0);  // four rollouts
  CHECK(learner.actor_lr_now() == Approx(4e-4));
  drive(learner, 1, 32, 1);       // one rollout trained at the full rate
  CHECK(learner.actor_lr_now() == Approx(3e-4));
  drive(learner, 1, 64, 1);
  CHECK(learner.actor_lr_now() == Approx(1e-4));
  drive(learner, 1, 64, 1);       // beyond the budget: 0, never negative
  CHECK(learner.actor_lr_now() == 0.0);
  // by episodes when the run gives no steps
  PpoLearner by_episodes(info, cfg, 5);
  by_episodes.set_budget(0, 10);
  drive(by_episodes, 4, 3, 1);
  CHECK(by_episodes.actor_lr_now() == Approx(0.6 * 4e-4));
  // off: the configured rate
  cfg.anneal_lr = false;
  PpoLearner fixed(info, cfg, 5);
  fixed.set_budget(32, 0);
  drive(fixed, 1, 64, 1);
  CHECK(fixed.actor_lr_now() == Approx(4e-4));
}

TEST_CASE("checkpoints keep the normaliser in section NORM; format 4 files have none",
          "[normalizer][checkpoint]") {
  PolicyCheckpoint c;
  c.task = "hopper";
  c.algo = "ppo";
  c.sizes = {2, 3, 1};
  c.acts = {Activation::kTanh, Activation::kLinear};
  c.genome.assign(13, 0.25f);
  PolicyHead head;
  head.nact = 1;
  head.scores = "mean actions";
  c.head = head;
  ObsNormalizer n;
  n.mean = {1.5, -2.0};
  n.var = {0.5, 9.0};
  n.clip = 7.0;
  c.normalizer = n;
  const std::string bytes = encode_checkpoint(c);
  const PolicyCheckpoint d = decode_checkpoint(bytes, "t.ckpt");
  REQUIRE(d.normalizer.has_value());
  CHECK(*d.normalizer == n);
  CHECK(encode_checkpoint(d) == bytes);

  // without a normaliser: a NORM section of one u32 0
  PolicyCheckpoint plain = c;
  plain.normalizer.reset();
  const PolicyCheckpoint p = decode_checkpoint(encode_checkpoint(plain), "t.ckpt");
  CHECK_FALSE(p.normalizer.has_value());

  // a corrupt variance is refused by name (the checksum redone, as a foreign writer would)
  std::string broken = bytes;
  // var[1]: after n, epsilon and clip (20 bytes), the means (count and 2 values, 24), the
  // variances' count and var[0]
  const size_t at = broken.find("NORM") + 12 + 20 + 24 + 8 + 8;
  const double negative = -9.0;
  std::memcpy(&broken[at], &negative, 8);
  const CheckpointHeader h = decode_checkpoint_header(bytes, "t.ckpt");
  uint64_t sum = fnv1a64(broken.data(), h.header_bytes - 8);
  sum = fnv1a64(broken.data() + h.header_bytes, broken.size() - h.header_bytes, sum);
  std::memcpy(&broken[h.header_bytes - 8], &sum, 8);
  CHECK_THROWS_WITH(decode_checkpoint(broken, "t.ckpt"),
                    Catch::Contains("malformed normaliser: input 1"));
  // a writer never puts a normaliser of another width in front of the network
  PolicyCheckpoint misfit = c;
  misfit.normalizer->mean.push_back(0.0);
  misfit.normalizer->var.push_back(1.0);
  CHECK_THROWS_WITH(encode_checkpoint(misfit), Catch::Contains("internal error"));
}

TEST_CASE("a locomotion run's policy carries its normaliser into eval and verify",
          "[normalizer][locomotion]") {
  TempRoot tmp;
  TrainOptions opt = tiny_run("hopper", "ppo", 8, tmp.path);
  const TrainResult r = train(opt);
  const std::string ckpt = r.folder + "/checkpoints/final.ckpt";
  const PolicyCheckpoint ck = load_checkpoint(ckpt);
  REQUIRE(ck.normalizer.has_value());
  CHECK(ck.normalizer->size() == 11);
  CHECK(ck.normalizer->clip == 10.0);
  CHECK(ck.acts.back() == Activation::kLinear);  // the preset's linear mean
  // the run's eval and a bare checkpoint's both apply it
  for (const bool bare : {false, true}) {
    LoadedPolicy lp =
        bare ? load_policy("eval", "", ckpt, "") : load_policy("eval", r.folder, "", "");
    REQUIRE(lp.policy->input_normalizer() != nullptr);
    CHECK(*lp.policy->input_normalizer() == *ck.normalizer);
    float obs[11];
    lp.loaded.task->restart();
    Rng rng(1, Stream::kEpisode, 0);
    lp.loaded.task->reset(rng);
    lp.loaded.task->observe(obs);
    float z[11], want[3], got[3];
    ck.normalizer->apply(obs, z);
    Mlp net(ck.sizes, ck.acts);
    std::copy(ck.genome.begin(), ck.genome.end(), net.params());
    net.forward(z, want);
    for (float& a : want) a = std::clamp(a, -1.0f, 1.0f);
    int index = 0;
    lp.policy->act(obs, &index, got);
    for (int i = 0; i < 3; ++i) CHECK(got[i] == want[i]);
  }
  // verify folds it into the first layer: the folded network on raw inputs is the network on
  // normalised ones, where nothing clips
  LoadedTask lt = load_task("hopper");
  const VerifyTarget t = make_verify_target(ck, nullptr, lt.task->info(), ckpt);
  REQUIRE(t.normalizer.has_value());
  Mlp net(ck.sizes, ck.acts);
  std::copy(ck.genome.begin(), ck.genome.end(), net.params());
  double x[11];
  float xf[11], z[11], want[3];
  for (int i = 0; i < 11; ++i) {
    x[i] = ck.normalizer->mean[i] + 0.5 * std::sqrt(ck.normalizer->var[i]) * ((i % 3) - 1);
    xf[i] = static_cast<float>(x[i]);
  }
  ck.normalizer->apply(xf, z);
  net.forward(z, want);
  double y[3];
  t.net.forward(x, y);
  for (int i = 0; i < 3; ++i) CHECK(y[i] == Approx(want[i]).margin(1e-4));
  CHECK_THAT(t.net.description, Catch::Contains("input normaliser folded"));
  std::vector<double> lo(11), hi(11);
  for (int i = 0; i < 11; ++i) lo[i] = hi[i] = ck.normalizer->mean[i];
  CHECK(t.normalizer_clips(lo, hi).empty());
  hi[4] = ck.normalizer->mean[4] + 20.0 * std::sqrt(ck.normalizer->var[4] + 1e-8);
  CHECK_THAT(t.normalizer_clips(lo, hi), Catch::Contains("input 4 reaches 20"));
}

TEST_CASE("locomotion presets give PPO CleanRL's settings; navigation keeps the paper's",
          "[normalizer][locomotion]") {
  for (const char* algo : {"ppo", "gppo"}) {
    RunConfig hopper;
    hopper.apply_algo_defaults(algo_spec(algo), load_task("hopper").task->info());
    const PpoConfig& p = hopper.learner_values<PpoConfig>();
    CHECK(p.horizon == 2048);
    CHECK(p.envs == 2);
    CHECK(p.minibatch == 64);
    CHECK(p.actor_hidden == 64);
    CHECK(p.actor_output == "linear");
    CHECK(p.init == "orthogonal");
    CHECK(p.normalize_obs);
    CHECK(p.normalize_reward);
    CHECK(p.anneal_lr);
    CHECK(p.joint_grad_norm);
    CHECK(p.critic_lr == 3e-4);
    CHECK(p.init_log_std == 0.0);
    hopper.resolve_defaults();
    CHECK(hopper.run.steps == 1000000);  // the task's budget is in steps
    CHECK(hopper.run.episodes == 0);
    RunConfig aquatic;
    aquatic.apply_algo_defaults(algo_spec(algo), load_task("aquatic").task->info());
    const PpoConfig& q = aquatic.learner_values<PpoConfig>();
    CHECK(q.horizon == 256);
    CHECK(q.envs == 1);
    CHECK(q.actor_hidden == 32);
    CHECK(q.actor_output == "tanh");
    CHECK_FALSE(q.normalize_obs);
    aquatic.resolve_defaults();
    CHECK(aquatic.run.episodes == 1500);
    CHECK(aquatic.run.steps == 0);
  }
  // a run's config.toml is read as written: a file without the new keys (an earlier run) keeps
  // their defaults, not the presets
  TempRoot tmp;
  write_file_atomic(tmp.path + "/config.toml",
                    "[run]\ntask = \"hopper\"\nalgo = \"ppo\"\n[ppo]\nhorizon = 512\n");
  const RunConfig old = load_run_config_file(tmp.path + "/config.toml");
  CHECK(old.learner_values<PpoConfig>().horizon == 512);
  CHECK_FALSE(old.learner_values<PpoConfig>().normalize_obs);
}

TEST_CASE("a step budget ends the run with the episode that reaches it; resume extends it",
          "[normalizer][resume]") {
  TempRoot tmp;
  // a budget that does not depend on the total: without annealing, 400 then 900 steps are
  // one run of 900 (an annealed rate spreads over the total it is given)
  auto budget = [&](const std::string& out, int steps) {
    TrainOptions o = tiny_run("hopper", "ppo", 0, tmp.path + out);
    o.config.run.episodes = 0;
    o.config.run.steps = steps;
    o.config.learner_values<PpoConfig>().anneal_lr = false;
    o.config_text.clear();
    return o;
  };
  TrainOptions opt = budget("/a", 400);
  const TrainResult r = train(opt);
  CHECK(r.env_steps >= 400);
  const auto rows = lines_of(r.folder + "/episodes.csv");
  REQUIRE(rows.size() >= 3);
  // the last episode crossed the budget, the one before had not reached it
  auto env_steps_of = [](const std::string& row) {
    const size_t a = row.find(','), b = row.find(',', a + 1);
    return std::stol(row.substr(a + 1, b - a - 1));
  };
  CHECK(env_steps_of(rows.back()) == r.env_steps);
  CHECK(env_steps_of(rows[rows.size() - 2]) < 400);
  // resume with a new step total: the same as one run of that total
  TrainOptions more;
  more.resume = r.folder;
  more.steps = 900;
  more.quiet = true;
  const TrainResult resumed = train(more);
  CHECK(resumed.env_steps >= 900);
  const TrainResult s = train(budget("/b", 900));
  CHECK(s.env_steps == resumed.env_steps);
  CHECK(csv_rows(s.folder + "/episodes.csv") == csv_rows(resumed.folder + "/episodes.csv"));
  CHECK(read_file(s.folder + "/checkpoints/final.ckpt") ==
        read_file(resumed.folder + "/checkpoints/final.ckpt"));
  // a finished budget is refused by name
  TrainOptions again;
  again.resume = r.folder;
  again.quiet = true;
  CHECK_THROWS_WITH(train(again), Catch::Contains("has finished its 900 training steps"));
  again.steps = 500;
  CHECK_THROWS_WITH(train(again), Catch::Contains("--steps 500 is not more than the"));
}

TEST_CASE("gppo on locomotion: evaluations by training steps, their steps counted beside, the "
          "mutation rate keyed on the return's progress", "[normalizer][locomotion][evo]") {
  TempRoot tmp;
  // a hopper paid 100 per healthy step: returns of a few thousand, a progress between the
  // random return (19.5) and the threshold (3800) that moves the mutation rate
  const std::string scene = edited_scene("hopper", {{"locomotion_healthy_reward", "100"}},
                                         tmp.path + "/rich_hopper.xml");
  TrainOptions opt = tiny_run("hopper", "gppo", 0, tmp.path, 7, 1, scene);
  opt.config.run.episodes = 0;
  opt.config.run.steps = 1500;
  Config c;
  opt.config.bind(c);
  c.set("genetic.every_steps=250");
  opt.config_text.clear();
  const TrainResult r = train(opt);
  // a generation after each episode that passed a multiple of 250 steps
  const auto episodes = lines_of(r.folder + "/episodes.csv");
  const auto genetic = lines_of(r.folder + "/genetic.csv");
  std::vector<double> rewards;
  std::vector<int> due;
  long before = 0;
  for (size_t i = 1; i < episodes.size(); ++i) {
    std::stringstream row(episodes[i]);
    std::string episode, steps, len, reward;
    std::getline(row, episode, ',');
    std::getline(row, steps, ',');
    std::getline(row, len, ',');
    std::getline(row, reward, ',');
    const long after = std::stol(steps);
    rewards.push_back(std::stod(reward));
    if (after / 250 > before / 250) due.push_back(std::stoi(episode));
    before = after;
  }
  REQUIRE(due.size() >= 5);
  REQUIRE(genetic.size() == due.size() + 1);
  CHECK(r.evaluations == static_cast<int>(due.size()));
  // each row: the episode it followed, and the rate of the progress then
  const TaskSpec& spec = task_spec("hopper");
  for (size_t g = 0; g < due.size(); ++g) {
    std::stringstream row(genetic[g + 1]);
    std::string episode, generation, mut_p;
    std::getline(row, episode, ',');
    std::getline(row, generation, ',');
    std::getline(row, mut_p, ',');
    CHECK(std::stoi(episode) == due[g]);
    const int e = due[g];
    double sum = 0.0;
    const int from = std::max(0, e - 100);
    for (int k = from; k < e; ++k) sum += rewards[k];
    const double progress = spec.progress(sum / (e - from));
    const double want = progress >= 0.7 ? 0.1 : progress >= 0.3 ? 0.4 : 0.75;
    INFO("generation " << g << " after episode " << e << ": progress " << progress);
    CHECK(std::stod(mut_p) == want);
  }
  // the evaluations' steps, beside the training steps: 11 members x 1 episode each time
  CHECK(r.eval_env_steps >= 11L * static_cast<long>(due.size()));
  CHECK(r.env_steps >= 1500);
  const std::string summary = read_file(r.folder + "/summary.json");
  CHECK_THAT(summary, Catch::Contains("\"eval_env_steps\": " + std::to_string(r.eval_env_steps)));
  CHECK_THAT(summary, Catch::Contains("\"final_return\": "));
}
