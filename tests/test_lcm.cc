// io/lcm_sink: the message types round-trip and reject what is not theirs; the sink publishes one
// message per record with the record's values (memq:// in-process, file:// log read back by
// lcm::LogFile); bad explicit URLs are usage errors; an unusable LCM warns once and goes on.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <lcm/lcm-cpp.hpp>
#include <string>
#include <vector>

#include "core/error.h"
#include "io/lcm_sink.h"
#include "run/algorithms.h"
#include "run/trainer.h"
#include "run_helpers.h"
#include <filesystem>
#include <fstream>
#include <sstream>
// lcm-gen 1.3.1's decode() reads its fingerprint through an out-parameter that gcc -O3 takes
// for maybe-uninitialized (it is set whenever decode goes on)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include "superl/episode_t.hpp"
#include "superl/genetic_t.hpp"
#include "superl/learner_t.hpp"
#pragma GCC diagnostic pop

using namespace superl;

namespace {

episode_t sample_episode() {
  episode_t m;
  m.utime = 1700000000123456;
  m.run_id = "aquatic__gppo__7__20240101-120000";
  m.task = "aquatic";
  m.algo = "gppo";
  m.seed = 7;
  m.episode = 42;
  m.env_steps = 123456789012;
  m.steps = 311;
  m.reward = -0.75;
  m.dense_reward = 3.25;
  m.success = 1;
  m.reason = "success";
  m.success_rate = 0.37;
  m.exploration = 0.61;
  m.wall_s = 12.5;
  m.steps_per_s = 9876.5;
  return m;
}

genetic_t sample_genetic() {
  genetic_t m;
  m.utime = 1700000000654321;
  m.run_id = "indoor__sgrainbow__3__x";
  m.strategy = "supe_rl";
  m.episode = 50;
  m.generation = 4;
  m.n_members = 3;
  m.member_fitness = {2, 5, 1};
  m.member_reward = {0.5, 3.5, -1.0};
  m.member_dense_reward = {1.25, 2.5, -0.5};
  m.best_fitness = 5;
  m.updated = 1;
  m.cumulative_updates = 3;
  m.evaluations = 5;
  m.eval_wall_s = 0.75;
  m.n_values = 2;
  m.names = {"mut_p", "winner"};
  m.values = {0.4, 1};
  return m;
}

learner_t sample_learner() {
  learner_t m;
  m.utime = 1700000000000001;
  m.run_id = "r";
  m.episode = 10;
  m.updates = 4096;
  m.n_values = 2;
  m.names = {"losses/td_loss", "charts/epsilon"};
  m.values = {0.125, 0.02};
  m.has_ppo = 0;
  m.policy_loss = m.value_loss = m.entropy = m.approx_kl = m.clip_fraction = 0.0;
  m.has_rainbow = 1;
  m.td_loss = 0.125;
  m.mean_q = 0.0;
  m.beta = 0.0;
  m.epsilon = 0.02;
  return m;
}

template <class M>
std::vector<uint8_t> encode(const M& m) {
  std::vector<uint8_t> buf(m.getEncodedSize());
  REQUIRE(m.encode(buf.data(), 0, static_cast<int>(buf.size())) == static_cast<int>(buf.size()));
  return buf;
}

void check_same(const episode_t& a, const episode_t& b) {
  CHECK(a.utime == b.utime);
  CHECK(a.run_id == b.run_id);
  CHECK(a.task == b.task);
  CHECK(a.algo == b.algo);
  CHECK(a.seed == b.seed);
  CHECK(a.episode == b.episode);
  CHECK(a.env_steps == b.env_steps);
  CHECK(a.steps == b.steps);
  CHECK(a.reward == b.reward);  // doubles travel bit-exact
  CHECK(a.dense_reward == b.dense_reward);
  CHECK(a.success == b.success);
  CHECK(a.reason == b.reason);
  CHECK(a.success_rate == b.success_rate);
  CHECK(a.exploration == b.exploration);
  CHECK(a.wall_s == b.wall_s);
  CHECK(a.steps_per_s == b.steps_per_s);
}

// fd 2 sent to a temporary file while `f` runs; returns what was written
template <class F>
std::string capture_stderr(F&& f) {
  std::FILE* tmp = std::tmpfile();
  REQUIRE(tmp);
  std::fflush(stderr);
  const int saved = dup(2);
  REQUIRE(saved >= 0);
  REQUIRE(dup2(fileno(tmp), 2) >= 0);
  try {
    f();
  } catch (...) {
    std::fflush(stderr);
    dup2(saved, 2);
    close(saved);
    std::fclose(tmp);
    throw;
  }
  std::fflush(stderr);
  dup2(saved, 2);
  close(saved);
  std::string text;
  std::rewind(tmp);
  char buf[512];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, tmp)) > 0) text.append(buf, n);
  std::fclose(tmp);
  return text;
}

