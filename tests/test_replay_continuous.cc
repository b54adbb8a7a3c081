// the replay buffer of the continuous off-policy learners (TD3, DDPG, SAC): action vectors,
// uniform sampling (CleanRL's ReplayBuffer: independent uniform slots, weights 1), the ring
// order, exact resume through save/load, refusal of damaged states naming the field, the byte
// sizes the header documents, and Rainbow's discrete prioritized layout kept byte for byte.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/rng.h"
#include "core/serial.h"
#include "rl/replay.h"
#include "run_helpers.h"

using namespace superl;
using superl::test::error_message;

namespace {

ReplayConfig continuous_config(int capacity, int nobs, int nact, ReplaySampling sampling) {
  ReplayConfig cfg;
  cfg.capacity = capacity;
  cfg.nobs = nobs;
  cfg.action_size = nact;
  cfg.sampling = sampling;
  cfg.alpha = 0.6;
  cfg.priority_eps = 1e-6;
  return cfg;
}

// transition number t of a scripted stream, every field a distinct hand-readable value:
//   obs = (t, t + 0.5, ...), next_obs = obs + 100, action_k = ((t + k) % 5 - 2) / 2 in [-1, 1],
//   reward = 10 t, done every third, nsteps 1
struct Scripted {
  int nobs, nact;
  std::vector<float> obs, next_obs, action;
  Scripted(int nobs_, int nact_) : nobs(nobs_), nact(nact_), obs(nobs_), next_obs(nobs_), action(nact_) {}
  void make(int t) {
    for (int k = 0; k < nobs; ++k) {
      obs[k] = static_cast<float>(t) + 0.5f * static_cast<float>(k);
      next_obs[k] = obs[k] + 100.0f;
    }
    for (int k = 0; k < nact; ++k) action[k] = static_cast<float>((t + k) % 5 - 2) / 2.0f;
  }
  int push(ReplayBuffer& replay, int t) {
    make(t);
    return replay.push(obs.data(), action.data(), 10.0f * static_cast<float>(t), next_obs.data(),
                       t % 3 == 2, 1);
  }
};

std::string saved(const ReplayBuffer& replay) {
  Writer w;
  replay.save(w);
  return w.take();
}

// loads `bytes` into `replay`; "<accepted>" or the error message
std::string load_message(ReplayBuffer& replay, const std::string& bytes, int max_nsteps = 1) {
  return error_message([&] {
    Reader r(bytes, "test state");
    replay.load(r, 0, max_nsteps);
    r.finish();
  });
}

void write_i32(std::string& bytes, size_t offset, int32_t v) { std::memcpy(&bytes[offset], &v, 4); }
void write_f32(std::string& bytes, size_t offset, float v) { std::memcpy(&bytes[offset], &v, 4); }

}  // namespace

TEST_CASE("continuous replay stores and returns action vectors", "[replay-continuous]") {
  ReplayBuffer replay(continuous_config(8, 2, 3, ReplaySampling::kUniform));
  CHECK_FALSE(replay.discrete());
  CHECK_FALSE(replay.prioritized());
  CHECK(replay.action_size() == 3);
  const float obs[2] = {0.25f, -4.0f}, next[2] = {1.5f, 2.0f};
  const float actions[3][3] = {{-1.0f, 0.0f, 1.0f}, {0.125f, -0.75f, 0.5f}, {1e-7f, -1e-7f, 0.999f}};
  for (int i = 0; i < 3; ++i)
    CHECK(replay.push(obs, actions[i], 2.0f * i, next, i == 1, i + 1) == i);
  REQUIRE(replay.size() == 3);
  for (int i = 0; i < 3; ++i) {
    // exact: the floats are copied, never converted
    for (int k = 0; k < 3; ++k) CHECK(replay.action_vector(i)[k] == actions[i][k]);
    CHECK(replay.obs(i)[0] == 0.25f);
    CHECK(replay.obs(i)[1] == -4.0f);
    CHECK(replay.next_obs(i)[1] == 2.0f);
    CHECK(replay.reward(i) == 2.0f * i);
    CHECK(replay.done(i) == (i == 1));
    CHECK(replay.nsteps(i) == i + 1);
  }
  // the caller's array is copied: changing it afterwards leaves the slot alone
  float a[3] = {0.5f, 0.5f, 0.5f};
  replay.push(obs, a, 0.0f, next, false, 1);
  a[0] = -0.5f;
  CHECK(replay.action_vector(3)[0] == 0.5f);

  // wiring mistakes are internal errors, not silent
  const float outside[3] = {0.0f, 1.0001f, 0.0f};
  CHECK_THROWS_WITH(replay.push(obs, outside, 0.0f, next, false, 1),
                    Catch::Contains("outside [-1, 1]"));
  CHECK_THROWS_WITH(replay.push(obs, 1, 0.0f, next, false, 1),
                    Catch::Contains("action index pushed into a continuous replay"));
  CHECK_THROWS_WITH(replay.update_priority(0, 1.0), Catch::Contains("uniform replay"));
  CHECK_THROWS_WITH(replay.priority(0), Catch::Contains("uniform replay"));
  NStepAccumulator nstep(1, 0.99, 2);
  CHECK_THROWS_WITH(nstep.add(obs, 0, 0.0f, next, false, false, replay),
                    Catch::Contains("continuous replay"));
  // the refused pushes changed nothing
  CHECK(replay.size() == 4);

  PrioritizedReplay discrete(4, 2, 0.6, 1e-6);
  CHECK(discrete.discrete());
  CHECK(discrete.prioritized());
  CHECK_THROWS_WITH(discrete.push(obs, a, 0.0f, next, false, 1),
                    Catch::Contains("action vector pushed into a discrete replay"));
}

