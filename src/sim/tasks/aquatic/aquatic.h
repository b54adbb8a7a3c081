// the aquatic navigation task (see model/aquatic.xml for its parameters)
#pragma once
#include <memory>

#include "sim/task.h"

namespace superl {

// throws superl::Error naming what the scene lacks when it is not a aquatic scene
std::unique_ptr<NavigationTask> make_aquatic_task(std::shared_ptr<const Scene> scene);

}  // namespace superl