int count(const std::string& text, const std::string& word) {
  int n = 0;
  for (size_t at = text.find(word); at != std::string::npos; at = text.find(word, at + 1)) ++n;
  return n;
}

RunInfo sample_run() {
  RunInfo run;
  run.run_id = "indoor__grainbow__5__t";
  run.folder = "runs/indoor__grainbow__5__t";
  run.task = "indoor";
  run.algo = "grainbow";
  run.seed = 5;
  run.episodes = 3;
  return run;
}

EpisodeRecord sample_record(int episode) {
  EpisodeRecord e;
  e.episode = episode;
  e.env_steps = 1000L * episode;
  e.steps = 100 + episode;
  e.reward = 0.5 * episode;
  e.dense_reward = -0.25 * episode;
  e.success = episode % 2 == 1;
  e.reason = e.success ? "success" : "collision";
  e.success_rate = 0.1 * episode;
  e.exploration = 1.0 / episode;
  e.wall_s = 2.0 * episode;
  e.steps_per_s = 500.0;
  return e;
}

GeneticRecord sample_genetic_record() {
  GeneticRecord g;
  g.strategy = "supe_rl";
  g.episode = 10;
  g.generation = 0;
  g.cumulative_updates = 1;
  g.evaluations = 1;
  GenerationReport& r = g.report;
  r.members.resize(4);
  const int fitness[] = {3, 1, 6, 6};
  for (int i = 0; i < 4; ++i) {
    r.members[i].fitness = fitness[i];
    r.members[i].reward = i - 1.5;
    r.members[i].dense_reward = 0.25 * i;
  }
  r.updated = true;
  r.wall_seconds = 1.5;
  using F = MetricValue::Format;
  r.row = {{"mut_p", 0.75, F::kFixed3}, {"winner", 2, F::kInteger},
           {"transitions_shared", 30, F::kInteger}};
  return g;
}

LearnerStats sample_stats() {
  LearnerStats s;
  s.values = {{"losses/policy_loss", -0.01}, {"losses/value_loss", 0.3},
              {"losses/entropy", 1.2},       {"losses/approx_kl", 0.004},
              {"losses/clip_fraction", 0.1}, {"charts/policy_std", 0.6}};
  return s;
}

// in-process subscriber. LCM 1.3.1 has no lambda subscribe; function-pointer handlers with a
// context (subscribeFunction), not member-function ones: gcc 12's -fsanitize=vptr miscompiles the
// `(obj->*method)(...)` call inside lcm-cpp-impl.hpp's member-function subscription (`make asan`
// then crashes in LCM's header, not in superl)
struct Collector {
  std::vector<std::string> channels;
  std::vector<episode_t> episodes;
  std::vector<genetic_t> genetics;
  std::vector<learner_t> learners;
  static void on_episode(const lcm::ReceiveBuffer*, const std::string& ch, const episode_t* m,
                         Collector* c) {
    c->channels.push_back(ch);
    c->episodes.push_back(*m);
  }
  static void on_genetic(const lcm::ReceiveBuffer*, const std::string& ch, const genetic_t* m,
                         Collector* c) {
    c->channels.push_back(ch);
    c->genetics.push_back(*m);
  }
  static void on_learner(const lcm::ReceiveBuffer*, const std::string& ch, const learner_t* m,
                         Collector* c) {
    c->channels.push_back(ch);
    c->learners.push_back(*m);
  }
};