TEST_CASE("uniform sampling is independent and uniform over the filled slots (chi-square)",
          "[replay-continuous]") {
  // 10 of 16 slots filled: only slots 0..9 may come out, each with probability 1/10
  const int filled = 10;
  ReplayBuffer replay(continuous_config(16, 1, 1, ReplaySampling::kUniform));
  Scripted s(1, 1);
  for (int t = 0; t < filled; ++t) s.push(replay, t);

  const int batch = 64, rounds = 2000;  // 128000 draws
  std::vector<int> index(batch);
  std::vector<float> weight(batch, -1.0f);
  std::vector<double> count(filled, 0.0), pairs(filled * filled, 0.0);
  Rng rng(11, Stream::kReplay);
  for (int r = 0; r < rounds; ++r) {
    replay.sample(batch, 0.4, rng, index.data(), weight.data());
    for (int j = 0; j < batch; ++j) {
      REQUIRE(index[j] >= 0);
      REQUIRE(index[j] < filled);
      REQUIRE(weight[j] == 1.0f);  // exactly 1: no importance correction in uniform mode
      count[index[j]] += 1.0;
      // consecutive draws within a batch: independence makes every ordered pair 1/100
      if (j + 1 < batch) pairs[index[j] * filled + index[j + 1]] += 1.0;
    }
  }
  // chi-square against uniform, 9 dof: 27.88 is the 0.1% upper tail (a correct sampler fails
  // this once in a thousand seeds; the seed is fixed, so the test is deterministic)
  const double n = static_cast<double>(batch) * rounds;
  double chi2 = 0.0;
  for (int i = 0; i < filled; ++i) {
    const double expect = n / filled;
    chi2 += (count[i] - expect) * (count[i] - expect) / expect;
  }
  INFO("chi2 marginal " << chi2);
  CHECK(chi2 < 27.88);
  // pairs: 100 cells, 99 dof, 0.1% tail 148.23. A stratified sampler (Rainbow's) would put
  // every draw j in one segment and fail this by thousands.
  const double npairs = static_cast<double>(batch - 1) * rounds;
  double chi2_pairs = 0.0;
  for (double c : pairs) {
    const double expect = npairs / (filled * filled);
    chi2_pairs += (c - expect) * (c - expect) / expect;
  }
  INFO("chi2 pairs " << chi2_pairs);
  CHECK(chi2_pairs < 148.23);

  // the documented draw order: slot j is rng.below(size) of the j-th draw (what exact resume
  // and reproducible runs rely on)
  Rng a(5, Stream::kReplay), b(5, Stream::kReplay);
  replay.sample(batch, 0.0, a, index.data(), weight.data());
  for (int j = 0; j < batch; ++j) CHECK(index[j] == static_cast<int>(b.below(filled)));
}

