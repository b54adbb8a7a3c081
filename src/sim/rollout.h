// the one episode loop: genetic and `eval` evaluation, videos and bench run their episodes
// through run_episode(), and training, whose environments step in lockstep, runs each of its
// steps through take_step() and make_transition(), the same loop's body; so an action that is
// not finite, a diverged physics step, the transition a learner sees and the observation swap
// are handled in one place.
//
//   obs = observe()
//   loop: act(obs) -> action
//         action not finite (a NaN in a network's output) -> the episode ends as diverged; the
//           physics never sees it, and no transition is made
//         step(action) -> reward, terminal; next_obs = observe()
//         unless the step diverged (MuJoCo reset its mjData): on_step(transition, result)
//         obs <- next_obs
//
// A transition is terminal when the step ended the MDP (a success or a collision: no bootstrap
// past it) and truncated when a timeout cut the episode short (the state had a future). A
// diverged step is never learned from: its transition does not exist.
#pragma once
#include <algorithm>
#include <utility>
#include <vector>

#include "core/rng.h"
#include "sim/task.h"

namespace superl {

// one environment step as a learner sees it
struct Transition {
  const float* obs = nullptr;       // (nobs) s_t
  int action = 0;                   // discrete action index
  const float* values = nullptr;    // (nact) continuous action actually executed, or null
  float reward = 0.0f;              // r_t
  const float* next_obs = nullptr;  // (nobs) s_{t+1}
  bool terminal = false;            // s_{t+1} is terminal: do not bootstrap
  bool truncated = false;           // the episode was cut (timeout) without a terminal state
  int env = 0;                      // the training environment it came from (0..envs-1), for a
                                    // learner whose rollouts hold several in lockstep
};

// whether an action may reach the physics: a discrete index >= 0, or finite continuous values
// (a policy reports a NaN in its outputs as index -1 or non-finite values)
inline bool action_finite(bool discrete, int index, const float* values, int nact) {
  return discrete ? index >= 0 : all_finite(values, nact);
}

// what one episode did, as a sum plus a count (merged later by whoever runs many)
struct EpisodeStats {
  Terminal terminal = Terminal::kNone;  // why it ended
  int steps = 0;                        // control steps, the diverged one included
  double reward = 0.0;                  // summed training reward
  double dense_reward = 0.0;            // summed dense shaping term (Table 1)
  bool success() const { return terminal == Terminal::kSuccess; }
  bool diverged() const { return terminal == Terminal::kDiverged; }
};

// the scratch of one episode loop: observation buffers and the action, made once per thread
// so that an episode allocates nothing
struct RolloutScratch {
  std::vector<float> obs, next_obs, values;  // (nobs), (nobs), (max(1, nact))
  explicit RolloutScratch(const TaskInfo& info)
      : obs(info.nobs), next_obs(info.nobs), values(std::max(1, info.nact)) {}
};

// runs one episode of `task` from its current state (the caller has reset it) to its end.
//   act(const float* obs, int* index, float* values): the action for obs; discrete tasks set
//     *index, continuous tasks fill values (nact)
//   on_step(const Transition&, const StepResult&): every step that did not diverge, after the
//     physics; the transition's pointers are valid during the call only
// one control step of an episode loop, after the policy chose (index, values): the physics,
// unless the action is not finite (then the step ends the episode as diverged and the physics
// never sees it), and unless the step diverged the next observation into next_obs (nobs)
inline StepResult take_step(Task& task, int index, const float* values, float* next_obs) {
  const TaskInfo& info = task.info();
  StepResult s;
  if (action_finite(info.discrete, index, values, info.nact))
    s = task.step(info.discrete ? Action::discrete(index) : Action::continuous(values));
  else
    s.terminal = Terminal::kDiverged;  // a NaN action never reaches the physics
  if (s.terminal != Terminal::kDiverged) task.observe(next_obs);
  return s;
}

// the step in an episode's sums
inline void add_step(EpisodeStats& stats, const StepResult& s) {
  ++stats.steps;
  stats.reward += s.reward;
  stats.dense_reward += s.dense_reward;
  stats.terminal = s.terminal;
}

// the transition of a step that did not diverge; its pointers are the caller's buffers
inline Transition make_transition(const TaskInfo& info, const float* obs, int index,
                                  const float* values, const StepResult& s,
                                  const float* next_obs) {
  Transition t;
  t.obs = obs;
  t.action = index;
  t.values = info.discrete ? nullptr : values;
  t.reward = static_cast<float>(s.reward);
  t.next_obs = next_obs;
  t.terminal = ends_mdp(s.terminal);
  t.truncated = s.terminal == Terminal::kTimeout;
  return t;
}

// runs one episode of `task` from its current state (the caller has reset it) to its end.
//   act(const float* obs, int* index, float* values): the action for obs; discrete tasks set
//     *index, continuous tasks fill values (nact)
//   on_step(const Transition&, const StepResult&): every step that did not diverge, after the
//     physics; the transition's pointers are valid during the call only
template <class Act, class OnStep>
EpisodeStats run_episode(Task& task, RolloutScratch& scratch, Act&& act, OnStep&& on_step) {
  const TaskInfo& info = task.info();
  EpisodeStats stats;
  task.observe(scratch.obs.data());
  while (stats.terminal == Terminal::kNone) {
    int index = 0;
    float* values = scratch.values.data();
    act(static_cast<const float*>(scratch.obs.data()), &index, values);
    const StepResult s = take_step(task, index, values, scratch.next_obs.data());
    add_step(stats, s);
    if (s.terminal == Terminal::kDiverged) break;
    const Transition t =
        make_transition(info, scratch.obs.data(), index, values, s, scratch.next_obs.data());
    on_step(t, static_cast<const StepResult&>(s));
    std::swap(scratch.obs, scratch.next_obs);
  }
  return stats;
}

// the same without a per-step observer
template <class Act>
EpisodeStats run_episode(Task& task, RolloutScratch& scratch, Act&& act) {
  return run_episode(task, scratch, std::forward<Act>(act),
                     [](const Transition&, const StepResult&) {});
}

}  // namespace superl
