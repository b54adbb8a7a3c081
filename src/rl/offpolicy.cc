#include "rl/offpolicy.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/serial.h"
#include "rl/registry.h"

namespace superl {

void OffPolicyConfig::bind(Config& c, const std::string& s) {
  c.add(s + ".buffer_size", &buffer_size,
        "replay slots, the oldest overwritten when full (checkpoints hold every filled slot: "
        "8 nobs + 4 nact + 6 bytes each)", 1, 4000000);
  c.add(s + ".batch_size", &batch_size, "transitions per training step, uniform with replacement",
        1, 1 << 16);
  c.add(s + ".gamma", &gamma, "discount factor", 0.0, 1.0);
  c.add(s + ".tau", &tau, "Polyak rate of the target networks", 0.0, 1.0);
  c.add(s + ".learning_starts", &learning_starts,
        "uniform random actions before, one training step per environment step after "
        "(counting the steps a population strategy hands over)", 0, 2000000000);
  c.add(s + ".policy_frequency", &policy_frequency, "the actor trains every k training steps", 1,
        1000);
  c.add(s + ".hidden", &hidden, "width of the two ReLU hidden layers of actor and critics", 1,
        kMaxLayerWidth);
}

void offpolicy_apply_hidden(const std::vector<int>& sizes, const std::vector<Activation>& acts,
                            const TaskInfo& info, const std::string& section, Activation out,
                            OffPolicyConfig& cfg, Activation hidden) {
  const std::string have = "its network (" + network_text(sizes, acts) + ")";
  const bool fits = sizes.size() == 4 && acts.size() == 3 && sizes[1] == sizes[2] &&
                    acts[0] == hidden && acts[1] == hidden && acts[2] == out;
  if (!fits)
    throw Error(have + " has layers " + section + " does not build on task " + info.name +
                ": two " + activation_name(hidden) + " layers of one width (" + section +
                ".hidden), then " + activation_name(out));
  Config c;
  OffPolicyConfig changed = cfg;
  changed.bind(c, section);
  set_keys(c, {section + ".hidden=" + std::to_string(sizes[1])},
           have + " has hidden layers outside " + section + "'s settings");
  cfg = changed;
}

namespace {

// ERL's critic: [s, a] -> (elu(Ws s + bs), elu(Wa a + ba)), each 200 wide -> 300 LayerNorm-ELU
// -> 1, every block drawn as nn.Linear draws it (uniform in +-1/sqrt(its fan-in)), the output
// layer times 0.1
Mlp erl_critic(int nobs, int nact, Rng& init) {
  const int branch = kErlCriticBranch;
  Mlp net({nobs + nact, 2 * branch, kErlCriticHidden, 1},
          {Activation::kElu, Activation::kLayerNormElu, Activation::kLinear});
  net.init_fan_in(init);  // layers 1 and 2 as drawn; layer 0 drawn again by blocks below
  MatrixMap w = net.weight(0, net.params());
  VectorMap b = net.bias(0, net.params());
  w.setZero();
  const double bound_s = 1.0 / std::sqrt(static_cast<double>(nobs));
  const double bound_a = 1.0 / std::sqrt(static_cast<double>(nact));
  for (int j = 0; j < nobs; ++j)
    for (int i = 0; i < branch; ++i) w(i, j) = static_cast<float>(init.uniform(-bound_s, bound_s));
  for (int i = 0; i < branch; ++i) b(i) = static_cast<float>(init.uniform(-bound_s, bound_s));
  for (int j = 0; j < nact; ++j)
    for (int i = 0; i < branch; ++i)
      w(branch + i, nobs + j) = static_cast<float>(init.uniform(-bound_a, bound_a));
  for (int i = 0; i < branch; ++i) b(branch + i) = static_cast<float>(init.uniform(-bound_a, bound_a));
  net.scale_layer(2, 0.1f);
  return net;
}

}  // namespace

Critic::Critic(int nobs, int nact, int hidden, double lr, int batch, Rng& init, NetworkForm form)
    : nact(nact) {
  if (form == NetworkForm::kErl) {
    net = erl_critic(nobs, nact, init);
    split = kErlCriticBranch;
  } else {
    net = Mlp({nobs + nact, hidden, hidden, 1},
              {Activation::kRelu, Activation::kRelu, Activation::kLinear});
    net.init_fan_in(init);
  }
  target = net;
  grad.assign(net.nparams(), 0.0f);
  opt = Adam(net.nparams(), AdamConfig{lr, 0.9, 0.999, 1e-8});
  q.assign(batch, 0.0f);
  dq.assign(batch, 0.0f);
  dx.assign(static_cast<size_t>(nobs + nact) * batch, 0.0f);
}

void Critic::finish_gradient() {
  if (split > 0) {
    // the state rows see no action, the action rows no state
    MatrixMap g = net.weight(0, grad.data());
    const int nobs = net.nin() - nact;
    g.block(0, nobs, split, nact).setZero();
    g.block(split, 0, g.rows() - split, nobs).setZero();
  }
  if (max_grad_norm > 0.0f) clip_grad_norm(grad.data(), net.nparams(), max_grad_norm);
}

void Critic::save(Writer& w) const {
  w.floats(net.params(), net.nparams());
  w.floats(target.params(), target.nparams());
  opt.save(w);
}

void Critic::load(Reader& r) {
  r.floats(net.params(), net.nparams(), "critic parameters");
  r.floats(target.params(), target.nparams(), "target critic parameters");
  opt.load(r);
}

DeterministicActor::DeterministicActor(int nobs, int nact, int hidden, double lr, Rng& init,
                                       NetworkForm form) {
  const Activation h = form == NetworkForm::kErl ? Activation::kLayerNormTanh : Activation::kRelu;
  net = Mlp({nobs, hidden, hidden, nact}, {h, h, Activation::kTanh});
  net.init_fan_in(init);
  if (form == NetworkForm::kErl) net.scale_layer(2, 0.1f);
  target = net;
  grad.assign(net.nparams(), 0.0f);
  opt = Adam(net.nparams(), AdamConfig{lr, 0.9, 0.999, 1e-8});
}

void DeterministicActor::explore(const float* obs, Rng& rng, double noise_std,
                                 float* values) const {
  net.forward(obs, values);
  for (int i = 0; i < net.nout(); ++i)
    values[i] = static_cast<float>(std::clamp(values[i] + rng.normal(0.0, noise_std), -1.0, 1.0));
}

void DeterministicActor::save(Writer& w) const {
  w.floats(net.params(), net.nparams());
  w.floats(target.params(), target.nparams());
  opt.save(w);
}

void DeterministicActor::load(Reader& r) {
  r.floats(net.params(), net.nparams(), "actor parameters");
  r.floats(target.params(), target.nparams(), "target actor parameters");
  opt.load(r);
}

void pack_inputs(const float* obs, const float* act, int nobs, int nact, int batch, float* x) {
  const int nin = nobs + nact;
  for (int j = 0; j < batch; ++j) {
    std::copy(obs + static_cast<size_t>(j) * nobs, obs + static_cast<size_t>(j + 1) * nobs,
              x + static_cast<size_t>(j) * nin);
    std::copy(act + static_cast<size_t>(j) * nact, act + static_cast<size_t>(j + 1) * nact,
              x + static_cast<size_t>(j) * nin + nobs);
  }
}

void ActorPolicy::act(const float* obs, int* index, float* values) {
  actor_.forward(obs, out_.data());
  if (head_.kind == PolicyHead::Kind::kSquashedGaussian) {
    for (int i = 0; i < head_.nact; ++i) values[i] = std::tanh(out_[i]);
    return;
  }
  // tanh outputs are in [-1, 1]; the clamp only guards rounding (a NaN stays a NaN: the caller
  // ends the episode as diverged)
  for (int i = 0; i < head_.nact; ++i) values[i] = std::clamp(out_[i], -1.0f, 1.0f);
}

PolicyHead deterministic_head(const TaskInfo& info) {
  PolicyHead h;  // direct: the tanh outputs are the action
  h.nact = info.nact;
  h.scores = "actions";
  return h;
}

void require_head(const PolicyHead& recorded, const PolicyHead& own, const std::string& learner,
                  const TaskInfo& info) {
  if (recorded != own)
    throw Error("its head (" + recorded.describe() + ") is not " + learner + "'s on task " +
                info.name + " (" + own.describe() + ")");
}

void genetic_move(float* actor, float* target, const float* best, int n, GeneticRule rule,
                  double tau) {
  const float t = static_cast<float>(tau);
  const bool copy_actor = rule == GeneticRule::kCopyAgentSoftTarget;
  const bool copy_target = rule == GeneticRule::kSoftAgentCopyTarget;
  if (copy_actor) std::copy(best, best + n, actor);
  else soft_update(actor, best, n, t);
  if (!target) return;
  if (copy_target) std::copy(best, best + n, target);
  else soft_update(target, best, n, t);
}

// ---------------------------------------------------------------------------------------------
// the loop

OffPolicyLearner::OffPolicyLearner(const TaskInfo& info, const OffPolicyConfig& cfg,
                                   uint64_t seed)
    : info_(info), cfg_(cfg), nobs_(info.nobs), nact_(info.nact) {
  SUPERL_CHECK(!info.discrete && nobs_ > 0 && nact_ > 0,
               "a continuous off-policy learner needs a continuous-action task");
  ReplayConfig rc;
  rc.capacity = cfg_.buffer_size;
  rc.nobs = nobs_;
  rc.action_size = nact_;
  rc.sampling = ReplaySampling::kUniform;
  replay_ = ReplayBuffer(rc);
  sample_rng_ = Rng(seed, Stream::kReplay, 0);
  noise_rng_ = Rng(seed, Stream::kNoise, 0);
  const size_t B = static_cast<size_t>(cfg_.batch_size);
  b_obs_.assign(B * nobs_, 0.0f);
  b_next_.assign(B * nobs_, 0.0f);
  b_act_.assign(B * nact_, 0.0f);
  b_rew_.assign(B, 0.0f);
  b_done_.assign(B, 0.0f);
  b_index_.assign(B, 0);
  b_weight_.assign(B, 1.0f);
  x_.assign(B * (nobs_ + nact_), 0.0f);
  mu_.assign(B * nact_, 0.0f);
  da_.assign(B * nact_, 0.0f);
  y_.assign(B, 0.0f);
}

void OffPolicyLearner::act(const float* obs, Rng& rng, int* index, float* values, int env) {
  SUPERL_CHECK(env == 0, "an off-policy learner steps one environment");
  if (experience() < cfg_.learning_starts) {
    // CleanRL's action_space.sample(): uniform in the bounds [-1, 1]
    for (int i = 0; i < nact_; ++i) values[i] = static_cast<float>(rng.uniform(-1.0, 1.0));
    return;
  }
  explore(obs, rng, values);
}

bool OffPolicyLearner::store(const Transition& t) {
  if (!t.values || !all_finite(t.obs, nobs_) || !all_finite(t.next_obs, nobs_) ||
      !all_finite(t.values, nact_) || !std::isfinite(t.reward)) {
    ++rejected_steps_;
    return false;
  }
  // the buffer refuses actions outside [-1, 1]; the executed action is inside by the task's
  // contract, the clamp only guards a stray rounding
  float a[kMaxLayerWidth];
  for (int i = 0; i < nact_; ++i) a[i] = std::clamp(t.values[i], -1.0f, 1.0f);
  replay_.push(t.obs, a, t.reward, t.next_obs, t.terminal, 1);
  return true;
}

void OffPolicyLearner::observe(const Transition& t) {
  const long g = steps_++;
  const long h = experience() - 1;  // this step's index among every stored one
  store(t);
  if (h > cfg_.learning_starts && replay_.size() > 0) {
    sample_batch();
    if (!train(g)) ++skipped_updates_;
  }
}

bool OffPolicyLearner::add_experience(const std::vector<Transition>& batch) {
  for (const Transition& t : batch)
    if (store(t)) ++shared_;
  return true;
}

long OffPolicyLearner::train_extra(long steps) {
  // once the buffer (its own steps and those handed over) holds more than learning_starts
  // transitions: ERL trains from its shared buffer's 640th on, whoever made them
  if (replay_.size() <= cfg_.learning_starts) return 0;
  long taken = 0;
  for (long k = 0; k < steps; ++k) {
    sample_batch();
    if (train(extra_steps_++)) ++taken;
    else ++skipped_updates_;
  }
  return taken;
}

void OffPolicyLearner::sample_batch() {
  const int B = cfg_.batch_size;
  replay_.sample(B, 0.0, sample_rng_, b_index_.data(), b_weight_.data());
  for (int j = 0; j < B; ++j) {
    const int i = b_index_[j];
    std::copy(replay_.obs(i), replay_.obs(i) + nobs_,
              b_obs_.data() + static_cast<size_t>(j) * nobs_);
    std::copy(replay_.next_obs(i), replay_.next_obs(i) + nobs_,
              b_next_.data() + static_cast<size_t>(j) * nobs_);
    std::copy(replay_.action_vector(i), replay_.action_vector(i) + nact_,
              b_act_.data() + static_cast<size_t>(j) * nact_);
    b_rew_[j] = replay_.reward(i);
    b_done_[j] = replay_.done(i) ? 1.0f : 0.0f;
  }
}

bool OffPolicyLearner::action_values(const float* obs, const float* values, const int* indices,
                                     int n, float* q) {
  SUPERL_CHECK(values != nullptr, "action_values of a continuous learner without actions");
  Critic& c = first_critic();
  // in chunks, so that a genetic memory of thousands of states needs no workspace that large
  constexpr int kChunk = 1024;
  MlpWorkspace ws;
  std::vector<float> x;
  for (int start = 0; start < n; start += kChunk) {
    const int m = std::min(kChunk, n - start);
    x.resize(static_cast<size_t>(nobs_ + nact_) * m);
    pack_inputs(obs + static_cast<size_t>(start) * nobs_,
                values + static_cast<size_t>(start) * nact_, nobs_, nact_, m, x.data());
    forward_batch(c.net, x.data(), m, ws, q + start);
  }
  return true;
}

void OffPolicyLearner::forward_critics(std::vector<Critic>& critics, int n, const float* x,
                                       bool target) {
  const int B = cfg_.batch_size;
  // each critic on its own thread when there are two: the same arithmetic either way
#pragma omp parallel for num_threads(std::min(threads_, n)) schedule(static)
  for (int k = 0; k < n; ++k) {
    Critic& c = critics[k];
    if (target) forward_batch(c.target, x, B, c.target_ws, c.q.data());
    else forward_batch(c.net, x, B, c.ws, c.q.data());
  }
}

double OffPolicyLearner::fit_critics(std::vector<Critic>& critics, const float* x,
                                     const float* y) {
  const int n = static_cast<int>(critics.size()), B = cfg_.batch_size;
  std::vector<double> loss(n, 0.0);
  std::vector<uint8_t> finite(n, 1);
#pragma omp parallel for num_threads(std::min(threads_, n)) schedule(static)
  for (int k = 0; k < n; ++k) {
    Critic& c = critics[k];
    forward_batch(c.net, x, B, c.ws, c.q.data());
    // mean over the batch of (q - y)^2: d/dq_j = 2 (q_j - y_j) / B
    double sum = 0.0;
    for (int j = 0; j < B; ++j) {
      const double e = static_cast<double>(c.q[j]) - y[j];
      sum += e * e;
      c.dq[j] = static_cast<float>(2.0 * e / B);
    }
    loss[k] = sum / B;
    std::fill(c.grad.begin(), c.grad.end(), 0.0f);
    backward_batch(c.net, c.ws, c.dq.data(), c.grad.data());
    c.finish_gradient();
    finite[k] = std::isfinite(loss[k]) && all_finite(c.grad.data(), c.net.nparams());
  }
  double total = 0.0;
  for (int k = 0; k < n; ++k) {
    if (!finite[k]) return std::nan("");
    total += loss[k];
  }
#pragma omp parallel for num_threads(std::min(threads_, n)) schedule(static)
  for (int k = 0; k < n; ++k) critics[k].opt.step(critics[k].net.params(), critics[k].grad.data());
  return total;
}

void OffPolicyLearner::critic_input_gradients(std::vector<Critic>& critics, int n) {
#pragma omp parallel for num_threads(std::min(threads_, n)) schedule(static)
  for (int k = 0; k < n; ++k)
    backward_batch(critics[k].net, critics[k].ws, critics[k].dq.data(), nullptr,
                   critics[k].dx.data());
}

void OffPolicyLearner::polyak(float* target, const float* net, int n) const {
  // soft_update(a, b, n, t): a = t a + (1 - t) b, here target = (1 - tau) target + tau net
  soft_update(target, net, n, static_cast<float>(1.0 - cfg_.tau));
}

void OffPolicyLearner::soft_update_targets(std::vector<Critic>& critics) {
  for (Critic& c : critics) polyak(c.target.params(), c.net.params(), c.net.nparams());
}

double OffPolicyLearner::deterministic_policy_step(DeterministicActor& actor,
                                                   std::vector<Critic>& critics) {
  const int B = cfg_.batch_size;
  forward_batch(actor.net, b_obs_.data(), B, actor.ws, mu_.data());
  pack_inputs(b_obs_.data(), mu_.data(), nobs_, nact_, B, x_.data());
  Critic& q = critics[0];
  forward_critics(critics, 1, x_.data(), false);
  double loss = 0.0;
  for (int j = 0; j < B; ++j) {
    loss -= q.q[j];
    q.dq[j] = -1.0f / B;
  }
  loss /= B;
  critic_input_gradients(critics, 1);
  for (int j = 0; j < B; ++j)
    std::copy(q.action_gradient(j), q.action_gradient(j) + nact_,
              da_.data() + static_cast<size_t>(j) * nact_);
  std::fill(actor.grad.begin(), actor.grad.end(), 0.0f);
  backward_batch(actor.net, actor.ws, da_.data(), actor.grad.data());
  if (actor.max_grad_norm > 0.0f)
    clip_grad_norm(actor.grad.data(), actor.net.nparams(), actor.max_grad_norm);
  if (!std::isfinite(loss) || !all_finite(actor.grad.data(), actor.net.nparams()))
    return std::nan("");
  actor.opt.step(actor.net.params(), actor.grad.data());
  ++actor_updates_;
  return loss;
}

DeterministicActorCritic::DeterministicActorCritic(const TaskInfo& info,
                                                   const OffPolicyConfig& cfg, uint64_t seed,
                                                   double actor_lr, double critic_lr,
                                                   int ncritics, double exploration_noise,
                                                   NetworkForm form)
    : OffPolicyLearner(info, cfg, seed), exploration_noise_(exploration_noise) {
  Rng actor_init(seed, Stream::kInit, 0);
  actor_ = DeterministicActor(nobs_, nact_, cfg_.hidden, actor_lr, actor_init, form);
  for (int k = 0; k < ncritics; ++k) {
    Rng critic_init(seed, Stream::kInit, 1 + static_cast<uint64_t>(k));
    critics_.emplace_back(nobs_, nact_, cfg_.hidden, critic_lr, cfg_.batch_size, critic_init,
                          form);
  }
}

std::unique_ptr<Policy> DeterministicActorCritic::make_policy() const {
  return std::make_unique<ActorPolicy>(actor_.net, deterministic_head(info_));
}

void DeterministicActorCritic::explore(const float* obs, Rng& rng, float* values) {
  actor_.explore(obs, rng, exploration_noise_, values);
}

void DeterministicActorCritic::genetic_update(const float* best, GeneticRule rule, double tau) {
  SUPERL_CHECK(tau >= 0.0 && tau <= 1.0, "genetic_update: tau outside [0, 1]");
  if (!all_finite(best, actor_.net.nparams())) {
    ++skipped_updates_;  // never let a broken genome into the actor
    return;
  }
  // the actor and its target move towards the best child (the rule says how: soft, or a copy
  // of one of them). The critics stay: they estimate Q of the replayed behaviour under the
  // current actor, which the soft step moves by (1 - tau) of a mutation, of the order of a few
  // of the actor's own steps; their next targets come from the moved target actor, so they
  // follow it as they follow those steps. The Adams keep their moments, as PPO's do
  // (rl/ppo/ppo.cc): the jump is small, the running gradient scale stays valid, and a reset
  // would make the next steps full lr-sized sign steps on every weight.
  genetic_move(actor_.net.params(), actor_.target.params(), best, actor_.net.nparams(), rule,
               tau);
  ++genetic_updates_;
}

void DeterministicActorCritic::own_stats(LearnerStats& s) const {
  s.values = {{"losses/qf_loss", last_q_loss_},
              {"losses/qf1_values", last_q_},
              {"losses/actor_loss", last_actor_loss_}};
}

void DeterministicActorCritic::save_networks(Writer& w) const {
  actor_.save(w);
  for (const Critic& c : critics_) c.save(w);
  for (double v : {last_q_loss_, last_actor_loss_, last_q_}) w.f64(v);
}

void DeterministicActorCritic::load_networks(Reader& r) {
  actor_.load(r);
  for (Critic& c : critics_) c.load(r);
  for (double* v : {&last_q_loss_, &last_actor_loss_, &last_q_}) *v = r.f64("statistics");
}

LearnerStats OffPolicyLearner::stats() const {
  LearnerStats s;
  own_stats(s);
  s.values.push_back({"charts/replay_size", static_cast<double>(replay_.size())});
  s.values.push_back({"charts/actor_updates", static_cast<double>(actor_updates_)});
  s.values.push_back({"charts/shared_transitions", static_cast<double>(shared_)});
  s.values.push_back({"charts/skipped_updates", static_cast<double>(skipped_updates_)});
  return s;
}

// ---------------------------------------------------------------------------------------------
// checkpoints

void OffPolicyLearner::save_state(Writer& w) const {
  w.str(name());
  w.i32(nobs_);
  w.i32(nact_);
  for (long c : {steps_, updates_, actor_updates_, skipped_updates_, rejected_steps_,
                 genetic_updates_, episodes_, shared_, extra_steps_})
    w.i64(c);
  w.rng(sample_rng_);
  w.rng(noise_rng_);
  replay_.save(w);
  save_networks(w);
}

void OffPolicyLearner::load_state(Reader& r) {
  const std::string name = r.str("learner name");
  if (name != this->name()) r.fail("holds a " + name + " learner, not " + this->name());
  const int nobs = r.i32("observation size"), nact = r.i32("action size");
  if (nobs != nobs_ || nact != nact_)
    r.fail("a " + name + " learner for " + std::to_string(nobs) + " observations and " +
           std::to_string(nact) + " actions does not fit this task (" + std::to_string(nobs_) +
           ", " + std::to_string(nact_) + ")");
  for (long* c : {&steps_, &updates_, &actor_updates_, &skipped_updates_, &rejected_steps_,
                  &genetic_updates_, &episodes_, &shared_, &extra_steps_}) {
    *c = static_cast<long>(r.i64("counters"));
    if (*c < 0) r.fail("a negative counter");
  }
  r.rng(sample_rng_, "replay stream");
  r.rng(noise_rng_, "noise stream");
  replay_.load(r, nact_, 1);
  load_networks(r);
}

}  // namespace superl
