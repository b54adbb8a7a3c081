// `superl train`: train() sets a run up, then reads as Algorithm 1 of the paper, one episode at a
// time: play it, report it, let the population strategy run its generation when due, then
// videos, checkpoints and progress. The run folder (run/run_folder.h) and the run state with its
// checkpoint encoding (run/run_state.h) live beside it.
//
// A learner with several environments (Learner::envs(), e.g. ppo.envs) plays them in lockstep:
// each step acts in every environment in order, steps their physics in parallel (one task and
// mjData each, on the run's threads), then hands the learner their transitions in order. When
// episodes end, each is reported in environment order as if it were the only one, and the
// environment begins its next episode at the next step; so threads change only the speed.
// Episodes are keyed (seeded) in the order they begin. With one environment this is exactly
// the episode loop of run_episode().
#include "run/trainer.h"

#include <omp.h>
#include <unistd.h>

#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "core/timer.h"
#include "run/checkpoint.h"
#include "run/csv_sink.h"

namespace superl {

namespace {

double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// adds the seconds of its scope to `to`, however the scope ends
class AddTime {
 public:
  explicit AddTime(double& to) : to_(to) {}
  ~AddTime() { to_ += timer_.seconds(); }

 private:
  double& to_;
  Timer timer_;
};

std::string short_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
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

// one run: the constructor checks and builds everything (nothing is written), open() makes or
// resumes the run folder, episode() trains one episode and what follows it, finish() closes
class Trainer {
 public:
  explicit Trainer(const TrainOptions& opt);
  void open();
  bool done() const { return budget_spent() || result_.interrupted != 0; }
  // lockstep steps until episodes end, and what follows each; for a standalone strategy one
  // generation, whose episodes are the run's
  void step();
  TrainResult finish();

 private:
  // the run's target reached: its episodes, or its training steps (whichever it has, first)
  bool budget_spent() const {
    return (episodes_ > 0 && st_.episode >= episodes_) || (steps_ > 0 && counted() >= steps_);
  }
  // the steps the budget counts (run.budget): with "all" the population's too, not the
  // champion's tests, which are a measurement and go into no replay (ERL's and CEM-RL's code
  // count neither their test episodes)
  long counted() const {
    return st_.env_steps + (count_all_ ? st_.eval_steps - st_.champion.steps : 0);
  }
  // what schedules keyed on the success rate read: the rate over the last 100 episodes, or on
  // a task without success its substitute, the progress of their mean return to the task's
  // threshold (TaskSpec::progress)
  double schedule_rate() const {
    return loaded_.task->info().has_success ? st_.window.rate()
                                            : spec_.progress(st_.returns.mean());
  }
  // the task's threshold in windows of episodes: the success rate's, or on a task without
  // success the mean return's
  bool at_threshold(const SuccessWindow& window, const ReturnWindow& returns) const {
    return loaded_.task->info().has_success ? window.rate() >= spec_.success_threshold
                                            : returns.mean() >= spec_.return_threshold;
  }
  std::vector<int> play();
  EpisodeRecord end_episode(int env);
  EpisodeRecord count(int episode, const EpisodeStats& played);
  void report(EpisodeRecord& rec);
  GenerationReport generation();
  void record(GenerationReport report);
  void champion_tests(GenerationReport& report);
  // genetic.csv's columns after "episode": the strategy's, then for one that reports a
  // champion the run's window of its tests: champion_tests (test episodes so far),
  // champion_success_rate and champion_return (over the last 100 of them)
  std::vector<std::string> genetic_columns() const {
    std::vector<std::string> c = strategy_->columns();
    if (strategy_->reports_champion())
      for (const char* name : {"champion_tests", "champion_success_rate", "champion_return"})
        c.push_back(name);
    return c;
  }
  void after(int before, const EpisodeRecord& last);
  std::unique_ptr<Policy> run_policy() const;
  // the phases so far with this process's wall and CPU seconds
  TimeAccount time_account() const {
    TimeAccount t = time_;
    t.wall = wall_.seconds();
    t.cpu = cpu_seconds() - cpu_start_;
    return t;
  }
  void video(int episode);
  void progress(const EpisodeRecord& rec, int episode);
  void resume();
  void write_checkpoint(const std::string& rel);
  // a policy of this run (run_policy()'s shape) with a checkpoint's genome and normaliser
  std::unique_ptr<Policy> policy_of(const PolicyCheckpoint& ck, const std::string& label) const;
  // best.ckpt: `policy`'s greedy result on the run's episode set `key` (local, on the run's
  // threads), a scoring of the run's policy now, and the choice when the run ends
  MemberResult score(const Policy& policy, uint64_t key, int episodes);
  void score_candidate();
  void write_best();

