// what the continuous off-policy actor-critic learners (TD3, DDPG, SAC: rl/td3, rl/ddpg, rl/sac)
// share, so that each of their folders holds its own update and nothing else:
//   - the keys every one of them has (buffer, batch, discount, Polyak rate, learning start,
//     policy delay, network width), bound under the learner's own section;
//   - the training loop of CleanRL's scripts: uniform random actions for the first
//     learning_starts steps, every step stored in a uniform replay buffer, one training step
//     per environment step once the step count passes learning_starts;
//   - the critics Q(s, a) over [s, a] (the action enters at the first layer, as in CleanRL), in
//     pairs updated on two threads when there are two (TD3's and SAC's twins), and their
//     target copies;
//   - the greedy policies (a deterministic tanh actor; tanh of a squashed Gaussian's mean);
//   - checkpoints: counters, random streams and the whole replay buffer, then the learner's
//     networks and optimizers.
//
// the step count: step g (0-based) is the g-th training environment step the learner observed.
// act() explores at random while g < learning_starts; observe() stores step g and trains once
// when g > learning_starts (CleanRL's `global_step > learning_starts`), so the first update is
// at step learning_starts + 1. Transitions a population strategy hands over (add_experience)
// go into the same buffer without counting as steps, but they count towards the learning
// start: with h of them, the random phase ends at g + h = learning_starts (Supe-RL's winners'
// shared steps count too). ERL's learner plays one episode per generation beside ten members'
// and its own steps alone would keep it random for the whole run (its first 19 episodes on
// hopper came to 372 steps, under ERL's 640); ERL's actor acts, with noise, from its first step.
//
// time limits: a truncated step is stored with done = 0 and its true next state, so the
// target bootstraps through the time limit; only a terminal state (a fall) stops it
// (CleanRL's real_next_obs and `terminations` only).
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/config.h"
#include "core/rng.h"
#include "nn/mlp.h"
#include "nn/optim.h"
#include "rl/learner.h"
#include "rl/replay.h"
#include "sim/task.h"

namespace superl {

// the keys of every continuous off-policy learner, CleanRL's defaults (td3_continuous_action.py)
struct OffPolicyConfig {
  int buffer_size = 1000000;   // replay slots; the oldest transition is overwritten when full
  int batch_size = 256;        // transitions per training step, drawn uniformly with replacement
  double gamma = 0.99;         // discount factor
  double tau = 0.005;          // Polyak rate of the target networks: target += tau (net - target)
  int learning_starts = 25000; // random actions before, training after this many steps
  int policy_frequency = 2;    // the actor (and, for TD3/DDPG, the targets) train every k steps
  int hidden = 256;            // width of the two ReLU hidden layers of actor and critics

