// the population-strategy interface: Supe-RL today, GA, ERL, PDERL and CEM-RL next are peers
// over the shared population evaluator (evo/evaluator.h). A strategy decides what to evaluate
// and when, what to do with the results (move the learner, share transitions, replace members),
// keeps its own state for checkpoints and reports one metrics row per generation.
#pragma once
#include <cstdint>
#include <memory>
#include <string>

#include "core/config.h"
#include "evo/evaluator.h"
#include "rl/learner.h"
#include "rl/registry.h"
#include "sim/registry.h"

namespace superl {

class Writer;
class Reader;

// what a generation did, as genetic.csv and SUPERL_GENETIC report it
struct GeneticOutcome {
  int generation = 0;
  double mut_p = 0.0;
  std::vector<MemberResult> members;  // [0] is the agent, [1..N] the children
  int winner = 0;                     // index into members; 0 when the agent keeps its place
  bool updated = false;               // the learner moved towards a member
  int transitions_shared = 0;         // transitions the learner took from the evaluation
  double wall_seconds = 0.0;
};

class PopulationStrategy {
 public:
  virtual ~PopulationStrategy() = default;
  // whether a generation follows training episode `episode` (1-based)
  virtual bool due(int episode) const = 0;
  // one generation over `learner`; success_rate is the learner's over the last 100 episodes;
  // `generation` counts from 0 and keys every random stream of the generation
  virtual GeneticOutcome generation(Learner& learner, double success_rate, int generation) = 0;
  // what carries over from one generation to the next (the trainer keeps the counters),
  // for checkpoints; load_state() throws superl::Error naming the field that does not fit
  virtual void save_state(Writer& w) const = 0;
  virtual void load_state(Reader& r) = 0;
};

// one strategy's hyper-parameters, bound to a Config, and the strategy made from them
class StrategySettings {
 public:
  virtual ~StrategySettings() = default;
  virtual std::unique_ptr<StrategySettings> clone() const = 0;
  // the strategy's config section, e.g. [genetic]
  virtual void bind(Config& c) = 0;
  // defaults that depend on the learner it runs over (set before presets and files apply)
  virtual void adapt_to(const LearnerSpec& learner) {}
  // cross-key checks; throws UsageError naming the keys
  virtual void validate() const {}
  // the strategy of a run: per-thread evaluation tasks on `scene`, every stream keyed by seed
  virtual std::unique_ptr<PopulationStrategy> make(const TaskSpec& spec,
                                                   std::shared_ptr<const Scene> scene,
                                                   uint64_t seed, int threads) const = 0;
};

struct StrategySpec {
  std::string name;         // "supe_rl": --algo rows refer to it
  std::string section;      // its config section: "genetic"
  std::string description;  // one line for `superl list`
  std::function<std::unique_ptr<StrategySettings>()> settings;  // the defaults
};

const std::vector<StrategySpec>& strategy_specs();
// the spec by name; throws UsageError listing the valid names
const StrategySpec& strategy_spec(const std::string& name);

}  // namespace superl
