// placeholder until the indoor task lands
#include "sim/indoor.h"
#include "core/error.h"
namespace superl {
std::unique_ptr<Task> make_indoor_task(std::shared_ptr<const Scene>) { throw Error("indoor task not built yet"); }
}  // namespace superl
