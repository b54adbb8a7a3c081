#include "run/trainer.h"

#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <deque>
#include <sstream>

#include "core/build_info.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "core/serial.h"
#include "core/timer.h"
#include "run/csv_sink.h"
#include "run/checkpoint.h"

namespace superl {

namespace {

constexpr int kWindow = 100;  // episodes of the success rate (the paper's curves)

// success rate over the last `window` episodes, as a sum plus a count
class SuccessWindow {
 public:
  explicit SuccessWindow(int window) : window_(window) {}
  void push(bool s) {
    q_.push_back(s);
    sum_ += s;
    if (static_cast<int>(q_.size()) > window_) {
      sum_ -= q_.front();
      q_.pop_front();
    }
  }
  double rate() const { return q_.empty() ? 0.0 : static_cast<double>(sum_) / q_.size(); }
  int size() const { return static_cast<int>(q_.size()); }
  void save(Writer& w) const {
    std::vector<uint8_t> v(q_.begin(), q_.end());  // oldest first
    w.i32(window_);
    w.u64(v.size());
    for (uint8_t b : v) w.u8(b);
  }
  void load(Reader& r) {
    if (r.i32("success window length") != window_) r.fail("success window of another length");
    const uint64_t n = r.u64("success window size");
    if (n > static_cast<uint64_t>(window_)) r.fail("success window holds too many episodes");
    q_.clear();
    sum_ = 0;
    for (uint64_t i = 0; i < n; ++i) push(r.flag("success window"));
  }

