// placeholder until the aquatic task lands
#include "sim/aquatic.h"
#include "core/error.h"
namespace superl {
std::unique_ptr<Task> make_aquatic_task(std::shared_ptr<const Scene>) { throw Error("aquatic task not built yet"); }
}  // namespace superl
