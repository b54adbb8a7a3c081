// what the locomotion tasks share: their scene numerics `locomotion_<key>`, read with a range,
// and the motors' command ranges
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

}  // namespace superl
