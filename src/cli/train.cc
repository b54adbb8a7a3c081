#include "cli/train.h"

#include <signal.h>
#include <unistd.h>

#include <omp.h>

#include <CLI/CLI.hpp>

#include "cli/policy.h"
#include "core/config.h"
#include "core/error.h"
#include "run/algorithms.h"
#include "run/checkpoint.h"
#include "sim/registry.h"

namespace superl {

namespace {

// defaults < algorithm defaults < --config file < --set < explicit flags
RunConfig resolve_config(const TrainFlags& f, std::string* toml_out,
                         std::shared_ptr<const Scene>* scene_out) {
  // the file may name the task and algorithm; flags win
  RunConfig probe;
  {
    Config c;
    probe.bind_run(c);
    if (!f.config_file.empty()) c.load_file(f.config_file);
    // --set run.task=... counts too; the other keys are checked once the algo is known
    for (const auto& s : f.sets)
      if (s.compare(0, 4, "run.") == 0) c.set(s);
  }
  RunConfig cfg;
  cfg.run.task = f.task_opt->count() ? f.task : probe.run.task;
  cfg.run.algo = f.algo_opt->count() ? f.algo : probe.run.algo;
  const AlgoSpec& algo = algo_spec(cfg.run.algo);
  const TaskSpec& spec = task_spec(cfg.run.task);
  std::string scene = f.scene_opt->count() ? f.scene : probe.run.scene;
  // the task's info decides some defaults (discrete or continuous heads)
  LoadedTask loaded = load_task(spec.name, scene);
  const TaskInfo& info = loaded.task->info();
  cfg.apply_algo_defaults(algo, info);
  Config c;
  cfg.bind(c);
  if (!f.config_file.empty()) c.load_file(f.config_file);
  for (const auto& s : f.sets) c.set(s);
  cfg.run.task = spec.name;
  cfg.run.algo = algo.name;
  cfg.run.scene = scene;
  if (f.seed_opt->count()) cfg.run.seed = f.seed;
  if (f.episodes_opt->count()) cfg.run.episodes = f.episodes;
  // a step budget alone ends the run, unless episodes are given too (resolve_defaults() gives
  // the task's episodes only to a run with neither)
  if (f.steps_opt->count()) cfg.run.steps = static_cast<int>(f.steps);
  cfg.resolve_defaults();
  validate_run_config(algo, info, cfg);  // before any run folder exists
  if (toml_out) *toml_out = c.to_toml();
  if (scene_out) *scene_out = loaded.scene;  // compiled once: the trainer takes it
  return cfg;
}

// a resumed run keeps its identity: flags that would change it are refused, naming the flag
void check_resume_flags(const TrainFlags& f, const RunConfig& run) {
  const std::string why = ": a resumed run keeps the task, algo, seed and hyper-parameters of " +
                          f.resume + "/config.toml (start a new run to change them)";
  for (CLI::Option* o : {f.config_opt, f.set_opt, f.scene_opt, f.out_opt})
    if (o->count()) throw UsageError(o->get_name() + " cannot be combined with --resume" + why);
  if (f.task_opt->count() && f.task != run.run.task)
    throw UsageError("--task " + f.task + ": the run in " + f.resume + " has task " +
                     run.run.task + why);
  if (f.algo_opt->count() && f.algo != run.run.algo)
    throw UsageError("--algo " + f.algo + ": the run in " + f.resume + " has algo " +
                     run.run.algo + why);
  if (f.seed_opt->count() && f.seed != run.run.seed)
    throw UsageError("--seed " + std::to_string(f.seed) + ": the run in " + f.resume + " has seed " +
                     std::to_string(run.run.seed) + why);
}

std::atomic<int> g_stop{0};

extern "C" void on_stop_signal(int sig) {
  // async-signal-safe only: an atomic store and write(2)
  g_stop.store(sig);
  static const char msg[] =
      "\nsuperl: stopping after this episode to write a checkpoint (once more to abort now)\n";
  ssize_t ignored = ::write(STDERR_FILENO, msg, sizeof msg - 1);
  (void)ignored;
}

}  // namespace

void add_train_flags(CLI::App* cmd, TrainFlags& f) {
  f.task_opt = cmd->add_option("--task", f.task, "task: " + task_names() + " (default aquatic)");
  f.algo_opt = cmd->add_option("--algo", f.algo, "algorithm: " + algo_names() + " (default gppo)");
  f.seed_opt = cmd->add_option("--seed", f.seed, "seed of every random stream (default 1)");
  f.episodes_opt = cmd->add_option(
      "--episodes", f.episodes,
      "training episodes (default: enough for the paper's threshold); with --resume the new "
      "total, counting the episodes already done");
  f.steps_opt = cmd->add_option(
      "--steps", f.steps,
      "training environment steps: the run ends with the episode that reaches them (and with "
      "--episodes too, whichever comes first); with --resume the new total");
  cmd->add_option("--threads", f.threads, "threads for the genetic evaluation (default: all cores)");
  f.config_opt = cmd->add_option("--config", f.config_file, "TOML file of hyper-parameters");
  f.set_opt = cmd->add_option("--set", f.sets, "override one hyper-parameter: key=value (repeatable)")
                  ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  f.out_opt = cmd->add_option("--out", f.out, "parent folder of run folders (default runs)");
  f.scene_opt = cmd->add_option("--scene", f.scene, "MJCF scene file instead of the task's own");
  cmd->add_flag("--quiet", f.quiet, "no progress lines");
  f.lcm_opt = cmd->add_option("--lcm", f.lcm_url,
                              "LCM URL for live metrics (default: $LCM_DEFAULT_URL or LCM's "
                              "udpm://239.255.76.67:7667?ttl=0); watch with tools/lcm-spy");
  CLI::Option* no_lcm_opt = cmd->add_flag("--no-lcm", f.no_lcm, "do not publish live metrics");
  f.lcm_opt->excludes(no_lcm_opt);
  cmd->add_option("--lcm-channel-prefix", f.lcm_prefix,
                  "prefix of the channels SUPERL_EPISODE, SUPERL_GENETIC, SUPERL_LEARNER");
  cmd->add_option("--video-every", f.video_every,
                  "every K episodes, an MP4 of the greedy agent in RUN/videos/episode_K.mp4 "
                  "(default 0: none)");
  cmd->add_option("--resume", f.resume,
                  "continue the run in this folder from its newest checkpoint, with its own "
                  "config.toml; its CSVs go on without a gap or a duplicate");
  cmd->add_option("--checkpoint-every", f.checkpoint_every,
                  "a full-state checkpoint every K episodes in RUN/checkpoints/epNNNNNN.ckpt "
                  "(default 100; 0: only final.ckpt)");
  f.keep_opt = cmd->add_option("--keep-checkpoints", f.keep_checkpoints,
                  "periodic checkpoints kept, the newest (0: all; default 3, and 1 for td3, "
                  "ddpg and sac, whose checkpoints hold their replay buffer)");
}

TrainOptions train_options(const TrainFlags& f) {
  if (f.threads < 0)
    throw UsageError("--threads must be positive (got " + std::to_string(f.threads) + ")");
  if (f.episodes_opt->count() && f.episodes <= 0)
    throw UsageError("--episodes must be positive (got " + std::to_string(f.episodes) + ")");
  if (f.steps_opt->count() && (f.steps <= 0 || f.steps > 2000000000))
    throw UsageError("--steps must be in [1, 2000000000] (got " + std::to_string(f.steps) + ")");
  if (f.checkpoint_every < 0)
    throw UsageError("--checkpoint-every must be >= 0 (got " + std::to_string(f.checkpoint_every) + ")");
  if (f.keep_opt->count() && f.keep_checkpoints < 0)
    throw UsageError("--keep-checkpoints must be >= 0 (got " + std::to_string(f.keep_checkpoints) + ")");
  TrainOptions opt;
  if (!f.resume.empty()) {
    opt.config = read_run_config(f.resume);
    check_resume_flags(f, opt.config);
    opt.resume = f.resume;
    opt.episodes = f.episodes_opt->count() ? f.episodes : 0;
    opt.steps = f.steps_opt->count() ? f.steps : 0;
  } else {
    opt.config = resolve_config(f, &opt.config_text, &opt.scene);
    opt.out = f.out;
  }
  opt.threads = f.threads;
  opt.quiet = f.quiet;
  opt.video_every = f.video_every;
  opt.checkpoint_every = f.checkpoint_every;
  opt.keep_checkpoints = f.keep_opt->count() ? f.keep_checkpoints : -1;
  return opt;
}

const std::atomic<int>* stop_on_signals() {
  struct sigaction sa = {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  // the first signal of a kind asks for a clean stop; the handler then reverts to the default,
  // so a second one ends the process at once
  sa.sa_flags = SA_RESETHAND | SA_RESTART;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  return &g_stop;
}

namespace {
// the run's resolved config, as the trainer reads it
RunConfig run_config_of(const TrainOptions& opt) {
  RunConfig cfg = opt.resume.empty() ? opt.config : read_run_config(opt.resume);
  cfg.resolve_defaults();
  return cfg;
}
}  // namespace

PolicyCodec train_policy_codec(const TrainOptions& opt) {
  const RunConfig cfg = run_config_of(opt);
  const LoadedTask lt = opt.scene && opt.resume.empty()
                            ? LoadedTask{opt.scene, task_spec(cfg.run.task).make(opt.scene)}
                            : load_task(cfg.run.task, cfg.run.scene);
  const TaskInfo info = lt.task->info();
  PolicyCodec c;
  c.encode = [task = cfg.run.task, algo = cfg.run.algo](const Policy& p) {
    return encode_checkpoint(policy_checkpoint(task, algo, p));
  };
  c.decode = [cfg, info](const std::string& bytes) {
    return checkpoint_policy(decode_checkpoint(bytes, "of rank 0"), &cfg, info, "of rank 0");
  };
  return c;
}

int serve_train_evaluations(const TrainOptions& opt) {
  const RunConfig cfg = run_config_of(opt);
  const TaskSpec& spec = task_spec(cfg.run.task);
  const LoadedTask lt = opt.scene && opt.resume.empty()
                            ? LoadedTask{opt.scene, spec.make(opt.scene)}
                            : load_task(cfg.run.task, cfg.run.scene);
  PopulationEvaluator evaluator(spec, lt.scene, opt.threads > 0 ? opt.threads
                                                                 : omp_get_num_procs());
  evaluator.serve(train_policy_codec(opt));
  return 0;
}

}  // namespace superl