  const TrainOptions& opt_;
  RunConfig cfg_;
  const AlgoSpec& algo_;
  const TaskSpec& spec_;
  LoadedTask loaded_;
  std::unique_ptr<Learner> learner_;  // null for a standalone strategy
  std::unique_ptr<PopulationStrategy> strategy_;  // null for an algorithm without one
  // the run's policy when its strategy reports a champion (from its first generation on)
  std::shared_ptr<const Policy> champion_;
  uint64_t seed_;
  std::string config_values_;  // run_config_values(cfg_), kept in every checkpoint
  RunState st_;
  TrainResult result_;
  int episodes_ = 0;           // the episode target; 0: none (a step budget)
  long steps_ = 0;             // the training step target; 0: none
  long start_steps_ = 0;       // counted() steps done before this session (resume)
  bool count_all_ = false;     // run.budget = "all"
  double wall_offset_ = 0.0;   // wall seconds of the sessions before this one (resume)
  double last_row_wall_ = 0.0; // the wall seconds of the last episodes.csv row
  std::unique_ptr<CsvSink> csv_;
  std::vector<MetricsSink*> sinks_;
  // the learner's environments, st_.envs[e] their progress: the first is loaded_.task
  struct Env {
    Task* task = nullptr;
    std::unique_ptr<Task> own;       // the others' own task on the run's scene
    std::vector<float> next_obs;     // (nobs)
    std::vector<float> values;       // (max(1, nact)) the continuous action
    int index = 0;                   // the discrete action
    StepResult result;               // of the last step
  };
  std::vector<Env> envs_;
  std::vector<Task*> tasks_;         // envs_' tasks, for checkpoints
  int threads_ = 1;
  std::unique_ptr<PopulationEvaluator> selection_;  // best.ckpt's scorings, made when first due
  int keep_checkpoints_ = 3;         // periodic checkpoints kept (0: all)
  long checkpoint_bytes_ = 0;        // the size of the last checkpoint written, for progress
  long due_steps_ = 0;               // training steps when the strategy was last asked if due
  Timer wall_;
  double cpu_start_ = 0.0;
  TimeAccount time_;  // wall and cpu filled in by finish()
  bool tty_ = false;
  double last_progress_ = -1e9, reward_sum_since_ = 0.0;
  int episodes_since_ = 0;
};

Trainer::Trainer(const TrainOptions& opt)
    : opt_(opt),
      // a resumed run takes everything from its folder; --episodes is the new total
      cfg_(opt.resume.empty() ? opt.config : read_run_config(opt.resume)),
      algo_(algo_spec(cfg_.run.algo)),
      spec_(task_spec(cfg_.run.task)),
      loaded_(opt.scene && opt.resume.empty()
                  ? LoadedTask{opt.scene, spec_.make(opt.scene)}
                  : load_task(cfg_.run.task, cfg_.run.scene)),
      seed_(static_cast<uint64_t>(cfg_.run.seed)) {
  if (opt.checkpoint_every < 0)
    throw UsageError("--checkpoint-every must be >= 0 (got " +
                     std::to_string(opt.checkpoint_every) + ")");
  if (opt.keep_checkpoints < -1)
    throw UsageError("--keep-checkpoints must be >= 0 (got " +
                     std::to_string(opt.keep_checkpoints) + ")");
  // videos: bad options and a missing ffmpeg are reported before any run folder exists
  if (opt.video_every < 0)
    throw UsageError("--video-every must be >= 0 (got " + std::to_string(opt.video_every) + ")");
  if (opt.video_every > 0) {
    SUPERL_CHECK(opt.videos != nullptr, "--video-every without a renderer");
    opt.videos->check(*loaded_.scene);
  }
  cfg_.resolve_defaults();
  count_all_ = cfg_.run.budget == "all";
  const TaskInfo& info = loaded_.task->info();
  if (cfg_.has_learner()) learner_ = make_learner(algo_, info, cfg_);
  threads_ = opt.threads > 0 ? opt.threads : omp_get_num_procs();
  if (learner_) learner_->set_threads(threads_);
  keep_checkpoints_ = opt.keep_checkpoints >= 0 ? opt.keep_checkpoints
                      : algo_.has_learner()    ? algo_.learner_spec().kept_checkpoints
                      : cfg_.strategy()        ? cfg_.strategy()->kept_checkpoints()
                                               : 3;
  if (const StrategySettings* s = cfg_.strategy())
    strategy_ = s->make(spec_, loaded_.scene, seed_, threads_);
  SUPERL_CHECK(learner_ || strategy_, "a run with neither a learner nor a strategy");
  config_values_ = run_config_values(cfg_);
  st_.action_rng = Rng(seed_, Stream::kAction);
  const int envs = learner_ ? learner_->envs() : 1;
  envs_.resize(static_cast<size_t>(envs));
  st_.envs.resize(static_cast<size_t>(envs));
  for (int e = 0; e < envs; ++e) {
    Env& env = envs_[e];
    if (e == 0) {
      env.task = loaded_.task.get();
    } else {
      env.own = spec_.make(loaded_.scene);
      env.task = env.own.get();
    }
    env.task->restart();
    env.next_obs.assign(info.nobs, 0.0f);
    env.values.assign(std::max(1, info.nact), 0.0f);
    st_.envs[e].obs.assign(info.nobs, 0.0f);
    tasks_.push_back(env.task);
  }
  tty_ = isatty(STDERR_FILENO);
}

// the resumed folder: its newest checkpoint read and checked, then (only then) its CSVs cut
// back to it, stale temporaries out and the new target in config.toml
void Trainer::resume() {
  const std::string& folder = opt_.resume;
  RunSettings& rs = cfg_.run;
  const std::string rel = newest_checkpoint(folder);
  if (rel.empty())
    throw UsageError("--resume " + folder + ": no checkpoint in " + folder +
                     "/checkpoints to continue from (the run stopped before its first one)");
  const std::string path = folder + "/" + rel;
  TrainingCheckpoint ck = load_training_checkpoint(path);
  check_checkpoint_run(path, ck.policy.task, ck.policy.algo, rs, "the run's config.toml");
  const auto policy = run_policy();
  const Mlp* net = policy->network();
  if (ck.policy.sizes != net->sizes() || ck.policy.acts != net->activations())
    throw Error("checkpoint " + path + ": network " +
                Mlp(ck.policy.sizes, ck.policy.acts).describe() + " does not match task " +
                rs.task + " with algo " + rs.algo + " (" + net->describe() + ")");
  ResumeCheck check;
  check.format = ck.version;
  check.values = config_values_;
  decode_state(ck.state, path, rs, check, ck.episode, st_, strategy_.get(), tasks_,
               learner_.get());
  // the candidates for best.ckpt are this run's policies: checked now, not when it ends
  for (size_t i = 0; i < st_.best.size(); ++i) {
    const PolicyCheckpoint& b = st_.best[i].policy;
    if (b.sizes != net->sizes() || b.acts != net->activations() ||
        static_cast<int>(b.genome.size()) != policy->genome_size())
      throw Error("checkpoint " + path + ": best candidate " + std::to_string(i) + "'s network " +
                  Mlp(b.sizes, b.acts).describe() + " is not this run's (" + net->describe() +
                  ")");
  }
  // the champion a format-7 checkpoint of a learner's run holds as its policy (before format 7
  // that was the learner's: the champion is then the next generation's); a standalone
  // strategy's champion is its own policy()
  if (strategy_ && strategy_->reports_champion() && learner_ && check.format >= 7 &&
      st_.generation > 0)
    champion_ = policy_of(ck.policy, path + " (its champion)");
  due_steps_ = st_.env_steps;
  const int target = opt_.episodes > 0 ? opt_.episodes : rs.episodes;
  const long steps_target = opt_.steps > 0 ? opt_.steps : rs.steps;
  if (opt_.episodes > 0 && target < st_.episode)
    throw UsageError("--episodes " + std::to_string(target) + " is fewer than the " +
                     std::to_string(st_.episode) + " episodes " + folder + " has trained");
  if (opt_.steps > 0 && steps_target <= counted())
    throw UsageError("--steps " + std::to_string(steps_target) + " is not more than the " +
                     std::to_string(counted()) + " steps " + folder + " has trained");
  if (target > 0 && target <= st_.episode)
    throw UsageError("--resume " + folder + ": the run has finished its " +
                     std::to_string(st_.episode) + " episodes; give --episodes N with N > " +
                     std::to_string(st_.episode) + " to train it further");
  if (steps_target > 0 && steps_target <= counted())
    throw UsageError("--resume " + folder + ": the run has finished its " +
                     std::to_string(steps_target) + " training steps; give --steps N with N > " +
                     std::to_string(counted()) + " to train it further");
  rs.episodes = target;
  rs.steps = static_cast<int>(steps_target);
  const CsvPrefix episodes_csv =
      read_csv_prefix(folder + "/episodes.csv", CsvSink::episodes_header(), st_.episode_rows);
  CsvPrefix genetic_csv;
  if (strategy_)
    genetic_csv = read_csv_prefix(folder + "/genetic.csv",
                                  CsvSink::genetic_header(genetic_columns()), st_.genetic_rows);

  truncate_file(folder + "/episodes.csv", episodes_csv.bytes);
  if (strategy_) truncate_file(folder + "/genetic.csv", genetic_csv.bytes);
  remove_stale_temporaries(folder);
  write_file_atomic(folder + "/config.toml", config_text(cfg_));
  if (!episodes_csv.rows.empty()) wall_offset_ = last_column(episodes_csv.rows.back());
  if (st_.episode_at_threshold > 0)
    result_.wall_at_threshold = last_column(episodes_csv.rows[st_.episode_at_threshold - 1]);
  if (st_.champion.episode_at_threshold > 0)
    result_.champion_wall_at_threshold =
        last_column(episodes_csv.rows[st_.champion.episode_at_threshold - 1]);
  result_.folder = folder;
  result_.checkpoint = rel;
  result_.start_episode = st_.episode;
  std::printf("run: %s (resumed at episode %d from %s)\n", folder.c_str(), st_.episode,
              rel.c_str());
  // config.toml now has this version's form, which a format-2 checkpoint's hash no longer
  // matches: after open() that checkpoint is written again in this format (the same state)
}

void Trainer::open() {
  const bool resuming = !opt_.resume.empty();
  if (resuming) {
    resume();
  } else {
    // the run folder first, so the user knows where to look
    result_.folder = make_run_folder(opt_.out, cfg_.run);
    std::printf("run: %s\n", result_.folder.c_str());
    write_file_atomic(result_.folder + "/config.toml",
                      opt_.config_text.empty() ? config_text(cfg_) : opt_.config_text);
  }
  std::fflush(stdout);
  episodes_ = cfg_.run.episodes;
  steps_ = cfg_.run.steps;
  start_steps_ = counted();
  if (learner_) learner_->set_budget(steps_, episodes_);
  const std::string& folder = result_.folder;
  csv_ = std::make_unique<CsvSink>(
      folder, strategy_ ? genetic_columns() : std::vector<std::string>{}, resuming);
  sinks_ = {csv_.get()};
  for (MetricsSink* s : opt_.sinks) sinks_.push_back(s);
  RunInfo run_info;
  run_info.folder = folder;
  run_info.run_id = folder.substr(folder.find_last_of('/') + 1);
  run_info.task = cfg_.run.task;
  run_info.algo = cfg_.run.algo;
  run_info.seed = cfg_.run.seed;
  run_info.episodes = episodes_;
  for (MetricsSink* s : sinks_) s->begin(run_info);
  wall_.reset();
  cpu_start_ = cpu_seconds();
}

// Algorithm 1, lines 3-9, for every environment at once: lockstep steps until an episode
// ends; returns the environments whose episode ended, in order
std::vector<int> Trainer::play() {
  const TaskInfo& info = loaded_.task->info();
  const int n = static_cast<int>(envs_.size());
  std::vector<int> ended;
  while (ended.empty()) {
    Timer all;
    double learning = 0.0;
    for (int e = 0; e < n; ++e) {
      EnvProgress& p = st_.envs[e];
      if (p.running) continue;
      p.episode = ++st_.begun;
      Rng episode_rng(seed_, Stream::kEpisode, static_cast<uint64_t>(p.episode));
      envs_[e].task->reset(episode_rng);
      envs_[e].task->observe(p.obs.data());
      p.stats = EpisodeStats{};
      p.running = true;
    }
    {
      Timer acting;
      for (int e = 0; e < n; ++e) {
        Env& env = envs_[e];
        env.index = 0;
        learner_->act(st_.envs[e].obs.data(), st_.action_rng, &env.index, env.values.data(), e);
      }
      time_.acting += acting.seconds();
    }
    // the physics: each environment its own task and mjData, nothing shared but the model
    auto physics = [&](int e) {
      Env& env = envs_[e];
      env.result = take_step(*env.task, env.index, env.values.data(), env.next_obs.data());
    };
    {
      const AddTime timed(time_.physics);
      if (n > 1 && threads_ > 1) {
#pragma omp parallel for num_threads(std::min(threads_, n)) schedule(static)
        for (int e = 0; e < n; ++e) physics(e);
      } else {
        for (int e = 0; e < n; ++e) physics(e);
      }
    }
    for (int e = 0; e < n; ++e) {
      Env& env = envs_[e];
      EnvProgress& p = st_.envs[e];
      const StepResult& s = env.result;
      add_step(p.stats, s);
      ++st_.env_steps;
      if (s.terminal != Terminal::kDiverged) {
        Transition t = make_transition(info, p.obs.data(), env.index, env.values.data(), s,
                                       env.next_obs.data());
        t.env = e;
        Timer observe;
        learner_->observe(t);
        learning += observe.seconds();
        std::swap(p.obs, env.next_obs);
      }
      if (s.terminal != Terminal::kNone) {
        p.running = false;
        ended.push_back(e);
      }
    }
    time_.learner += learning;
    time_.env += all.seconds() - learning;
  }
  return ended;
}

// environment env's episode has ended: counted, the learner told, reported, and the population
// strategy's generation when due
EpisodeRecord Trainer::end_episode(int env) {
  EpisodeRecord rec = count(++st_.episode, st_.envs[env].stats);
  {
    const AddTime timed(time_.learner);
    learner_->end_episode(rec.success, schedule_rate(), env);
  }
  rec.exploration = learner_->exploration();
  report(rec);
  if (strategy_ && strategy_->due(st_.episode, due_steps_, st_.env_steps)) record(generation());
  due_steps_ = st_.env_steps;
  if (st_.episode % 10 == 0 || budget_spent())
    for (MetricsSink* s : sinks_) s->learner(st_.episode, learner_->updates(), learner_->stats());
  return rec;
}

// an episode played, as the run counts it
EpisodeRecord Trainer::count(int episode, const EpisodeStats& played) {
  EpisodeRecord rec;
  rec.episode = episode;
  rec.steps = played.steps;
  rec.reward = played.reward;
  rec.dense_reward = played.dense_reward;
  rec.success = played.success();
  rec.reason = terminal_name(played.terminal);
  st_.window.push(rec.success);
  st_.returns.push(rec.reward);
  st_.diverged += played.diverged();
  return rec;
}

// the episode's row to every sink, and the run's success statistics
void Trainer::report(EpisodeRecord& rec) {
  rec.env_steps = st_.env_steps;
  rec.success_rate = st_.window.rate();
  rec.wall_s = wall_offset_ + wall_.seconds();
  last_row_wall_ = rec.wall_s;
  rec.steps_per_s = rec.wall_s > 0 ? st_.env_steps / rec.wall_s : 0.0;
  for (MetricsSink* s : sinks_) s->episode(rec);
  ++st_.episode_rows;
  // "best" only counts full windows, so a lucky first episode is not a 100% rate (the last
  // episode's rate joins it in the summary)
  const bool full = st_.window.size() >= kSuccessWindow;
  if (full) {
    st_.best_full_window = std::max(st_.best_full_window, st_.window.rate());
    st_.best_full_return = std::max(st_.best_full_return, st_.returns.mean());
  }
  if (st_.episode_at_threshold < 0 && full && at_threshold(st_.window, st_.returns)) {
    st_.episode_at_threshold = rec.episode;
    result_.wall_at_threshold = rec.wall_s;
  }
  reward_sum_since_ += rec.reward;
  ++episodes_since_;
}

// Algorithm 1, lines 10-17: the population strategy's generation
GenerationReport Trainer::generation() {
  Timer t;
  GenerationReport r = strategy_->generation(
      learner_.get(), {st_.generation, schedule_rate(), st_.genetic_updates});
  // the gradient steps inside it are the learner's time
  const double learner = std::min(r.learner_seconds, t.seconds());
  time_.genetic += t.seconds() - learner;
  time_.learner += learner;
  result_.eval_episodes_skipped += r.episodes_skipped;
  // a learner's evaluation steps are beside its training steps (a standalone strategy's
  // episodes are the run's own, counted as training)
  if (learner_)
    for (const MemberResult& m : r.members) st_.eval_steps += m.steps;
  return r;
}

// a generation's champion and its test episodes: the run's policy from now on, and the
// champion's windows (the threshold as the training episodes' is judged, at the wall time of
// the episode the generation followed), which end the report's row
void Trainer::champion_tests(GenerationReport& report) {
  if (!strategy_->reports_champion()) return;
  SUPERL_CHECK(report.champion != nullptr, "a generation without the champion it reports");
  champion_ = report.champion;
  ChampionTests& c = st_.champion;
  for (const EpisodeStats& e : report.champion_episodes) {
    c.episodes += 1;
    c.window.push(e.success());
    c.returns.push(e.reward);
    c.steps += e.steps;
    st_.eval_steps += e.steps;
    if (c.window.size() < kSuccessWindow) continue;
    c.best_full_window = std::max(c.best_full_window, c.window.rate());
    c.best_full_return = std::max(c.best_full_return, c.returns.mean());
    if (c.episode_at_threshold < 0 && at_threshold(c.window, c.returns)) {
      c.episode_at_threshold = st_.episode;
      result_.champion_wall_at_threshold = last_row_wall_;
    }
  }
  using F = MetricValue::Format;
  report.row.push_back({"champion_tests", static_cast<double>(c.episodes), F::kInteger});
  report.row.push_back({"champion_success_rate", c.window.rate(), F::kFixed3});
  report.row.push_back({"champion_return", c.returns.mean(), F::kFixed3});
}

// the generation's row to every sink, after the episode it followed
void Trainer::record(GenerationReport report) {
  GeneticRecord g;
  g.strategy = algo_.strategy;
  g.generation = st_.generation;
  st_.generation += 1;
  st_.evaluations += 1;
  st_.genetic_updates += report.updated ? 1 : 0;
  g.episode = st_.episode;
  g.evaluations = st_.evaluations;
  g.cumulative_updates = st_.genetic_updates;
  champion_tests(report);
  g.report = std::move(report);
  for (MetricsSink* s : sinks_) s->genetic(g);
  ++st_.genetic_rows;
}

// the policy of the run now: the champion of a strategy that reports one, else the learner's,
// or a standalone strategy's best member
std::unique_ptr<Policy> Trainer::run_policy() const {
  if (champion_) return champion_->clone();
  return learner_ ? learner_->make_policy() : strategy_->policy();
}

// a video of the agent as it is now: a greedy copy on its own task and episode seed, so
// training goes on exactly as without videos; a failed video is a warning
void Trainer::video(int episode) {
  const std::string& folder = result_.folder;
  const std::string path = folder + "/videos/episode_" + std::to_string(episode) + ".mp4";
  const AddTime timed(time_.videos);
  try {
    make_dirs(folder + "/videos");
    auto policy = run_policy();
    opt_.videos->render(spec_, loaded_.scene, *policy, seed_, path, cfg_.run.algo);
  } catch (const UsageError&) {
    throw;
  } catch (const Error& e) {
    warn(std::string("no video ") + path + ": " + e.what());
  }
}

// a full-state checkpoint of the run as it is now: rows on disk first, then the file, so a
// checkpoint never counts rows that could be lost
void Trainer::write_checkpoint(const std::string& rel) {
  const AddTime timed(time_.checkpoints);
  csv_->sync();
  TrainingCheckpoint ck;
  ck.policy = policy_checkpoint(cfg_.run.task, cfg_.run.algo, *run_policy());
  ck.episode = st_.episode;
  ck.state = encode_state(cfg_.run, config_values_, st_, strategy_.get(), tasks_,
                          learner_.get());
  try {
    save_checkpoint(result_.folder + "/" + rel, ck);
  } catch (const Error& e) {
    std::string msg = e.what();
    if (!result_.checkpoint.empty())
      msg += "; the previous checkpoint " + result_.checkpoint + " is intact: fix the cause, "
             "then continue with superl train --resume " + result_.folder;
    throw Error(msg);
  }
  result_.checkpoint = rel;
  checkpoint_bytes_ = file_size(result_.folder + "/" + rel);
}

std::unique_ptr<Policy> Trainer::policy_of(const PolicyCheckpoint& ck,
                                           const std::string& label) const {
  std::unique_ptr<Policy> p = run_policy();
  if (static_cast<int>(ck.genome.size()) != p->genome_size())
    throw Error("checkpoint " + label + ": its policy has " + std::to_string(ck.genome.size()) +
                " parameters, this run's " + std::to_string(p->genome_size()));
  std::copy(ck.genome.begin(), ck.genome.end(), p->genome());
  if (ObsNormalizer* norm = p->input_normalizer()) {
    if (!ck.normalizer)
      throw Error("checkpoint " + label + ": its policy has no observation normaliser");
    *norm = *ck.normalizer;
  }
  return p;
}

MemberResult Trainer::score(const Policy& policy, uint64_t key, int episodes) {
  // a local evaluator: across ranks the strategy's evaluations keep theirs to themselves
  if (!selection_)
    selection_ = std::make_unique<PopulationEvaluator>(spec_, loaded_.scene, threads_, true);
  return selection_->evaluate_one(policy, {seed_, key, episodes}).members[0];
}

// the run's policy now, scored greedily on the selection set, joins the candidates when it is
// among the best_candidates best so far. It only reads the run: training goes on exactly as
// without it
void Trainer::score_candidate() {
  const AddTime timed(time_.selection);
  const auto policy = run_policy();
  const MemberResult m = score(*policy, kBestSelectionKey, cfg_.run.best_episodes);
  BestCandidate c;
  c.episode = st_.episode;
  c.fitness = m.fitness;
  c.reward = m.reward;
  c.policy = policy_checkpoint(cfg_.run.task, cfg_.run.algo, *policy);
  std::vector<BestCandidate>& best = st_.best;
  best.insert(std::upper_bound(best.begin(), best.end(), c, scores_above), std::move(c));
  const size_t kept = static_cast<size_t>(cfg_.run.best_candidates);
  if (best.size() > kept) best.resize(kept);
}

// checkpoints/best.ckpt: of the candidates and the final policy, the one that scores best on
// held-out episodes (the best of many noisy selection scores is biased upward: the choice
// is made on episodes none of them was chosen on). With no candidate the final policy is it
void Trainer::write_best() {
  const AddTime timed(time_.selection);
  TrainResult::Best& out = result_.best;
  BestCandidate last;
  last.episode = st_.episode;
  last.policy = policy_checkpoint(cfg_.run.task, cfg_.run.algo, *run_policy());
  const BestCandidate* chosen = &last;
  out.candidates = static_cast<int>(st_.best.size());
  if (!st_.best.empty()) {
    const int n = cfg_.run.best_rescore;
    const bool success = loaded_.task->info().has_success;
    auto rescore = [&](BestCandidate& c) {
      const MemberResult m = score(*policy_of(c.policy, result_.folder + " (best candidate)"),
                                   kBestRescoreKey, n);
      c.fitness = m.fitness;
      c.reward = m.reward;
      return success ? static_cast<double>(m.successes) / n : 0.0;
    };
    const double final_rate = rescore(last);
    std::vector<BestCandidate> pool = st_.best;
    double rate = final_rate;
    for (BestCandidate& c : pool) {
      if (c.episode == last.episode) continue;  // the final policy, scored at the last episode
      const double r = rescore(c);
      if (scores_above(c, *chosen)) {
        chosen = &c;
        rate = r;
      }
    }
    out.rescore_episodes = n;
    out.final_success_rate = final_rate;
    out.final_return = last.reward / n;
    out.success_rate = rate;
    out.mean_return = chosen->reward / n;
    out.episode = chosen->episode;
    out.kept = true;
    save_checkpoint(result_.folder + "/checkpoints/best.ckpt", chosen->policy, chosen->episode);
    return;
  }
  out.episode = last.episode;
  out.kept = true;
  save_checkpoint(result_.folder + "/checkpoints/best.ckpt", last.policy, last.episode);
}

// a live line on a terminal, a plain line every 10 s otherwise
void Trainer::progress(const EpisodeRecord& rec, int episode) {
  const double now = wall_.seconds();
  if (opt_.quiet || (now - last_progress_ < (tty_ ? 0.25 : 10.0) && !budget_spent())) return;
  // the remaining share of whichever budget ends the run first, at this session's pace
  double left = 1e300;
  if (episodes_ > 0)
    left = std::min(left, (episodes_ - episode) * now / (episode - result_.start_episode));
  if (steps_ > 0 && counted() > start_steps_)
    left = std::min(left, static_cast<double>(steps_ - counted()) * now /
                              static_cast<double>(counted() - start_steps_));
  const double eta = std::max(0.0, left);
  const std::string updates =
      !learner_   ? "generation " + std::to_string(st_.generation)
      : strategy_ ? "updates " + std::to_string(st_.genetic_updates) + "/" +
                        std::to_string(st_.evaluations)
                  : "";
  // where the time went so far: the population strategy's share, and its environment steps
  // beside the training steps
  auto percent = [](double part, double whole) {
    return std::to_string(static_cast<int>(whole > 0 ? 100.0 * part / whole + 0.5 : 0.0)) + "%";
  };
  const std::string share =
      strategy_ && learner_ && now > 0
          ? "  genetic " + percent(time_.genetic, now) + " (steps " +
                percent(static_cast<double>(st_.eval_steps), static_cast<double>(st_.env_steps)) +
                ")"
          : "";
  // the budget: episodes, or training steps (in thousands) when the run counts those
  char budget[96];
  if (steps_ > 0 && episodes_ > 0)
    std::snprintf(budget, sizeof budget, "episode %d/%d  steps %ldk/%ldk", episode, episodes_,
                  counted() / 1000, steps_ / 1000);
  else if (steps_ > 0)
    std::snprintf(budget, sizeof budget, "episode %d  steps %ldk/%ldk", episode,
                  counted() / 1000, steps_ / 1000);
  else
    std::snprintf(budget, sizeof budget, "episode %d/%d", episode, episodes_);
  // a task without success reports its return only
  char score[64];
  const double mean_reward = episodes_since_ ? reward_sum_since_ / episodes_since_ : 0.0;
  if (loaded_.task->info().has_success)
    std::snprintf(score, sizeof score, "success %5.1f%%  reward %7.2f", 100.0 * st_.window.rate(),
                  mean_reward);
  else
    std::snprintf(score, sizeof score, "return %8.1f", mean_reward);
  // the last checkpoint's size, where it is worth a look (a replay buffer's, 100 MB and more)
  char ckpt[48] = "";
  if (checkpoint_bytes_ >= (1L << 20))
    std::snprintf(ckpt, sizeof ckpt, "  checkpoint %.0f MB", checkpoint_bytes_ / 1e6);
  char line[400];
  std::snprintf(line, sizeof line, "%s  %s  %6.0f steps/s  %s%s%s  ETA %s", budget, score,
                rec.steps_per_s, updates.c_str(), share.c_str(), ckpt,
                format_duration(eta).c_str());
  if (tty_) std::fprintf(stderr, "\r\033[K%s", line);
  else std::fprintf(stderr, "%s\n", line);
  last_progress_ = now;
  reward_sum_since_ = 0.0;
  episodes_since_ = 0;
}

void Trainer::step() {
  const int before = st_.episode;
  EpisodeRecord last;
  if (learner_) {
    // every episode that ended in the step, even past the budget: a resumed run with a larger
    // one then goes on exactly as one that had it from the start
    for (int env : play()) last = end_episode(env);
  } else {
    GenerationReport g = generation();
    SUPERL_CHECK(!g.episodes.empty(), "a standalone generation that played no episode");
    for (const EpisodeStats& played : g.episodes) {
      st_.env_steps += played.steps;
      st_.begun += 1;
      last = count(++st_.episode, played);
      last.exploration = g.exploration;
      report(last);
    }
    record(std::move(g));
  }
  after(before, last);
}

// videos, checkpoints and progress once the run has passed episode `before`: every K
// episodes means every multiple of K crossed (a generation of a standalone strategy plays many)
void Trainer::after(int before, const EpisodeRecord& last) {
  const int episode = st_.episode;
  auto crossed = [&](int every) { return every > 0 && episode / every > before / every; };
  if (crossed(opt_.video_every)) video(episode);
  // a candidate for best.ckpt, before the checkpoint that keeps it (also at the last episode:
  // a run resumed with a larger budget then has the candidates of one that had it all along)
  if (crossed(cfg_.run.best_every)) score_candidate();
  // checkpoints between episodes: periodic ones (the last episode writes final.ckpt), and one
  // when asked to stop
  const bool stop = opt_.stop && opt_.stop->load() != 0 && !budget_spent();
  if (!budget_spent() && (crossed(opt_.checkpoint_every) || stop)) {
    write_checkpoint(checkpoint_name(episode));
    prune_checkpoints(result_.folder, keep_checkpoints_);
  }
  progress(last, episode);
  if (stop) result_.interrupted = opt_.stop->load();
}

TrainResult Trainer::finish() {
  if (!opt_.quiet && tty_) std::fprintf(stderr, "\n");
  TrainResult& r = result_;
  r.wall_seconds = wall_offset_ + wall_.seconds();
  r.episodes = st_.episode;
  r.env_steps = st_.env_steps;
  r.diverged = st_.diverged;
  r.evaluations = st_.evaluations;
  r.genetic_updates = st_.genetic_updates;
  r.final_success_rate = st_.window.rate();
  r.best_success_rate = std::max(st_.best_full_window, st_.window.rate());
  r.final_return = st_.returns.mean();
  r.best_return = std::max(st_.best_full_return, st_.returns.mean());
  r.eval_env_steps = st_.eval_steps;
  r.episode_at_threshold = st_.episode_at_threshold;
  if (r.episode_at_threshold < 0) r.wall_at_threshold = -1.0;
  if (strategy_ && strategy_->reports_champion()) {
    const ChampionTests& c = st_.champion;
    r.champion = true;
    r.champion_episodes = c.episodes;
    r.champion_steps = c.steps;
    r.champion_success_rate = c.window.rate();
    r.champion_best_success_rate = std::max(c.best_full_window, c.window.rate());
    r.champion_return = c.returns.mean();
    r.champion_best_return = std::max(c.best_full_return, c.returns.mean());
    r.champion_episode_at_threshold = c.episode_at_threshold;
    if (c.episode_at_threshold < 0) r.champion_wall_at_threshold = -1.0;
  }
  if (r.interrupted) {
    // a stopped run is not a finished one: no final.ckpt, no summary.json (resume finishes it)
    r.time = time_account();
    csv_->sync();
    for (MetricsSink* s : sinks_) s->end();
    return r;
  }
  write_checkpoint("checkpoints/final.ckpt");
  if (cfg_.run.best_every > 0) write_best();
  r.time = time_account();
  write_file_atomic(r.folder + "/summary.json", summary_json(r, cfg_.run));
  for (MetricsSink* s : sinks_) s->end();
  const bool has_success = loaded_.task->info().has_success;
  // the champion's figure, for a strategy that reports one
  const std::string champion =
      !r.champion || r.champion_episodes == 0
          ? ""
          : ", champion " +
                (has_success ? std::to_string(100.0 * r.champion_success_rate).substr(0, 5) + "%"
                             : "return " + short_number(r.champion_return)) +
                " (last " + std::to_string(std::min<long>(r.champion_episodes, kSuccessWindow)) +
                " test episodes)";
  if (!opt_.quiet)
    log_line("done: " + std::to_string(r.episodes) + " episodes, " +
             (has_success
                  ? "success rate " +
                        std::to_string(100.0 * r.final_success_rate).substr(0, 5) + "%"
                  : std::to_string(r.env_steps) + " steps, return " +
                        short_number(r.final_return) + " (last 100 episodes)") +
             champion + ", " +
             format_duration(r.wall_seconds) +
             (!learner_   ? ", generations " + std::to_string(r.evaluations)
              : strategy_ ? ", genetic updates " + std::to_string(r.genetic_updates) + "/" +
                                std::to_string(r.evaluations)
                          : ""));
  return r;
}

}  // namespace

TrainResult train(const TrainOptions& opt) {
  Trainer trainer(opt);
  trainer.open();
  while (!trainer.done()) trainer.step();
  return trainer.finish();
}

EvalResult evaluate_policy(const TaskSpec& spec, std::shared_ptr<const Scene> scene,
                           const Policy& policy, int episodes, uint64_t seed, int threads) {
  PopulationEvaluator ev(spec, scene, threads);
  // a key no training generation uses: evaluation sets differ from genetic ones
  const Evaluation all = ev.evaluate_one(policy, {seed, kEvalKey, episodes});
  const MemberResult& m = all.members[0];
  EvalResult r;
  r.per_episode = all.items;
  r.episodes = episodes;
  r.success_rate = static_cast<double>(m.successes) / episodes;
  r.mean_reward = m.reward / episodes;
  r.mean_dense_reward = m.dense_reward / episodes;
  r.mean_steps = static_cast<double>(m.steps) / episodes;
  r.mean_sim_seconds = r.mean_steps * ev.info().control_dt;
  r.diverged = m.diverged;
  return r;
}

}  // namespace superl
