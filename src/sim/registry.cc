#include "sim/registry.h"

#include <unistd.h>

#include <cstdlib>
#include <fstream>

#include "core/error.h"
#include "sim/tasks/aquatic/aquatic.h"
#include "sim/tasks/indoor/indoor.h"
#include "sim/tasks/locomotion/locomotion.h"

namespace superl {

const char* terminal_name(Terminal t) {
  switch (t) {
    case Terminal::kNone: return "none";
    case Terminal::kSuccess: return "success";
    case Terminal::kCollision: return "collision";
    case Terminal::kTimeout: return "timeout";
    case Terminal::kDiverged: return "diverged";
  }
  return "unknown";
}

namespace {
// PPO on the locomotion tasks as CleanRL's ppo_continuous_action.py runs it (the published
// gymnasium v4 scores): 2048-step rollouts, 32 minibatches of 64, 10 epochs, 64-64 tanh networks
// with a linear mean output and log-std 0, orthogonal init, one Adam of lr 3e-4 (eps 1e-5)
// annealed to 0, one gradient-norm clip of 0.5 over both networks, observations normalised and
// rewards scaled (both clipped at 10), clip 0.2 with a clipped value loss, no entropy bonus
std::vector<std::string> locomotion_presets() {
  return {
    "ppo.horizon=2048",        "ppo.minibatch=64",       "ppo.epochs=10",
    "ppo.gamma=0.99",          "ppo.gae_lambda=0.95",    "ppo.clip=0.2",
    "ppo.clip_value=true",     "ppo.value_coef=0.5",     "ppo.entropy_coef=0",
    "ppo.actor_lr=0.0003",     "ppo.critic_lr=0.0003",   "ppo.adam_eps=0.00001",
    "ppo.max_grad_norm=0.5",   "ppo.joint_grad_norm=true", "ppo.anneal_lr=true",
    "ppo.actor_hidden=64",     "ppo.critic_hidden=64",   "ppo.actor_output=linear",
    "ppo.init=orthogonal",     "ppo.actor_init_scale=0.01", "ppo.init_log_std=0",
    "ppo.normalize_obs=true",  "ppo.obs_clip=10",        "ppo.normalize_reward=true",
    "ppo.reward_clip=10",
  };
}
}  // namespace

const std::vector<TaskSpec>& task_specs() {
  static const std::vector<TaskSpec> specs = {
      {"indoor", "indoor.xml",
       "TurtleBot3-like differential drive robot, 19-ray laser, walled room with obstacles; "
       "5 discrete turn rates",
       [](std::shared_ptr<const Scene> s) { return make_indoor_task(std::move(s)); }, 2000, 0.90,
       {}},
      {"aquatic", "aquatic.xml",
       "catamaran drone with two thrusters on a seeded time-varying wave field; continuous "
       "differential thrust",
       [](std::shared_ptr<const Scene> s) { return make_aquatic_task(std::move(s)); }, 1500, 0.95,
       {}},
      // locomotion: no success; a budget of 1M training steps, as the published scores use
      {"half_cheetah", "half_cheetah.xml",
       "gymnasium's HalfCheetah-v5: a planar two-legged runner, 6 motors; reward: forward "
       "velocity minus control cost",
       [](std::shared_ptr<const Scene> s) { return make_half_cheetah_task(std::move(s)); }, 0,
       0.0, locomotion_presets(), 1000000},
      {"hopper", "hopper.xml",
       "gymnasium's Hopper-v5: a planar one-legged hopper, 3 motors; reward: alive bonus, forward "
       "velocity, control cost; ends when it falls",
       [](std::shared_ptr<const Scene> s) { return make_hopper_task(std::move(s)); }, 0, 0.0,
       locomotion_presets(), 1000000},
  };
  return specs;
}

std::string task_names() {
  std::string out;
  for (const auto& s : task_specs()) out += (out.empty() ? "" : ", ") + s.name;
  return out;
}

const TaskSpec& task_spec(const std::string& name) {
  for (const auto& s : task_specs())
    if (s.name == name) return s;
  throw UsageError("unknown task '" + name + "' (valid: " + task_names() + ")");
}

static bool file_exists(const std::string& p) { return std::ifstream(p).good(); }

std::string model_dir() {
  if (const char* env = std::getenv("SUPERL_MODEL_DIR")) return env;
  char buf[4096];
  ssize_t n = readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n > 0) {
    buf[n] = 0;
    std::string exe(buf);
    std::string dir = exe.substr(0, exe.find_last_of('/'));
    // the binary lives at the top of the checkout (./superl) or in build/ below it
    for (const std::string& cand : {dir + "/model", dir + "/../model"})
      if (file_exists(cand + "/indoor.xml")) return cand;
  }
  return "model";
}

std::string default_scene_path(const TaskSpec& spec) { return model_dir() + "/" + spec.scene_file; }

LoadedTask load_task(const std::string& name, const std::string& scene_path) {
  const TaskSpec& spec = task_spec(name);
  LoadedTask out;
  out.scene = Scene::load(scene_path.empty() ? default_scene_path(spec) : scene_path);
  out.task = spec.make(out.scene);
  return out;
}

}  // namespace superl
