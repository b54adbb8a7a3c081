// the policy head a checkpoint records (format 4, "HEAD" after "PLCY"): its bytes, its checks
// against the network's shape, the learners' round trip through it (settings -> head -> settings
// -> make_policy), and bare --checkpoint files of C51 and plain Rainbow runs read without their
// config.toml by eval's loader and by verify, bare files of non-default hidden widths read with
// the file's widths (and refused with the reason when no setting builds them). Files of format 3
// keep the old inference of the head.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "cli/policy.h"
#include "cli/verify.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/rng.h"
#include "core/serial.h"
#include "rl/ppo/ppo.h"
#include "rl/rainbow/rainbow.h"
#include "run/checkpoint.h"
#include "run_helpers.h"

using namespace superl;
using test::TempRoot;

namespace {

PolicyHead c51_head(int nact, bool dueling, int atoms, double vmin, double vmax) {
  PolicyHead h;
  h.kind = PolicyHead::Kind::kDistributional;
  h.nact = nact;
  h.dueling = dueling;
  h.atoms = atoms;
  h.vmin = vmin;
  h.vmax = vmax;
  h.scores = "Q values";
  return h;
}

// a bare rainbow policy on the indoor task: 21-4-9, a dueling C51 head of 2 actions with 3 atoms
// ((1 + 2) * 3 = 9 outputs); the task's 5 actions do not matter to the file format
PolicyCheckpoint c51_sample() {
  PolicyCheckpoint c;
  c.task = "indoor";
  c.algo = "rainbow";
  c.sizes = {21, 4, 9};
  c.acts = {Activation::kRelu, Activation::kLinear};
  c.genome.resize(21 * 4 + 4 + 4 * 9 + 9);
  for (size_t i = 0; i < c.genome.size(); ++i) c.genome[i] = 0.01f * static_cast<float>(i);
  c.head = c51_head(2, true, 3, -1.5, 2.25);
  return c;
}

std::string error_of(const std::string& bytes) {
  return test::error_message([&] { decode_checkpoint(bytes, "t.ckpt"); });
}

template <class T>
T at(const std::string& b, size_t off) {
  T v;
  REQUIRE(off + sizeof(T) <= b.size());
  std::memcpy(&v, b.data() + off, sizeof(T));
  return v;
}
template <class T>
void put(std::string& b, size_t off, T v) {
  REQUIRE(off + sizeof(T) <= b.size());
  std::memcpy(&b[off], &v, sizeof(T));
}

// the checksum of a file whose bytes were edited: FNV-1a of the header before the checksum,
// continued over the payload (checkpoint.h)
void rechecksum(std::string& b) {
  const CheckpointHeader h = decode_checkpoint_header(b, "t.ckpt");
  const uint64_t sum = fnv1a64(b.data() + h.header_bytes, b.size() - h.header_bytes,
                               fnv1a64(b.data(), h.header_bytes - 8));
  put<uint64_t>(b, h.header_bytes - 8, sum);
}

// where the HEAD section's content starts: after the header, the PLCY tag and size (12 bytes),
// the floats, and the HEAD tag and size
size_t head_content_at(const std::string& b, size_t nparams) {
  return decode_checkpoint_header(b, "t.ckpt").header_bytes + 12 + 4 * nparams + 12;
}

// the same file as format `version` wrote it: format 4 without the NORM section, format 3
// without HEAD and NORM; version, payload size and checksum redone (the header layout is the
// same)
std::string as_version(const std::string& v5, uint32_t version) {
  const CheckpointHeader h = decode_checkpoint_header(v5, "t.ckpt");
  REQUIRE(h.version == kCheckpointVersion);
  const size_t plcy = h.header_bytes;
  const size_t head = plcy + 12 + at<uint64_t>(v5, plcy + 4);
  REQUIRE(v5.compare(head, 4, "HEAD") == 0);
  const size_t norm = head + 12 + at<uint64_t>(v5, head + 4);
  REQUIRE(v5.compare(norm, 4, "NORM") == 0);
  const size_t after = norm + 12 + at<uint64_t>(v5, norm + 4);
  std::string v3 = v5.substr(0, version >= 4 ? norm : head) + v5.substr(after);
  put<uint32_t>(v3, 8, version);
  put<uint64_t>(v3, h.header_bytes - 16, v3.size() - h.header_bytes);
  rechecksum(v3);
  return v3;
}

}  // namespace

