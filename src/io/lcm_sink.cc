#include "io/lcm_sink.h"

#include <arpa/inet.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <lcm/lcm-cpp.hpp>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/log.h"
// lcm-gen 1.3.1's decode() reads its fingerprint through an out-parameter that gcc -O3 takes
// for maybe-uninitialized (it is set whenever decode goes on)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include "superl/episode_t.hpp"
#include "superl/genetic_t.hpp"
#include "superl/learner_t.hpp"
#pragma GCC diagnostic pop

namespace superl {

const char* const kLcmEpisodeChannel = "SUPERL_EPISODE";
const char* const kLcmGeneticChannel = "SUPERL_GENETIC";
const char* const kLcmLearnerChannel = "SUPERL_LEARNER";

namespace {

// LCM's own default when neither a URL nor $LCM_DEFAULT_URL is given
const char* const kLcmBuiltinUrl = "udpm://239.255.76.67:7667?ttl=0";
// LCM_MAX_CHANNEL_NAME_LENGTH of lcm 1.3.1
const int kMaxChannelLength = 63;

// ---- URLs ----------------------------------------------------------------------------------

// provider://network?key=value&key=value, split the way lcm_parse_url splits it
struct LcmUrl {
  std::string provider, network;
  std::vector<std::pair<std::string, std::string>> options;
};

bool parse_url(const std::string& url, LcmUrl* out) {
  const size_t sep = url.find("://");
  if (sep == std::string::npos || sep == 0) return false;
  out->provider = url.substr(0, sep);
  std::string rest = url.substr(sep + 3);
  const size_t q = rest.find('?');
  out->network = rest.substr(0, q);
  if (q == std::string::npos) return true;
  std::string opts = rest.substr(q + 1);
  size_t start = 0;
  while (start <= opts.size()) {
    size_t end = opts.find_first_of(",&", start);
    if (end == std::string::npos) end = opts.size();
    std::string kv = opts.substr(start, end - start);
    if (!kv.empty()) {
      const size_t eq = kv.find('=');
      out->options.push_back(eq == std::string::npos
                                 ? std::make_pair(kv, std::string())
                                 : std::make_pair(kv.substr(0, eq), kv.substr(eq + 1)));
    }
    start = end + 1;
  }
  return true;
}

bool parse_int(const std::string& s, long lo, long hi, long* value) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (errno != 0 || *end != '\0' || v < lo || v > hi) return false;
  *value = v;
  return true;
}

// "ADDR:PORT" of udpm/mpudpm: a dotted-quad IPv4 multicast address and a port in 1..65535
// (lcm 1.3.1 takes a missing port as port 0, which then fails every publish)
void check_multicast_target(const std::string& url, const std::string& network) {
  if (network.empty()) return;  // LCM's default group and port
  const size_t colon = network.find(':');
  const std::string addr = network.substr(0, colon);
  in_addr a{};
  if (inet_pton(AF_INET, addr.c_str(), &a) != 1)
    throw UsageError("--lcm " + url + ": \"" + addr +
                     "\" is not an IPv4 address (expected e.g. udpm://239.255.76.67:7667)");
  const uint32_t host = ntohl(a.s_addr);
  if ((host >> 28) != 0xE)
    throw UsageError("--lcm " + url + ": " + addr +
                     " is not a multicast address (224.0.0.0 to 239.255.255.255)");
  long port = 0;
  if (colon == std::string::npos)
    throw UsageError("--lcm " + url + ": missing port (expected " + addr + ":7667)");
  if (!parse_int(network.substr(colon + 1), 1, 65535, &port))
    throw UsageError("--lcm " + url + ": bad port \"" + network.substr(colon + 1) +
                     "\" (expected 1 to 65535)");
}

void check_options(const std::string& url, const LcmUrl& u,
                   const std::vector<std::pair<const char*, std::pair<long, long>>>& numeric,
                   const std::vector<const char*>& other) {
  for (const auto& [key, value] : u.options) {
    bool known = false;
    for (const auto& [name, range] : numeric) {
      if (key != name) continue;
      known = true;
      long v = 0;
      if (!parse_int(value, range.first, range.second, &v))
        throw UsageError("--lcm " + url + ": bad value \"" + value + "\" for " + key +
                         " (expected an integer in " + std::to_string(range.first) + ".." +
                         std::to_string(range.second) + ")");
    }
    for (const char* name : other) known |= key == name;
    if (!known) {
      std::string names;
      for (const auto& n : numeric) names += std::string(names.empty() ? "" : ", ") + n.first;
      for (const char* n : other) names += std::string(names.empty() ? "" : ", ") + n;
      throw UsageError("--lcm " + url + ": unknown option \"" + key + "\" for " + u.provider +
                       ":// (known: " + (names.empty() ? "none" : names) + ")");
    }
  }
}

// ---- stderr capture ------------------------------------------------------------------------

// lcm_create reports its failures on stderr, some of them a dozen lines of advice; we run it with
// fd 2 sent to a temporary file and fold what it said into one warning. Called once, before
// training starts its threads.
template <class F>
std::string with_stderr_captured(F&& f) {
  std::FILE* tmp = std::tmpfile();
  std::fflush(stderr);
  const int saved = tmp ? dup(2) : -1;
  if (saved < 0 || dup2(fileno(tmp), 2) < 0) {
    if (saved >= 0) close(saved);
    if (tmp) std::fclose(tmp);
    f();
    return "";
  }
  f();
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

// the first `max_lines` non-empty lines of `text`, joined with "; "
std::string first_lines(const std::string& text, int max_lines) {
  std::string out;
  size_t start = 0;
  int nlines = 0;
  while (start < text.size() && nlines < max_lines) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    while (!line.empty() && (line.back() == ' ' || line.back() == '\r')) line.pop_back();
    if (!line.empty()) {
      out += (out.empty() ? "" : "; ") + line;
      ++nlines;
    }
    start = end + 1;
  }
  return out;
}

int64_t now_utime() {
  using namespace std::chrono;
  return duration_cast<microseconds>(system_clock::now().time_since_epoch()).count();
}

// ---- the sink ------------------------------------------------------------------------------

class LcmSink : public MetricsSink {
 public:
  // lcm: owned (may be null: LCM did not start, every message is dropped) or borrowed
  LcmSink(std::unique_ptr<lcm::LCM> owned, lcm::LCM* lcm, std::string url,
          const std::string& prefix)
      : owned_(std::move(owned)),
        lcm_(lcm),
        url_(std::move(url)),
        episode_channel_(prefix + kLcmEpisodeChannel),
        genetic_channel_(prefix + kLcmGeneticChannel),
        learner_channel_(prefix + kLcmLearnerChannel),
        // tcpq reconnects, printing three lines, on every publish after a failure
        stop_after_failure_(url_.rfind("tcpq://", 0) == 0) {}