 private:
  int window_;
  std::deque<bool> q_;
  int sum_ = 0;
};

// everything of the training loop that decides what comes next; with the task's and the
// learner's state it is the "TRAN" section of a checkpoint
struct RunState {
  int episode = 0;               // training episodes done
  long env_steps = 0;
  int diverged = 0;
  double best_full_window = 0.0; // best success rate over full windows
  int episode_at_threshold = -1;
  SuccessWindow window{kWindow};
  Rng action_rng;                // one exploration stream for the whole run
  // the genetic layer's counters; the evaluator itself keeps nothing between generations
  // (every evaluation episode restarts its task and is keyed by generation, member, episode)
  int generation = 0, evaluations = 0, genetic_updates = 0;
  // rows of episodes.csv and genetic.csv written (one per episode, one per evaluation)
  long episode_rows = 0, genetic_rows = 0;
};

// "key = value" lines of run_config_values() by key
std::vector<std::pair<std::string, std::string>> value_lines(const std::string& text) {
  std::vector<std::pair<std::string, std::string>> out;
  size_t at = 0;
  while (at < text.size()) {
    size_t end = text.find('\n', at);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(at, end - at);
    const size_t eq = line.find(" = ");
    if (eq != std::string::npos) out.push_back({line.substr(0, eq), line.substr(eq + 3)});
    at = end + 1;
  }
  return out;
}

// how the config values a checkpoint was written with (`then`) differ from the config's now,
// "" when the run may go on: every key of then has the same value now. A key only now is one
// this superl added since; the run's config.toml did not have it, so it holds the default,
// and a new key's default keeps the old behaviour (when it does not, the numerics version
// says so). A key only then is one this superl no longer reads: the run cannot go on.
std::string config_change(const std::string& then, const std::string& now) {
  const auto before = value_lines(then), after = value_lines(now);
  std::string out;
  int shown = 0, differing = 0;
  for (const auto& [key, value] : before) {
    auto it = std::find_if(after.begin(), after.end(), [&](const auto& kv) { return kv.first == key; });
    std::string what;
    if (it == after.end()) what = key + " = " + value + " is no longer a key of this superl";
    else if (it->second != value) what = key + " was " + value + ", now " + it->second;
    if (what.empty()) continue;
    ++differing;
    if (shown++ < 3) out += (out.empty() ? "" : "; ") + what;
  }
  if (differing > shown) out += "; " + std::to_string(differing - shown) + " more";
  return out;
}

// format 2's fingerprint: FNV-1a 64 of the config.toml text with the [run] table's episodes
// set to 0, as the superl of that format wrote config.toml (so a run folder of that version
// whose config.toml is unchanged gives the stored value)
uint64_t legacy_fingerprint(const std::string& toml) {
  std::string text = toml;
  const size_t run = text.find("[run]\n");
  const size_t key = run == std::string::npos ? run : text.find("\nepisodes = ", run);
  if (key != std::string::npos) {
    const size_t begin = key + 12, end = text.find('\n', begin);
    text.replace(begin, end - begin, "0");
  }
  return fnv1a64(text.data(), text.size());
}

// "TRAN": trainer ("TRNR"), the population strategy's counters and state ("GENE"), task
// ("TASK"), learner ("LRNR")
// the trainer section, format 3: task, algo, seed, the numerics version and the config values
// (run_config_values) the run depends on, then the counters. Format 2 had a u64 hash of the
// config.toml text (comments and all) where the numerics version and the values now are.
std::string encode_state(const RunSettings& rs, const std::string& values, const RunState& st,
                         const PopulationStrategy* strategy, const Task& task,
                         const Learner& learner) {
  Writer w;
  w.begin("TRNR");
  w.str(rs.task);
  w.str(rs.algo);
  w.i32(rs.seed);
  w.u32(kNumericsVersion);
  w.str(values);
  w.i64(st.episode);
  w.i64(st.env_steps);
  w.i32(st.diverged);
  w.f64(st.best_full_window);
  w.i32(st.episode_at_threshold);
  st.window.save(w);
  w.rng(st.action_rng);
  w.i64(st.episode_rows);
  w.i64(st.genetic_rows);
  w.end();
  w.begin("GENE");
  w.i32(st.generation);
  w.i32(st.evaluations);
  w.i32(st.genetic_updates);
  if (strategy) strategy->save_state(w);
  w.end();
  w.begin("TASK");
  task.save_state(w);
  w.end();
  w.begin("LRNR");
  learner.save_state(w);
  w.end();
  return w.take();
}

// what a resumed run checks of the config it continues with (see encode_state)
struct ResumeCheck {
  uint32_t format = 0;        // the checkpoint's format version
  std::string values;         // run_config_values() of the config now
  std::string legacy_toml;    // format 2: the run folder's config.toml as it is on disk
};

void decode_state(const std::string& bytes, const std::string& path, const RunSettings& rs,
                  const ResumeCheck& check, int64_t header_episode, RunState& st,
                  PopulationStrategy* strategy, Task& task, Learner& learner) {
  Reader all(bytes, "checkpoint " + path);
  Reader r = all.section("TRNR", "trainer");
  const std::string task_name = r.str("task"), algo = r.str("algo");
  const int seed = r.i32("seed");
  if (task_name != rs.task || algo != rs.algo || seed != rs.seed)
    r.fail("written by a " + task_name + "/" + algo + " run with seed " + std::to_string(seed) +
           ", not this " + rs.task + "/" + rs.algo + " run with seed " + std::to_string(rs.seed));
  if (check.format >= 3) {
    const uint32_t numerics = r.u32("numerics version");
    if (numerics != kNumericsVersion)
      r.fail("written by a superl whose numbers are version " + std::to_string(numerics) +
             "; this superl computes version " + std::to_string(kNumericsVersion) +
             " (CHANGES.md says what changed), so the run cannot go on exactly: finish it with "
             "the superl that started it, or start a new run");
    const std::string then = r.str("config values", size_t(1) << 20);
    const std::string why = config_change(then, check.values);
    if (!why.empty())
      r.fail("the run's config differs from the one this checkpoint was written with (" + why +
             "); a run continues only with the config it started with");
  } else if (r.u64("config fingerprint") != legacy_fingerprint(check.legacy_toml)) {
    r.fail("the run's config.toml has changed since this checkpoint was written (hyper-"
           "parameters differ); a run continues only with the config it started with");
  }
  st.episode = static_cast<int>(r.i64("episode"));
  if (st.episode != header_episode || st.episode < 0)
    r.fail("episode " + std::to_string(st.episode) + " differs from the header's " +
           std::to_string(header_episode));
  st.env_steps = static_cast<long>(r.i64("env steps"));
  st.diverged = r.i32("diverged episodes");
  st.best_full_window = r.f64("best success rate");
  st.episode_at_threshold = r.i32("episode at threshold");
  st.window.load(r);
  r.rng(st.action_rng, "action stream");
  st.episode_rows = static_cast<long>(r.i64("episodes.csv rows"));
  st.genetic_rows = static_cast<long>(r.i64("genetic.csv rows"));
  r.finish();
  if (st.env_steps < 0 || st.diverged < 0 || st.episode_rows != st.episode || st.genetic_rows < 0)
    r.fail("inconsistent counters");

  Reader g = all.section("GENE", "genetic layer");
  st.generation = g.i32("generation");
  st.evaluations = g.i32("evaluations");
  st.genetic_updates = g.i32("genetic updates");
  if (strategy) strategy->load_state(g);
  g.finish();
  if (st.generation < 0 || st.evaluations != st.genetic_rows || st.genetic_updates < 0 ||
      st.genetic_updates > st.evaluations)
    g.fail("inconsistent counters");

  Reader t = all.section("TASK", "task");
  task.load_state(t);
  t.finish();
  Reader l = all.section("LRNR", "learner");
  learner.load_state(l);
  l.finish();
  all.finish();
}

std::string timestamp() {
  std::time_t t = std::time(nullptr);
  std::tm tm;
  localtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y%m%d-%H%M%S", &tm);
  return buf;
}

// a fresh folder runs/<task>__<algo>__<seed>__<time>[-k]
std::string make_run_folder(const std::string& out, const RunSettings& r) {
  make_dirs(out);
  const std::string base =
      out + "/" + r.task + "__" + r.algo + "__" + std::to_string(r.seed) + "__" + timestamp();
  std::string folder = base;
  for (int k = 2; path_exists(folder); ++k) folder = base + "-" + std::to_string(k);
  make_dirs(folder);
  make_dirs(folder + "/checkpoints");
  return folder;
}

std::string format_duration(double s) {
  char buf[32];
  if (s < 0 || !std::isfinite(s)) return "?";
  int total = static_cast<int>(s + 0.5);
  if (total >= 3600)
    std::snprintf(buf, sizeof buf, "%dh%02dm", total / 3600, total / 60 % 60);
  else
    std::snprintf(buf, sizeof buf, "%dm%02ds", total / 60, total % 60);
  return buf;
}

// a JSON string literal: quotes, backslashes and control characters escaped
std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

std::string json_summary(const TrainResult& r, const RunSettings& s) {
  std::ostringstream os;
  os.precision(6);
  os << "{\n"
     << "  \"task\": \"" << s.task << "\",\n"
     << "  \"algo\": \"" << s.algo << "\",\n"
     << "  \"seed\": " << s.seed << ",\n"
     << "  \"episodes\": " << r.episodes << ",\n"
     << "  \"final_success_rate\": " << r.final_success_rate << ",\n"
     << "  \"best_success_rate\": " << r.best_success_rate << ",\n"
     << "  \"env_steps\": " << r.env_steps << ",\n"
     << "  \"wall_seconds\": " << r.wall_seconds << ",\n"
     << "  \"env_steps_per_second\": " << (r.wall_seconds > 0 ? r.env_steps / r.wall_seconds : 0)
     << ",\n"
     << "  \"genetic_evaluations\": " << r.evaluations << ",\n"
     << "  \"genetic_updates\": " << r.genetic_updates << ",\n"
     << "  \"diverged_episodes\": " << r.diverged << ",\n"
     << "  \"episode_at_threshold\": " << r.episode_at_threshold << ",\n"
     << "  \"wall_seconds_at_threshold\": " << r.wall_at_threshold << ",\n";
  // what the numbers depend on besides the config: the build and the machine
  const BuildInfo& b = build_info();
  const MachineInfo m = machine_info();
  os << "  \"build\": {\"version\": " << json_string(b.version)
     << ", \"compiler\": " << json_string(b.compiler) << ", \"flags\": " << json_string(b.flags)
     << ", \"isa\": " << json_string(b.isa) << ", \"eigen\": " << json_string(b.eigen)
     << ", \"mujoco\": " << json_string(b.mujoco) << "},\n"
     << "  \"machine\": {\"cpu\": " << json_string(m.cpu)
     << ", \"extensions\": " << json_string(m.extensions) << ", \"cores\": " << m.cores
     << "}\n"
     << "}\n";
  return os.str();
}

std::string config_text(RunConfig cfg) {
  Config c;
  cfg.bind(c);
  return c.to_toml();
}

// the periodic checkpoints of a run folder, by episode, oldest first
std::vector<std::pair<int, std::string>> periodic_checkpoints(const std::string& folder) {
  std::vector<std::pair<int, std::string>> out;
  for (const std::string& name : list_folder(folder + "/checkpoints")) {
    // epNNNNNN.ckpt, six or more digits
    if (name.size() < 13 || name.compare(0, 2, "ep") != 0 ||
        name.compare(name.size() - 5, 5, ".ckpt") != 0)
      continue;
    const std::string digits = name.substr(2, name.size() - 7);
    if (digits.find_first_not_of("0123456789") != std::string::npos || digits.size() > 9) continue;
    out.push_back({std::atoi(digits.c_str()), "checkpoints/" + name});
  }
  std::sort(out.begin(), out.end());
  return out;
}

// the newest checkpoint of a run folder (relative path), or "" when there is none: periodic
// ones by their name, final.ckpt by its header; on a tie final.ckpt
std::string newest_checkpoint(const std::string& folder) {
  std::string best;
  int best_episode = -1;
  for (const auto& [episode, path] : periodic_checkpoints(folder))
    if (episode > best_episode) best_episode = episode, best = path;
  const std::string final_path = folder + "/checkpoints/final.ckpt";
  if (path_exists(final_path)) {
    const CheckpointHeader h = load_checkpoint_header(final_path);
    if (h.episode >= best_episode) best = "checkpoints/final.ckpt";
  }
  return best;
}

// the last column of a CSV row (wall_s)
double last_column(const std::string& row) {
  const size_t comma = row.find_last_of(',');
  return comma == std::string::npos ? 0.0 : std::atof(row.c_str() + comma + 1);
}

}  // namespace

std::string checkpoint_name(int episode) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "checkpoints/ep%06d.ckpt", episode);
  return buf;
}

