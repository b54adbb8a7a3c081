#include "rl/ddpg/ddpg.h"

#include <cmath>

#include "core/serial.h"

namespace superl {

void DdpgConfig::bind(Config& c) {
  common.bind(c, "ddpg");
  c.add("ddpg.learning_rate", &learning_rate,
        "Adam step size of the actor, and of the critic unless ddpg.critic_learning_rate is set",
        0.0, 1.0);
  c.add("ddpg.critic_learning_rate", &critic_learning_rate,
        "Adam step size of the critic (0: ddpg.learning_rate)", 0.0, 1.0);
  c.add("ddpg.exploration_noise", &exploration_noise,
        "std of the Gaussian added to the actor's action while training", 0.0, 10.0);
  c.add("ddpg.network", &network,
        "cleanrl: ReLU layers of ddpg.hidden, the action at the critic's first layer; erl: ERL's "
        "and PDERL's, LayerNorm-tanh actor layers of ddpg.hidden and a critic of 200-wide ELU "
        "state and action branches into 300 LayerNorm-ELU",
        {"cleanrl", "erl"});
  c.add("ddpg.critic_max_grad_norm", &critic_max_grad_norm,
        "the critic's gradient is scaled down to this L2 norm before each step (0: no clip)", 0.0,
        1e9);
  c.add("ddpg.actor_max_grad_norm", &actor_max_grad_norm,
        "the actor's gradient is scaled down to this L2 norm before each step (0: no clip)", 0.0,
        1e9);
}

DdpgLearner::DdpgLearner(const TaskInfo& info, const DdpgConfig& cfg, uint64_t seed)
    : DeterministicActorCritic(
          info, cfg.common, seed, cfg.learning_rate,
          cfg.critic_learning_rate > 0 ? cfg.critic_learning_rate : cfg.learning_rate, 1,
          cfg.exploration_noise, cfg.form()) {
  actor_.max_grad_norm = static_cast<float>(cfg.actor_max_grad_norm);
  for (Critic& c : critics_) c.max_grad_norm = static_cast<float>(cfg.critic_max_grad_norm);
}

bool DdpgLearner::train(long step) {
  const int B = cfg_.batch_size;
  // the target: the target critic at (s', actor_target(s'))
  forward_batch(actor_.target, b_next_.data(), B, actor_.target_ws, mu_.data());
  pack_inputs(b_next_.data(), mu_.data(), nobs_, nact_, B, x_.data());
  forward_critics(critics_, 1, x_.data(), true);
  for (int j = 0; j < B; ++j)
    y_[j] = static_cast<float>(b_rew_[j] + cfg_.gamma * (1.0 - b_done_[j]) * critics_[0].q[j]);

  pack_inputs(b_obs_.data(), b_act_.data(), nobs_, nact_, B, x_.data());
  const double q_loss = fit_critics(critics_, x_.data(), y_.data());
  if (!std::isfinite(q_loss)) return false;
  last_q_loss_ = q_loss;
  double q_mean = 0.0;
  for (int j = 0; j < B; ++j) q_mean += critics_[0].q[j];
  last_q_ = q_mean / B;
  ++updates_;

  if (step % cfg_.policy_frequency != 0) return true;
  const double actor_loss = deterministic_policy_step(actor_, critics_);
  if (std::isfinite(actor_loss)) last_actor_loss_ = actor_loss;
  else ++skipped_updates_;  // the actor stays; the critics stepped, their targets follow
  polyak(actor_.target.params(), actor_.net.params(), actor_.net.nparams());
  soft_update_targets(critics_);
  return true;
}

std::unique_ptr<Learner> make_ddpg(const TaskInfo& info, const DdpgConfig& cfg, uint64_t seed) {
  return std::make_unique<DdpgLearner>(info, cfg, seed);
}

PolicyHead ddpg_head(const TaskInfo& info, const DdpgConfig&) { return deterministic_head(info); }

void ddpg_apply_head(const PolicyHead& recorded, const TaskInfo& info, DdpgConfig& cfg) {
  require_head(recorded, ddpg_head(info, cfg), "ddpg", info);
}

void ddpg_apply_hidden(const std::vector<int>& sizes, const std::vector<Activation>& acts,
                       const TaskInfo& info, DdpgConfig& cfg) {
  // the recorded actor says which form made it: LayerNorm-tanh layers are ERL's
  const bool erl = !acts.empty() && acts[0] == Activation::kLayerNormTanh;
  DdpgConfig changed = cfg;
  changed.network = erl ? "erl" : "cleanrl";
  offpolicy_apply_hidden(sizes, acts, info, "ddpg", Activation::kTanh, changed.common,
                         erl ? Activation::kLayerNormTanh : Activation::kRelu);
  cfg = changed;
}

}  // namespace superl
