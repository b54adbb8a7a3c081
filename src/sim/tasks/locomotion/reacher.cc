// Reacher, as gymnasium defines it (gymnasium/envs/mujoco/reacher_v5.py; v4, reacher_v4.py,
// with the scene numeric locomotion_version 4). One control step as the other locomotion tasks:
// ctrl = the action clipped to the motors' ctrlrange, frame_skip (2) mj_steps, then
// mj_rnePostConstraint; no mj_forward after stepping, so the bodies' places (xpos) are those
// of the last mj_step's start, one physics step behind qpos, as gymnasium reads them.
//
//   observation  cos(qpos[0:2]), sin(qpos[0:2]), qpos[2:4] (the target's place), qvel[0:2],
//                (xpos[fingertip] - xpos[target])[0:2]: 10 values; v4 appends the z
//                difference (always about 0): 11
//   reward       -dist_weight (1) * |xpos[fingertip] - xpos[target]| (the 3-D distance)
//                - ctrl_cost_weight (1) * sum(action^2); v5 takes the distance after the step,
//                v4 before it (gymnasium issue 821)
//   termination  none; an episode is truncated after 50 steps (a timeout)
//   reset        qpos = qpos0 + U(-0.1, 0.1) per entry; then the target, drawn from
//                U(-0.2, 0.2)^2 until it lies inside the disc of radius 0.2, into qpos[2:4];
//                qvel = U(-0.005, 0.005) per entry, the target's two set to 0 (in that order of
//                draws)
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/serial.h"
#include "sim/tasks/locomotion/locomotion.h"
#include "sim/tasks/locomotion/numbers.h"

namespace superl {

namespace {

class ReacherTask final : public Task {
 public:
  explicit ReacherTask(std::shared_ptr<const Scene> scene);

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

  int robot_body() const override { return arm_; }
  bool camera_focus(double xy[2]) const override {
    xy[0] = data_->qpos[2];
    xy[1] = data_->qpos[3];
    return true;
  }
  // the scene's camera above the arena, else the follow camera
  std::string video_camera() const override {
    return mj_name2id(m_, mjOBJ_CAMERA, "top") >= 0 ? "top" : "";
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw Error("scene " + scene_->path() + ": " + what + " (task reacher)");
  }
  // |xpos[fingertip] - xpos[target]|, in 3-D, from the bodies' places as they are now
  double distance() const;