// handles until nothing arrives for 50 ms (memq delivers immediately; the bound only ends the loop)
void drain(lcm::LCM& lcm) {
  for (int i = 0; i < 1000 && lcm.handleTimeout(50) > 0; ++i) {
  }
}

}  // namespace

TEST_CASE("lcm types round-trip through encode and decode", "[lcm]") {
  {
    const episode_t a = sample_episode();
    const auto buf = encode(a);
    episode_t b;
    REQUIRE(b.decode(buf.data(), 0, static_cast<int>(buf.size())) == static_cast<int>(buf.size()));
    check_same(a, b);
  }
  {
    const genetic_t a = sample_genetic();
    const auto buf = encode(a);
    genetic_t b;
    REQUIRE(b.decode(buf.data(), 0, static_cast<int>(buf.size())) == static_cast<int>(buf.size()));
    CHECK(b.utime == a.utime);
    CHECK(b.run_id == a.run_id);
    CHECK(b.episode == a.episode);
    CHECK(b.strategy == "supe_rl");
    CHECK(b.generation == a.generation);
    CHECK(b.n_members == 3);
    CHECK(b.member_fitness == a.member_fitness);
    CHECK(b.member_reward == a.member_reward);
    CHECK(b.member_dense_reward == a.member_dense_reward);
    CHECK(b.best_fitness == a.best_fitness);
    CHECK(b.updated == a.updated);
    CHECK(b.cumulative_updates == a.cumulative_updates);
    CHECK(b.evaluations == a.evaluations);
    CHECK(b.eval_wall_s == a.eval_wall_s);
    CHECK(b.n_values == 2);
    CHECK(b.names == a.names);
    CHECK(b.values == a.values);
  }
  {
    const learner_t a = sample_learner();
    const auto buf = encode(a);
    learner_t b;
    REQUIRE(b.decode(buf.data(), 0, static_cast<int>(buf.size())) == static_cast<int>(buf.size()));
    CHECK(b.utime == a.utime);
    CHECK(b.run_id == a.run_id);
    CHECK(b.episode == a.episode);
    CHECK(b.updates == a.updates);
    CHECK(b.n_values == 2);
    CHECK(b.names == a.names);
    CHECK(b.values == a.values);
    CHECK(b.has_ppo == 0);
    CHECK(b.has_rainbow == 1);
    CHECK(b.td_loss == a.td_loss);
    CHECK(b.epsilon == a.epsilon);
  }
}