  // registers the fields as "<section>.<key>"
  void bind(Config& c, const std::string& section);
};

// the hidden layers a checkpoint recorded over cfg: two layers of one width (<section>.hidden)
// and activation `hidden`, then an output layer of activation `out`; throws Error with the
// reason
void offpolicy_apply_hidden(const std::vector<int>& sizes, const std::vector<Activation>& acts,
                            const TaskInfo& info, const std::string& section, Activation out,
                            OffPolicyConfig& cfg, Activation hidden = Activation::kRelu);

// the networks of a deterministic actor-critic (ddpg.network):
//   kCleanRl  CleanRL's: actor nobs-H-H-nact ReLU, tanh output; critic nobs+nact-H-H-1 ReLU, the
//             action at the first layer; PyTorch's nn.Linear initialisation
//   kErl      ERL's and PDERL's (core/ddpg.py of both): actor nobs-H-H-nact with LayerNorm then
//             tanh on both hidden layers, tanh output; critic with the state and the action each
//             through its own 200-wide ELU layer, the two concatenated into 300 LayerNorm-ELU,
//             then 1; nn.Linear's initialisation, the output layers' weights and biases times 0.1
//             (the critic's, and the actor's: ERL builds its actors with init=True)
// ERL's critic is one Mlp here: its first layer is (nobs + nact) -> 400 with the two branches
// as diagonal blocks, rows [0, 200) reading the state and [200, 400) the action; the blocks
// outside start at 0 and their gradient is zeroed (Critic::split), so Adam and the soft
// updates keep them at 0 exactly: the same function and the same training as two layers.
enum class NetworkForm { kCleanRl, kErl };
constexpr int kErlCriticBranch = 200, kErlCriticHidden = 300;

// a Q network over [obs, action] (nobs + nact -> H -> H -> 1, ReLU; or ERL's), its target copy,
// its gradient, optimizer and workspaces
struct Critic {
  Mlp net, target;
  AlignedFloats grad;           // (net nparams)
  Adam opt;
  MlpWorkspace ws, target_ws;
  std::vector<float> q;         // (batch) the last forward's outputs
  std::vector<float> dq;        // (batch) d loss / d q
  std::vector<float> dx;        // (nobs + nact, batch) d loss / d input of the last backward
  int split = 0;              // ERL's form: the first layer's rows reading the state (the rest
                              //   read the action); 0: one dense first layer
  float max_grad_norm = 0.0f; // the gradient's L2 norm is clipped to this before each Adam step
                              //   (0: no clip; ERL and PDERL clip at 10)
  Critic() = default;
  Critic(int nobs, int nact, int hidden, double lr, int batch, Rng& init,
         NetworkForm form = NetworkForm::kCleanRl);
  // the gradient of a backward made ready for the step: the branches' outside zeroed (split),
  // then the norm clipped
  void finish_gradient();
  // d loss / d a of batch sample j after a backward: the last nact rows of dx's column j
  const float* action_gradient(int j) const {
    return dx.data() + static_cast<size_t>(j) * net.nin() + (net.nin() - nact);
  }
  int nact = 0;
  // networks and optimizer, for checkpoints
  void save(Writer& w) const;
  void load(Reader& r);
};

// a deterministic tanh actor (TD3, DDPG): nobs-H-H-nact, ReLU (or ERL's LayerNorm-tanh) then
// tanh (the action), its target copy, gradient, optimizer and workspaces
struct DeterministicActor {
  Mlp net, target;
  AlignedFloats grad;  // (net nparams)
  Adam opt;
  MlpWorkspace ws, target_ws;
  float max_grad_norm = 0.0f;  // as Critic's (PDERL clips its actor at 10, ERL does not)
  DeterministicActor() = default;
  DeterministicActor(int nobs, int nact, int hidden, double lr, Rng& init,
                     NetworkForm form = NetworkForm::kCleanRl);
  // clip(net(obs) + N(0, noise_std), -1, 1) into values (nact)
  void explore(const float* obs, Rng& rng, double noise_std, float* values) const;
  void save(Writer& w) const;
  void load(Reader& r);
};

// x (nobs + nact, batch) = the columns [obs_j; act_j] of obs (batch, nobs) and act (batch, nact)
void pack_inputs(const float* obs, const float* act, int nobs, int nact, int batch, float* x);

// the greedy policy of an actor network, by its head: a deterministic tanh actor's outputs are
// the action (TD3, DDPG); a tanh-squashed Gaussian's action is tanh of its mean outputs (SAC)
class ActorPolicy final : public Policy {
 public:
  ActorPolicy(const Mlp& actor, const PolicyHead& head)
      : actor_(actor), head_(head), out_(actor.nout(), 0.0f) {}
  int genome_size() const override { return actor_.nparams(); }
  float* genome() override { return actor_.params(); }
  const float* genome() const override { return actor_.params(); }
  void act(const float* obs, int* index, float* values) override;
  void scores(const float* obs, float* out) override { actor_.forward(obs, out); }
  std::unique_ptr<Policy> clone() const override {
    return std::make_unique<ActorPolicy>(actor_, head_);
  }
  const Mlp* network() const override { return &actor_; }
  PolicyHead output_head() const override { return head_; }