  void begin(const RunInfo& run) override { run_ = run; }

  void episode(const EpisodeRecord& e) override {
    if (!lcm_) return;
    episode_t m;
    m.utime = now_utime();
    m.run_id = run_.run_id;
    m.task = run_.task;
    m.algo = run_.algo;
    m.seed = run_.seed;
    m.episode = e.episode;
    m.env_steps = e.env_steps;
    m.steps = e.steps;
    m.reward = e.reward;
    m.dense_reward = e.dense_reward;
    m.success = e.success;
    m.reason = e.reason;
    m.success_rate = e.success_rate;
    m.exploration = e.exploration;
    m.wall_s = e.wall_s;
    m.steps_per_s = e.steps_per_s;
    publish(episode_channel_, m);
  }

  void genetic(const GeneticRecord& g) override {
    if (!lcm_) return;
    const GenerationReport& r = g.report;
    genetic_t m;
    m.utime = now_utime();
    m.run_id = run_.run_id;
    m.strategy = g.strategy;
    m.episode = g.episode;
    m.generation = g.generation;
    m.n_members = static_cast<int32_t>(r.members.size());
    m.member_fitness.resize(r.members.size());
    m.member_reward.resize(r.members.size());
    m.member_dense_reward.resize(r.members.size());
    // fitness as the task scores it: whole for targets reached, any value for a return
    m.best_fitness = r.members.empty() ? 0.0 : r.members[0].fitness;
    for (size_t i = 0; i < r.members.size(); ++i) {
      m.member_fitness[i] = r.members[i].fitness;
      m.member_reward[i] = r.members[i].reward;
      m.member_dense_reward[i] = r.members[i].dense_reward;
      m.best_fitness = std::max(m.best_fitness, m.member_fitness[i]);
    }
    m.updated = r.updated;
    m.cumulative_updates = g.cumulative_updates;
    m.evaluations = g.evaluations;
    m.eval_wall_s = r.wall_seconds;
    m.n_values = static_cast<int32_t>(r.row.size());
    for (const MetricValue& v : r.row) {
      m.names.push_back(v.name);
      m.values.push_back(v.value);
    }
    publish(genetic_channel_, m);
  }