TEST_CASE("a policy head's output count, checks and text, by hand", "[checkpoint]") {
  PolicyHead direct;
  direct.nact = 5;
  direct.scores = "Q values";
  CHECK(direct.nout() == 5);
  CHECK(direct.problem() == "");
  CHECK(direct.describe() == "direct head, Q values of 5 actions");
  PolicyHead dueling = direct;
  dueling.kind = PolicyHead::Kind::kDueling;
  dueling.dueling = true;
  CHECK(dueling.nout() == 6);  // [V, A_0 .. A_4]
  CHECK(dueling.problem() == "");
  // C51 over 5 actions with 11 atoms: (1 + 5) * 11 dueling, 5 * 11 plain
  CHECK(c51_head(5, true, 11, -5, 5).nout() == 66);
  CHECK(c51_head(5, false, 11, -5, 5).nout() == 55);
  CHECK(c51_head(5, true, 11, -5, 5).describe() ==
        "C51 head (11 atoms on [-5, 5], dueling), Q values of 5 actions");
  // contradictions between the fields
  PolicyHead bad = direct;
  bad.dueling = true;
  CHECK_THAT(bad.problem(), Catch::Contains("cannot be dueling"));
  bad = dueling;
  bad.dueling = false;
  CHECK_THAT(bad.problem(), Catch::Contains("without its dueling flag"));
  CHECK_THAT(c51_head(5, true, 1, -5, 5).problem(), Catch::Contains("at least 2 atoms"));
  CHECK_THAT(c51_head(5, true, 11, 5, 5).problem(), Catch::Contains("vmin < vmax"));
  CHECK_THAT(c51_head(5, true, 11, std::nan(""), 5).problem(), Catch::Contains("vmin < vmax"));
  bad = direct;
  bad.vmax = 1.0;
  CHECK_THAT(bad.problem(), Catch::Contains("only a distributional head has a support"));
  bad = direct;
  bad.nact = 0;
  CHECK_THAT(bad.problem(), Catch::Contains("0 actions"));
}

TEST_CASE("this format writes the head as a HEAD section right after PLCY, byte by byte",
          "[checkpoint]") {
  const PolicyCheckpoint c = c51_sample();
  const std::string bytes = encode_checkpoint(c);
  const CheckpointHeader h = decode_checkpoint_header(bytes, "t.ckpt");
  CHECK(h.version == kCheckpointVersion);
  const size_t plcy = h.header_bytes;
  CHECK(bytes.compare(plcy, 4, "PLCY") == 0);
  CHECK(at<uint64_t>(bytes, plcy + 4) == 4 * c.genome.size());
  const size_t head = plcy + 12 + 4 * c.genome.size();
  CHECK(bytes.compare(head, 4, "HEAD") == 0);
  // kind 2, 2 actions, dueling 1, 3 atoms, vmin -1.5, vmax 2.25, "Q values": 4 * 4 + 2 * 8 +
  // 4 + 8 = 44 bytes
  CHECK(at<uint64_t>(bytes, head + 4) == 44);
  const size_t x = head + 12;
  CHECK(at<uint32_t>(bytes, x) == 2);
  CHECK(at<uint32_t>(bytes, x + 4) == 2);
  CHECK(at<uint32_t>(bytes, x + 8) == 1);
  CHECK(at<uint32_t>(bytes, x + 12) == 3);
  CHECK(at<double>(bytes, x + 16) == -1.5);
  CHECK(at<double>(bytes, x + 24) == 2.25);
  CHECK(at<uint32_t>(bytes, x + 32) == 8);
  CHECK(bytes.compare(x + 36, 8, "Q values") == 0);
  // then NORM: no normaliser is a u32 0, and the payload ends there (no training state)
  CHECK(bytes.compare(x + 44, 4, "NORM") == 0);
  CHECK(at<uint64_t>(bytes, x + 48) == 4);
  CHECK(at<uint32_t>(bytes, x + 56) == 0);
  CHECK(x + 60 == bytes.size());

  const PolicyCheckpoint d = decode_checkpoint(bytes, "t.ckpt");
  REQUIRE(d.head.has_value());
  CHECK(*d.head == *c.head);
  CHECK(d.genome == c.genome);
  CHECK(encode_checkpoint(d) == bytes);

  // a training checkpoint: PLCY, HEAD, then TRAN
  TrainingCheckpoint t;
  t.policy = c;
  t.episode = 9;
  t.state = "state bytes";
  const std::string tb = encode_checkpoint(t);
  CHECK(tb.compare(head, 4, "HEAD") == 0);
  CHECK(tb.compare(head + 12 + 44 + 16, 4, "TRAN") == 0);
  const TrainingCheckpoint back = decode_training_checkpoint(tb, "t.ckpt");
  CHECK(back.version == kCheckpointVersion);
  CHECK(back.state == "state bytes");
  REQUIRE(back.policy.head.has_value());
  CHECK(*back.policy.head == *c.head);

  // every checkpoint from format 4 on has one: writing none is a bug of the writer
  PolicyCheckpoint none = c;
  none.head.reset();
  CHECK_THROWS_WITH(encode_checkpoint(none), Catch::Contains("internal error"));
  PolicyCheckpoint misfit = c;
  misfit.head->nact = 3;  // (1 + 3) * 3 = 12 outputs, the network has 9
  CHECK_THROWS_WITH(encode_checkpoint(misfit), Catch::Contains("internal error"));
}

