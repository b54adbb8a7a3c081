// the one list of population strategies: a strategy lives in its own folder (evo/<name>/) and
// joins here with one row
#include "core/registry.h"
#include "evo/strategy.h"
#include "evo/supe_rl/supe_rl.h"

namespace superl {

const std::vector<StrategySpec>& strategy_specs() {
  static const std::vector<StrategySpec> specs = {
      {"supe_rl", "genetic",
       "Supe-RL: every GE episodes N mutated children of the agent, the best one soft-updates it",
       [] { return std::make_unique<SupeRlSettings>(); }},
  };
  return specs;
}

const StrategySpec& strategy_spec(const std::string& name) {
  return spec_named(strategy_specs(), name, "population strategy");
}

}  // namespace superl
