// the indoor navigation task (see model/indoor.xml for its parameters)
#pragma once
#include <memory>

#include "sim/task.h"

namespace superl {

// throws superl::Error naming what the scene lacks when it is not a indoor scene
std::unique_ptr<NavigationTask> make_indoor_task(std::shared_ptr<const Scene> scene);

}  // namespace superl