RunConfig read_run_config(const std::string& folder) {
  if (!is_directory(folder)) throw UsageError("--resume " + folder + ": not a folder");
  if (!path_exists(folder + "/config.toml") || !is_directory(folder + "/checkpoints"))
    throw UsageError("--resume " + folder + ": not a superl run folder (it lacks config.toml or "
                     "checkpoints/)");
  return load_run_config_file(folder + "/config.toml");
}

std::string run_config_values(const RunConfig& config) {
  RunConfig c = config;
  Config bound;
  c.bind(bound);
  return bound.values_text({"run.episodes"});
}

PolicyCheckpoint policy_checkpoint(const RunSettings& s, const Policy& policy) {
  PolicyCheckpoint c;
  c.task = s.task;
  c.algo = s.algo;
  const Mlp* net = policy.network();
  SUPERL_CHECK(net != nullptr, "policy exposes its network");
  c.sizes = net->sizes();
  c.acts = net->activations();
  c.head = policy.output_head();
  c.genome.assign(policy.genome(), policy.genome() + policy.genome_size());
  return c;
}

TrainResult train(const TrainOptions& opt) {
  const bool resuming = !opt.resume.empty();
  // a resumed run takes everything from its folder; --episodes is the new total
  RunConfig cfg = resuming ? read_run_config(opt.resume) : opt.config;
  RunSettings& rs = cfg.run;
  const AlgoSpec& algo = algo_spec(rs.algo);
  LoadedTask loaded = load_task(rs.task, rs.scene);
  Task& task = *loaded.task;
  const TaskInfo& info = task.info();
  const int threads = opt.threads > 0 ? opt.threads : omp_get_num_procs();
  if (opt.checkpoint_every < 0)
    throw UsageError("--checkpoint-every must be >= 0 (got " +
                     std::to_string(opt.checkpoint_every) + ")");
  if (opt.keep_checkpoints < 0)
    throw UsageError("--keep-checkpoints must be >= 0 (got " +
                     std::to_string(opt.keep_checkpoints) + ")");
  // videos: bad options and a missing ffmpeg are reported before any run folder exists
  if (opt.video_every < 0)
    throw UsageError("--video-every must be >= 0 (got " + std::to_string(opt.video_every) + ")");
  if (opt.video_every > 0) {
    SUPERL_CHECK(opt.videos != nullptr, "--video-every without a renderer");
    opt.videos->check(*loaded.scene);
  }

  std::unique_ptr<Learner> learner = make_learner(algo, info, cfg);
  const TaskSpec& spec = task_spec(rs.task);
  std::unique_ptr<PopulationStrategy> strategy;
  if (const StrategySettings* s = cfg.strategy())
    strategy = s->make(spec, loaded.scene, static_cast<uint64_t>(rs.seed), threads);
  const uint64_t seed = static_cast<uint64_t>(rs.seed);
  const std::string config_values = run_config_values(cfg);
  RunState st;
  st.action_rng = Rng(seed, Stream::kAction);
  task.restart();

  TrainResult result;
  double wall_offset = 0.0;  // wall seconds of the sessions before this one (resume)
  bool upgrade_checkpoint = false;
  if (resuming) {
    // everything is read and checked before the folder is touched
    const std::string& folder = opt.resume;
    const std::string rel = newest_checkpoint(folder);
    if (rel.empty())
      throw UsageError("--resume " + folder + ": no checkpoint in " + folder +
                       "/checkpoints to continue from (the run stopped before its first one)");
    const std::string path = folder + "/" + rel;
    TrainingCheckpoint ck = load_training_checkpoint(path);
    if (ck.policy.task != rs.task || ck.policy.algo != rs.algo)
      throw Error("checkpoint " + path + " is " + ck.policy.task + "/" + ck.policy.algo +
                  " but the run's config.toml says " + rs.task + "/" + rs.algo);
    const auto policy = learner->make_policy();
    const Mlp* net = policy->network();
    if (ck.policy.sizes != net->sizes() || ck.policy.acts != net->activations())
      throw Error("checkpoint " + path + ": network " + Mlp(ck.policy.sizes, ck.policy.acts).describe() +
                  " does not match task " + rs.task + " with algo " + rs.algo + " (" +
                  net->describe() + ")");
    ResumeCheck check;
    check.format = ck.version;
    check.values = config_values;
    if (ck.version < 3) check.legacy_toml = read_file(folder + "/config.toml", size_t(4) << 20);
    decode_state(ck.state, path, rs, check, ck.episode, st, strategy.get(), task, *learner);
    // config.toml is rewritten below in this version's form, which a format-2 checkpoint's
    // hash no longer matches: that checkpoint is written again in format 3 (the same state)
    upgrade_checkpoint = ck.version < 3;
    if (rs.episodes <= 0) rs.episodes = spec.default_episodes;
    const int target = opt.episodes > 0 ? opt.episodes : rs.episodes;
    if (target < st.episode)
      throw UsageError("--episodes " + std::to_string(target) + " is fewer than the " +
                       std::to_string(st.episode) + " episodes " + folder + " has trained");
    if (target == st.episode)
      throw UsageError("--resume " + folder + ": the run has finished its " +
                       std::to_string(st.episode) + " episodes; give --episodes N with N > " +
                       std::to_string(st.episode) + " to train it further");
    rs.episodes = target;
    const CsvPrefix episodes_csv =
        read_csv_prefix(folder + "/episodes.csv", CsvSink::episodes_header(), st.episode_rows);
    CsvPrefix genetic_csv;
    if (algo.genetic())
      genetic_csv =
          read_csv_prefix(folder + "/genetic.csv", CsvSink::genetic_header(), st.genetic_rows);

    // now the folder: CSVs back to the checkpoint, stale temporaries out, the new target in
    truncate_file(folder + "/episodes.csv", episodes_csv.bytes);
    if (algo.genetic()) truncate_file(folder + "/genetic.csv", genetic_csv.bytes);
    for (const std::string& name : list_folder(folder + "/checkpoints"))
      if (name.find(".tmp.") != std::string::npos) remove_file(folder + "/checkpoints/" + name);
    write_file_atomic(folder + "/config.toml", config_text(cfg));
    if (!episodes_csv.rows.empty()) wall_offset = last_column(episodes_csv.rows.back());
    if (st.episode_at_threshold > 0)
      result.wall_at_threshold = last_column(episodes_csv.rows[st.episode_at_threshold - 1]);
    result.folder = folder;
    result.checkpoint = rel;
    result.start_episode = st.episode;
    std::printf("run: %s (resumed at episode %d from %s)\n", folder.c_str(), st.episode,
                rel.c_str());
  } else {
    if (rs.episodes <= 0) rs.episodes = spec.default_episodes;
    // the run folder first, so the user knows where to look
    result.folder = make_run_folder(opt.out, rs);
    std::printf("run: %s\n", result.folder.c_str());
    write_file_atomic(result.folder + "/config.toml",
                      opt.config_text.empty() ? config_text(cfg) : opt.config_text);
  }
  std::fflush(stdout);
  const int episodes = rs.episodes;
  const std::string& folder = result.folder;

  CsvSink csv(folder, algo.genetic(), resuming);
  std::vector<MetricsSink*> sinks = {&csv};
  for (MetricsSink* s : opt.sinks) sinks.push_back(s);
  RunInfo run_info;
  run_info.folder = folder;
  run_info.run_id = folder.substr(folder.find_last_of('/') + 1);
  run_info.task = rs.task;
  run_info.algo = rs.algo;
  run_info.seed = rs.seed;
  run_info.episodes = episodes;
  for (MetricsSink* s : sinks) s->begin(run_info);

  // a full-state checkpoint of the run as it is now: rows on disk first, then the file, so a
  // checkpoint never counts rows that could be lost
  auto write_checkpoint = [&](const std::string& rel) {
    csv.sync();
    TrainingCheckpoint ck;
    ck.policy = policy_checkpoint(rs, *learner->make_policy());
    ck.episode = st.episode;
    ck.state = encode_state(rs, config_values, st, strategy.get(), task, *learner);
    try {
      save_checkpoint(folder + "/" + rel, ck);
    } catch (const Error& e) {
      std::string msg = e.what();
      if (!result.checkpoint.empty())
        msg += "; the previous checkpoint " + result.checkpoint + " is intact: fix the cause, "
               "then continue with superl train --resume " + folder;
      throw Error(msg);
    }
    result.checkpoint = rel;
  };
  auto prune_checkpoints = [&]() {
    if (opt.keep_checkpoints <= 0) return;
    auto all = periodic_checkpoints(folder);
    for (size_t i = 0; i + opt.keep_checkpoints < all.size(); ++i)
      remove_file(folder + "/" + all[i].second);
  };
  if (upgrade_checkpoint) write_checkpoint(result.checkpoint);

  RolloutScratch scratch(info);
  const double threshold = spec.success_threshold;
  const bool tty = isatty(STDERR_FILENO);
  Timer wall;
  double last_progress = -1e9;
  double reward_sum_since = 0.0;
  int episodes_since = 0;

  while (st.episode < episodes) {
    const int episode = ++st.episode;
    // Algorithm 1, lines 3-9: one training episode
    Rng episode_rng(seed, Stream::kEpisode, static_cast<uint64_t>(episode));
    task.reset(episode_rng);
    const EpisodeStats played = run_episode(
        task, scratch,
        [&](const float* obs, int* index, float* values) {
          learner->act(obs, st.action_rng, index, values);
        },
        [&](const Transition& t, const StepResult&) { learner->observe(t); });
    EpisodeRecord rec;
    rec.episode = episode;
    rec.steps = played.steps;
    rec.reward = played.reward;
    rec.dense_reward = played.dense_reward;
    const Terminal reason = played.terminal;
    rec.success = reason == Terminal::kSuccess;
    st.window.push(rec.success);
    learner->end_episode(rec.success, st.window.rate());
    st.env_steps += rec.steps;
    st.diverged += reason == Terminal::kDiverged;
    rec.env_steps = st.env_steps;
    rec.reason = terminal_name(reason);
    rec.success_rate = st.window.rate();
    rec.exploration = learner->exploration();
    rec.wall_s = wall_offset + wall.seconds();
    rec.steps_per_s = rec.wall_s > 0 ? st.env_steps / rec.wall_s : 0.0;
    for (MetricsSink* s : sinks) s->episode(rec);
    ++st.episode_rows;
    // "best" only counts full windows, so a lucky first episode is not a 100% rate (the last
    // episode's rate joins it in the summary)
    if (st.window.size() >= kWindow)
      st.best_full_window = std::max(st.best_full_window, st.window.rate());
    if (st.episode_at_threshold < 0 && st.window.size() >= kWindow &&
        st.window.rate() >= threshold) {
      st.episode_at_threshold = episode;
      result.wall_at_threshold = rec.wall_s;
    }
    reward_sum_since += rec.reward;
    ++episodes_since;

    // Algorithm 1, lines 10-17: the periodical genetic evaluation
    if (strategy && strategy->due(episode)) {
      GeneticRecord g;
      g.outcome = strategy->generation(*learner, st.window.rate(), st.generation++);
      st.evaluations += 1;
      st.genetic_updates += g.outcome.updated ? 1 : 0;
      g.episode = episode;
      g.evaluations = st.evaluations;
      g.cumulative_updates = st.genetic_updates;
      for (MetricsSink* s : sinks) s->genetic(g);
      ++st.genetic_rows;
    }
    if (episode % 10 == 0 || episode == episodes)
      for (MetricsSink* s : sinks) s->learner(episode, learner->updates(), learner->stats());

    // a video of the agent as it is now: a greedy copy on its own task and episode seed
    // (io/video.h), so training goes on exactly as without videos
    if (opt.video_every > 0 && episode % opt.video_every == 0) {
      const std::string path = folder + "/videos/episode_" + std::to_string(episode) + ".mp4";
      try {
        make_dirs(folder + "/videos");
        auto policy = learner->make_policy();
        opt.videos->render(spec, loaded.scene, *policy, seed, path, rs.algo);
      } catch (const UsageError&) {
        throw;
      } catch (const Error& e) {
        warn(std::string("no video ") + path + ": " + e.what());
      }
    }

    // checkpoints between episodes: periodic ones (the last episode writes final.ckpt), and
    // one when asked to stop
    const bool stop = opt.stop && opt.stop->load() != 0 && episode < episodes;
    const bool periodic = opt.checkpoint_every > 0 && episode % opt.checkpoint_every == 0;
    if (episode < episodes && (periodic || stop)) {
      write_checkpoint(checkpoint_name(episode));
      prune_checkpoints();
    }

    // progress: a live line on a terminal, a plain line every 10 s otherwise
    const double now = wall.seconds();
    if (!opt.quiet && (now - last_progress >= (tty ? 0.25 : 10.0) || episode == episodes)) {
      const double eta = (episodes - episode) * now / (episode - result.start_episode);
      char line[256];
      std::snprintf(line, sizeof line,
                    "episode %d/%d  success %5.1f%%  reward %7.2f  %6.0f steps/s  %s%s  ETA %s",
                    episode, episodes, 100.0 * st.window.rate(),
                    episodes_since ? reward_sum_since / episodes_since : 0.0, rec.steps_per_s,
                    algo.genetic() ? "updates " : "",
                    algo.genetic() ? (std::to_string(st.genetic_updates) + "/" +
                                    std::to_string(st.evaluations))
                                       .c_str()
                                 : "",
                    format_duration(eta).c_str());
      if (tty) std::fprintf(stderr, "\r\033[K%s", line);
      else std::fprintf(stderr, "%s\n", line);
      last_progress = now;
      reward_sum_since = 0.0;
      episodes_since = 0;
    }
    if (stop) {
      result.interrupted = opt.stop->load();
      break;
    }
  }
  if (!opt.quiet && tty) std::fprintf(stderr, "\n");

  result.wall_seconds = wall_offset + wall.seconds();
  result.episodes = st.episode;
  result.env_steps = st.env_steps;
  result.diverged = st.diverged;
  result.evaluations = st.evaluations;
  result.genetic_updates = st.genetic_updates;
  result.final_success_rate = st.window.rate();
  result.best_success_rate = std::max(st.best_full_window, st.window.rate());
  result.episode_at_threshold = st.episode_at_threshold;
  if (result.episode_at_threshold < 0) result.wall_at_threshold = -1.0;
  if (result.interrupted) {
    // a stopped run is not a finished one: no final.ckpt, no summary.json (resume finishes it)
    csv.sync();
    for (MetricsSink* s : sinks) s->end();
    return result;
  }

  write_checkpoint("checkpoints/final.ckpt");
  write_file_atomic(folder + "/summary.json", json_summary(result, rs));
  for (MetricsSink* s : sinks) s->end();
  if (!opt.quiet)
    log_line("done: " + std::to_string(result.episodes) + " episodes, success rate " +
             std::to_string(100.0 * result.final_success_rate).substr(0, 5) + "%, " +
             format_duration(result.wall_seconds) +
             (algo.genetic() ? ", genetic updates " + std::to_string(result.genetic_updates) + "/" +
                                 std::to_string(result.evaluations)
                           : ""));
  return result;
}

EvalResult evaluate_policy(const TaskSpec& spec, std::shared_ptr<const Scene> scene,
                           const Policy& policy, int episodes, uint64_t seed, int threads) {
  PopulationEvaluator ev(spec, scene, threads);
  const std::vector<Member> members = {Member::explicit_genome(
      std::vector<float>(policy.genome(), policy.genome() + policy.genome_size()))};
  // a key no training generation uses: evaluation sets differ from genetic ones
  const EpisodeSet set{seed, 1ull << 40, episodes};
  const MemberResult m = ev.evaluate(policy, {}, members, set, false).members[0];
  EvalResult r;
  r.episodes = episodes;
  r.success_rate = static_cast<double>(m.fitness) / episodes;
  r.mean_reward = m.reward / episodes;
  r.mean_dense_reward = m.dense_reward / episodes;
  r.mean_steps = static_cast<double>(m.steps) / episodes;
  r.mean_sim_seconds = r.mean_steps * ev.info().control_dt;
  r.diverged = m.diverged;
  return r;
}

}  // namespace superl
