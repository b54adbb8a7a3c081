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

// one column of a strategy's metrics row: genetic.csv writes it after the trainer's "episode"
// column, SUPERL_GENETIC carries it in names/values
struct MetricValue {
  enum class Format {
    kInteger,  // "%d" of the rounded value
    kFixed3,   // "%.3f"
    kFitness,  // a whole number (targets reached) as an integer, any other with 6 decimals
  };
  std::string name;
  double value = 0.0;
  Format format = Format::kFixed3;
};

// what the trainer tells a generation
struct GenerationContext {
  int generation = 0;         // counts from 0 and keys every random stream of the generation
  // the learner's success rate over the last 100 training episodes; on a task without success
  // its substitute, the progress of the mean return over them from the task's random-policy
  // return to its threshold, in [0, 1] (TaskSpec::progress)
  double success_rate = 0.0;
  int updates_so_far = 0;     // generations before this one that moved the learner
};

// what a generation did, as every population strategy reports it
struct GenerationReport {
  std::vector<MemberResult> members;  // every member evaluated, in the strategy's own order
  bool updated = false;               // the learner moved (the run counts genetic updates)
  std::vector<MetricValue> row;       // the strategy's columns, as columns() names them
  double wall_seconds = 0.0;          // of the whole generation
  double learner_seconds = 0.0;       // of it, gradient steps (ERL's and PDERL's learner on the
                                      // population's steps, CEM-TD3's actors and critic): the
                                      // run's time.learner, not its genetic evaluation
  long episodes_skipped = 0;          // evaluation episodes an exact early exit skipped
  // a standalone strategy (no learner): every episode the generation played, in the order it
  // reports them; they are the run's episodes (episodes.csv, the success window, the budget)
  std::vector<EpisodeStats> episodes;
  double exploration = 0.0;           // ... and their exploration column (the GA's sigma)
  // a strategy that reports a champion (PopulationStrategy::reports_champion): the policy the
  // run reports from now on (checkpoints, videos, eval, verify), and its test episodes this
  // generation, played on keys no training or evaluation episode uses, in no replay; the run
  // keeps their success and return windows beside its training episodes' (summary.json's
  // "champion")
  std::shared_ptr<const Policy> champion;
  std::vector<EpisodeStats> champion_episodes;
};

class PopulationStrategy {
 public:
  virtual ~PopulationStrategy() = default;
  // the names of its metrics row (genetic.csv's header after "episode"), the same every
  // generation
  virtual std::vector<std::string> columns() const = 0;
  // whether a generation follows training episode `episode` (1-based), which took the run's
  // training steps from steps_before to steps_after; a standalone strategy's run is its
  // generations, one after the other
  virtual bool due(int episode, long steps_before, long steps_after) const = 0;
  // one generation over `learner` (null for a standalone strategy)
  virtual GenerationReport generation(Learner* learner, const GenerationContext& context) = 0;
  // a standalone strategy: the run's policy now (its best member), for checkpoints, videos and
  // eval; null for a strategy over a learner (the learner's policy is the run's)
  virtual std::unique_ptr<Policy> policy() const { return nullptr; }
  // whether the run reports the population's champion rather than the learner's or the
  // members' own episodes: ERL and PDERL (the best member of each generation, as their code
  // tests it), CEM-RL (the distribution's mean) and the GA (its elite). Each generation's report
  // then carries the champion and its test episodes
  virtual bool reports_champion() const { return false; }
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

  // a standalone strategy runs without a learner (its algorithm names none) and owns its
  // members' network, as a learner's settings own the acting network: the checks of the
  // network on a task (UsageError naming the key), how its outputs read, the head a checkpoint
  // recorded applied (superl::Error with the reason when this strategy builds no such head),
  // and a policy with freshly initialised weights
  virtual bool standalone() const { return false; }
  virtual void validate(const TaskInfo& info) const {}
  virtual PolicyHead head(const TaskInfo& info) const;
  virtual void apply_head(const PolicyHead& recorded, const TaskInfo& info);
  // as LearnerSettings::apply_hidden: the settings changed to build a recorded shape's hidden
  // layers, superl::Error with the reason when none does
  virtual void apply_hidden(const std::vector<int>& sizes, const std::vector<Activation>& acts,
                            const TaskInfo& info);
  virtual std::unique_ptr<Policy> make_policy(const TaskInfo& info, uint64_t seed) const;
  // a standalone strategy's periodic checkpoints kept unless told (--keep-checkpoints), as
  // LearnerSpec::kept_checkpoints: 1 where each holds a replay buffer
  virtual int kept_checkpoints() const { return 3; }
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

// members ranked by fitness, best first; ties to the higher index (ERL's and CEM-RL's code sort
// ascending, stably, and reverse)
std::vector<int> rank_best_first(const std::vector<double>& fitness);

// the key offset of champion tests: generation g's test episodes are keyed kChampionTestKey + g,
// apart from every generation's evaluation (keyed g) and from `superl eval`'s set (2^40)
constexpr uint64_t kChampionTestKey = 1ull << 41;

// the champion's test in generation g: `genome` in `prototype`'s shape (and with its input
// normaliser) on `episodes` test episodes, unrecorded; fills r.champion and
// r.champion_episodes and returns the fitness per episode (ERL's test_score: a success rate,
// or a mean return), 0 without episodes
double test_champion(PopulationEvaluator& evaluator, const Policy& prototype, const float* genome,
                     uint64_t seed, uint64_t generation, int episodes, GenerationReport& r);

const std::vector<StrategySpec>& strategy_specs();
// the spec by name; throws UsageError listing the valid names
const StrategySpec& strategy_spec(const std::string& name);

}  // namespace superl