TEST_CASE("lcm decode rejects truncated, foreign and random bytes", "[lcm]") {
  const auto episode = encode(sample_episode());
  const auto genetic = encode(sample_genetic());
  const auto learner = encode(sample_learner());
  episode_t e;
  genetic_t g;
  learner_t l;
  // truncated: every proper prefix fails (the fingerprint alone is 8 bytes)
  for (size_t n : {size_t(0), size_t(4), size_t(8), episode.size() / 2, episode.size() - 1})
    CHECK(e.decode(episode.data(), 0, static_cast<int>(n)) < 0);
  CHECK(g.decode(genetic.data(), 0, static_cast<int>(genetic.size()) - 1) < 0);
  CHECK(l.decode(learner.data(), 0, static_cast<int>(learner.size()) - 1) < 0);
  // foreign: another type's bytes fail the fingerprint check
  CHECK(e.decode(genetic.data(), 0, static_cast<int>(genetic.size())) < 0);
  CHECK(e.decode(learner.data(), 0, static_cast<int>(learner.size())) < 0);
  CHECK(g.decode(episode.data(), 0, static_cast<int>(episode.size())) < 0);
  CHECK(l.decode(episode.data(), 0, static_cast<int>(episode.size())) < 0);
  // the fingerprints differ, so that is what is checked
  CHECK(episode_t::getHash() != genetic_t::getHash());
  CHECK(episode_t::getHash() != learner_t::getHash());
  CHECK(genetic_t::getHash() != learner_t::getHash());
  // random bytes (a fixed xorshift sequence): a chance fingerprint match is 2^-64
  std::vector<uint8_t> noise(256);
  uint64_t x = 0x9e3779b97f4a7c15ULL;
  for (auto& b : noise) {
    x ^= x << 13, x ^= x >> 7, x ^= x << 17;
    b = static_cast<uint8_t>(x);
  }
  CHECK(e.decode(noise.data(), 0, static_cast<int>(noise.size())) < 0);
  CHECK(g.decode(noise.data(), 0, static_cast<int>(noise.size())) < 0);
  CHECK(l.decode(noise.data(), 0, static_cast<int>(noise.size())) < 0);
  // a correct fingerprint then a string length past the end must not read past the buffer
  // (a negative length is not caught by lcm-gen 1.3.1's C++ code: std::string::assign throws)
  std::vector<uint8_t> bad(episode.begin(), episode.begin() + 16);  // fingerprint, utime
  for (int b : {0x7f, 0xff, 0xff, 0xff, int('a'), int('b'), int('c'), 0})
    bad.push_back(static_cast<uint8_t>(b));  // run_id
  CHECK(e.decode(bad.data(), 0, static_cast<int>(bad.size())) < 0);
}

TEST_CASE("lcm sink publishes one message per record over memq", "[lcm]") {
  lcm::LCM lcm("memq://");
  REQUIRE(lcm.good());
  Collector c;
  lcm.subscribeFunction("P_SUPERL_EPISODE", &Collector::on_episode, &c);
  lcm.subscribeFunction("P_SUPERL_GENETIC", &Collector::on_genetic, &c);
  lcm.subscribeFunction("P_SUPERL_LEARNER", &Collector::on_learner, &c);
  auto sink = make_lcm_sink(lcm, "P_");
  const RunInfo run = sample_run();
  sink->begin(run);
  for (int ep = 1; ep <= 3; ++ep) sink->episode(sample_record(ep));
  sink->genetic(sample_genetic_record());
  sink->learner(10, 777, sample_stats());
  sink->end();
  drain(lcm);

  REQUIRE(c.episodes.size() == 3);
  for (int i = 0; i < 3; ++i) {
    const EpisodeRecord r = sample_record(i + 1);
    const episode_t& m = c.episodes[i];
    CHECK(m.run_id == run.run_id);
    CHECK(m.task == "indoor");
    CHECK(m.algo == "grainbow");
    CHECK(m.seed == 5);
    CHECK(m.episode == r.episode);
    CHECK(m.env_steps == r.env_steps);
    CHECK(m.steps == r.steps);
    CHECK(m.reward == r.reward);
    CHECK(m.dense_reward == r.dense_reward);
    CHECK(bool(m.success) == r.success);
    CHECK(m.reason == r.reason);
    CHECK(m.success_rate == r.success_rate);
    CHECK(m.exploration == r.exploration);
    CHECK(m.wall_s == r.wall_s);
    CHECK(m.steps_per_s == r.steps_per_s);
    CHECK(m.utime > 1500000000000000);  // microseconds since the epoch, after 2017
  }
  REQUIRE(c.genetics.size() == 1);
  const genetic_t& g = c.genetics[0];
  CHECK(g.run_id == run.run_id);
  CHECK(g.strategy == "supe_rl");
  CHECK(g.episode == 10);
  CHECK(g.generation == 0);
  CHECK(g.n_members == 4);
  CHECK(g.member_fitness == std::vector<double>{3, 1, 6, 6});
  CHECK(g.member_reward == std::vector<double>{-1.5, -0.5, 0.5, 1.5});
  CHECK(g.member_dense_reward == std::vector<double>{0.0, 0.25, 0.5, 0.75});
  CHECK(g.best_fitness == 6);
  CHECK(g.updated == 1);
  CHECK(g.cumulative_updates == 1);
  CHECK(g.evaluations == 1);
  CHECK(g.eval_wall_s == 1.5);
  // the strategy's row, in its order
  CHECK(g.n_values == 3);
  CHECK(g.names == std::vector<std::string>{"mut_p", "winner", "transitions_shared"});
  CHECK(g.values == std::vector<double>{0.75, 2, 30});
  REQUIRE(c.learners.size() == 1);
  const learner_t& l = c.learners[0];
  CHECK(l.episode == 10);
  CHECK(l.updates == 777);
  REQUIRE(l.n_values == 6);
  CHECK(l.names[1] == "losses/value_loss");
  CHECK(l.values[1] == 0.3);
  CHECK(l.names[5] == "charts/policy_std");
  CHECK(l.has_ppo == 1);
  CHECK(l.has_rainbow == 0);
  CHECK(l.policy_loss == -0.01);
  CHECK(l.value_loss == 0.3);
  CHECK(l.entropy == 1.2);
  CHECK(l.approx_kl == 0.004);
  CHECK(l.clip_fraction == 0.1);
  CHECK(l.td_loss == 0.0);  // not reported by PPO
  CHECK(c.channels.size() == 5);
}