  void learner(int episode, long updates, const LearnerStats& s) override {
    if (!lcm_) return;
    learner_t m;
    m.utime = now_utime();
    m.run_id = run_.run_id;
    m.episode = episode;
    m.updates = updates;
    m.n_values = static_cast<int32_t>(s.values.size());
    m.names.reserve(s.values.size());
    m.values.reserve(s.values.size());
    for (const auto& [name, value] : s.values) {
      m.names.push_back(name);
      m.values.push_back(value);
    }
    // the fixed fields: 0 unless the learner reports them
    struct Field {
      const char* name;
      double* value;
      int8_t* group;
    };
    m.has_ppo = m.has_rainbow = 0;
    const Field fields[] = {
        {"losses/policy_loss", &m.policy_loss, &m.has_ppo},
        {"losses/value_loss", &m.value_loss, &m.has_ppo},
        {"losses/entropy", &m.entropy, &m.has_ppo},
        {"losses/approx_kl", &m.approx_kl, &m.has_ppo},
        {"losses/clip_fraction", &m.clip_fraction, &m.has_ppo},
        {"losses/td_loss", &m.td_loss, &m.has_rainbow},
        {"charts/mean_q", &m.mean_q, &m.has_rainbow},
        {"charts/beta", &m.beta, &m.has_rainbow},
        {"charts/epsilon", &m.epsilon, &m.has_rainbow},
    };
    for (const Field& f : fields) {
      *f.value = 0.0;
      for (const auto& [name, value] : s.values) {
        if (name != f.name) continue;
        *f.value = value;
        *f.group = 1;
      }
    }
    publish(learner_channel_, m);
  }

 private:
  template <class Message>
  void publish(const std::string& channel, const Message& m) {
    if (!lcm_ || stopped_) return;
    if (lcm_->publish(channel, &m) == 0) return;
    // one warning per run; later failures stay quiet (a udpm send that fails is silent, and
    // the stream resumes by itself when the route comes back)
    if (!warned_) {
      warned_ = true;
      warn("LCM: cannot publish on " + url_ + " (channel " + channel +
           "); training goes on, live metrics may be missing");
    }
    if (stop_after_failure_) stopped_ = true;
  }

  std::unique_ptr<lcm::LCM> owned_;
  lcm::LCM* lcm_ = nullptr;
  std::string url_;
  std::string episode_channel_, genetic_channel_, learner_channel_;
  bool stop_after_failure_ = false;
  bool warned_ = false, stopped_ = false;
  RunInfo run_;
};

}  // namespace

