#include "sim/tasks/locomotion/numbers.h"

#include <cmath>
#include <cstdio>

#include "core/error.h"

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

}  // namespace superl
