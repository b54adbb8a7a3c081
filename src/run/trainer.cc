#include "run/trainer.h"

#include <omp.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <ctime>
#include <deque>
#include <sstream>

#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "core/timer.h"
#include "io/csv_sink.h"
#include "run/checkpoint.h"

namespace superl {

namespace {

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

 private:
  int window_;
  std::deque<bool> q_;
  int sum_ = 0;
};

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
     << "  \"wall_seconds_at_threshold\": " << r.wall_at_threshold << "\n"
     << "}\n";
  return os.str();
}

}  // namespace

PolicyCheckpoint policy_checkpoint(const RunSettings& s, const Policy& policy) {
  PolicyCheckpoint c;
  c.task = s.task;
  c.algo = s.algo;
  const Mlp* net = policy.network();
  SUPERL_CHECK(net != nullptr, "policy exposes its network");
  c.sizes = net->sizes();
  c.acts = net->activations();
  c.genome.assign(policy.genome(), policy.genome() + policy.genome_size());
  return c;
}

TrainResult train(const TrainOptions& opt) {
  const RunConfig& cfg = opt.config;
  const RunSettings& rs = cfg.run;
  const AlgoSpec& algo = algo_spec(rs.algo);
  LoadedTask loaded = load_task(rs.task, rs.scene);
  Task& task = *loaded.task;
  const TaskInfo& info = task.info();
  const int episodes = rs.episodes > 0 ? rs.episodes : default_episodes(rs.task, rs.algo);
  const int threads = opt.threads > 0 ? opt.threads : omp_get_num_procs();
  // videos: bad options and a missing ffmpeg are reported before any run folder exists
  if (opt.video_every < 0)
    throw UsageError("--video-every must be >= 0 (got " + std::to_string(opt.video_every) + ")");
  if (opt.video_every > 0) {
    validate_video_options(opt.video, loaded.scene->model());
    find_ffmpeg();
  }

  // the run folder first, so the user knows where to look
  TrainResult result;
  result.folder = make_run_folder(opt.out, rs);
  std::printf("run: %s\n", result.folder.c_str());
  std::fflush(stdout);
  write_file_atomic(result.folder + "/config.toml", opt.config_text);

  std::unique_ptr<Learner> learner = make_learner(algo, info, cfg);
  std::unique_ptr<GeneticEvaluator> evaluator;
  if (algo.genetic)
    evaluator = std::make_unique<GeneticEvaluator>(task_spec(rs.task), loaded.scene, cfg.genetic,
                                                   static_cast<uint64_t>(rs.seed), threads);

  CsvSink csv(result.folder, algo.genetic);
  std::vector<MetricsSink*> sinks = {&csv};
  for (MetricsSink* s : opt.sinks) sinks.push_back(s);
  RunInfo run_info;
  run_info.folder = result.folder;
  run_info.run_id = result.folder.substr(result.folder.find_last_of('/') + 1);
  run_info.task = rs.task;
  run_info.algo = rs.algo;
  run_info.seed = rs.seed;
  run_info.episodes = episodes;
  for (MetricsSink* s : sinks) s->begin(run_info);

  const uint64_t seed = static_cast<uint64_t>(rs.seed);
  Rng action_rng(seed, Stream::kAction);  // one exploration stream for the whole run
  std::vector<float> obs(info.nobs), next_obs(info.nobs), values(std::max(1, info.nact));
  SuccessWindow window(100);
  const double threshold = info.discrete ? 0.90 : 0.95;  // the paper's levels
  const bool tty = isatty(STDERR_FILENO);
  Timer wall;
  double last_progress = -1e9;
  double reward_sum_since = 0.0;
  int episodes_since = 0;
  int generation = 0;

  task.restart();
  for (int episode = 1; episode <= episodes; ++episode) {
    // Algorithm 1, lines 3-9: one training episode
    Rng episode_rng(seed, Stream::kEpisode, static_cast<uint64_t>(episode));
    task.reset(episode_rng);
    task.observe(obs.data());
    EpisodeRecord rec;
    rec.episode = episode;
    Terminal reason = Terminal::kNone;
    while (reason == Terminal::kNone) {
      int index = 0;
      learner->act(obs.data(), action_rng, &index, values.data());
      StepResult s;
      if (!info.discrete && !all_finite(values.data(), info.nact)) {
        s.terminal = Terminal::kDiverged;  // a NaN action never reaches the physics
      } else {
        s = task.step(info.discrete ? Action::discrete(index) : Action::continuous(values.data()));
      }
      task.observe(next_obs.data());
      if (s.terminal != Terminal::kDiverged) {
        Transition t;
        t.obs = obs.data();
        t.action = index;
        t.values = info.discrete ? nullptr : values.data();
        t.reward = static_cast<float>(s.reward);
        t.next_obs = next_obs.data();
        t.terminal = ends_mdp(s.terminal);
        t.truncated = s.terminal == Terminal::kTimeout;
        learner->observe(t);
      }
      rec.reward += s.reward;
      rec.dense_reward += s.dense_reward;
      ++rec.steps;
      reason = s.terminal;
      std::swap(obs, next_obs);
    }
    rec.success = reason == Terminal::kSuccess;
    window.push(rec.success);
    learner->end_episode(rec.success, window.rate());
    result.env_steps += rec.steps;
    result.diverged += reason == Terminal::kDiverged;
    rec.env_steps = result.env_steps;
    rec.reason = terminal_name(reason);
    rec.success_rate = window.rate();
    rec.exploration = learner->exploration();
    rec.wall_s = wall.seconds();
    rec.steps_per_s = rec.wall_s > 0 ? result.env_steps / rec.wall_s : 0.0;
    for (MetricsSink* s : sinks) s->episode(rec);
    result.episodes = episode;
    result.final_success_rate = window.rate();
    // "best" only counts full windows, so a lucky first episode is not a 100% rate
    if (window.size() >= 100 || episode == episodes)
      result.best_success_rate = std::max(result.best_success_rate, window.rate());
    if (result.episode_at_threshold < 0 && window.size() >= 100 && window.rate() >= threshold) {
      result.episode_at_threshold = episode;
      result.wall_at_threshold = rec.wall_s;
    }
    reward_sum_since += rec.reward;
    ++episodes_since;

    // Algorithm 1, lines 10-17: the periodical genetic evaluation
    if (evaluator && episode % cfg.genetic.every == 0) {
      GeneticRecord g;
      g.outcome = evaluator->run(*learner, window.rate(), generation++);
      result.evaluations += 1;
      result.genetic_updates += g.outcome.updated ? 1 : 0;
      g.episode = episode;
      g.evaluations = result.evaluations;
      g.cumulative_updates = result.genetic_updates;
      for (MetricsSink* s : sinks) s->genetic(g);
    }
    if (episode % 10 == 0 || episode == episodes)
      for (MetricsSink* s : sinks) s->learner(episode, learner->updates(), learner->stats());

    // a video of the agent as it is now: a greedy copy on its own task and episode seed
    // (io/video.h), so training goes on exactly as without videos
    if (opt.video_every > 0 && episode % opt.video_every == 0) {
      const std::string path =
          result.folder + "/videos/episode_" + std::to_string(episode) + ".mp4";
      try {
        make_dirs(result.folder + "/videos");
        auto policy = learner->make_policy();
        render_episodes(task_spec(rs.task), loaded.scene, *policy, 1, seed, path, opt.video,
                        rs.algo);
      } catch (const UsageError&) {
        throw;
      } catch (const Error& e) {
        warn(std::string("no video ") + path + ": " + e.what());
      }
    }

    // progress: a live line on a terminal, a plain line every 10 s otherwise
    const double now = wall.seconds();
    if (!opt.quiet && (now - last_progress >= (tty ? 0.25 : 10.0) || episode == episodes)) {
      const double eta = (episodes - episode) * now / episode;
      char line[256];
      std::snprintf(line, sizeof line,
                    "episode %d/%d  success %5.1f%%  reward %7.2f  %6.0f steps/s  %s%s  ETA %s",
                    episode, episodes, 100.0 * window.rate(),
                    episodes_since ? reward_sum_since / episodes_since : 0.0, rec.steps_per_s,
                    algo.genetic ? "updates " : "",
                    algo.genetic ? (std::to_string(result.genetic_updates) + "/" +
                                    std::to_string(result.evaluations))
                                       .c_str()
                                 : "",
                    format_duration(eta).c_str());
      if (tty) std::fprintf(stderr, "\r\033[K%s", line);
      else std::fprintf(stderr, "%s\n", line);
      last_progress = now;
      reward_sum_since = 0.0;
      episodes_since = 0;
    }
  }
  if (!opt.quiet && tty) std::fprintf(stderr, "\n");
  result.wall_seconds = wall.seconds();

  auto policy = learner->make_policy();
  save_checkpoint(result.folder + "/checkpoints/final.ckpt", policy_checkpoint(rs, *policy));
  write_file_atomic(result.folder + "/summary.json", json_summary(result, rs));
  for (MetricsSink* s : sinks) s->end();
  if (!opt.quiet)
    log_line("done: " + std::to_string(result.episodes) + " episodes, success rate " +
             std::to_string(100.0 * result.final_success_rate).substr(0, 5) + "%, " +
             format_duration(result.wall_seconds) +
             (algo.genetic ? ", genetic updates " + std::to_string(result.genetic_updates) + "/" +
                                 std::to_string(result.evaluations)
                           : ""));
  return result;
}

EvalResult evaluate_policy(const TaskSpec& spec, std::shared_ptr<const Scene> scene,
                           const Policy& policy, int episodes, uint64_t seed, int threads) {
  GeneticConfig gc;
  GeneticEvaluator ev(spec, scene, gc, seed, threads);
  std::vector<float> genome(policy.genome(), policy.genome() + policy.genome_size());
  // a key no training generation uses: evaluation sets differ from genetic ones
  const uint64_t key = 1ull << 40;
  MemberResult m = ev.evaluate(policy, genome, 1, episodes, key, false)[0];
  auto task = spec.make(scene);
  EvalResult r;
  r.episodes = episodes;
  r.success_rate = static_cast<double>(m.fitness) / episodes;
  r.mean_reward = m.reward / episodes;
  r.mean_dense_reward = m.dense_reward / episodes;
  r.mean_steps = static_cast<double>(m.steps) / episodes;
  r.mean_sim_seconds = r.mean_steps * task->info().control_dt;
  r.diverged = m.diverged;
  return r;
}

}  // namespace superl