 private:
  Mlp actor_;
  PolicyHead head_;
  std::vector<float> out_;  // (nout) scratch
};

// the head of a deterministic tanh actor on a task: its outputs are the actions
PolicyHead deterministic_head(const TaskInfo& info);
// a recorded head (a checkpoint's) equals `own`, else Error naming the learner
void require_head(const PolicyHead& recorded, const PolicyHead& own, const std::string& learner,
                  const TaskInfo& info);

// moves an actor and, if given, its target towards `best` by one of the genetic rules
// (rl/learner.h): soft theta = tau theta + (1 - tau) best, or copy
void genetic_move(float* actor, float* target, const float* best, int n, GeneticRule rule,
                  double tau);

class OffPolicyLearner : public Learner {
 public:
  OffPolicyLearner(const TaskInfo& info, const OffPolicyConfig& cfg, uint64_t seed);

  void act(const float* obs, Rng& rng, int* index, float* values, int env) override;
  void observe(const Transition& t) override;
  void end_episode(bool success, double success_rate, int env) override { ++episodes_; }
  // the transitions go into replay as they are (a population's evaluation episodes)
  bool add_experience(const std::vector<Transition>& batch) override;
  // steps training steps on fresh batches once the buffer holds more than learning_starts
  // transitions (their own count sets the policy delay)
  long train_extra(long steps) override;
  // Q1(s, a): the first critic (TD3's and SAC's clipped targets take the smaller of two; the
  // deterministic policy gradient follows the first, and so does PDERL's filter)
  bool action_values(const float* obs, const float* values, const int* indices, int n,
                     float* q) override;
  void set_threads(int threads) override { threads_ = std::max(1, threads); }
  long updates() const override { return updates_; }
  // losses/*, charts/* of the learner (own_stats()), then the shared counters
  LearnerStats stats() const override;
  // header, counters, streams, replay buffer, then save_networks() / load_networks()
  void save_state(Writer& w) const override;
  void load_state(Reader& r) override;

  // for tests
  const OffPolicyConfig& common() const { return cfg_; }
  const ReplayBuffer& replay() const { return replay_; }
  long steps() const { return steps_; }
  long actor_updates() const { return actor_updates_; }
  long skipped_updates() const { return skipped_updates_; }
  long genetic_updates() const { return genetic_updates_; }
  // draws a batch from replay into the batch arrays below
  void sample_batch();
  // the batch arrays, (batch, nobs) etc.
  std::vector<float>& batch_obs() { return b_obs_; }
  std::vector<float>& batch_actions() { return b_act_; }
  std::vector<float>& batch_rewards() { return b_rew_; }
  std::vector<float>& batch_next_obs() { return b_next_; }
  std::vector<float>& batch_done() { return b_done_; }
  // the deterministic policy gradient step (TD3, DDPG) on the batch's states:
  // L = -mean Q(s, actor(s)) with Q = critics[0], d L / d a_j = -(1/B) dQ/da at (s_j,
  // actor(s_j)) (the critic is not trained by it), actor.grad = d L / d theta, one Adam step
  // of the actor; returns L (non-finite: nothing was stepped)
  double deterministic_policy_step(DeterministicActor& actor, std::vector<Critic>& critics);

 protected:
  // a training action for obs after learning_starts (values: nact in [-1, 1])
  virtual void explore(const float* obs, Rng& rng, float* values) = 0;
  // one training step at step `step` on a freshly sampled batch; returns false when the
  // critics' losses or gradients were not finite (nothing changed). A non-finite actor step
  // is skipped alone and counted in skipped_updates_ (the critics and targets went on)
  virtual bool train(long step) = 0;
  // the critic action_values() asks: critics[0]
  virtual Critic& first_critic() = 0;
  virtual void save_networks(Writer& w) const = 0;
  virtual void load_networks(Reader& r) = 0;
  // the learner's own diagnostics of its last training step
  virtual void own_stats(LearnerStats& s) const = 0;

