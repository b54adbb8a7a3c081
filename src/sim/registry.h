// the one list of tasks. Every test that should cover all tasks iterates over task_specs().
// A task is its own folder, src/sim/tasks/<name>/ (its class and a make_<name>_task()), plus
// one row in task_specs() (registry.cc): nothing else names it.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "sim/task.h"

namespace superl {

struct TaskSpec {
  std::string name;           // "indoor"
  std::string scene_file;     // default scene, relative to the model directory
  std::string description;    // one line for `superl list`
  // makes a task on a scene; throws superl::Error naming what the scene lacks
  std::function<std::unique_ptr<Task>(std::shared_ptr<const Scene>)> make;
  // training episodes of a run that gives no budget: enough for every algorithm to reach the
  // threshold on the README's seeds; 0: the task's budget is default_steps
  int default_episodes = 1500;
  // the success rate over 100 episodes that counts as solved (the paper's levels: 0.90 indoor,
  // 0.95 aquatic): summary.json's episode_at_threshold. Meaningful only for a task whose
  // TaskInfo::has_success is set
  double success_threshold = 0.95;
  // "section.key=value" defaults of the algorithms on this task, over their own and their
  // algorithm's presets: each applies to an algorithm that reads its section (the locomotion
  // tasks give PPO CleanRL's settings). A new run takes them; a run's config.toml holds every
  // value, so a resumed run does not read them again
  std::vector<std::string> presets;
  // training steps of a run that gives no budget, where the task counts steps (locomotion)
  int default_steps = 0;
  // a task without success: the mean return over 100 training episodes that counts as solved
  // (summary.json's episode_at_threshold), and the mean return of a uniformly random policy;
  // progress() between them stands in for the success rate in schedules keyed on it (Supe-RL's
  // mutation rate)
  double return_threshold = 0.0;
  double random_return = 0.0;
  // (mean_return - random_return) / (return_threshold - random_return), clipped to [0, 1]
  double progress(double mean_return) const;
};

const std::vector<TaskSpec>& task_specs();
// the spec by name; throws UsageError listing the valid names
const TaskSpec& task_spec(const std::string& name);
std::string task_names();  // "indoor, aquatic"

// the folder holding our scenes: $SUPERL_MODEL_DIR, else model/ beside the executable, else
// ./model
std::string model_dir();
// the default scene path of a task
std::string default_scene_path(const TaskSpec& spec);

// loads a scene (default path when `scene_path` is empty) and makes one task on it, which
// validates that the scene has everything the task needs
struct LoadedTask {
  std::shared_ptr<const Scene> scene;
  std::unique_ptr<Task> task;
};
LoadedTask load_task(const std::string& name, const std::string& scene_path = "");

}  // namespace superl
