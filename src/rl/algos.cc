#include "rl/algos.h"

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

void RunConfig::bind(Config& c) {
  c.add("run.task", &run.task, "task", {"indoor", "aquatic"});
  c.add("run.algo", &run.algo, "algorithm", {"ppo", "gppo", "rainbow", "grainbow", "sgrainbow"});
  c.add("run.scene", &run.scene, "MJCF scene file; empty: the task's own");
  c.add("run.seed", &run.seed, "seed of every random stream", 0, 2147483647);
  c.add("run.episodes", &run.episodes, "training episodes (0: the default for task and algo)", 0,
        100000000);
  ppo.bind(c);
  rainbow.bind(c);
  genetic.bind(c);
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