TEST_CASE("a full continuous replay overwrites the oldest slot first", "[replay-continuous]") {
  ReplayBuffer replay(continuous_config(3, 2, 2, ReplaySampling::kUniform));
  Scripted s(2, 2);
  // pushes 0..4 into 3 slots: 0 1 2, then 3 -> slot 0, 4 -> slot 1; slot 2 keeps push 2
  const int expect_slot[5] = {0, 1, 2, 0, 1};
  for (int t = 0; t < 5; ++t) CHECK(s.push(replay, t) == expect_slot[t]);
  CHECK(replay.size() == 3);
  const int holds[3] = {3, 4, 2};
  for (int i = 0; i < 3; ++i) {
    const int t = holds[i];
    INFO("slot " << i << " should hold push " << t);
    CHECK(replay.obs(i)[0] == static_cast<float>(t));
    CHECK(replay.next_obs(i)[1] == static_cast<float>(t) + 100.5f);
    CHECK(replay.reward(i) == 10.0f * t);
    // action_k = ((t + k) % 5 - 2) / 2: push 3 -> (0.5, 1), push 4 -> (1, -1), push 2 -> (0, 0.5)
    const float expect_action[3][2] = {{0.5f, 1.0f}, {1.0f, -1.0f}, {0.0f, 0.5f}};
    CHECK(replay.action_vector(i)[0] == expect_action[i][0]);
    CHECK(replay.action_vector(i)[1] == expect_action[i][1]);
    CHECK(replay.done(i) == (t % 3 == 2));
  }
  // the oldest left is push 2 in slot 2: it goes next
  CHECK(s.push(replay, 5) == 2);
  CHECK(replay.obs(2)[0] == 5.0f);
}

TEST_CASE("save then load continues with bit-identical samples", "[replay-continuous]") {
  for (ReplaySampling sampling : {ReplaySampling::kUniform, ReplaySampling::kPrioritized}) {
    for (int pushes : {4, 13}) {  // partly filled, and wrapped (13 into 7 slots: position 6)
      INFO((sampling == ReplaySampling::kUniform ? "uniform" : "prioritized") << ", " << pushes
                                                                              << " pushes");
      const ReplayConfig cfg = continuous_config(7, 3, 2, sampling);
      ReplayBuffer original(cfg);
      Scripted s(3, 2);
      for (int t = 0; t < pushes; ++t) s.push(original, t);
      if (original.prioritized())
        for (int i = 0; i < original.size(); ++i) original.update_priority(i, 0.5 + i);
      Rng rng(21, Stream::kReplay);
      std::vector<int> index(5);
      std::vector<float> weight(5);
      original.sample(5, 0.4, rng, index.data(), weight.data());  // the stream moves on first

      // a checkpoint: the buffer and the sampling stream
      Writer w;
      original.save(w);
      w.rng(rng);
      const std::string bytes = w.take();
      ReplayBuffer loaded(cfg);
      Rng loaded_rng(999, Stream::kReplay);  // a different stream, overwritten by the load
      Reader r(bytes, "test state");
      loaded.load(r, 0, 1);
      r.rng(loaded_rng, "replay stream");
      r.finish();

      REQUIRE(loaded.size() == original.size());
      for (int i = 0; i < original.size(); ++i) {
        CHECK(std::memcmp(loaded.obs(i), original.obs(i), 3 * sizeof(float)) == 0);
        CHECK(std::memcmp(loaded.next_obs(i), original.next_obs(i), 3 * sizeof(float)) == 0);
        CHECK(std::memcmp(loaded.action_vector(i), original.action_vector(i), 2 * sizeof(float)) == 0);
        CHECK(loaded.reward(i) == original.reward(i));
        CHECK(loaded.done(i) == original.done(i));
        if (original.prioritized()) CHECK(loaded.priority(i) == original.priority(i));
      }
      // the same further life: samples, pushes into the same slot, priorities, samples again
      std::vector<int> index2(5);
      std::vector<float> weight2(5);
      for (int round = 0; round < 4; ++round) {
        original.sample(5, 0.4, rng, index.data(), weight.data());
        loaded.sample(5, 0.4, loaded_rng, index2.data(), weight2.data());
        CHECK(index == index2);
        CHECK(std::memcmp(weight.data(), weight2.data(), 5 * sizeof(float)) == 0);
        const int slot = s.push(original, 100 + round);
        CHECK(s.push(loaded, 100 + round) == slot);
        if (original.prioritized()) {
          original.update_priority(index[0], 3.0 + round);
          loaded.update_priority(index2[0], 3.0 + round);
        }
      }
      // and the states written afterwards are the same bytes
      CHECK(saved(loaded) == saved(original));
    }
  }
}

