// the population evaluator, shared by `eval`, Supe-RL and every population method: members
// (genomes of one network shape) run the same seeded episodes, in parallel with OpenMP, one
// task and one policy copy per thread, greedy actions. The result does not depend on the thread
// count: each (member, episode) item is independent (its task restarts, its episode seed sets
// targets, starts and waves) and results land in indexed slots, combined in a fixed order.
//
// A member is either an explicit genome or a parent plus a keyed mutation. The second form is
// all that must travel to rebuild a child anywhere (Salimans et al. 2017 send seeds, not
// weights): the child is mutate(parent, Rng(seed, kMutation, generation, child), mut_p, mut_v).
#pragma once
#include <cstdint>
#include <memory>
#include <vector>

#include "core/rng.h"
#include "rl/learner.h"
#include "sim/registry.h"
#include "sim/rollout.h"

namespace superl {

// Algorithm 2 of the paper: child = parent with round(mut_p * n) distinct weights each
// += N(0, mut_v). (The paper samples indices with replacement; distinct indices make "a fraction
// mut_p of the weights" exact.) Draws come only from `rng`.
void mutate(const float* parent, float* child, int n, double mut_p, double mut_v, Rng& rng);

// a keyed mutation: the stream Rng(seed, Stream::kMutation, generation, child)
struct Mutation {
  uint64_t seed = 0;
  uint64_t generation = 0;
  uint64_t child = 0;
  double mut_p = 0.0;  // fraction of the weights mutated
  double mut_v = 0.0;  // std dev of the noise added to each
};

struct Member {
  std::vector<float> genome;  // explicit: genome_size floats; empty when made from a parent
  int parent = -1;            // else: index into the parents given to evaluate()
  Mutation mutation;          //   mutated by this keyed mutation
  static Member explicit_genome(std::vector<float> g);
  static Member mutated(int parent, const Mutation& m);
};

// the episodes every member runs: episode e starts from the task's restart state and is reset
// with Rng(seed, Stream::kEvaluation, key, e)
struct EpisodeSet {
  uint64_t seed = 0;
  uint64_t key = 0;
  int episodes = 0;
};

// one member's results summed over the episode set
struct MemberResult {
  // by the task's rule (TaskInfo::fitness): kSuccesses, the targets reached (a whole number,
  // exact in a double); kReturn, `reward` below. Higher is better
  double fitness = 0.0;
  int successes = 0;          // episodes that ended in a success (0 for tasks without one)
  double reward = 0.0;        // summed training reward
  double dense_reward = 0.0;  // summed dense term (Table 1)
  long steps = 0;             // control steps
  int diverged = 0;           // episodes ended by physics divergence or a non-finite action
};

struct Evaluation {
  std::vector<MemberResult> members;  // (nmembers)
  std::vector<EpisodeStats> items;    // (nmembers, episodes): member m's episode e at m*episodes+e
  int episodes = 0;
};

class PopulationEvaluator {
 public:
  // per-thread tasks are made here, once, and reused by every evaluation
  PopulationEvaluator(const TaskSpec& spec, std::shared_ptr<const Scene> scene, int threads);
  ~PopulationEvaluator();

  // every member on the episode set. `prototype` gives the network (each thread clones it);
  // parents[i] points at genome_size floats; record: keep each item's transitions for
  // transitions() (what Supe-RL shares with a value-based learner)
  Evaluation evaluate(const Policy& prototype, const std::vector<const float*>& parents,
                      const std::vector<Member>& members, const EpisodeSet& set, bool record);

  // member m's genome in the last evaluation (explicit, or the mutated child made from it)
  const float* genome(int member) const;
  // the transitions of member m's episode e in the last evaluation with record set, in step
  // order; the pointers stay valid until the next evaluate()
  std::vector<Transition> transitions(int member, int episode) const;

  int threads() const { return threads_; }
  const TaskInfo& info() const;

 private:
  struct Worker;
  struct Recorded;
  const TaskSpec& spec_;
  std::shared_ptr<const Scene> scene_;
  int threads_;
  std::vector<std::unique_ptr<Worker>> workers_;
  std::vector<float> genomes_;  // (nmembers, genome_size) of the last evaluation
  int genome_size_ = 0;
  int episodes_ = 0;
  std::vector<Recorded> recorded_;  // (nmembers, episodes) when recording
};

}  // namespace superl
