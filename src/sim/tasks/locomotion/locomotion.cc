// the locomotion tasks, as gymnasium defines them (gymnasium/envs/mujoco/<env>_v5.py; v4 where
// an option says so). One control step: ctrl = the action clipped to the motors' ctrlrange,
// frame_skip mj_steps, then mj_rnePostConstraint (the contact forces some observations read),
// as gymnasium's MujocoEnv.do_simulation does; positions are read from qpos.
//
// HalfCheetah (half_cheetah_v5.py; v4 is the same but for info keys):
//   observation  qpos[1:] (rootx left out), then qvel, 17 values, unclipped
//   reward       forward_reward_weight (1) * (x_after - x_before) / dt
//                - ctrl_cost_weight (0.1) * sum(action^2), dt = frame_skip (5) * 0.01 s
//   termination  none; an episode is truncated after 1000 steps (a timeout, not a terminal
//                state)
//   reset        qpos = qpos0 + U(-0.1, 0.1) per entry, qvel = 0.1 * N(0, 1) per entry
//
// Hopper (hopper_v5.py; v4 differs only in the healthy reward of the terminating step):
//   observation  qpos[1:] (rootx left out), then qvel clipped to [-10, 10], 11 values
//   reward       healthy_reward (1) while healthy + forward_reward_weight (1) * dx / dt
//                - ctrl_cost_weight (0.001) * sum(action^2), dt = 4 * 0.002 s (RK4). v4 pays the
//                healthy reward on the terminating step too (`locomotion_version` 4)
//   healthy      every entry of (qpos[2:], qvel) in (-100, 100), qpos[1] (the torso's height)
//                in (0.7, inf), qpos[2] (its pitch) in (-0.2, 0.2), all strict; the episode
//                ends (a terminal state, Terminal::kCollision: a fall) when it is not
//   episode      1000 steps, then a truncation
//   reset        qpos = qpos0 + U(-0.005, 0.005), qvel = U(-0.005, 0.005) per entry
//
// Walker2d (walker2d_v5.py; v4 differs in the healthy reward of the terminating step, as
// Hopper's, and in its model: the right foot's friction is 0.9, not 1.9, model/walker2d_v4.xml):
//   observation  qpos[1:] (rootx left out), then qvel clipped to [-10, 10], 17 values
//   reward       healthy_reward (1) while healthy + forward_reward_weight (1) * dx / dt
//                - ctrl_cost_weight (0.001) * sum(action^2), dt = 4 * 0.002 s (RK4)
//   healthy      qpos[1] (the torso's height) in (0.8, 2.0) and qpos[2] (its pitch) in (-1, 1),
//                strict; no range on the rest of the state (unlike Hopper)
//   episode      1000 steps, then a truncation
//   reset        qpos = qpos0 + U(-0.005, 0.005), qvel = U(-0.005, 0.005) per entry
//
// Swimmer (swimmer_v5.py; v4 is the same but for info keys):
//   observation  qpos[2:] (slider1 and slider2, the torso's x and y, left out), then qvel, 8
//                values, unclipped
//   reward       forward_reward_weight (1) * dx / dt - ctrl_cost_weight (1e-4) * sum(action^2),
//                x = qpos[0] (slider1), dt = 4 * 0.01 s (RK4)
//   termination  none; truncated after 1000 steps
//   reset        qpos = qpos0 + U(-0.1, 0.1), qvel = U(-0.1, 0.1) per entry (both uniform)
//
// Ant (ant_v5.py; v4, ant_v4.py with its default use_contact_forces=False, with the scene numeric
// locomotion_version 4):
//   observation  qpos[2:] (the free joint's x and y left out; its quaternion as it is), qvel,
//                then clip(cfrc_ext[1:], -1, 1), the 6 external force entries of every body but
//                the world (MuJoCo's order: torque, then force): 13 + 14 + 78 = 105 values; v4
//                without the forces: 27
//   reward       healthy_reward (1) while healthy + forward_reward_weight (1) * dx / dt, x the
//                torso's xpos (a physics step behind qpos, as gymnasium reads it), dt = 5 * 0.01
//                s (RK4), - ctrl_cost_weight (0.5) * sum(action^2) - contact_cost_weight (5e-4) *
//                sum(clip(cfrc_ext, -1, 1)^2) over all bodies; v4 has no contact cost and pays
//                the healthy reward on the terminating step too
//   healthy      every qpos and qvel entry finite and 0.2 <= qpos[2] (the torso's height) <= 1.0,
//                inclusive; the episode ends when it is not
//   episode      1000 steps, then a truncation
//   reset        qpos = qpos0 + U(-0.1, 0.1) per entry (the quaternion too; gymnasium does not
//                renormalise it, MuJoCo 2.2's mj_forward does, in qpos: the first observation
//                of an episode holds a unit quaternion here), qvel = 0.1 * N(0, 1) per entry
#include "sim/tasks/locomotion/locomotion.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/serial.h"
#include "sim/tasks/locomotion/numbers.h"

