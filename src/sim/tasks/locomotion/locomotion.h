// the MuJoCo locomotion tasks of gymnasium (v5, with the v4 forms as options): a planar or
// legged body runs forward for its return; no target, no success
#pragma once
#include <memory>
#include <string>

#include "sim/task.h"

namespace superl {

// throws superl::Error naming what the scene lacks
std::unique_ptr<Task> make_half_cheetah_task(std::shared_ptr<const Scene> scene);
std::unique_ptr<Task> make_hopper_task(std::shared_ptr<const Scene> scene);
std::unique_ptr<Task> make_walker2d_task(std::shared_ptr<const Scene> scene);
std::unique_ptr<Task> make_swimmer_task(std::shared_ptr<const Scene> scene);
std::unique_ptr<Task> make_ant_task(std::shared_ptr<const Scene> scene);
std::unique_ptr<Task> make_reacher_task(std::shared_ptr<const Scene> scene);  // reacher.cc

}  // namespace superl
