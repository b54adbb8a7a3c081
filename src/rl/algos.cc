#include "rl/algos.h"

#include <algorithm>

#include "core/error.h"

namespace superl {

const std::vector<AlgoSpec>& algo_specs() {
  static const std::vector<AlgoSpec> specs = {
      {"ppo", "ppo", false, false, "clipped PPO with GAE, Gaussian (or categorical) policy"},
      {"gppo", "ppo", true, false, "PPO + Supe-RL genetic soft updates (paper 3.1.2)"},
      {"rainbow", "rainbow", false, true,
       "double + dueling DQN with prioritized replay (n-step, C51, noisy as switches)"},
      {"grainbow", "rainbow", true, true,
       "Rainbow + genetic evaluation: best child copied into the agent, SGD (paper 3.1.1)"},
      {"sgrainbow", "rainbow", true, true,
       "Rainbow + genetic soft updates of agent and target, tau'=0.3 (paper 3.1.1)"},
  };
  return specs;
}

std::string algo_names() {
  std::string out;
  for (const auto& a : algo_specs()) out += (out.empty() ? "" : ", ") + a.name;
  return out;
}

const AlgoSpec& algo_spec(const std::string& name) {
  for (const auto& a : algo_specs())
    if (a.name == name) return a;
  throw UsageError("unknown algo '" + name + "' (valid: " + algo_names() + ")");
}

void RunConfig::apply_algo_defaults(const AlgoSpec& algo, const TaskInfo& info) {
  run.algo = algo.name;
  run.task = info.name;
  if (algo.name == "grainbow") {
    // paper 3.1.1: the best child replaces the agent, the target follows with tau'=0.1, and the
    // optimizer is SGD with its lr decayed 0.1 -> 0.001 by the success rate
    genetic.rule = "copy_agent_soft_target";
    genetic.tau = 0.1;
    rainbow.optimizer = "sgd";
    rainbow.sgd_lr_by_success = true;
  } else {
    genetic.rule = "soft_both";
    genetic.tau = 0.3;
  }
  // on-policy PPO cannot learn from the population's transitions (paper 3.1.2)
  genetic.share_experience = algo.base == "rainbow";
}

namespace {
// every algorithm's own section, beside [run]
const std::vector<std::string> kSections = {"ppo", "rainbow", "genetic"};

const AlgoSpec* find_algo(const std::string& name) {
  for (const auto& a : algo_specs())
    if (a.name == name) return &a;
  return nullptr;
}
}  // namespace

std::vector<std::string> algo_sections(const AlgoSpec& algo) {
  std::vector<std::string> out = {"run", algo.base};
  if (algo.genetic) out.push_back("genetic");
  return out;
}

void RunConfig::bind_run(Config& c) {
  std::vector<std::string> algos;
  for (const auto& a : algo_specs()) algos.push_back(a.name);
  c.add("run.task", &run.task, "task", {"indoor", "aquatic"});
  c.add("run.algo", &run.algo, "algorithm", algos);
  c.add("run.scene", &run.scene, "MJCF scene file; empty: the task's own");
  c.add("run.seed", &run.seed, "seed of every random stream", 0, 2147483647);
  c.add("run.episodes", &run.episodes, "training episodes (0: the default for task and algo)", 0,
        100000000);
  c.ignore_tables(kSections, "run.algo decides which sections are read");
}

void RunConfig::bind(Config& c) {
  bind_run(c);
  // an unknown run.algo binds no section: algo_spec() reports it where the algo is used
  const AlgoSpec* algo = find_algo(run.algo);
  if (!algo) return;
  const std::vector<std::string> mine = algo_sections(*algo);
  auto reads = [&](const char* section) {
    return std::find(mine.begin(), mine.end(), section) != mine.end();
  };
  if (reads("ppo")) ppo.bind(c);
  if (reads("rainbow")) rainbow.bind(c);
  if (reads("genetic")) genetic.bind(c);
  std::vector<std::string> others;
  std::string list;
  for (const std::string& s : kSections)
    if (!reads(s.c_str())) others.push_back(s);
  for (const std::string& s : mine) list += (list.empty() ? "[" : ", [") + s + "]";
  c.ignore_tables(others, "algo " + algo->name + " reads " + list);
}

RunConfig load_run_config_file(const std::string& path) {
  RunConfig probe;
  {
    Config c;
    probe.bind_run(c);
    c.load_file(path);  // [run] only: the other tables are looked at below
  }
  RunConfig cfg;
  cfg.run.algo = probe.run.algo;
  Config c;
  cfg.bind(c);
  c.load_file(path);
  return cfg;
}

int default_episodes(const std::string& task, const std::string& algo) {
  if (task == "indoor") return 2000;
  return 1500;
}

std::unique_ptr<Learner> make_learner(const AlgoSpec& algo, const TaskInfo& info,
                                      const RunConfig& cfg) {
  const uint64_t seed = static_cast<uint64_t>(cfg.run.seed);
  if (algo.base == "ppo") return make_ppo(info, cfg.ppo, seed);
  if (!info.discrete)
    throw UsageError("--algo " + algo.name + " needs a discrete-action task; " + info.name +
                     " is continuous (use ppo or gppo)");
  return make_rainbow(info, cfg.rainbow, seed);
}

void validate_run_config(const AlgoSpec& algo, const TaskInfo& info, const RunConfig& cfg) {
  // the widest layer an Mlp takes (nn/mlp.cc); the learners would fail an internal check
  constexpr int kMaxWidth = 1024;
  auto width = [&](const std::string& what, long n) {
    if (n > kMaxWidth)
      throw UsageError(what + " makes a network layer " + std::to_string(n) +
                       " wide; at most " + std::to_string(kMaxWidth) + " is supported");
  };
  width("task " + info.name + "'s " + std::to_string(info.nobs) + " observations", info.nobs);
  width("task " + info.name + "'s " + std::to_string(info.nact) + " actions", info.nact);
  if (algo.base == "rainbow" && cfg.rainbow.c51) {
    const long nhead = static_cast<long>(cfg.rainbow.dueling ? 1 + info.nact : info.nact) *
                       cfg.rainbow.atoms;
    width("rainbow.atoms = " + std::to_string(cfg.rainbow.atoms) + " with " +
              std::to_string(info.nact) + " actions" +
              (cfg.rainbow.dueling ? " and a dueling head" : ""),
          nhead);
  }
  if (!(cfg.genetic.sr_mid <= cfg.genetic.sr_high))
    throw UsageError("genetic.sr_mid (" + std::to_string(cfg.genetic.sr_mid) +
                     ") must not exceed genetic.sr_high (" + std::to_string(cfg.genetic.sr_high) +
                     ")");
  // the learner's own checks (ppo.minibatch <= ppo.horizon, rainbow.vmin < rainbow.vmax, ...)
  make_learner(algo, info, cfg);
}

}  // namespace superl