namespace superl {

namespace {

// how a task draws its reset noise per entry, with the scene's scale s
enum class Noise {
  kUniform,  // U(-s, s)
  kNormal,   // s * N(0, 1)
};

// an interval: open (lo, hi), or closed [lo, hi]; `on` false: no check
struct Range {
  bool on = false;
  double lo = 0.0, hi = 0.0;
  bool closed = false;
  bool inside(double x) const {
    return !on || (closed ? (x >= lo && x <= hi) : (x > lo && x < hi));
  }
};
constexpr double kInf = std::numeric_limits<double>::infinity();

struct LocomotionSpec {
  const char* name = "";
  // the joints whose positions are the body's place, left out of the observation: a slide
  // along x (the model's first degree of freedom, the forward position) and, for a body that
  // moves in the plane (Swimmer), one along y (its second); or a free joint (Ant), whose x and
  // y are left out
  const char* root_x = "rootx";
  const char* root_y = nullptr;
  const char* root_free = nullptr;
  // gymnasium's defaults, each a scene numeric `locomotion_<key>` may override
  int frame_skip = 1;
  double forward_reward_weight = 1.0, ctrl_cost_weight = 0.0, reset_noise_scale = 0.0;
  int max_steps = 1000;
  Noise qpos_noise = Noise::kUniform, qvel_noise = Noise::kUniform;
  double velocity_clip = 0.0;  // |qvel| entries in the observation clipped to this; 0: none
  // health (gymnasium's is_healthy): the paid reward while healthy, and the ranges; a task
  // with no range on never ends before its truncation
  double healthy_reward = 0.0;
  Range healthy_z;            // qpos[z_index], the torso's height
  int z_index = 1;
  Range healthy_angle;        // qpos[2], the torso's pitch (planar bodies)
  Range healthy_state;        // every entry of qpos[2:] and qvel
  bool healthy_finite = false;  // every entry of qpos and qvel finite (Ant)
  // the forward velocity from the torso's place (xpos, Ant; a physics step behind qpos, as
  // gymnasium reads it), else from qpos[0]
  bool forward_from_xpos = false;
  // > 0: the bodies' external forces (cfrc_ext, clipped to +-1) are observed and charged
  // this weight per squared entry (Ant-v5; v4 neither observes nor charges them)
  double contact_cost_weight = 0.0;
};

LocomotionSpec half_cheetah_spec() {
  LocomotionSpec s;
  s.name = "half_cheetah";
  s.frame_skip = 5;
  s.ctrl_cost_weight = 0.1;
  s.reset_noise_scale = 0.1;
  s.qvel_noise = Noise::kNormal;
  return s;
}

LocomotionSpec hopper_spec() {
  LocomotionSpec s;
  s.name = "hopper";
  s.frame_skip = 4;
  s.ctrl_cost_weight = 1e-3;
  s.reset_noise_scale = 5e-3;
  s.velocity_clip = 10.0;
  s.healthy_reward = 1.0;
  s.healthy_z = {true, 0.7, kInf};
  s.healthy_angle = {true, -0.2, 0.2};
  s.healthy_state = {true, -100.0, 100.0};
  return s;
}

LocomotionSpec walker2d_spec() {
  LocomotionSpec s;
  s.name = "walker2d";
  s.frame_skip = 4;
  s.ctrl_cost_weight = 1e-3;
  s.reset_noise_scale = 5e-3;
  s.velocity_clip = 10.0;
  s.healthy_reward = 1.0;
  s.healthy_z = {true, 0.8, 2.0};
  s.healthy_angle = {true, -1.0, 1.0};
  return s;
}

LocomotionSpec swimmer_spec() {
  LocomotionSpec s;
  s.name = "swimmer";
  s.root_x = "slider1";
  s.root_y = "slider2";
  s.frame_skip = 4;
  s.ctrl_cost_weight = 1e-4;
  s.reset_noise_scale = 0.1;
  return s;
}

LocomotionSpec ant_spec() {
  LocomotionSpec s;
  s.name = "ant";
  s.root_x = nullptr;
  s.root_free = "root";
  s.frame_skip = 5;
  s.ctrl_cost_weight = 0.5;
  s.reset_noise_scale = 0.1;
  s.qvel_noise = Noise::kNormal;
  s.healthy_reward = 1.0;
  s.healthy_z = {true, 0.2, 1.0, true};
  s.z_index = 2;
  s.healthy_finite = true;
  s.forward_from_xpos = true;
  s.contact_cost_weight = 5e-4;
  return s;
}

class LocomotionTask final : public Task {
 public:
  LocomotionTask(const LocomotionSpec& spec, std::shared_ptr<const Scene> scene);

