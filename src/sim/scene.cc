#include "sim/scene.h"

#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <mutex>

#include "core/error.h"
#include "core/fs.h"
#include "core/serial.h"

namespace superl {

namespace {

void throw_mujoco_error(const char* msg) { throw Error(std::string("MuJoCo error: ") + msg); }
void ignore_mujoco_warning(const char*) {}

std::string type_name(mjtObj type) {
  switch (type) {
    case mjOBJ_BODY: return "body";
    case mjOBJ_JOINT: return "joint";
    case mjOBJ_GEOM: return "geom";
    case mjOBJ_SITE: return "site";
    case mjOBJ_ACTUATOR: return "actuator";
    case mjOBJ_SENSOR: return "sensor";
    case mjOBJ_HFIELD: return "hfield";
    case mjOBJ_CAMERA: return "camera";
    case mjOBJ_NUMERIC: return "custom numeric";
    default: return "object";
  }
}

// MuJoCo's messages span lines ("XML parse error 14:\nError=... Line number=1: ...\n\n"):
// one line, runs of white space made one space
std::string one_line(const char* text) {
  std::string out;
  for (const char* p = text; *p; ++p) {
    const bool space = std::isspace(static_cast<unsigned char>(*p));
    if (space && (out.empty() || out.back() == ' ')) continue;
    out += space ? ' ' : *p;
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

// compiles with the error text MuJoCo writes into a buffer (the loader never calls the
// error handler for parse errors); `label` names the source in the message
mjModel* compile(const std::string& path, const mjVFS* vfs, const std::string& label) {
  install_mujoco_handlers();
  char err[1024] = {0};
  mjModel* m = mj_loadXML(path.c_str(), vfs, err, sizeof(err));
  if (!m) {
    std::string msg = err[0] ? one_line(err) : "unknown error";
    throw Error("cannot load scene " + label + ": " + msg);
  }
  if (err[0]) {
    // a compiled model with a warning: MuJoCo reports it in the same buffer
    mj_deleteModel(m);
    throw Error("scene " + label + " compiled with a warning: " + one_line(err));
  }
  return m;
}

}  // namespace

void install_mujoco_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_error = throw_mujoco_error;
    mju_user_warning = ignore_mujoco_warning;
  });
}

std::shared_ptr<const Scene> Scene::load(const std::string& path) {
  std::ifstream probe(path);
  if (!probe) throw Error("cannot open scene " + path + ": " + std::strerror(errno));
  if (is_directory(path)) throw Error("cannot open scene " + path + ": it is a folder");
  mjModel* m = compile(path, nullptr, path);
  return std::shared_ptr<const Scene>(new Scene(m, path));
}

std::shared_ptr<const Scene> Scene::from_string(const std::string& xml, const std::string& label) {
  // MuJoCo 2.2 loads text through its virtual file system
  mjVFS vfs;
  mj_defaultVFS(&vfs);
  const char* name = "inline_scene.xml";
  if (mj_makeEmptyFileVFS(&vfs, name, static_cast<int>(xml.size()) + 1) != 0)
    throw Error("cannot stage scene " + label + " in MuJoCo's VFS");
  int index = mj_findFileVFS(&vfs, name);
  std::memcpy(vfs.filedata[index], xml.c_str(), xml.size() + 1);
  mjModel* m = nullptr;
  try {
    m = compile(name, &vfs, label);
  } catch (...) {
    mj_deleteVFS(&vfs);
    throw;
  }
  mj_deleteVFS(&vfs);
  return std::shared_ptr<const Scene>(new Scene(m, label));
}

Scene::~Scene() { mj_deleteModel(model_); }

bool Scene::has_param(const char* name) const { return id(mjOBJ_NUMERIC, name) >= 0; }

double Scene::param(const char* name, double fallback) const {
  int i = id(mjOBJ_NUMERIC, name);
  if (i < 0) return fallback;
  if (model_->numeric_size[i] < 1)
    throw Error("scene " + path_ + ": custom numeric '" + name + "' has no value");
  return model_->numeric_data[model_->numeric_adr[i]];
}