TEST_CASE("format 3 files read as before: no head", "[checkpoint]") {
  const std::string v3 = as_version(encode_checkpoint(c51_sample()), 3);
  const PolicyCheckpoint d = decode_checkpoint(v3, "t.ckpt");
  CHECK_FALSE(d.head.has_value());
  CHECK(d.genome == c51_sample().genome);
  // and a format 4 file without its HEAD section is refused: a bare policy ends too early, a
  // training checkpoint has another section there
  std::string v4_without = v3;
  put<uint32_t>(v4_without, 8, 4);
  rechecksum(v4_without);
  CHECK_THAT(error_of(v4_without), Catch::Contains("checkpoint t.ckpt: truncated (policy head"));
  TrainingCheckpoint t;
  t.policy = c51_sample();
  t.state = "state";
  std::string tran_without = as_version(encode_checkpoint(t), 3);
  put<uint32_t>(tran_without, 8, 4);
  rechecksum(tran_without);
  CHECK_THAT(error_of(tran_without),
             Catch::Contains("checkpoint t.ckpt: section policy head (tag HEAD) expected, found "
                             "tag 'TRAN'"));
}

TEST_CASE("a corrupt head is one clear error naming the checkpoint and the reason",
          "[checkpoint]") {
  const PolicyCheckpoint c = c51_sample();
  const std::string good = encode_checkpoint(c);
  const size_t x = head_content_at(good, c.genome.size());
  auto with = [&](size_t off, auto value) {
    std::string b = good;
    put(b, off, value);
    rechecksum(b);
    return error_of(b);
  };
  // without a new checksum any edit is a corrupt file
  std::string flipped = good;
  flipped[x] ^= 1;
  CHECK_THAT(error_of(flipped), Catch::Contains("checksum mismatch"));
  // the head contradicts the network: 3 actions read (1 + 3) * 3 = 12 outputs, the network has 9
  CHECK_THAT(with(x + 4, uint32_t{3}),
             Catch::Contains("checkpoint t.ckpt") &&
                 Catch::Contains("its head (C51 head (3 atoms on [-1.5, 2.25], dueling), Q values "
                                 "of 3 actions) reads 12 network outputs but the network has 9 "
                                 "(corrupt checkpoint)"));
  // not dueling: 2 * 3 = 6 outputs
  CHECK_THAT(with(x + 8, uint32_t{0}), Catch::Contains("reads 6 network outputs"));
  // fields that contradict each other or are out of range
  CHECK_THAT(with(x, uint32_t{7}), Catch::Contains("unknown head kind 7"));
  CHECK_THAT(with(x, uint32_t{0}), Catch::Contains("malformed head: a direct head cannot be dueling"));
  CHECK_THAT(with(x + 8, uint32_t{2}), Catch::Contains("head dueling flag 2"));
  CHECK_THAT(with(x + 4, uint32_t{0}), Catch::Contains("a head of 0 actions"));
  CHECK_THAT(with(x + 12, uint32_t{1}), Catch::Contains("at least 2 atoms"));
  CHECK_THAT(with(x + 12, uint32_t{5000000}), Catch::Contains("a head of 5000000 atoms"));
  CHECK_THAT(with(x + 16, std::nan("")), Catch::Contains("finite vmin < vmax"));
  CHECK_THAT(with(x + 24, -2.0), Catch::Contains("finite vmin < vmax"));
  CHECK_THAT(with(x + 36, '\x01'), Catch::Contains("not a printable name"));
  CHECK_THAT(with(x + 32, uint32_t{100}), Catch::Contains("head scores"));
  // every byte of the section flipped, with a good checksum: an error or a file that reads,
  // never anything else
  for (size_t i = x - 12; i < good.size(); ++i) {
    std::string b = good;
    b[i] ^= 0x20;
    rechecksum(b);
    const std::string e = error_of(b);
    if (e != "<accepted>") CHECK_THAT(e, Catch::Contains("checkpoint t.ckpt"));
  }
}