TEST_CASE("lcm sink writes a log that lcm::LogFile reads back", "[lcm]") {
  const test::TempRoot tmp;  // removed with the log even when a check fails
  const std::string path = tmp.path + "/run.lcmlog";
  {
    LcmOptions opt;
    opt.url = "file://" + path + "?mode=w";
    opt.explicit_url = true;
    opt.channel_prefix = "T/";
    std::string said = capture_stderr([&] {
      auto sink = make_lcm_sink(opt);
      sink->begin(sample_run());
      sink->episode(sample_record(1));
      sink->episode(sample_record(2));
      sink->genetic(sample_genetic_record());
      sink->learner(2, 5, sample_stats());
      sink->end();
    });  // the sink closes the log here
    CHECK(said.empty());
  }
  lcm::LogFile log(path, "r");
  REQUIRE(log.good());
  std::vector<std::string> channels;
  int decoded = 0;
  while (const lcm::LogEvent* ev = log.readNextEvent()) {
    channels.push_back(ev->channel);
    if (ev->channel == "T/SUPERL_EPISODE") {
      episode_t m;
      REQUIRE(m.decode(ev->data, 0, ev->datalen) == ev->datalen);
      CHECK(m.episode == static_cast<int>(channels.size()));
      CHECK(m.reward == sample_record(m.episode).reward);
      ++decoded;
    } else if (ev->channel == "T/SUPERL_GENETIC") {
      genetic_t m;
      REQUIRE(m.decode(ev->data, 0, ev->datalen) == ev->datalen);
      CHECK(m.best_fitness == 6);
      ++decoded;
    } else if (ev->channel == "T/SUPERL_LEARNER") {
      learner_t m;
      REQUIRE(m.decode(ev->data, 0, ev->datalen) == ev->datalen);
      CHECK(m.value_loss == 0.3);
      ++decoded;
    }
  }
  CHECK(channels == std::vector<std::string>{"T/SUPERL_EPISODE", "T/SUPERL_EPISODE",
                                             "T/SUPERL_GENETIC", "T/SUPERL_LEARNER"});
  CHECK(decoded == 4);
}