std::vector<double> Scene::param_vector(const char* name,
                                        const std::vector<double>& fallback) const {
  int i = id(mjOBJ_NUMERIC, name);
  if (i < 0) return fallback;
  const mjtNum* p = model_->numeric_data + model_->numeric_adr[i];
  return std::vector<double>(p, p + model_->numeric_size[i]);
}

int Scene::id(mjtObj type, const std::string& name) const {
  return mj_name2id(model_, type, name.c_str());
}

int Scene::require(mjtObj type, const std::string& name, const std::string& task) const {
  int i = id(type, name);
  if (i < 0)
    throw Error("scene " + path_ + " lacks " + type_name(type) + " '" + name + "' (needed by task " +
                task + ")");
  return i;
}

SimData::SimData(const mjModel* m) : data_(mj_makeData(m)) {
  if (!data_) throw Error("MuJoCo could not allocate mjData");
}
SimData::~SimData() { mj_deleteData(data_); }

bool sim_diverged(const mjData* d) {
  return d->warning[mjWARN_BADQPOS].number > 0 || d->warning[mjWARN_BADQVEL].number > 0 ||
         d->warning[mjWARN_BADQACC].number > 0 || d->warning[mjWARN_BADCTRL].number > 0;
}

void clear_warnings(mjData* d) {
  for (int i = 0; i < mjNWARNING; ++i) {
    d->warning[i].number = 0;
    d->warning[i].lastinfo = 0;
  }
}

void save_physics(Writer& w, const mjModel* m, const mjData* d) {
  w.doubles(&d->time, 1);
  w.doubles(d->qpos, m->nq);
  w.doubles(d->qvel, m->nv);
  w.doubles(d->act, m->na);
  w.doubles(d->ctrl, m->nu);
  w.doubles(d->qacc_warmstart, m->nv);
  w.doubles(d->qfrc_applied, m->nv);
  w.doubles(d->xfrc_applied, 6 * static_cast<size_t>(m->nbody));
  w.doubles(d->mocap_pos, 3 * static_cast<size_t>(m->nmocap));
  w.doubles(d->mocap_quat, 4 * static_cast<size_t>(m->nmocap));
  w.doubles(d->userdata, m->nuserdata);
}

void load_physics(Reader& r, const mjModel* m, mjData* d) {
  // read into a copy first: a damaged section leaves d untouched
  std::vector<mjtNum> buf;
  const size_t sizes[] = {1,
                          static_cast<size_t>(m->nq),
                          static_cast<size_t>(m->nv),
                          static_cast<size_t>(m->na),
                          static_cast<size_t>(m->nu),
                          static_cast<size_t>(m->nv),
                          static_cast<size_t>(m->nv),
                          6 * static_cast<size_t>(m->nbody),
                          3 * static_cast<size_t>(m->nmocap),
                          4 * static_cast<size_t>(m->nmocap),
                          static_cast<size_t>(m->nuserdata)};
  mjtNum* dest[] = {&d->time,          d->qpos,         d->qvel,         d->act,
                    d->ctrl,           d->qacc_warmstart, d->qfrc_applied, d->xfrc_applied,
                    d->mocap_pos,      d->mocap_quat,   d->userdata};
  const char* names[] = {"time",   "qpos",         "qvel",         "act",
                         "ctrl",   "qacc_warmstart", "qfrc_applied", "xfrc_applied",
                         "mocap_pos", "mocap_quat", "userdata"};
  size_t total = 0;
  for (size_t n : sizes) total += n;
  buf.resize(total);
  size_t at = 0;
  for (int i = 0; i < 11; ++i) {
    r.doubles(buf.data() + at, sizes[i], names[i]);
    at += sizes[i];
  }
  for (mjtNum v : buf)
    if (!std::isfinite(v)) r.fail("the physics state is not finite");
  auto restore = [&] {
    size_t off = 0;
    for (int i = 0; i < 11; ++i) {
      if (sizes[i]) std::memcpy(dest[i], buf.data() + off, sizeof(mjtNum) * sizes[i]);
      off += sizes[i];
    }
  };
  restore();
  // derived quantities (poses, contacts, sensors) for the restored state; mj_forward
  // normalises quaternions in qpos in place, so the saved inputs go back bit for bit after it
  // (normalising twice is not always the identity in floating point)
  mj_forward(m, d);
  restore();
  clear_warnings(d);
}

}  // namespace superl