TEST_CASE("a learner's head goes through its settings and back into its policy",
          "[checkpoint]") {
  LoadedTask indoor = load_task("indoor");
  LoadedTask aquatic = load_task("aquatic");
  const TaskInfo& di = indoor.task->info();
  const TaskInfo& ci = aquatic.task->info();
  REQUIRE(di.nact == 5);
  REQUIRE(ci.nact == 2);

  SECTION("rainbow: each recorded head builds a network of the hand-counted width") {
    struct Case {
      PolicyHead head;
      int nout;
    };
    PolicyHead plain;
    plain.nact = 5;
    plain.scores = "Q values";
    PolicyHead dueling = plain;
    dueling.kind = PolicyHead::Kind::kDueling;
    dueling.dueling = true;
    const std::vector<Case> cases = {{plain, 5},
                                     {dueling, 6},
                                     {c51_head(5, true, 11, -5.0, 5.0), 66},
                                     {c51_head(5, false, 7, -0.1, 0.3), 35}};
    for (const Case& k : cases) {
      INFO(k.head.describe());
      RunConfig cfg;
      cfg.apply_algo_defaults(algo_spec("sgrainbow"), di);  // dueling, no C51
      cfg.learner().apply_head(k.head, di);
      CHECK(cfg.learner().head(di) == k.head);
      const auto policy = cfg.learner().make(di, 1)->make_policy();
      REQUIRE(policy->network() != nullptr);
      CHECK(policy->network()->sizes() == std::vector<int>({21, 64, 64, k.nout}));
      CHECK(policy->output_head() == k.head);
    }
    // the defaults' head, written by a learner of them
    RunConfig defaults;
    defaults.apply_algo_defaults(algo_spec("rainbow"), di);
    CHECK(defaults.learner().make(di, 1)->make_policy()->output_head() == dueling);
  }
  SECTION("rainbow refuses heads it does not build, with the reason") {
    RunConfig cfg;
    cfg.apply_algo_defaults(algo_spec("rainbow"), di);
    PolicyHead four = c51_head(4, true, 11, -5, 5);
    CHECK_THROWS_WITH(cfg.learner().apply_head(four, di),
                      Catch::Contains("its head scores 4 actions but task indoor has 5"));
    PolicyHead logits = c51_head(5, true, 11, -5, 5);
    logits.scores = "logits";
    CHECK_THROWS_WITH(cfg.learner().apply_head(logits, di),
                      Catch::Contains("rainbow scores Q values, not logits"));
    CHECK_THROWS_WITH(cfg.learner().apply_head(c51_head(5, true, 2000, -5, 5), di),
                      Catch::Contains("outside rainbow.atoms <= 1001"));
    CHECK_THROWS_WITH(cfg.learner().apply_head(c51_head(5, true, 11, -5e6, 5), di),
                      Catch::Contains("[-1e6, 1e6]"));
    // nothing was changed by the refusals: the defaults' dueling head of 5 actions
    const PolicyHead now = cfg.learner().head(di);
    CHECK(now.kind == PolicyHead::Kind::kDueling);
    CHECK(now.nact == 5);
    CHECK(now.atoms == 1);
  }
  SECTION("ppo: one head per task, its own") {
    RunConfig cfg;
    cfg.apply_algo_defaults(algo_spec("gppo"), ci);
    PolicyHead own;
    own.nact = 2;
    own.scores = "mean actions";
    CHECK(cfg.learner().head(ci) == own);
    CHECK(cfg.learner().make(ci, 1)->make_policy()->output_head() == own);
    cfg.learner().apply_head(own, ci);
    PolicyHead dueling = own;
    dueling.kind = PolicyHead::Kind::kDueling;
    dueling.dueling = true;
    dueling.nact = 1;
    CHECK_THROWS_WITH(cfg.learner().apply_head(dueling, ci),
                      Catch::Contains("its head (dueling head, mean actions of 1 action) is not "
                                      "ppo's on task aquatic (direct head, mean actions of 2 "
                                      "actions)"));
    RunConfig discrete;
    discrete.apply_algo_defaults(algo_spec("ppo"), di);
    CHECK(discrete.learner().head(di).scores == "logits");
  }
}