void validate_lcm_url(const std::string& url) {
  if (url.empty()) return;  // LCM's default
  LcmUrl u;
  if (!parse_url(url, &u))
    throw UsageError("--lcm " + url +
                     ": not an LCM URL (expected provider://target?options, e.g. "
                     "udpm://239.255.76.67:7667?ttl=0, file:///tmp/run.lcmlog?mode=w or memq://)");
  if (u.provider == "udpm") {
    check_multicast_target(url, u.network);
    check_options(url, u, {{"ttl", {0, 255}}, {"recv_buf_size", {0, 1L << 30}}},
                  {"transmit_only"});
  } else if (u.provider == "mpudpm") {
    check_multicast_target(url, u.network);
    check_options(url, u,
                  {{"ttl", {0, 255}}, {"recv_buf_size", {0, 1L << 30}}, {"nports", {1, 65535}}},
                  {});
  } else if (u.provider == "file") {
    if (u.network.empty())
      throw UsageError("--lcm " + url + ": missing file name (expected file:///path/run.lcmlog?mode=w)");
    std::string mode = "r";
    for (const auto& [key, value] : u.options)
      if (key == "mode") mode = value;
    check_options(url, u, {}, {"mode", "speed", "start_timestamp"});
    if (mode != "w" && mode != "a")
      throw UsageError("--lcm " + url + ": a log for writing needs mode=w or mode=a (got mode=" +
                       mode + "), e.g. file://" + u.network + "?mode=w");
  } else if (u.provider == "memq") {
    check_options(url, u, {}, {});
  } else if (u.provider == "tcpq") {
    const size_t colon = u.network.rfind(':');
    long port = 0;
    if (colon == std::string::npos || colon == 0 ||
        !parse_int(u.network.substr(colon + 1), 1, 65535, &port))
      throw UsageError("--lcm " + url + ": expected tcpq://HOST:PORT");
    check_options(url, u, {}, {});
  } else {
    throw UsageError("--lcm " + url + ": unknown LCM provider \"" + u.provider +
                     "\" (known: udpm, mpudpm, file, memq, tcpq)");
  }
}

void validate_lcm_channel_prefix(const std::string& prefix) {
  const int longest = static_cast<int>(std::string(kLcmEpisodeChannel).size());
  const int room = kMaxChannelLength - longest;
  if (static_cast<int>(prefix.size()) > room)
    throw UsageError("--lcm-channel-prefix \"" + prefix + "\": too long (" +
                     std::to_string(prefix.size()) + " characters; LCM channel names have at most " +
                     std::to_string(kMaxChannelLength) + ", so the prefix at most " +
                     std::to_string(room) + ")");
  for (char c : prefix)
    if (static_cast<unsigned char>(c) <= ' ' || c == 0x7f)
      throw UsageError("--lcm-channel-prefix \"" + prefix +
                       "\": no spaces or control characters in LCM channel names");
}

std::unique_ptr<MetricsSink> make_lcm_sink(const LcmOptions& options) {
  if (options.explicit_url) validate_lcm_url(options.url);
  validate_lcm_channel_prefix(options.channel_prefix);
  std::string url = options.url;
  if (url.empty()) {
    const char* env = std::getenv("LCM_DEFAULT_URL");
    url = env && *env ? env : kLcmBuiltinUrl;
  }
  std::unique_ptr<lcm::LCM> lcm;
  const std::string said = with_stderr_captured([&] { lcm = std::make_unique<lcm::LCM>(url); });
  if (!lcm->good()) {
    std::string why = first_lines(said, 1);
    std::string hint;
    if (said.find("multicast route") != std::string::npos)
      hint = "; to stream on this machine only: sudo ip route add 224.0.0.0/4 dev lo";
    warn("LCM cannot start on " + url + (why.empty() ? "" : " (" + why + ")") +
         "; training goes on without live metrics (--no-lcm: do not try)" + hint);
    return std::make_unique<LcmSink>(nullptr, nullptr, url, options.channel_prefix);
  }
  // LCM started but had something to say (e.g. an option it ignored): pass it on
  if (!said.empty()) std::fputs(said.c_str(), stderr);
  lcm::LCM* raw = lcm.get();
  return std::make_unique<LcmSink>(std::move(lcm), raw, url, options.channel_prefix);
}

std::unique_ptr<MetricsSink> make_lcm_sink(lcm::LCM& lcm, const std::string& channel_prefix) {
  validate_lcm_channel_prefix(channel_prefix);
  return std::make_unique<LcmSink>(nullptr, &lcm, "(shared LCM instance)", channel_prefix);
}

}  // namespace superl