  std::shared_ptr<const Scene> scene_;
  const mjModel* m_;
  SimData data_;
  TaskInfo info_;
  int arm_ = -1, fingertip_ = -1, target_ = -1;
  int frame_skip_ = 2, version_ = 5;
  double dist_weight_ = 1.0, ctrl_weight_ = 1.0;
  std::vector<double> ctrl_lo_, ctrl_hi_;
  int steps_ = 0;
  long physics_steps_ = 0;
};

ReacherTask::ReacherTask(std::shared_ptr<const Scene> scene)
    : scene_(std::move(scene)), m_(scene_->model()), data_(m_) {
  const Scene& s = *scene_;
  const std::string task = "reacher";
  // the arm's two hinges first, then the target's two slides: qpos[0:4], qvel[0:4]
  const char* joints[4] = {"joint0", "joint1", "target_x", "target_y"};
  for (int k = 0; k < 4; ++k) {
    const int j = s.require(mjOBJ_JOINT, joints[k], task);
    const int type = k < 2 ? mjJNT_HINGE : mjJNT_SLIDE;
    if (m_->jnt_type[j] != type || m_->jnt_qposadr[j] != k || m_->jnt_dofadr[j] != k)
      fail(std::string("joint '") + joints[k] + "' must be a " + (k < 2 ? "hinge" : "slide") +
           " and the model's degree of freedom " + std::to_string(k));
  }
  if (m_->nq != 4 || m_->nv != 4) fail("the model must have the four joints alone");
  arm_ = s.require(mjOBJ_BODY, "body0", task);
  fingertip_ = s.require(mjOBJ_BODY, "fingertip", task);
  target_ = s.require(mjOBJ_BODY, "target", task);
  motor_ranges(s, task, ctrl_lo_, ctrl_hi_);
  if (m_->nu != 2) fail("the arm has two motors, on joint0 and joint1");
  frame_skip_ = static_cast<int>(locomotion_number(s, task, "frame_skip", 2, 1, 1000, true));
  const int max_steps =
      static_cast<int>(locomotion_number(s, task, "max_steps", 50, 1, 1000000, true));
  dist_weight_ = locomotion_number(s, task, "dist_weight", 1.0, 0.0, 1e6);
  ctrl_weight_ = locomotion_number(s, task, "ctrl_cost_weight", 1.0, 0.0, 1e6);
  version_ = static_cast<int>(locomotion_number(s, task, "version", 5, 4, 5, true));

  info_.name = task;
  info_.nobs = version_ == 4 ? 11 : 10;
  info_.nact = 2;
  info_.discrete = false;
  info_.obs_low.assign(info_.nobs, -std::numeric_limits<float>::infinity());
  info_.obs_high.assign(info_.nobs, std::numeric_limits<float>::infinity());
  info_.obs_names = {"cos_joint0", "cos_joint1", "sin_joint0", "sin_joint1", "target_x",
                     "target_y",   "joint0_vel", "joint1_vel", "tip_to_target_x",
                     "tip_to_target_y"};
  if (version_ == 4) info_.obs_names.push_back("tip_to_target_z");
  info_.action_names = {"joint0", "joint1"};
  info_.max_steps = max_steps;
  info_.control_dt = frame_skip_ * m_->opt.timestep;
  info_.has_success = false;
  info_.fitness = Fitness::kReturn;
  restart();
}

void ReacherTask::restart() {
  restart_physics(m_, data_.get());
  steps_ = 0;
}

void ReacherTask::reset(Rng& rng) {
  mjData* d = data_.get();
  mj_resetData(m_, d);
  for (int i = 0; i < 4; ++i) d->qpos[i] = m_->qpos0[i] + rng.uniform(-0.1, 0.1);
  double gx = 0.0, gy = 0.0;
  do {
    gx = rng.uniform(-0.2, 0.2);
    gy = rng.uniform(-0.2, 0.2);
  } while (std::hypot(gx, gy) >= 0.2);
  d->qpos[2] = gx;
  d->qpos[3] = gy;
  for (int i = 0; i < 4; ++i) d->qvel[i] = rng.uniform(-0.005, 0.005);
  d->qvel[2] = d->qvel[3] = 0.0;
  mj_forward(m_, d);
  clear_warnings(d);
  steps_ = 0;
}

double ReacherTask::distance() const {
  const double* tip = data_->xpos + 3 * fingertip_;
  const double* goal = data_->xpos + 3 * target_;
  double sum = 0.0;
  for (int i = 0; i < 3; ++i) sum += (tip[i] - goal[i]) * (tip[i] - goal[i]);
  return std::sqrt(sum);
}

void ReacherTask::observe(float* obs) const {
  const mjData* d = data_.get();
  const double* tip = d->xpos + 3 * fingertip_;
  const double* goal = d->xpos + 3 * target_;
  int k = 0;
  for (int i = 0; i < 2; ++i) obs[k++] = static_cast<float>(std::cos(d->qpos[i]));
  for (int i = 0; i < 2; ++i) obs[k++] = static_cast<float>(std::sin(d->qpos[i]));
  for (int i = 2; i < 4; ++i) obs[k++] = static_cast<float>(d->qpos[i]);
  for (int i = 0; i < 2; ++i) obs[k++] = static_cast<float>(d->qvel[i]);
  for (int i = 0; i < (version_ == 4 ? 3 : 2); ++i) obs[k++] = static_cast<float>(tip[i] - goal[i]);
}

StepResult ReacherTask::step(const Action& action) {
  SUPERL_CHECK(action.values != nullptr, "reacher takes a continuous action");
  mjData* d = data_.get();
  const double ctrl_cost = command_motors(m_, d, action.values, ctrl_lo_, ctrl_hi_);
  // v4 charges the distance of the state the action was taken in
  const double before = distance();
  const bool stepped = step_physics(m_, d, frame_skip_, physics_steps_);
  ++steps_;
  StepResult r;
  if (!stepped) {
    r.terminal = Terminal::kDiverged;
    restart();
    return r;
  }
  const double dist = version_ == 4 ? before : distance();
  r.reward = -dist_weight_ * dist - ctrl_weight_ * ctrl_cost;
  r.dense_reward = r.reward;
  if (steps_ >= info_.max_steps) r.terminal = Terminal::kTimeout;
  return r;
}

void ReacherTask::save_state(Writer& w) const { save_episode(w, m_, data_.get(), steps_); }

void ReacherTask::load_state(Reader& r) {
  steps_ = load_episode(r, m_, data_.get(), info_.max_steps);
}

}  // namespace

std::unique_ptr<Task> make_reacher_task(std::shared_ptr<const Scene> scene) {
  return std::unique_ptr<Task>(new ReacherTask(std::move(scene)));
}

}  // namespace superl