  // helpers for the learners' updates, over critics[0..n): every critic's net (or target, if
  // `target`) on x (nobs + nact, batch) into its q; in parallel on up to threads_ threads
  void forward_critics(std::vector<Critic>& critics, int n, const float* x, bool target);
  // every critic's net: forward on x (the batch's [s, a]), mean squared error against y
  // (batch), one Adam step; returns the summed losses (non-finite: nothing was stepped)
  double fit_critics(std::vector<Critic>& critics, const float* x, const float* y);
  // backward of every critic's net from its dq after forward_critics(.., false), input
  // gradients only (into dx)
  void critic_input_gradients(std::vector<Critic>& critics, int n);
  // every critic's target += tau (net - target)
  void soft_update_targets(std::vector<Critic>& critics);
  // target += tau (net - target) over n floats
  void polyak(float* target, const float* net, int n) const;

  TaskInfo info_;
  OffPolicyConfig cfg_;
  int nobs_ = 0, nact_ = 0;
  int threads_ = 1;
  ReplayBuffer replay_;
  Rng sample_rng_;  // Stream::kReplay: minibatch draws
  Rng noise_rng_;   // Stream::kNoise: target smoothing noise, SAC's reparameterised samples

  // the batch, rows of one transition each
  std::vector<float> b_obs_, b_act_, b_rew_, b_next_, b_done_;
  std::vector<int> b_index_;
  std::vector<float> b_weight_;
  // scratch of the updates: critic inputs (batch, nobs + nact), actions and their gradients
  // (batch, nact), targets (batch)
  std::vector<float> x_, mu_, da_, y_;

  // the learning start's count: own steps and those handed over (add_experience)
  long experience() const { return steps_ + shared_; }
  long steps_ = 0;            // training environment steps observed
  long updates_ = 0;          // critic updates taken
  long actor_updates_ = 0;    // actor updates taken
  long skipped_updates_ = 0;  // training steps skipped for non-finite losses or gradients
  long rejected_steps_ = 0;   // transitions not stored for non-finite values
  long genetic_updates_ = 0;  // genetic_update() calls applied
  long episodes_ = 0;         // end_episode() calls
  long shared_ = 0;           // transitions taken through add_experience()
  long extra_steps_ = 0;      // training steps asked by train_extra()

 private:
  bool store(const Transition& t);
};

// what TD3 and DDPG share beyond the loop: a deterministic tanh actor over `ncritics` critics
// (keyed initialisation: the actor from stream (kInit, 0), critic k from (kInit, 1 + k)), the
// genome and greedy policy, the genetic move, Gaussian exploration, the statistics of the last
// step and the networks' part of checkpoints. Each learner's own update is its train()
class DeterministicActorCritic : public OffPolicyLearner {
 public:
  DeterministicActorCritic(const TaskInfo& info, const OffPolicyConfig& cfg, uint64_t seed,
                           double actor_lr, double critic_lr, int ncritics,
                           double exploration_noise, NetworkForm form = NetworkForm::kCleanRl);
  int genome_size() const override { return actor_.net.nparams(); }
  const float* genome() const override { return actor_.net.params(); }
  std::unique_ptr<Policy> make_policy() const override;
  // actor and target towards best; the critics and the Adams stay (see the .cc)
  void genetic_update(const float* best, GeneticRule rule, double tau) override;
  // the exploration noise's std
  double exploration() const override { return exploration_noise_; }

  // for tests
  DeterministicActor& actor() { return actor_; }
  std::vector<Critic>& critics() { return critics_; }

 protected:
  // clip(actor(obs) + N(0, exploration_noise), -1, 1)
  void explore(const float* obs, Rng& rng, float* values) override;
  Critic& first_critic() override { return critics_[0]; }
  // the actor, every critic, then the last step's statistics
  void save_networks(Writer& w) const override;
  void load_networks(Reader& r) override;
  // losses/qf_loss, losses/qf1_values, losses/actor_loss
  void own_stats(LearnerStats& s) const override;

  DeterministicActor actor_;
  std::vector<Critic> critics_;
  double exploration_noise_ = 0.0;
  double last_q_loss_ = 0.0, last_actor_loss_ = 0.0, last_q_ = 0.0;
};

}  // namespace superl