namespace {

// Q (nact) of a Rainbow network in double, from its flat parameters by the layout of nn/mlp.h
// ([W_0 | b_0 | W_1 | b_1 ...], W_l (nout, nin) column-major), ReLU hidden, linear head; the
// head combined by hand: dueling Q_a = V + A_a - mean_b A_b (per atom for C51), C51
// Q_a = sum_k z_k softmax_k(L_{a,.}) with z_k = vmin + k (vmax - vmin) / (K - 1)
std::vector<double> hand_q(const PolicyCheckpoint& ck, const PolicyHead& h,
                           const std::vector<double>& obs) {
  std::vector<double> x = obs;
  size_t off = 0;
  for (size_t l = 0; l + 1 < ck.sizes.size(); ++l) {
    const int nin = ck.sizes[l], nout = ck.sizes[l + 1];
    std::vector<double> y(nout);
    for (int r = 0; r < nout; ++r) {
      double s = ck.genome[off + static_cast<size_t>(nin) * nout + r];
      for (int c = 0; c < nin; ++c) s += ck.genome[off + r + static_cast<size_t>(c) * nout] * x[c];
      y[r] = l + 2 < ck.sizes.size() ? std::max(0.0, s) : s;
    }
    off += static_cast<size_t>(nin) * nout + nout;
    x = y;
  }
  const int nact = h.nact, K = h.atoms;
  std::vector<double> logits(static_cast<size_t>(nact) * K);  // (nact, K)
  for (int z = 0; z < K; ++z) {
    double mean = 0.0;
    if (h.dueling)
      for (int a = 0; a < nact; ++a) mean += x[K * (1 + a) + z] / nact;
    for (int a = 0; a < nact; ++a)
      logits[a * K + z] = h.dueling ? x[z] + x[K * (1 + a) + z] - mean : x[a * K + z];
  }
  std::vector<double> q(nact);
  for (int a = 0; a < nact; ++a) {
    if (K == 1) {
      q[a] = logits[a];
      continue;
    }
    double top = logits[a * K], norm = 0.0, e = 0.0;
    for (int z = 1; z < K; ++z) top = std::max(top, logits[a * K + z]);
    for (int z = 0; z < K; ++z) {
      const double p = std::exp(logits[a * K + z] - top);
      norm += p;
      e += p * (h.vmin + z * (h.vmax - h.vmin) / (K - 1));
    }
    q[a] = e / norm;
  }
  return q;
}

// a tiny indoor run of `algo` with some --set assignments (rainbow updates after 50 steps)
TrainResult tiny_indoor(const std::string& algo, const std::vector<std::string>& sets,
                        const std::string& out) {
  TrainOptions opt = test::tiny_run("indoor", algo, 2, out);
  Config c;
  opt.config.bind(c);
  for (const std::string& s : sets) c.set(s);
  opt.config_text = c.to_toml();
  return train(opt);
}

}  // namespace

