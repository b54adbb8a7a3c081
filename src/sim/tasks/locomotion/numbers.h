// what the locomotion tasks share: their scene numerics `locomotion_<key>`, read with a range,
// the motors' command ranges, and one control step's physics as gymnasium's do_simulation
#pragma once
#include <string>
#include <vector>

#include "sim/scene.h"

namespace superl {

// the scene's numeric locomotion_<key>, else `fallback`; throws Error "scene PATH: custom numeric
// 'locomotion_<key>' = V must be in [lo, hi] (task TASK)" outside the range (and, with `whole`,
// unless it is a whole number)
double locomotion_number(const Scene& scene, const std::string& task, const char* key,
                         double fallback, double lo, double hi, bool whole = false);

// each motor's ctrlrange (every one must be ctrllimited, and there must be one); throws Error
// naming the scene and the task
void motor_ranges(const Scene& scene, const std::string& task, std::vector<double>& lo,
                  std::vector<double>& hi);

// the motors' commands: each action entry clipped to its motor's range (a non-finite entry is
// 0); returns the sum of the squared commands, what a control cost charges
double command_motors(const mjModel* m, mjData* d, const float* action,
                      const std::vector<double>& lo, const std::vector<double>& hi);

// frame_skip mj_steps (counted in physics_steps), then mj_rnePostConstraint for the contact
// forces; false, and no mj_rnePostConstraint, as soon as a step diverges
bool step_physics(const mjModel* m, mjData* d, int frame_skip, long& physics_steps);

// mj_resetData, mj_forward and no warnings: a task's state before its first episode
void restart_physics(const mjModel* m, mjData* d);

// a task's state between two control steps: the physics, the episode's step count
// (0..max_steps) and the derived quantities the next step and observe() read
void save_episode(Writer& w, const mjModel* m, const mjData* d, int steps);
int load_episode(Reader& r, const mjModel* m, mjData* d, int max_steps);

}  // namespace superl
