#include "rl/registry.h"

#include "core/registry.h"
#include "rl/ppo/ppo.h"
#include "rl/rainbow/rainbow.h"

namespace superl {

const std::vector<LearnerSpec>& learner_specs() {
  static const std::vector<LearnerSpec> specs = {
      {"ppo", "clipped PPO with GAE, Gaussian (or categorical) policy", true, true, false,
       [] { return std::make_unique<SettingsOf<PpoConfig>>(make_ppo, nullptr, ppo_head,
                                                       ppo_apply_head); }},
      {"rainbow", "double + dueling DQN with prioritized replay (n-step, C51, noisy as switches)",
       true, false, true,
       [] { return std::make_unique<SettingsOf<RainbowConfig>>(make_rainbow, check_rainbow,
                                                           rainbow_head, rainbow_apply_head); }},
  };
  return specs;
}

const LearnerSpec& learner_spec(const std::string& name) {
  return spec_named(learner_specs(), name, "learner");
}

}  // namespace superl