TEST_CASE("bare checkpoints of C51 and plain Rainbow runs act and verify by their recorded head",
          "[checkpoint][verify]") {
  TempRoot tmp;
  LoadedTask indoor = load_task("indoor");
  const TaskInfo& info = indoor.task->info();

  struct Case {
    const char* name;
    const char* algo;
    std::vector<std::string> sets;
    PolicyHead head;  // what the run's settings say, by hand
    int nout;         // the network's last width, by hand
  };
  PolicyHead plain;
  plain.nact = 5;
  plain.scores = "Q values";
  const std::vector<Case> cases = {
      // 11 atoms on [-3, 7]: neither the defaults' 51 atoms nor their [-10, 10]
      {"c51", "rainbow", {"rainbow.c51=true", "rainbow.atoms=11", "rainbow.vmin=-3",
                          "rainbow.vmax=7"}, c51_head(5, true, 11, -3, 7), 66},
      {"c51-plain", "sgrainbow", {"rainbow.c51=true", "rainbow.dueling=false", "rainbow.atoms=5"},
       c51_head(5, false, 5, -10, 10), 25},
      {"plain", "grainbow", {"rainbow.dueling=false"}, plain, 5},
  };
  for (const Case& k : cases) {
    DYNAMIC_SECTION(k.name) {
      const TrainResult r = tiny_indoor(k.algo, k.sets, tmp.path + "/" + k.name);
      // the checkpoint alone, away from its run folder
      const std::string bare = tmp.path + "/" + k.name + ".ckpt";
      std::filesystem::copy_file(r.folder + "/checkpoints/final.ckpt", bare);
      const PolicyCheckpoint ck = load_checkpoint(bare);
      REQUIRE(ck.head.has_value());
      CHECK(*ck.head == k.head);
      CHECK(ck.sizes.back() == k.nout);

      // eval's and render's loader: the policy's greedy action is the hand-computed argmax Q
      LoadedPolicy bare_policy = load_policy("eval", "", bare, "");
      LoadedPolicy run_policy = load_policy("eval", r.folder, "", "");
      REQUIRE(bare_policy.policy->network()->sizes() == ck.sizes);
      Rng rng(5, Stream::kTest);
      int compared = 0;
      for (int s = 0; s < 200; ++s) {
        std::vector<double> obs(info.nobs);
        std::vector<float> obs_f(info.nobs);
        for (int i = 0; i < info.nobs; ++i)
          obs_f[i] = static_cast<float>(obs[i] = rng.uniform(-1.0, 2.0));
        obs = std::vector<double>(obs_f.begin(), obs_f.end());
        const std::vector<double> q = hand_q(ck, k.head, obs);
        int best = 0, second = -1;
        for (int a = 1; a < info.nact; ++a)
          if (q[a] > q[best]) best = a;
        for (int a = 0; a < info.nact; ++a)
          if (a != best && (second < 0 || q[a] > q[second])) second = a;
        // float rounding may swap near ties: only clear winners (margin 1e-4) are compared
        if (q[best] - q[second] < 1e-4) continue;
        ++compared;
        int got = -7, from_run = -7;
        bare_policy.policy->act(obs_f.data(), &got, nullptr);
        run_policy.policy->act(obs_f.data(), &from_run, nullptr);
        INFO("sample " << s << ": Q " << q[0] << " " << q[1] << " " << q[2] << " " << q[3] << " "
                       << q[4]);
        CHECK(got == best);
        CHECK(from_run == best);
      }
      CHECK(compared >= 150);

      // verify: plain heads are verified as the Q values themselves, C51 refused as such
      if (k.head.kind == PolicyHead::Kind::kDirect) {
        const VerifyTarget t = make_verify_target(ck, nullptr, info, bare);
        CHECK_FALSE(t.dueling);
        CHECK(t.net.nout() == 5);
        CHECK(t.head == "direct head, Q values of 5 actions");
      } else {
        CHECK_THROWS_WITH(make_verify_target(ck, nullptr, info, bare),
                          Catch::Contains("checkpoint " + bare + ": a C51 head"));
      }

      // the same file as format 3 wrote it knows no head: a bare read assumes the defaults'
      // dueling head of 6 outputs (51 atoms for C51 runs) and refuses this network, as before
      std::string v3 = as_version(read_file(bare), 3);
      write_file_atomic(bare, v3);
      const PolicyCheckpoint old = load_checkpoint(bare);
      CHECK_FALSE(old.head.has_value());
      CHECK_THROWS_WITH(load_policy("eval", "", bare, ""),
                        Catch::Contains("checkpoint " + bare + ": network shape does not match "
                                        "task indoor with algo " + k.algo));
      if (k.head.kind == PolicyHead::Kind::kDirect)
        CHECK_THROWS_WITH(make_verify_target(old, nullptr, info, bare),
                          Catch::Contains("the network has 5 outputs; a dueling head on task "
                                          "indoor has 6"));
      // with the run's config, as before
      const RunConfig cfg = load_run_config_file(r.folder + "/config.toml");
      CHECK(checkpoint_policy(old, &cfg, info, bare)->network()->sizes() == ck.sizes);
    }
  }
}