TEST_CASE("the saved state has the documented bytes per transition", "[replay-continuous]") {
  // continuous uniform: a fixed 69 bytes (i32 capacity, nobs, action size, u8 sampling, i32
  // size, position = 21; six array counts of 8 = 48) plus 8 nobs + 4 nact + 6 per transition.
  // Hopper (11, 3): 106 bytes, so 1M transitions are 106 MB.
  ReplayBuffer hopper(continuous_config(200, 11, 3, ReplaySampling::kUniform));
  Scripted s(11, 3);
  for (int t = 0; t < 100; ++t) s.push(hopper, t);
  CHECK(saved(hopper).size() == 69u + 100u * 106u);
  // only the filled part is written: an empty buffer is the fixed part alone
  CHECK(saved(ReplayBuffer(continuous_config(200, 11, 3, ReplaySampling::kUniform))).size() == 69u);
  // Ant v5 without contact forces (27, 8): 254 bytes; Ant v4 (111, 8): 926 bytes
  for (int nobs : {27, 111}) {
    ReplayBuffer ant(continuous_config(50, nobs, 8, ReplaySampling::kUniform));
    Scripted sa(nobs, 8);
    for (int t = 0; t < 10; ++t) sa.push(ant, t);
    CHECK(saved(ant).size() == 69u + 10u * (nobs == 27 ? 254u : 926u));
  }
  // Rainbow's discrete prioritized layout: 24 fixed bytes (4 i32 and the f64 max priority) and
  // seven array counts (56), 8 nobs + 18 per transition (indoor, nobs 21: 186)
  PrioritizedReplay indoor(30, 21, 0.6, 1e-6);
  std::vector<float> o(21, 0.5f);
  for (int t = 0; t < 10; ++t) indoor.push(o.data(), t % 5, 1.0f, o.data(), false, 1);
  CHECK(saved(indoor).size() == 80u + 10u * 186u);
}

TEST_CASE("a damaged or foreign replay state is refused naming the field", "[replay-continuous]") {
  // nobs 2, nact 3, 4 transitions in 6 slots; offsets in the layout of ReplayBuffer::save:
  //   0 capacity, 4 nobs, 8 action size, 12 sampling byte, 13 size, 17 position,
  //   21 obs (8 + 32), 61 next obs (8 + 32), 101 actions (8 + 48), 157 rewards (8 + 16),
  //   181 done (8 + 4), 193 n-step counts (8 + 4), end 205
  const ReplayConfig cfg = continuous_config(6, 2, 3, ReplaySampling::kUniform);
  ReplayBuffer replay(cfg);
  Scripted s(2, 3);
  for (int t = 0; t < 4; ++t) s.push(replay, t);
  const std::string good = saved(replay);
  REQUIRE(good.size() == 205u);
  {
    ReplayBuffer fresh(cfg);
    REQUIRE(load_message(fresh, good) == "<accepted>");
  }
  const auto refused = [&](std::string bytes) {
    ReplayBuffer fresh(cfg);
    return load_message(fresh, bytes);
  };

  // truncation anywhere names the field being read
  CHECK_THAT(refused(good.substr(0, 10)), Catch::Contains("truncated") && Catch::Contains("replay action size"));
  CHECK_THAT(refused(good.substr(0, 120)), Catch::Contains("truncated") && Catch::Contains("replay actions"));
  CHECK_THAT(refused(good.substr(0, 200)), Catch::Contains("truncated") && Catch::Contains("replay n-step counts"));
  CHECK_THAT(refused(good.substr(0, 0)), Catch::Contains("replay capacity"));

  std::string bytes = good;
  write_i32(bytes, 0, 7);
  CHECK_THAT(refused(bytes), Catch::Contains("replay of 7 slots of 2 observations"));
  bytes = good;
  write_i32(bytes, 8, 2);
  CHECK_THAT(refused(bytes), Catch::Contains("replay action size 2, the run's config has 3"));
  bytes = good;
  bytes[12] = 0;
  CHECK_THAT(refused(bytes), Catch::Contains("replay sampling is prioritized"));
  bytes = good;
  write_i32(bytes, 13, 5);  // size 5 with position 4: a partly filled ring must have next == size
  CHECK_THAT(refused(bytes), Catch::Contains("replay size 5 and position 4"));
  bytes = good;
  write_f32(bytes, 101 + 8 + 4 * (1 * 3 + 2), 1.5f);  // slot 1, component 2
  CHECK_THAT(refused(bytes), Catch::Contains("replay slot 1: action component 2 is 1.5"));
  bytes = good;
  write_f32(bytes, 101 + 8, std::numeric_limits<float>::quiet_NaN());
  CHECK_THAT(refused(bytes), Catch::Contains("replay slot 0: action component 0"));
  bytes = good;
  bytes[181 + 8 + 3] = 2;
  CHECK_THAT(refused(bytes), Catch::Contains("replay slot 3: done flag 2"));
  bytes = good;
  bytes[193 + 8 + 0] = 0;
  CHECK_THAT(refused(bytes), Catch::Contains("replay slot 0: n-step count 0"));
  // a state of another shape: the array count is checked against this buffer's
  ReplayBuffer two_obs(continuous_config(6, 2, 3, ReplaySampling::kUniform));
  Scripted s5(2, 3);
  for (int t = 0; t < 5; ++t) s5.push(two_obs, t);
  std::string longer = saved(two_obs);
  write_i32(longer, 13, 4);  // claims 4 slots but carries 5 observations' worth
  write_i32(longer, 17, 4);
  CHECK_THAT(refused(longer), Catch::Contains("replay observations: 10 elements where 8"));
  // every message starts with the reader's label (the checkpoint file in real use)
  CHECK_THAT(refused(good.substr(0, 50)), Catch::StartsWith("test state: "));
}

