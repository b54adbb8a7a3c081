// DDPG (Lillicrap et al. 2016, "Continuous control with deep reinforcement learning"), in the
// form of CleanRL's ddpg_continuous_action.py, whose defaults it keeps. That form follows
// Fujimoto et al.'s "OurDDPG" rather than the paper: Gaussian exploration noise N(0, 0.1)
// instead of Ornstein-Uhlenbeck, 256-256 layers with the action at the critic's first layer,
// one learning rate 3e-4, batch 256, tau 0.005, and the actor and targets updated every
// second step.
//
// networks: a deterministic actor nobs-256-256-nact (ReLU, tanh output: the action), one
// critic Q over [s, a] (nobs+nact-256-256-1, ReLU), target copies of both.
// the loop (rl/offpolicy.h): uniform random actions for learning_starts steps, then
//   a = clip(actor(s) + N(0, exploration_noise), -1, 1).
// one training step, read top to bottom in ddpg.cc:
//   target  y = r + gamma (1 - done) Q_target(s', actor_target(s'))    (no smoothing, one Q)
//   critic  L_Q = mean (Q(s, a) - y)^2, one Adam step
//   every policy_frequency steps:
//     actor   L_pi = -mean Q(s, actor(s)), one Adam step (the deterministic policy gradient)
//     targets theta' += tau (theta - theta') for the actor and the critic
// the genome is the actor's flat parameter buffer.
//
// ddpg.network = "erl" builds ERL's and PDERL's networks instead (rl/offpolicy.h NetworkForm):
// LayerNorm-tanh actor layers, the critic's state and action through their own 200-wide ELU
// layers into 300 LayerNorm-ELU; with ddpg.critic_max_grad_norm = 10 (both) and
// ddpg.actor_max_grad_norm = 10 (PDERL) as their code clips. Their OU exploration noise is not
// built: Gaussian noise of std exploration_noise here.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "rl/offpolicy.h"

namespace superl {

struct DdpgConfig {
  OffPolicyConfig common;          // buffer 1e6, batch 256, gamma 0.99, tau 0.005,
                                   //   learning_starts 25e3, policy_frequency 2, 256-256
  double learning_rate = 3e-4;     // Adam step size of the actor (and of the critic, unless ...)
  double critic_learning_rate = 0; // ... this is set (> 0): ERL's and PDERL's DDPG take 5e-4
                                   //   for the critic beside 5e-5 for the actor
  double exploration_noise = 0.1;  // std of the Gaussian added to the actor's action
  std::string network = "cleanrl";  // "cleanrl" or "erl" (rl/offpolicy.h NetworkForm)
  double critic_max_grad_norm = 0;  // clip of the critic's gradient norm (0: none)
  double actor_max_grad_norm = 0;   // clip of the actor's gradient norm (0: none)
  NetworkForm form() const {
    return network == "erl" ? NetworkForm::kErl : NetworkForm::kCleanRl;
  }

  void bind(Config& c);
};

class DdpgLearner final : public DeterministicActorCritic {
 public:
  DdpgLearner(const TaskInfo& info, const DdpgConfig& cfg, uint64_t seed);

  std::string name() const override { return "ddpg"; }
  // for tests
  bool train(long step) override;
};

std::unique_ptr<Learner> make_ddpg(const TaskInfo& info, const DdpgConfig& cfg, uint64_t seed);
PolicyHead ddpg_head(const TaskInfo& info, const DdpgConfig& cfg);
void ddpg_apply_head(const PolicyHead& recorded, const TaskInfo& info, DdpgConfig& cfg);
void ddpg_apply_hidden(const std::vector<int>& sizes, const std::vector<Activation>& acts,
                       const TaskInfo& info, DdpgConfig& cfg);

}  // namespace superl