namespace {

// a checkpoint of `policy` as a run of `algo` on `task` writes it (the trainer's fields)
PolicyCheckpoint checkpoint_of(const Policy& policy, const std::string& task,
                               const std::string& algo) {
  PolicyCheckpoint c;
  c.task = task;
  c.algo = algo;
  c.sizes = policy.network()->sizes();
  c.acts = policy.network()->activations();
  c.genome.assign(policy.genome(), policy.genome() + policy.genome_size());
  c.head = policy.output_head();
  return c;
}

// the policy of `algo` on the task of `info` with some --set assignments over its defaults
std::unique_ptr<Policy> policy_with(const std::string& algo, const TaskInfo& info,
                                    const std::vector<std::string>& sets) {
  RunConfig cfg;
  cfg.apply_algo_defaults(algo_spec(algo), info);
  Config c;
  cfg.bind(c);
  for (const std::string& s : sets) c.set(s);
  return make_learner(algo_spec(algo), info, cfg)->make_policy();
}

}  // namespace

TEST_CASE("a bare checkpoint of non-default hidden widths loads with the file's widths",
          "[checkpoint][verify]") {
  TempRoot tmp;
  using A = Activation;
  struct Case {
    const char* name;
    const char* task;
    const char* algo;
    std::vector<std::string> sets;
    std::vector<int> sizes;  // by hand: nobs, the set widths, the head's outputs
    std::vector<Activation> acts;
  };
  const std::vector<Case> cases = {
      // three hidden layers of 24 and the dueling head [V, A_0 .. A_4]: 6 outputs
      {"rainbow", "indoor", "sgrainbow", {"rainbow.hidden_layers=3", "rainbow.hidden_size=24"},
       {21, 24, 24, 24, 6}, {A::kRelu, A::kRelu, A::kRelu, A::kLinear}},
      // one hidden layer, a plain head of 5 Q values
      {"rainbow-1", "indoor", "rainbow", {"rainbow.hidden_layers=1", "rainbow.hidden_size=40",
                                          "rainbow.dueling=false"},
       {21, 40, 5}, {A::kRelu, A::kLinear}},
      {"ppo-discrete", "indoor", "ppo", {"ppo.discrete_hidden=20"}, {21, 20, 20, 5},
       {A::kRelu, A::kRelu, A::kLinear}},
      {"gppo", "aquatic", "gppo", {"ppo.actor_hidden=12"}, {3, 12, 12, 2},
       {A::kTanh, A::kTanh, A::kTanh}},
  };
  for (const Case& k : cases) {
    DYNAMIC_SECTION(k.name) {
      LoadedTask loaded = load_task(k.task);
      const TaskInfo& info = loaded.task->info();
      const std::unique_ptr<Policy> original = policy_with(k.algo, info, k.sets);
      REQUIRE(original->network()->sizes() == k.sizes);
      const std::string path = tmp.path + "/" + k.name + ".ckpt";
      save_checkpoint(path, checkpoint_of(*original, k.task, k.algo));
      const PolicyCheckpoint ck = load_checkpoint(path);

      // eval's and render's loader, with no config.toml: the file's widths, not the defaults'
      LoadedPolicy bare = load_policy("eval", "", path, "");
      REQUIRE(bare.policy->network() != nullptr);
      CHECK(bare.policy->network()->sizes() == k.sizes);
      CHECK(bare.policy->network()->activations() == k.acts);
      const VerifyTarget target = make_verify_target(ck, nullptr, info, path);
      REQUIRE(target.policy != nullptr);
      CHECK(target.policy->network()->sizes() == k.sizes);
      // the same greedy actions as the policy that was saved, bit for bit (the same floats
      // through the same network): 20 random observations
      Rng rng(6, Stream::kTest);
      for (int s = 0; s < 20; ++s) {
        std::vector<float> obs(info.nobs);
        std::vector<double> obs_d(info.nobs);
        for (int i = 0; i < info.nobs; ++i)
          obs_d[i] = obs[i] = static_cast<float>(rng.uniform(-1, 2));
        int want = -7, got = -7;
        std::vector<float> want_v(info.nact, 0.0f), got_v(info.nact, 1.0f);
        original->act(obs.data(), &want, want_v.data());
        bare.policy->act(obs.data(), &got, got_v.data());
        INFO("observation " << s);
        if (info.discrete) {
          CHECK(got == want);
          CHECK(target.policy_greedy(obs_d.data()) == want);
        } else {
          CHECK(got_v == want_v);
        }
      }
      // a run's config.toml still decides: the defaults' widths refuse this file
      RunConfig defaults;
      defaults.apply_algo_defaults(algo_spec(k.algo), info);
      CHECK_THROWS_WITH(checkpoint_policy(ck, &defaults, info, path),
                        Catch::Contains("network shape does not match"));
    }
  }
}