  const TaskInfo& info() const override { return info_; }
  void restart() override;
  void reset(Rng& rng) override;
  void observe(float* obs) const override;
  StepResult step(const Action& action) override;

  const mjModel* model() const override { return m_; }
  mjData* data() const override { return data_.get(); }
  int steps() const override { return steps_; }
  long physics_steps() const override { return physics_steps_; }

  void save_state(Writer& w) const override;
  void load_state(Reader& r) override;

  int robot_body() const override { return torso_; }
  // the scene's torso-tracking camera (the standard models' "track", a trackcom camera on the
  // torso, as gymnasium renders them), else the follow camera
  std::string video_camera() const override {
    return mj_name2id(m_, mjOBJ_CAMERA, "track") >= 0 ? "track" : "";
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw Error("scene " + scene_->path() + ": " + what + " (task " + spec_.name + ")");
  }
  double noise(Noise kind, Rng& rng) const {
    return kind == Noise::kUniform ? rng.uniform(-noise_scale_, noise_scale_)
                                   : noise_scale_ * rng.normal();
  }

  LocomotionSpec spec_;
  std::shared_ptr<const Scene> scene_;
  const mjModel* m_;
  SimData data_;
  TaskInfo info_;
  int torso_ = -1;
  int skip_ = 1;  // the qpos entries the observation leaves out (the root's place)
  int frame_skip_ = 1;
  double forward_weight_ = 1.0, ctrl_weight_ = 0.0, noise_scale_ = 0.0, healthy_reward_ = 0.0;
  int version_ = 5;  // gymnasium's v5, or v4 (the healthy reward on the terminating step)
  bool contacts_ = false;       // the bodies' external forces observed (Ant-v5)
  double contact_weight_ = 0.0;  // and charged per squared clipped entry
  bool healthy() const;
  std::vector<double> ctrl_lo_, ctrl_hi_;  // (nu) each motor's ctrlrange
  int steps_ = 0;
  long physics_steps_ = 0;
};

LocomotionTask::LocomotionTask(const LocomotionSpec& spec, std::shared_ptr<const Scene> scene)
    : spec_(spec), scene_(std::move(scene)), m_(scene_->model()), data_(m_) {
  const Scene& s = *scene_;
  const std::string task = spec_.name;
  // the root: a slide joint along x whose qpos is the first, the forward position (and one
  // along y, the second, for a body moving in the plane), or a free joint, the first
  if (spec_.root_free) {
    const int j = s.require(mjOBJ_JOINT, spec_.root_free, task);
    if (m_->jnt_type[j] != mjJNT_FREE || m_->jnt_qposadr[j] != 0)
      fail(std::string("joint '") + spec_.root_free + "' must be a free joint, the model's first");
    skip_ = 2;
  } else {
    const char* roots[2] = {spec_.root_x, spec_.root_y};
    for (int k = 0; k < 2 && roots[k]; ++k) {
      const int j = s.require(mjOBJ_JOINT, roots[k], task);
      if (m_->jnt_type[j] != mjJNT_SLIDE || m_->jnt_qposadr[j] != k)
        fail(std::string("joint '") + roots[k] + "' must be a slide joint and the model's " +
             (k == 0 ? "first" : "second") + " degree of freedom");
    }
    skip_ = spec_.root_y ? 2 : 1;
  }
  torso_ = s.require(mjOBJ_BODY, "torso", task);
  motor_ranges(s, task, ctrl_lo_, ctrl_hi_);
  auto number = [&](const char* key, double fallback, double lo, double hi) {
    return locomotion_number(s, task, key, fallback, lo, hi);
  };
  auto whole = [&](const char* key, int fallback, int lo, int hi) {
    return static_cast<int>(locomotion_number(s, task, key, fallback, lo, hi, true));
  };
  frame_skip_ = whole("frame_skip", spec_.frame_skip, 1, 1000);
  forward_weight_ = number("forward_reward_weight", spec_.forward_reward_weight, 0.0, 1e6);
  ctrl_weight_ = number("ctrl_cost_weight", spec_.ctrl_cost_weight, 0.0, 1e6);
  noise_scale_ = number("reset_noise_scale", spec_.reset_noise_scale, 0.0, 10.0);
  const int max_steps = whole("max_steps", spec_.max_steps, 1, 1000000);
  healthy_reward_ = number("healthy_reward", spec_.healthy_reward, -1e6, 1e6);
  version_ = whole("version", 5, 4, 5);
  // Ant-v5 observes and charges the bodies' external forces, v4 neither
  contact_weight_ =
      version_ == 5 ? number("contact_cost_weight", spec_.contact_cost_weight, 0.0, 1e6) : 0.0;
  contacts_ = version_ == 5 && spec_.contact_cost_weight > 0.0;

  info_.name = task;
  info_.nobs = m_->nq - skip_ + m_->nv + (contacts_ ? 6 * (m_->nbody - 1) : 0);
  info_.nact = m_->nu;
  info_.discrete = false;
  info_.obs_low.assign(info_.nobs, -std::numeric_limits<float>::infinity());
  info_.obs_high.assign(info_.nobs, std::numeric_limits<float>::infinity());
  // names: every joint's position entries (those after the root's place), then its velocity
  // entries, "<joint>_<k>" where a joint has several (a free joint: 7 and 6); then the bodies'
  // forces
  std::vector<std::string> positions, velocities;
  for (int j = 0; j < m_->njnt; ++j) {
    const char* n = mj_id2name(m_, mjOBJ_JOINT, j);
    const std::string base = n ? n : "joint" + std::to_string(j);
    const int type = m_->jnt_type[j];
    const int nq = type == mjJNT_FREE ? 7 : type == mjJNT_BALL ? 4 : 1;
    const int nv = type == mjJNT_FREE ? 6 : type == mjJNT_BALL ? 3 : 1;
    for (int k = 0; k < nq; ++k)
      positions.push_back(base + (nq > 1 ? "_" + std::to_string(k) : "") + "_pos");
    for (int k = 0; k < nv; ++k)
      velocities.push_back(base + (nv > 1 ? "_" + std::to_string(k) : "") + "_vel");
  }
  SUPERL_CHECK(static_cast<int>(positions.size()) == m_->nq &&
                   static_cast<int>(velocities.size()) == m_->nv,
               "joint widths");
  info_.obs_names.assign(positions.begin() + skip_, positions.end());
  info_.obs_names.insert(info_.obs_names.end(), velocities.begin(), velocities.end());
  if (contacts_)
    for (int b = 1; b < m_->nbody; ++b) {
      const char* n = mj_id2name(m_, mjOBJ_BODY, b);
      const std::string base = n ? n : "body" + std::to_string(b);
      for (int k = 0; k < 6; ++k) info_.obs_names.push_back(base + "_force_" + std::to_string(k));
    }
  // an unnamed motor (the standard Hopper's) is named after its joint
  for (int a = 0; a < m_->nu; ++a) {
    const char* n = mj_id2name(m_, mjOBJ_ACTUATOR, a);
    const char* j = m_->actuator_trntype[a] == mjTRN_JOINT
                        ? mj_id2name(m_, mjOBJ_JOINT, m_->actuator_trnid[2 * a])
                        : nullptr;
    info_.action_names.push_back(n ? n : j ? j : "motor" + std::to_string(a));
  }
  info_.max_steps = max_steps;
  info_.control_dt = frame_skip_ * m_->opt.timestep;
  info_.has_success = false;
  info_.fitness = Fitness::kReturn;
  restart();
}

void LocomotionTask::restart() {
  restart_physics(m_, data_.get());
  steps_ = 0;
}

void LocomotionTask::reset(Rng& rng) {
  // every episode starts from the initial pose plus noise, as gymnasium's reset_model: qpos
  // first, then qvel
  mjData* d = data_.get();
  mj_resetData(m_, d);
  for (int i = 0; i < m_->nq; ++i) d->qpos[i] = m_->qpos0[i] + noise(spec_.qpos_noise, rng);
  for (int i = 0; i < m_->nv; ++i) d->qvel[i] = noise(spec_.qvel_noise, rng);
  mj_forward(m_, d);
  clear_warnings(d);
  steps_ = 0;
}

void LocomotionTask::observe(float* obs) const {
  const mjData* d = data_.get();
  int k = 0;
  for (int i = skip_; i < m_->nq; ++i) obs[k++] = static_cast<float>(d->qpos[i]);
  const double clip = spec_.velocity_clip;
  for (int i = 0; i < m_->nv; ++i) {
    const double v = d->qvel[i];
    obs[k++] = static_cast<float>(clip > 0.0 ? std::clamp(v, -clip, clip) : v);
  }
  // the bodies' external forces but the world's, clipped to +-1 (zero until a step's
  // mj_rnePostConstraint: a reset's mj_forward leaves mj_resetData's zeros)
  if (contacts_)
    for (int i = 6; i < 6 * m_->nbody; ++i)
      obs[k++] = static_cast<float>(std::clamp(d->cfrc_ext[i], -1.0, 1.0));
}

StepResult LocomotionTask::step(const Action& action) {
  SUPERL_CHECK(action.values != nullptr, "a locomotion task takes a continuous action");
  mjData* d = data_.get();
  // the motors' commands: the action clipped to their ctrlrange, and the control cost on what
  // they get
  const double ctrl_cost =
      ctrl_weight_ * command_motors(m_, d, action.values, ctrl_lo_, ctrl_hi_);
  // the forward position: qpos[0], or the torso's place (a physics step behind qpos)
  auto forward = [&] { return spec_.forward_from_xpos ? d->xpos[3 * torso_] : d->qpos[0]; };
  const double x_before = forward();
  const bool stepped = step_physics(m_, d, frame_skip_, physics_steps_);
  ++steps_;
  StepResult r;
  if (!stepped) {
    r.terminal = Terminal::kDiverged;
    restart();
    return r;
  }
  const double velocity = (forward() - x_before) / info_.control_dt;
  const bool ok = healthy();
  // v4 paid the healthy reward whenever an unhealthy state ends the episode, so also on the
  // terminating step
  const double survive = ok || version_ == 4 ? healthy_reward_ : 0.0;
  // Ant-v5's contact cost: every body's clipped external force, the world's (0) included
  double contact_cost = 0.0;
  if (contacts_) {
    for (int i = 0; i < 6 * m_->nbody; ++i) {
      const double f = std::clamp(d->cfrc_ext[i], -1.0, 1.0);
      contact_cost += f * f;
    }
    contact_cost *= contact_weight_;
  }
  r.reward = survive + forward_weight_ * velocity - ctrl_cost - contact_cost;
  r.dense_reward = r.reward;
  if (!ok) r.terminal = Terminal::kCollision;  // a fall: a terminal state
  else if (steps_ >= info_.max_steps) r.terminal = Terminal::kTimeout;
  return r;
}

bool LocomotionTask::healthy() const {
  const mjData* d = data_.get();
  if (spec_.healthy_finite) {
    for (int i = 0; i < m_->nq; ++i)
      if (!std::isfinite(d->qpos[i])) return false;
    for (int i = 0; i < m_->nv; ++i)
      if (!std::isfinite(d->qvel[i])) return false;
  }
  if (!spec_.healthy_z.inside(d->qpos[spec_.z_index]) || !spec_.healthy_angle.inside(d->qpos[2]))
    return false;
  if (spec_.healthy_state.on) {
    for (int i = 2; i < m_->nq; ++i)
      if (!spec_.healthy_state.inside(d->qpos[i])) return false;
    for (int i = 0; i < m_->nv; ++i)
      if (!spec_.healthy_state.inside(d->qvel[i])) return false;
  }
  return true;
}

void LocomotionTask::save_state(Writer& w) const { save_episode(w, m_, data_.get(), steps_); }

void LocomotionTask::load_state(Reader& r) {
  steps_ = load_episode(r, m_, data_.get(), info_.max_steps);
}

}  // namespace

std::unique_ptr<Task> make_half_cheetah_task(std::shared_ptr<const Scene> scene) {
  return std::unique_ptr<Task>(new LocomotionTask(half_cheetah_spec(), std::move(scene)));
}

std::unique_ptr<Task> make_hopper_task(std::shared_ptr<const Scene> scene) {
  return std::unique_ptr<Task>(new LocomotionTask(hopper_spec(), std::move(scene)));
}

std::unique_ptr<Task> make_walker2d_task(std::shared_ptr<const Scene> scene) {
  return std::unique_ptr<Task>(new LocomotionTask(walker2d_spec(), std::move(scene)));
}

std::unique_ptr<Task> make_swimmer_task(std::shared_ptr<const Scene> scene) {
  return std::unique_ptr<Task>(new LocomotionTask(swimmer_spec(), std::move(scene)));
}

std::unique_ptr<Task> make_ant_task(std::shared_ptr<const Scene> scene) {
  return std::unique_ptr<Task>(new LocomotionTask(ant_spec(), std::move(scene)));
}

}  // namespace superl
