// a loaded MJCF scene: one immutable mjModel shared by every thread, plus typed access to the
// task parameters the scene carries as <custom><numeric name=... data=...> entries.
#pragma once
#include <mujoco/mujoco.h>

#include <memory>
#include <string>
#include <vector>

namespace superl {

class Writer;
class Reader;

// installs MuJoCo's error and warning handlers once (idempotent): errors become
// superl::Error exceptions, warnings are swallowed (tasks read d->warning counters instead),
// so no "Press Enter to exit" prompt and no MUJOCO_LOG.TXT
void install_mujoco_handlers();

class Scene {
 public:
  // loads and compiles an MJCF file; throws superl::Error naming the file and MuJoCo's message
  static std::shared_ptr<const Scene> load(const std::string& path);
  // compiles MJCF text (tests write small scenes inline); `label` names it in messages
  static std::shared_ptr<const Scene> from_string(const std::string& xml,
                                                  const std::string& label = "<inline MJCF>");
  ~Scene();
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  const mjModel* model() const { return model_; }
  const std::string& path() const { return path_; }

  // a <custom><numeric> scalar, or `fallback` when the scene does not define it
  double param(const char* name, double fallback) const;
  // a <custom><numeric> vector (all its values), or `fallback`
  std::vector<double> param_vector(const char* name, const std::vector<double>& fallback) const;
  bool has_param(const char* name) const;

  // object id by name, or -1
  int id(mjtObj type, const std::string& name) const;
  // object id by name; throws superl::Error "scene FILE lacks <what> 'NAME' (needed by TASK)"
  int require(mjtObj type, const std::string& name, const std::string& task) const;

 private:
  Scene(mjModel* model, std::string path) : model_(model), path_(std::move(path)) {}
  mjModel* model_;
  std::string path_;
};

// one mjData with RAII; each thread owns its own
class SimData {
 public:
  explicit SimData(const mjModel* m);
  ~SimData();
  SimData(const SimData&) = delete;
  SimData& operator=(const SimData&) = delete;
  mjData* get() const { return data_; }
  mjData* operator->() const { return data_; }

 private:
  mjData* data_;
};

// true when MuJoCo flagged the simulation as unstable since the counters were last cleared
// (bad qpos/qvel/qacc/ctrl); MuJoCo 2.2 then resets mjData silently, so callers must check
bool sim_diverged(const mjData* d);
// clears the warning counters (at episode start)
void clear_warnings(mjData* d);

// the inputs of MuJoCo's dynamics, i.e. what the next mj_step reads: time, qpos, qvel, act,
// ctrl, the constraint solver's warm start, applied forces, mocap poses and userdata.
// load_physics() checks every size against the model, then runs mj_forward so that the derived
// quantities (poses, contacts, sensors) match the state; for checkpoints
void save_physics(Writer& w, const mjModel* m, const mjData* d);
void load_physics(Reader& r, const mjModel* m, mjData* d);

}  // namespace superl