TEST_CASE("lcm urls: malformed explicit ones are usage errors naming the url", "[lcm]") {
  const char* bad[] = {
      "bogus://x",                             // unknown provider
      "garbage",                               // no provider://
      "://x",                                  // empty provider
      "udpm://notanip",                        // not an address
      "udpm://239.1:7667",                     // inet_aton would take it; we want 4 parts
      "udpm://10.0.0.1:7667",                  // not multicast
      "udpm://239.255.76.67",                  // no port: lcm 1.3.1 would use port 0
      "udpm://239.255.76.67:0",                // port out of range
      "udpm://239.255.76.67:7667abc",          // trailing garbage
      "udpm://239.255.76.67:7667?ttl=abc",     // non-numeric option
      "udpm://239.255.76.67:7667?ttl=300",     // ttl is a byte
      "udpm://239.255.76.67:7667?tll=0",       // unknown option
      "file://?mode=w",                        // no path
      "file:///tmp/x.lcmlog",                  // read mode: cannot publish
      "file:///tmp/x.lcmlog?mode=x",           // bad mode
      "memq://?x=1",                           // memq has no options
      "tcpq://localhost",                      // no port
  };
  for (const char* url : bad) {
    INFO(url);
    try {
      validate_lcm_url(url);
      FAIL("accepted");
    } catch (const UsageError& e) {
      CHECK(std::string(e.what()).find(url) != std::string::npos);
      CHECK(e.exit_code() == kExitUsage);
    }
    LcmOptions opt;
    opt.url = url;
    opt.explicit_url = true;
    CHECK_THROWS_AS(make_lcm_sink(opt), UsageError);
  }
  const char* good[] = {"", "udpm://", "udpm://239.255.76.67:7667", "udpm://239.255.76.67:7667?ttl=0",
                        "udpm://224.0.0.251:5353?ttl=1&recv_buf_size=2097152", "memq://",
                        "file:///tmp/run.lcmlog?mode=w", "file:///tmp/run.lcmlog?mode=a",
                        "tcpq://localhost:7700"};
  for (const char* url : good) {
    INFO(url);
    CHECK_NOTHROW(validate_lcm_url(url));
  }
  // the prefix must leave room for the channel names and hold no whitespace
  CHECK_NOTHROW(validate_lcm_channel_prefix(""));
  CHECK_NOTHROW(validate_lcm_channel_prefix("robot1/"));
  CHECK_NOTHROW(validate_lcm_channel_prefix(std::string(49, 'a')));
  CHECK_THROWS_AS(validate_lcm_channel_prefix(std::string(50, 'a')), UsageError);
  CHECK_THROWS_AS(validate_lcm_channel_prefix("a b"), UsageError);
  LcmOptions opt;
  opt.url = "memq://";
  opt.channel_prefix = "tab\there";
  CHECK_THROWS_AS(make_lcm_sink(opt), UsageError);
}

TEST_CASE("lcm sink on an unusable url warns once and goes on", "[lcm]") {
  SECTION("LCM cannot start: an unwritable log") {
    LcmOptions opt;
    opt.url = "file:///nonexistent-superl-dir/run.lcmlog?mode=w";  // well-formed, cannot open
    opt.explicit_url = true;
    std::string said = capture_stderr([&] {
      auto sink = make_lcm_sink(opt);
      sink->begin(sample_run());
      for (int ep = 1; ep <= 20; ++ep) sink->episode(sample_record(ep));
      sink->genetic(sample_genetic_record());
      sink->learner(20, 1, sample_stats());
      sink->end();
    });
    INFO(said);
    CHECK(count(said, "superl: warning:") == 1);
    CHECK(count(said, "\n") == 1);  // one line: LCM's own messages are folded into it
    CHECK(said.find(opt.url) != std::string::npos);
    CHECK(said.find("No such file") != std::string::npos);
  }
  SECTION("a malformed default URL (e.g. $LCM_DEFAULT_URL) is not the user's flag: a warning") {
    LcmOptions opt;
    opt.url = "bogus://x";
    opt.explicit_url = false;
    std::string said = capture_stderr([&] {
      auto sink = make_lcm_sink(opt);
      for (int ep = 1; ep <= 5; ++ep) sink->episode(sample_record(ep));
    });
    INFO(said);
    CHECK(count(said, "superl: warning:") == 1);
    CHECK(count(said, "\n") == 1);
  }
  SECTION("publishing fails: udpm without a port (port 0)") {
    // lcm 1.3.1 starts on it but every send fails; without a multicast route it does not start.
    // Either way: one warning, then silence
    LcmOptions opt;
    opt.url = "udpm://239.255.76.67";
    opt.explicit_url = false;
    std::string said = capture_stderr([&] {
      auto sink = make_lcm_sink(opt);
      sink->begin(sample_run());
      for (int ep = 1; ep <= 20; ++ep) sink->episode(sample_record(ep));
      sink->genetic(sample_genetic_record());
      sink->learner(20, 1, sample_stats());
    });
    INFO(said);
    CHECK(count(said, "superl: warning:") == 1);
    CHECK(count(said, "\n") == 1);
  }
}

