#include "run/algorithms.h"

#include <algorithm>

#include "core/error.h"
#include "core/registry.h"

namespace superl {

const std::vector<AlgoSpec>& algo_specs() {
  static const std::vector<AlgoSpec> specs = [] {
    // the DDPG of ERL's and PDERL's code (core/ddpg.py, parameters.py): their networks
    // (LayerNorm-tanh actor layers 128 wide, the critic's 200 + 200 ELU branches into 300
    // LayerNorm-ELU: rl/offpolicy.h), actor lr 5e-5, critic lr 5e-4, tau 0.001 after every step
    // (no policy delay), batch 128, training once the buffer holds 5 batches of 128 (its learner
    // has no random phase), the critic's gradient norm clipped at 10 (PDERL's actor's too). Not
    // here: OU noise (theta 0.15, sigma 0.2, scale 0.3: a stationary std of 0.11, here Gaussian
    // 0.1)
    const std::vector<std::string> erl_ddpg = {
        "ddpg.network=erl",        "ddpg.learning_rate=5e-5", "ddpg.critic_learning_rate=5e-4",
        "ddpg.tau=0.001",          "ddpg.policy_frequency=1", "ddpg.batch_size=128",
        "ddpg.hidden=128",         "ddpg.learning_starts=640", "ddpg.critic_max_grad_norm=10"};
    std::vector<std::string> pderl_ddpg = erl_ddpg;
    pderl_ddpg.push_back("ddpg.actor_max_grad_norm=10");
    // combinations of a learner with a population strategy
    const std::vector<AlgoSpec> combined = {
        {"gppo", "ppo", "supe_rl", {}, "PPO + Supe-RL genetic soft updates (paper 3.1.2)"},
        // paper 3.1.1: the best child replaces the agent, the target follows with tau' = 0.1,
        // and the optimizer is SGD with its lr decayed 0.1 -> 0.001 by the success rate
        {"grainbow", "rainbow", "supe_rl",
         {"genetic.rule=copy_agent_soft_target", "genetic.tau=0.1", "rainbow.optimizer=sgd",
          "rainbow.sgd_lr_by_success=true"},
         "Rainbow + genetic evaluation: best child copied into the agent, SGD (paper 3.1.1)"},
        {"sgrainbow", "rainbow", "supe_rl", {"genetic.rule=soft_both", "genetic.tau=0.3"},
         "Rainbow + genetic soft updates of agent and target, tau'=0.3 (paper 3.1.1)"},
        // the genome is the actor; actor and target actor move towards the best child, and the
        // winner's evaluation transitions go into replay, as for SGRainbow
        {"gtd3", "td3", "supe_rl", {},
         "TD3 + Supe-RL: soft updates of actor and target actor, the winner's steps replayed"},
        {"gddpg", "ddpg", "supe_rl", {},
         "DDPG + Supe-RL: soft updates of actor and target actor, the winner's steps replayed"},
        {"gsac", "sac", "supe_rl", {},
         "SAC + Supe-RL: soft updates of the actor, the winner's steps replayed"},
        // ERL as published runs over DDPG; the paper's ERL-R and ERL with PPO are adaptations
        // (evo/erl/erl.h): Rainbow takes the population's steps into its replay and trains on
        // them as on its own, PPO (on-policy) takes none, only its actor joins the population
        {"erl", "ddpg", "erl", erl_ddpg,
         "ERL over DDPG: population evolved beside it, every step replayed, its actor synced in"},
        {"erl-ppo", "ppo", "erl", {},
         "ERL with PPO (the paper's adaptation): the PPO actor joins the evolved population"},
        {"erl-rainbow", "rainbow", "erl", {},
         "ERL with Rainbow (the paper's ERL-R): the population's steps go into its replay"},
        // PDERL as published runs over DDPG, as ERL; the paper's Figure 5 runs it with Rainbow
        // and PPO (evo/pderl/pderl.h says how their critics filter the distillation)
        {"pderl", "ddpg", "pderl", pderl_ddpg,
         "PDERL over DDPG: ERL with Q-filtered distillation crossover and proximal mutation"},
        {"pderl-ppo", "ppo", "pderl", {},
         "PDERL with PPO (the paper's Figure 5D): its V critic filters the distillation"},
        {"pderl-rainbow", "rainbow", "pderl", {},
         "PDERL with Rainbow (the paper's Figure 5C): its Q values filter the distillation"},
    };
    // every learner is an algorithm of its own name, alone, followed by its combinations
    std::vector<AlgoSpec> out;
    for (const LearnerSpec& l : learner_specs()) {
      out.push_back({l.name, l.name, "", {}, l.description});
      for (const AlgoSpec& a : combined)
        if (a.learner == l.name) out.push_back(a);
    }
    // then every standalone strategy (no learner) as an algorithm of its own name
    for (const StrategySpec& s : strategy_specs())
      if (s.settings()->standalone()) out.push_back({s.name, "", s.name, {}, s.description});
    return out;
  }();
  return specs;
}

const LearnerSpec& AlgoSpec::learner_spec() const {
  SUPERL_CHECK(has_learner(), "the learner of algo " + name + ", which has none");
  return superl::learner_spec(learner);
}

std::string algo_names() { return names_of(algo_specs()); }

namespace {
const AlgoSpec* find_algo(const std::string& name) { return find_named(algo_specs(), name); }

// every section some algorithm reads, beside [run]
std::vector<std::string> all_sections() {
  std::vector<std::string> out;
  auto add = [&](const std::string& s) {
    if (std::find(out.begin(), out.end(), s) == out.end()) out.push_back(s);
  };
  for (const auto& l : learner_specs()) add(l.name);
  for (const auto& s : strategy_specs()) add(s.section);
  return out;
}
}  // namespace

const AlgoSpec& algo_spec(const std::string& name) { return spec_named(algo_specs(), name, "algo"); }

std::vector<std::string> algo_sections(const AlgoSpec& algo) {
  std::vector<std::string> out = {"run"};
  if (algo.has_learner()) out.push_back(algo.learner);
  if (algo.genetic()) out.push_back(strategy_spec(algo.strategy).section);
  return out;
}

RunConfig::RunConfig(const RunConfig& o) { *this = o; }

RunConfig& RunConfig::operator=(const RunConfig& o) {
  if (this == &o) return *this;
  run = o.run;
  parts_algo_ = o.parts_algo_;
  learner_ = o.learner_ ? o.learner_->clone() : nullptr;
  strategy_ = o.strategy_ ? o.strategy_->clone() : nullptr;
  return *this;
}

void RunConfig::make_parts() {
  const AlgoSpec* algo = find_algo(run.algo);
  if (!algo || parts_algo_ == algo->name) return;
  learner_ = algo->has_learner() ? algo->learner_spec().settings() : nullptr;
  strategy_ = algo->genetic() ? strategy_spec(algo->strategy).settings() : nullptr;
  if (strategy_ && learner_) strategy_->adapt_to(algo->learner_spec());
  parts_algo_ = algo->name;
  // the presets, through the parts' own keys (a preset naming no key is a bug of its row)
  Config c;
  if (learner_) learner_->bind(c);
  if (strategy_) strategy_->bind(c);
  for (const std::string& p : algo->presets) c.set(p);
}

bool RunConfig::has_learner() const {
  const_cast<RunConfig*>(this)->make_parts();
  return learner_ != nullptr;
}

LearnerSettings& RunConfig::learner() {
  make_parts();
  SUPERL_CHECK(learner_ != nullptr, "the learner of an unknown algo");
  return *learner_;
}
const LearnerSettings& RunConfig::learner() const {
  return const_cast<RunConfig*>(this)->learner();
}
StrategySettings* RunConfig::strategy() {
  make_parts();
  return strategy_.get();
}
const StrategySettings* RunConfig::strategy() const {
  return const_cast<RunConfig*>(this)->strategy();
}

void RunConfig::resolve_defaults() {
  if (run.episodes > 0 || run.steps > 0) return;
  const TaskSpec& spec = task_spec(run.task);
  if (spec.default_steps > 0) run.steps = spec.default_steps;
  else run.episodes = spec.default_episodes;
}

void RunConfig::apply_algo_defaults(const AlgoSpec& algo, const TaskInfo& info) {
  run.algo = algo.name;
  run.task = info.name;
  parts_algo_.clear();  // fresh defaults and presets
  make_parts();
  // the task's presets for the sections this algorithm reads (a preset naming no key of its
  // section is a bug of the task's row)
  const std::vector<std::string> sections = algo_sections(algo);
  Config c;
  if (learner_) learner_->bind(c);
  if (strategy_) strategy_->bind(c);
  for (const std::string& p : task_spec(info.name).presets) {
    const std::string section = p.substr(0, p.find('.'));
    if (section != "run" &&
        std::find(sections.begin(), sections.end(), section) != sections.end())
      c.set(p);
  }
}

void RunConfig::bind_run(Config& c) {
  std::vector<std::string> tasks, algos;
  for (const auto& t : task_specs()) tasks.push_back(t.name);
  for (const auto& a : algo_specs()) algos.push_back(a.name);
  c.add("run.task", &run.task, "task", tasks);
  c.add("run.algo", &run.algo, "algorithm", algos);
  c.add("run.scene", &run.scene, "MJCF scene file; empty: the task's own");
  c.add("run.seed", &run.seed, "seed of every random stream", 0, 2147483647);
  c.add("run.episodes", &run.episodes,
        "training episodes (0: the default for the task, or none when run.steps is set)", 0,
        100000000);
  c.add("run.steps", &run.steps,
        "training environment steps; the run ends with the episode that reaches them (0: none)",
        0, 2000000000);
  c.add("run.budget", &run.budget,
        "what run.steps counts: training (the learner's steps) or all (with the population's; "
        "not the champion's test episodes)",
        {"training", "all"});
  c.add("run.best_every", &run.best_every,
        "training episodes between greedy scorings of the run's policy for checkpoints/best.ckpt "
        "(0: no best.ckpt)", 0, 100000000);
  c.add("run.best_episodes", &run.best_episodes,
        "greedy episodes of each scoring, the same selection set every time", 1, 100000);
  c.add("run.best_candidates", &run.best_candidates,
        "best-scoring policies kept until the run ends", 1, 100);
  c.add("run.best_rescore", &run.best_rescore,
        "held-out greedy episodes on which the candidates and the final policy are scored again "
        "at the end; the best is best.ckpt", 1, 100000);
  c.ignore_tables(all_sections(), "run.algo decides which sections are read");
}

void RunConfig::bind(Config& c) {
  bind_run(c);
  // an unknown run.algo binds no section: algo_spec() reports it where the algo is used
  const AlgoSpec* algo = find_algo(run.algo);
  if (!algo) return;
  make_parts();
  if (learner_) learner_->bind(c);
  if (strategy_) strategy_->bind(c);
  const std::vector<std::string> mine = algo_sections(*algo);
  std::vector<std::string> others;
  for (const std::string& s : all_sections())
    if (std::find(mine.begin(), mine.end(), s) == mine.end()) others.push_back(s);
  std::string list;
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

namespace {
// the learner handles the task's action space; throws UsageError naming the algos that do
void check_action_space(const AlgoSpec& algo, const TaskInfo& info) {
  if (!algo.has_learner()) return;  // a standalone strategy's network fits either space
  const LearnerSpec& learner = algo.learner_spec();
  if (info.discrete ? !learner.discrete : !learner.continuous) {
    std::string others;
    for (const auto& a : algo_specs()) {
      bool fits = false;
      if (a.has_learner()) {
        fits = info.discrete ? a.learner_spec().discrete : a.learner_spec().continuous;
      } else {
        // a standalone strategy's own checks of the task say (cem-td3 is continuous only)
        try {
          strategy_spec(a.strategy).settings()->validate(info);
          fits = true;
        } catch (const UsageError&) {
        }
      }
      if (fits) others += (others.empty() ? "" : ", ") + a.name;
    }
    throw UsageError("--algo " + algo.name + " needs a " +
                     (info.discrete ? "continuous" : "discrete") + "-action task; " + info.name +
                     " is " + (info.discrete ? "discrete" : "continuous") + " (use " + others +
                     ")");
  }
}
}  // namespace

std::unique_ptr<Learner> make_learner(const AlgoSpec& algo, const TaskInfo& info,
                                      const RunConfig& cfg) {
  check_action_space(algo, info);
  return cfg.learner().make(info, static_cast<uint64_t>(cfg.run.seed));
}

void validate_run_config(const AlgoSpec& algo, const TaskInfo& info, const RunConfig& cfg) {
  check_layer_width("task " + info.name + "'s " + std::to_string(info.nobs) + " observations",
                    info.nobs);
  check_layer_width("task " + info.name + "'s " + std::to_string(info.nact) + " actions",
                    info.nact);
  if (const StrategySettings* s = cfg.strategy()) {
    s->validate();
    if (s->standalone()) s->validate(info);
  }
  check_action_space(algo, info);
  if (cfg.has_learner()) cfg.learner().validate(info);
}

PolicyHead policy_head(const RunConfig& cfg, const TaskInfo& info) {
  return cfg.has_learner() ? cfg.learner().head(info) : cfg.strategy()->head(info);
}

void apply_policy_head(RunConfig& cfg, const PolicyHead& recorded, const TaskInfo& info) {
  if (cfg.has_learner()) cfg.learner().apply_head(recorded, info);
  else cfg.strategy()->apply_head(recorded, info);
}

void apply_policy_hidden(RunConfig& cfg, const std::vector<int>& sizes,
                         const std::vector<Activation>& acts, const TaskInfo& info) {
  if (cfg.has_learner()) cfg.learner().apply_hidden(sizes, acts, info);
  else cfg.strategy()->apply_hidden(sizes, acts, info);
}

std::unique_ptr<Policy> make_policy(const AlgoSpec& algo, const TaskInfo& info,
                                    const RunConfig& cfg) {
  if (!algo.has_learner()) return cfg.strategy()->make_policy(info, cfg.run.seed);
  return make_learner(algo, info, cfg)->make_policy();
}

}  // namespace superl
