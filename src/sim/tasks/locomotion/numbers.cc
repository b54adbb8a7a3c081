#include "sim/tasks/locomotion/numbers.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "core/error.h"
#include "core/serial.h"

namespace superl {

namespace {
std::string text(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf;
}
}  // namespace

double locomotion_number(const Scene& scene, const std::string& task, const char* key,
                         double fallback, double lo, double hi, bool whole) {
  const std::string name = std::string("locomotion_") + key;
  const double v = scene.param(name.c_str(), fallback);
  const std::string where = "scene " + scene.path() + ": custom numeric '" + name + "'";
  if (!(v >= lo && v <= hi))
    throw Error(where + " = " + text(v) + " must be in [" + text(lo) + ", " + text(hi) +
                "] (task " + task + ")");
  if (whole && v != std::floor(v))
    throw Error(where + " must be a whole number (task " + task + ")");
  return v;
}

void motor_ranges(const Scene& scene, const std::string& task, std::vector<double>& lo,
                  std::vector<double>& hi) {
  const mjModel* m = scene.model();
  const std::string where = "scene " + scene.path() + ": ";
  if (m->nu < 1) throw Error(where + "the model has no actuators (task " + task + ")");
  lo.clear();
  hi.clear();
  for (int a = 0; a < m->nu; ++a) {
    if (!m->actuator_ctrllimited[a])
      throw Error(where + "every actuator must be ctrllimited (task " + task + ")");
    lo.push_back(m->actuator_ctrlrange[2 * a]);
    hi.push_back(m->actuator_ctrlrange[2 * a + 1]);
  }
}

double command_motors(const mjModel* m, mjData* d, const float* action,
                      const std::vector<double>& lo, const std::vector<double>& hi) {
  double squares = 0.0;
  for (int a = 0; a < m->nu; ++a) {
    const double v = std::isfinite(action[a]) ? action[a] : 0.0;
    d->ctrl[a] = std::clamp(v, lo[a], hi[a]);
    squares += d->ctrl[a] * d->ctrl[a];
  }
  return squares;
}

bool step_physics(const mjModel* m, mjData* d, int frame_skip, long& physics_steps) {
  for (int s = 0; s < frame_skip; ++s) {
    mj_step(m, d);
    ++physics_steps;
    if (sim_diverged(d)) return false;
  }
  mj_rnePostConstraint(m, d);
  return true;
}

void restart_physics(const mjModel* m, mjData* d) {
  mj_resetData(m, d);
  mj_forward(m, d);
  clear_warnings(d);
}

void save_episode(Writer& w, const mjModel* m, const mjData* d, int steps) {
  save_physics(w, m, d);
  w.i32(steps);
  // what step() and observe() read of the derived quantities: the bodies' positions, which
  // mj_step leaves one substep behind qpos (load_physics' mj_forward would bring them up to
  // date), and the contact forces of the last mj_rnePostConstraint
  w.doubles(d->xpos, 3 * static_cast<size_t>(m->nbody));
  w.doubles(d->cfrc_ext, 6 * static_cast<size_t>(m->nbody));
}

int load_episode(Reader& r, const mjModel* m, mjData* d, int max_steps) {
  load_physics(r, m, d);
  const int steps = r.i32("episode steps");
  if (steps < 0 || steps > max_steps) r.fail("episode step count out of range");
  // checkpoint format 5 ended the task's section here: its states come between episodes,
  // where reset() rebuilds both (a state inside a longer section always has them)
  if (r.left() == 0) return steps;
  const size_t nbody = static_cast<size_t>(m->nbody);
  std::vector<mjtNum> xpos(3 * nbody), cfrc(6 * nbody);
  r.doubles(xpos.data(), xpos.size(), "body positions");
  r.doubles(cfrc.data(), cfrc.size(), "contact forces");
  for (mjtNum v : xpos)
    if (!std::isfinite(v)) r.fail("the body positions are not finite");
  for (mjtNum v : cfrc)
    if (!std::isfinite(v)) r.fail("the contact forces are not finite");
  std::copy(xpos.begin(), xpos.end(), d->xpos);
  std::copy(cfrc.begin(), cfrc.end(), d->cfrc_ext);
  return steps;
}

}  // namespace superl