TEST_CASE("a bare checkpoint whose hidden layers no setting builds is refused with the reason",
          "[checkpoint][verify]") {
  using A = Activation;
  // a network of any shape with zero weights: only its shape is read before the refusal
  auto file = [](const char* task, const char* algo, std::vector<int> sizes,
                 std::vector<Activation> acts) {
    PolicyCheckpoint c;
    c.task = task;
    c.algo = algo;
    c.sizes = sizes;
    c.acts = acts;
    long n = 0;
    for (size_t l = 0; l + 1 < sizes.size(); ++l)
      n += static_cast<long>(sizes[l] + 1) * sizes[l + 1];  // W (out, in) and b (out)
    c.genome.assign(n, 0.0f);
    return c;
  };
  LoadedTask indoor = load_task("indoor"), aquatic = load_task("aquatic");
  const TaskInfo& di = indoor.task->info();
  const TaskInfo& ci = aquatic.task->info();
  // rainbow's hidden layers are one width, ReLU, at most 8 (rainbow.hidden_layers' range)
  CHECK_THROWS_WITH(
      checkpoint_policy(file("indoor", "sgrainbow", {21, 24, 32, 6},
                             {A::kRelu, A::kRelu, A::kLinear}), nullptr, di, "u.ckpt"),
      Catch::Contains("checkpoint u.ckpt: its network (21-24-32-6 relu,relu,linear) has hidden "
                      "layers rainbow does not build on task indoor: rainbow.hidden_layers of "
                      "one width (rainbow.hidden_size), relu"));
  CHECK_THROWS_WITH(
      checkpoint_policy(file("indoor", "rainbow", {21, 16, 16, 6},
                             {A::kTanh, A::kTanh, A::kLinear}), nullptr, di, "t.ckpt"),
      Catch::Contains("(21-16-16-6 tanh,tanh,linear) has hidden layers rainbow does not build"));
  const std::vector<int> nine = {21, 8, 8, 8, 8, 8, 8, 8, 8, 8, 6};
  std::vector<Activation> relu9(9, A::kRelu);
  relu9.push_back(A::kLinear);
  CHECK_THROWS_WITH(
      checkpoint_policy(file("indoor", "rainbow", nine, relu9), nullptr, di, "n.ckpt"),
      Catch::Contains("checkpoint n.ckpt: its network (21-8-8-8-8-8-8-8-8-8-6 "
                      "relu,relu,relu,relu,relu,relu,relu,relu,relu,linear) has hidden layers "
                      "outside rainbow's settings: 'rainbow.hidden_layers': 9 is outside [0, 8]"));
  // ppo's actor is two hidden layers of one width: tanh on aquatic, ReLU on indoor, <= 1024
  CHECK_THROWS_WITH(
      checkpoint_policy(file("aquatic", "gppo", {3, 8, 8, 8, 2},
                             {A::kTanh, A::kTanh, A::kTanh, A::kTanh}), nullptr, ci, "p.ckpt"),
      Catch::Contains("checkpoint p.ckpt: its network (3-8-8-8-2 tanh,tanh,tanh,tanh) has hidden "
                      "layers ppo does not build on task aquatic: two of one width "
                      "(ppo.actor_hidden), tanh"));
  CHECK_THROWS_WITH(
      checkpoint_policy(file("indoor", "ppo", {21, 16, 16, 5}, {A::kTanh, A::kTanh, A::kLinear}),
                        nullptr, di, "q.ckpt"),
      Catch::Contains("two of one width (ppo.discrete_hidden), relu"));
  CHECK_THROWS_WITH(
      checkpoint_policy(file("indoor", "ppo", {21, 1100, 1100, 5},
                             {A::kRelu, A::kRelu, A::kLinear}), nullptr, di, "w.ckpt"),
      Catch::Contains("hidden layers outside ppo's settings: 'ppo.discrete_hidden': 1100 is "
                      "outside [1, 1024]"));
  // verify refuses them by the same words (it reads the head through the same settings)
  CHECK_THROWS_WITH(make_verify_target(file("indoor", "sgrainbow", {21, 24, 32, 6},
                                            {A::kRelu, A::kRelu, A::kLinear}),
                                       nullptr, di, "u.ckpt"),
                    Catch::Contains("rainbow.hidden_layers of one width"));
}
