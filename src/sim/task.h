// the Task interface: one MuJoCo task (navigation or locomotion) over one scene, and
// NavigationTask, the tasks that have a target. A Task owns its mjData and holds no global
// state, so a program runs as many tasks as it has threads, all sharing one Scene.
//
// episode life cycle:
//   restart()            forget everything: robot back to its start pose
//   reset(rng)           begin the next episode; all randomness (targets, starts, waves) comes
//                        from `rng`, so an episode set is a list of seeds. Whether the robot keeps
//                        its pose (indoor: after a success) is the task's own rule.
//   observe(obs)         the observation, nobs floats, each within [obs_low, obs_high]
//   step(action)         one control step; returns the reward and why the episode ended (if it did)
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "core/rng.h"
#include "sim/render_hooks.h"
#include "sim/scene.h"

namespace superl {

class Writer;
class Reader;

// why an episode ended; kNone while it runs. kSuccess only from a task whose TaskInfo says
// has_success (navigation: the target reached); a task without that notion (locomotion) ends
// episodes by kTimeout, kCollision (a fall) or kDiverged only
enum class Terminal { kNone = 0, kSuccess, kCollision, kTimeout, kDiverged };
const char* terminal_name(Terminal t);
// for learning: a success or a collision ends the MDP (no bootstrapping past it); a timeout
// only cuts the episode short (the state had a future); a divergence is never learned from
inline bool ends_mdp(Terminal t) { return t == Terminal::kSuccess || t == Terminal::kCollision; }

// how the population evaluator (evo/evaluator) scores a member from its episode set, chosen by
// the task: higher is better, ties are the strategy's to break
enum class Fitness {
  kSuccesses,  // targets reached: the episodes that ended in kSuccess (the paper's rule)
  kReturn,     // the episodes' summed return (training reward), for tasks without success
};

struct TaskInfo {
  std::string name;                // registry name: "indoor", "aquatic"
  int nobs = 0;                    // observation size
  int nact = 0;                    // discrete: number of actions; continuous: action size
  bool discrete = false;           // discrete (index) or continuous (vector in [-1,1]^nact)
  std::vector<float> obs_low;      // (nobs) declared observation range
  std::vector<float> obs_high;     // (nobs)
  std::vector<std::string> obs_names;     // (nobs) e.g. "laser_0", "target_distance"
  std::vector<std::string> action_names;  // discrete: (nact) e.g. "turn_-90"; continuous: (nact)
  int max_steps = 0;               // control steps before a timeout
  double control_dt = 0.0;         // simulated seconds per control step
  // whether an episode can end in kSuccess at all. Only then do a success rate, its
  // 100-episode window and a success threshold mean anything; without it the task never
  // returns kSuccess
  bool has_success = true;
  // how a member's fitness comes from its episodes; kSuccesses needs has_success
  Fitness fitness = Fitness::kSuccesses;
};

// one control action: `index` for discrete tasks, `values` (nact floats in [-1,1]) otherwise
struct Action {
  int index = 0;
  const float* values = nullptr;
  static Action discrete(int i) { return Action{i, nullptr}; }
  static Action continuous(const float* v) { return Action{0, v}; }
};

struct StepResult {
  double reward = 0.0;
  Terminal terminal = Terminal::kNone;
  // the dense shaping term omega*(d_prev - d) of this step, also reported where it is not part
  // of the training reward (aquatic), for the paper's Table 1 "reward" column
  double dense_reward = 0.0;
};

class Task {
 public:
  virtual ~Task() = default;
  virtual const TaskInfo& info() const = 0;
  virtual void restart() = 0;
  virtual void reset(Rng& rng) = 0;
  virtual void observe(float* obs) const = 0;  // obs: (nobs)
  virtual StepResult step(const Action& action) = 0;

  // introspection for tests, rendering and verification
  virtual const mjModel* model() const = 0;
  virtual mjData* data() const = 0;
  virtual int steps() const = 0;             // control steps in the current episode
  // physics steps taken since construction (for benchmarks)
  virtual long physics_steps() const = 0;

  // the task's whole state between two control steps, for checkpoints: between episodes what
  // carries over to the next one, inside an episode what the rest of it reads; the physics
  // state and the task's own members that reset(), step() and observe() read (the pose kept
  // after a success, the sea, motor thrust, sensor errors, the episode's step count, derived
  // physics quantities a step reads before its own mj_step). load_state() follows restart()
  // on a task of the same scene and throws superl::Error naming the field when the state does
  // not fit; afterwards the task continues exactly as the saved one would have
  virtual void save_state(Writer& w) const = 0;
  virtual void load_state(Reader& r) = 0;

  // rendering hooks (sim/render_hooks.h): how the task's videos look, with no OpenGL. The
  // renderer keeps its own model copy and mjData, fills the data's qpos and mocap with the
  // frame's state (interpolated between two control steps) and runs mj_kinematics and
  // mj_camlight; the hooks read those, never the task's own mjData, and change nothing of the
  // task (const, callable from the renderer's thread while no step() runs)

  // once, on the renderer's fresh model copy, before its textures and meshes reach the GPU
  virtual void prepare_render_model(mjModel* render_model) const {}
  // the task's clock for update_render_model: the renderer reads it at each captured state
  // and interpolates it linearly for frames between two of them
  virtual double render_clock() const { return 0.0; }
  // every frame: the model state that is neither qpos nor mocap, at clock value `clock`;
  // appends to changed_hfields the height fields whose data it rewrote (the renderer uploads
  // those)
  virtual void update_render_model(mjModel* render_model, const mjData* render_data,
                                   double clock, std::vector<int>& changed_hfields) const {}
  // every frame: the geoms to draw besides the model's own, appended to `out`
  virtual void decorate(const mjModel* render_model, const mjData* render_data,
                        std::vector<Decoration>& out) const {}
  // the body the follow camera follows; -1: the renderer's guess (the first free joint's body)
  virtual int robot_body() const { return -1; }
  // the scene camera a video uses when none is asked for; "": the follow camera
  virtual std::string video_camera() const { return ""; }
  // the point besides the robot that the follow camera keeps in view; false: none
  virtual bool camera_focus(double xy[2]) const { return false; }
};

// a task with a target to reach (indoor, aquatic): what tests, the video overlay and the
// follow camera's default focus read. Generic code that needs a target asks navigation(task)
class NavigationTask : public Task {
 public:
  virtual double target_distance() const = 0;  // m, from the robot to the target now
  virtual void target_position(double xy[2]) const = 0;  // world x, y (m)
  // the follow camera keeps the target in view
  bool camera_focus(double xy[2]) const override {
    target_position(xy);
    return true;
  }
};

// the task's navigation side; null for a task without a target
inline const NavigationTask* navigation(const Task& task) {
  return dynamic_cast<const NavigationTask*>(&task);
}
inline NavigationTask* navigation(Task& task) { return dynamic_cast<NavigationTask*>(&task); }

}  // namespace superl