TEST_CASE("Rainbow's discrete prioritized replay keeps its checkpoint layout byte for byte",
          "[replay-continuous]") {
  // the layout of checkpoint formats 2 and 3, written field by field here: capacity, nobs,
  // size, position, max priority, obs, next obs, int actions, rewards, done, n-step counts,
  // p^alpha; no action-size or sampling field
  const float obs[6] = {1, 2, 3, 4, 5, 6}, next[6] = {-1, -2, -3, -4, -5, -6};
  const int32_t action[3] = {4, 0, 2};
  const float reward[3] = {0.5f, -1.0f, 2.0f};
  const uint8_t done[3] = {0, 1, 0}, nsteps[3] = {1, 3, 2};
  const double leaves[3] = {1.0, std::pow(2.5, 0.6), std::pow(0.25, 0.6)};
  Writer w;
  w.i32(5);  // capacity
  w.i32(2);  // nobs
  w.i32(3);  // size
  w.i32(3);  // position
  w.f64(2.5);
  w.floats(obs, 6);
  w.floats(next, 6);
  w.ints(action, 3);
  w.floats(reward, 3);
  w.bytes(done, 3);
  w.bytes(nsteps, 3);
  w.doubles(leaves, 3);
  const std::string legacy = w.take();

  PrioritizedReplay replay(5, 2, 0.6, 1e-6);
  Reader r(legacy, "legacy state");
  replay.load(r, 5, 3);
  r.finish();
  REQUIRE(replay.size() == 3);
  CHECK(replay.action(0) == 4);
  CHECK(replay.action(2) == 2);
  CHECK(replay.next_obs(1)[1] == -4.0f);
  CHECK(replay.nsteps(1) == 3);
  CHECK(replay.done(1));
  CHECK(replay.max_priority() == 2.5);
  CHECK(replay.priority(1) == std::pow(2.5, 0.6));
  CHECK(replay.total_priority() == Approx(1.0 + std::pow(2.5, 0.6) + std::pow(0.25, 0.6)).epsilon(1e-15));
  // written back, the same bytes
  CHECK(saved(replay) == legacy);
  // a pushed transition takes slot 3 with priority max^alpha = 2.5^0.6
  CHECK(replay.push(obs, 1, 0.0f, next, false, 1) == 3);
  CHECK(replay.priority(3) == std::pow(2.5, 0.6));
  // and an action index beyond nact is refused naming the slot
  PrioritizedReplay small(5, 2, 0.6, 1e-6);
  CHECK_THAT(error_message([&] {
               Reader r2(legacy, "legacy state");
               small.load(r2, 4, 3);
             }),
             Catch::Contains("replay slot 0: action 4 outside [0, 4)"));
}