namespace {
std::vector<std::vector<std::string>> csv_rows(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::vector<std::string> cols;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cols.push_back(c);
    rows.push_back(cols);
  }
  return rows;
}
}  // namespace

TEST_CASE("a training run over memq publishes one episode message per episodes.csv row",
          "[lcm][train]") {
  const test::TempRoot tmp;
  const std::string root = tmp.path;
  lcm::LCM lcm("memq://");
  REQUIRE(lcm.good());
  Collector c;
  lcm.subscribeFunction("SUPERL_EPISODE", &Collector::on_episode, &c);
  lcm.subscribeFunction("SUPERL_GENETIC", &Collector::on_genetic, &c);
  auto sink = make_lcm_sink(lcm, "");

  TrainOptions opt;
  LoadedTask lt = load_task("aquatic");
  opt.config.apply_algo_defaults(algo_spec("gppo"), lt.task->info());
  Config cfg;
  opt.config.bind(cfg);
  for (const char* kv : {"run.seed=3", "run.episodes=8", "genetic.every=4", "genetic.population=2",
                         "genetic.eval_episodes=2", "ppo.horizon=64", "ppo.minibatch=32"})
    cfg.set(kv);
  opt.config_text = cfg.to_toml();
  opt.out = root;
  opt.threads = 1;
  opt.quiet = true;
  opt.sinks.push_back(sink.get());
  TrainResult r = train(opt);
  drain(lcm);

  auto rows = csv_rows(r.folder + "/episodes.csv");
  REQUIRE(rows.size() == 8);
  REQUIRE(c.episodes.size() == rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    const episode_t& m = c.episodes[i];
    // columns: episode,env_steps,steps,reward,dense_reward,success,reason,success_rate,...
    CHECK(m.episode == std::stoi(rows[i][0]));
    CHECK(m.env_steps == std::stol(rows[i][1]));
    CHECK(m.reward == Approx(std::stod(rows[i][3])).margin(1e-6));  // the CSV keeps 6 decimals
    CHECK(static_cast<int>(m.success) == std::stoi(rows[i][5]));
    CHECK(m.reason == rows[i][6]);
    CHECK(m.success_rate == Approx(std::stod(rows[i][7])).margin(1e-4));
    CHECK(m.run_id == r.folder.substr(r.folder.find_last_of('/') + 1));
  }
  REQUIRE(c.genetics.size() == 2);  // evaluations after episodes 4 and 8
  // SUPERL_GENETIC carries genetic.csv's columns by name, with the same values
  const auto genetic = csv_rows(r.folder + "/genetic.csv");
  std::vector<std::string> header;
  {
    std::stringstream ss(test::lines_of(r.folder + "/genetic.csv").at(0));
    for (std::string c; std::getline(ss, c, ',');) header.push_back(c);
  }
  REQUIRE(genetic.size() == 2);
  for (size_t i = 0; i < 2; ++i) {
    const genetic_t& m = c.genetics[i];
    CHECK(m.strategy == "supe_rl");
    CHECK(m.episode == std::stoi(genetic[i][0]));
    REQUIRE(m.n_values + 1 == static_cast<int>(header.size()));
    for (int v = 0; v < m.n_values; ++v) {
      INFO("column " << header[v + 1]);
      CHECK(m.names[v] == header[v + 1]);
      CHECK(m.values[v] == Approx(std::stod(genetic[i][v + 1])).margin(1e-3));
    }
  }
}
