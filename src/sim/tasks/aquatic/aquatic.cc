// the aquatic navigation task (paper 3.1.2): a catamaran drone with two thrusters reaches targets
// on a seeded wave field. MuJoCo integrates a free body under gravity; the water is ours: every
// physics step, between mj_step1 (kinematics) and mj_step2 (dynamics), apply_forces writes
// buoyancy, drag, damping and thrust as the boat's applied force (qfrc_applied of its free
// joint, the same as xfrc_applied without MuJoCo's per-step Jacobian). No callbacks, no globals.
//
// episodes: a timeout, a divergence or restart() puts the boat back at its start pose, at rest
// on calm water (the paper: a timeout resets the robot to its starting position); after a
// success the next episode continues from the current pose and velocity, and its sea
// crossfades from the present one so the surface under the boat stays continuous. Every reset
// draws a target (uniform direction, distance in range, from the boat) and a sea (waves and
// surface current), in that order, then the seed of the episode's sensor noise.
//
// what the drone cannot see: the current (drag is relative to the water, so it carries the
// boat), the lag of its motors behind their command, and the errors of its sensors (a
// correlated GPS drift, a compass bias plus noise) through which it observes the target.
#include "sim/tasks/aquatic/aquatic.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/serial.h"
#include "sim/tasks/aquatic/aquatic_task.h"

namespace superl {

namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kGravity = 9.81;
constexpr const char* kTaskName = "aquatic";
// videos: the water's grid lines, this fraction of the way from the water's colour to white
constexpr double kWaterLineLift = 0.25;

// wraps an angle to [-pi, pi]
double wrap_angle(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a < 0) a += 2.0 * kPi;
  return a - kPi;
}

double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

// typed, validated access to the scene's aquatic_* numerics
class ParamReader {
 public:
  explicit ParamReader(const Scene& scene) : scene_(scene) {}

  double scalar(const char* name, double fallback, double lo, double hi) const {
    const double v = scene_.param(name, fallback);
    if (!(v >= lo && v <= hi))
      fail(name, "= " + num(v) + " must be in [" + num(lo) + ", " + num(hi) + "]");
    return v;
  }
  int integer(const char* name, int fallback, int lo, int hi) const {
    const double v = scalar(name, fallback, lo, hi);
    if (v != std::floor(v)) fail(name, "= " + num(v) + " must be a whole number");
    return static_cast<int>(v);
  }
  // n values, each in [lo, hi]
  void vector(const char* name, int n, double* inout, double lo, double hi) const {
    std::vector<double> fallback(inout, inout + n);
    std::vector<double> v = scene_.param_vector(name, fallback);
    if (static_cast<int>(v.size()) != n)
      fail(name, "has " + std::to_string(v.size()) + " values, needs " + std::to_string(n));
    for (int i = 0; i < n; ++i) {
      if (!(v[i] >= lo && v[i] <= hi))
        fail(name, "value " + num(v[i]) + " must be in [" + num(lo) + ", " + num(hi) + "]");
      inout[i] = v[i];
    }
  }
  // a [min max] pair within [lo, hi], min <= max
  void range(const char* name, double* min, double* max, double lo, double hi) const {
    double v[2] = {*min, *max};
    vector(name, 2, v, lo, hi);
    if (v[0] > v[1]) fail(name, "= [" + num(v[0]) + " " + num(v[1]) + "] must have min <= max");
    *min = v[0];
    *max = v[1];
  }
  [[noreturn]] void fail(const char* name, const std::string& why) const {
    throw Error("scene " + scene_.path() + ": custom numeric '" + name + "' " + why +
                " (task aquatic)");
  }

 private:
  static std::string num(double v) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%g", v);
    return buf;
  }
  const Scene& scene_;
};

}  // namespace

AquaticParams read_aquatic_params(const Scene& scene) {
  ParamReader r(scene);
  AquaticParams p;
  p.thrust_max = r.scalar("aquatic_thrust_max", p.thrust_max, 0.0, 1e4);
  p.thrust_reverse = r.scalar("aquatic_thrust_reverse", p.thrust_reverse, 0.0, 1.0);
  p.thrust_time_constant =
      r.scalar("aquatic_thrust_time_constant", p.thrust_time_constant, 0.0, 100.0);
  p.water_density = r.scalar("aquatic_water_density", p.water_density, 1.0, 1e5);
  p.hull_samples = r.integer("aquatic_hull_samples", p.hull_samples, 1, 16);
  r.vector("aquatic_drag_linear", 3, p.drag_linear, 0.0, 1e5);
  r.vector("aquatic_drag_quadratic", 3, p.drag_quadratic, 0.0, 1e5);
  r.vector("aquatic_angular_damping", 3, p.angular_damping, 0.0, 1e5);
  r.range("aquatic_target_distance", &p.target_distance_min, &p.target_distance_max, 0.0, 1e4);
  if (p.target_distance_max <= 0.0)
    r.fail("aquatic_target_distance", "must have a positive maximum");
  p.success_radius = r.scalar("aquatic_success_radius", p.success_radius, 1e-6, 1e4);
  p.control_dt = r.scalar("aquatic_control_dt", p.control_dt, 1e-6, 100.0);
  p.max_steps = r.integer("aquatic_max_steps", p.max_steps, 1, 10000000);
  r.vector("aquatic_start", 3, p.start, -1e4, 1e4);
  WaveRanges& w = p.waves;
  w.ncomponents = r.integer("aquatic_wave_components", w.ncomponents, 0,
                            WaveField::kMaxComponents / 2);
  r.range("aquatic_wave_amplitude", &w.amplitude_min, &w.amplitude_max, 0.0, 10.0);
  r.range("aquatic_wave_length", &w.wavelength_min, &w.wavelength_max, 1e-3, 1e4);
  w.spread = r.scalar("aquatic_wave_spread", w.spread, 0.0, kPi);
  r.range("aquatic_wave_speed", &w.speed_min, &w.speed_max, 0.0, 100.0);
  w.ramp = r.scalar("aquatic_wave_ramp", w.ramp, 0.0, 1e4);
  r.range("aquatic_current", &w.current_min, &w.current_max, 0.0, 10.0);
  p.pitch_scale = r.scalar("aquatic_pitch_scale", p.pitch_scale, 1e-6, kPi);
  double gps[2] = {p.gps_noise, p.gps_correlation_time};
  r.vector("aquatic_gps_noise", 2, gps, 0.0, 1e4);
  if (gps[1] <= 0.0) r.fail("aquatic_gps_noise", "must have a positive correlation time");
  p.gps_noise = gps[0];
  p.gps_correlation_time = gps[1];
  double compass[2] = {p.compass_noise, p.compass_bias};
  r.vector("aquatic_compass_noise", 2, compass, 0.0, kPi);
  p.compass_noise = compass[0];
  p.compass_bias = compass[1];
  p.max_tilt = r.scalar("aquatic_max_tilt", p.max_tilt, 0.0, kPi);
  return p;
}

AquaticTask::AquaticTask(std::shared_ptr<const Scene> scene)
    : scene_(std::move(scene)), model_(scene_->model()), data_(model_) {
  const Scene& s = *scene_;
  const mjModel* m = model_;
  params_ = read_aquatic_params(s);
  const std::string where = "scene " + s.path() + ": ";

  // the boat: a body with a free joint as its first joint
  boat_body_ = s.require(mjOBJ_BODY, "drone", kTaskName);
  if (m->body_jntnum[boat_body_] != 1 || m->jnt_type[m->body_jntadr[boat_body_]] != mjJNT_FREE)
    throw Error(where +
                "body 'drone' needs a free joint as its only joint (needed by task aquatic)");
  const int joint = m->body_jntadr[boat_body_];
  qpos_adr_ = m->jnt_qposadr[joint];
  dof_adr_ = m->jnt_dofadr[joint];

  // the thrusters push along the body x axis at their sites
  const char* thruster_names[2] = {"thruster_left", "thruster_right"};
  for (int side = 0; side < 2; ++side) {
    thruster_site_[side] = s.require(mjOBJ_SITE, thruster_names[side], kTaskName);
    if (m->site_bodyid[thruster_site_[side]] != boat_body_)
      throw Error(where + "site '" + thruster_names[side] +
                  "' must be on body 'drone' (needed by task aquatic)");
  }

  // the hulls carry buoyancy: `hull_samples` points along the bottom of each hull box, each
  // standing for an equal share of its waterplane (length x width) and its height
  const char* hull_names[2] = {"hull_left", "hull_right"};
  double waterplane = 0.0;
  double bottom_z = 0.0;
  double hull_height = 1e9;
  const int n = params_.hull_samples;
  for (const char* name : hull_names) {
    const int g = s.require(mjOBJ_GEOM, name, kTaskName);
    if (m->geom_type[g] != mjGEOM_BOX || m->geom_bodyid[g] != boat_body_)
      throw Error(where + "geom '" + name +
                  "' must be a box on body 'drone' (needed by task aquatic)");
    const mjtNum* size = m->geom_size + 3 * g;  // half sizes
    double rot[9];
    mju_quat2Mat(rot, m->geom_quat + 4 * g);
    for (int j = 0; j < n; ++j) {
      // in the geom frame: evenly along x, on the bottom face
      const double in_geom[3] = {size[0] * (-1.0 + (2.0 * j + 1.0) / n), 0.0, -size[2]};
      double local[3];
      mju_rotVecMat(local, in_geom, rot);
      for (int i = 0; i < 3; ++i) point_local_[i][npoints_] = local[i] + m->geom_pos[3 * g + i];
      point_area_[npoints_] = 4.0 * size[0] * size[1] / n;
      point_depth_max_[npoints_] = 2.0 * size[2];
      bottom_z += point_local_[2][npoints_];
      ++npoints_;
    }
    waterplane += 4.0 * size[0] * size[1];
    hull_height = std::min(hull_height, 2.0 * size[2]);
  }
  bottom_z /= npoints_;
  // Archimedes at rest on calm water: mass = rho * waterplane * draft
  const double mass = m->body_subtreemass[boat_body_];
  rest_draft_ = mass / (params_.water_density * waterplane);
  if (rest_draft_ >= hull_height)
    throw Error(where + "the hulls cannot float body 'drone' (" + std::to_string(mass) +
                " kg needs a draft of " + std::to_string(rest_draft_) + " m, hull height " +
                std::to_string(hull_height) + " m) (task aquatic)");
  inv_rest_draft_ = 1.0 / rest_draft_;
  start_z_ = -rest_draft_ - bottom_z;
  // whole-boat drag shared equally by the points
  for (int i = 0; i < 3; ++i) {
    point_drag_linear_[i] = params_.drag_linear[i] / npoints_;
    point_drag_quadratic_[i] = params_.drag_quadratic[i] / npoints_;
  }

  // the target marker and the water surface
  const int target_body = s.require(mjOBJ_BODY, "target", kTaskName);
  target_mocap_ = m->body_mocapid[target_body];
  if (target_mocap_ < 0) throw Error(where + "body 'target' must be a mocap body (task aquatic)");
  hfield_id_ = s.require(mjOBJ_HFIELD, "waves", kTaskName);
  water_geom_ = s.require(mjOBJ_GEOM, "water", kTaskName);
  if (m->geom_type[water_geom_] != mjGEOM_HFIELD || m->geom_dataid[water_geom_] != hfield_id_)
    throw Error(where + "geom 'water' must be of type hfield on hfield 'waves' (task aquatic)");
  water_mocap_ = m->body_mocapid[m->geom_bodyid[water_geom_]];
  if (water_mocap_ < 0)
    throw Error(where + "geom 'water' must be on a mocap body (task aquatic)");

  // whole physics steps per control step
  const double dt = m->opt.timestep;
  substeps_ = static_cast<int>(std::lround(params_.control_dt / dt));
  if (substeps_ < 1 || std::fabs(substeps_ * dt - params_.control_dt) > 1e-6 * params_.control_dt)
    throw Error(where + "custom numeric 'aquatic_control_dt' = " +
                std::to_string(params_.control_dt) + " must be a whole multiple of the timestep " +
                std::to_string(dt) + " (task aquatic)");

  info_.name = kTaskName;
  info_.nobs = 3;
  info_.nact = 2;
  info_.discrete = false;
  info_.obs_low = {0.0f, -1.0f, -1.0f};
  info_.obs_high = {1.0f, 1.0f, 1.0f};
  info_.obs_names = {"target_distance", "target_bearing", "pitch"};
  info_.action_names = {"thrust_left", "thrust_right"};
  info_.max_steps = params_.max_steps;
  info_.control_dt = substeps_ * dt;

  // the motors' first-order lag, exact for a command held over a physics step
  thrust_blend_ = params_.thrust_time_constant > 0.0
                      ? 1.0 - std::exp(-dt / params_.thrust_time_constant)
                      : 1.0;
  // the GPS error's Gauss-Markov step over one control period: keep^2 + fresh^2 = 1 keeps its
  // variance at gps_noise^2
  gps_keep_ = std::exp(-info_.control_dt / params_.gps_correlation_time);
  gps_fresh_ = std::sqrt(1.0 - gps_keep_ * gps_keep_);

  restart();
}

void AquaticTask::set_wave_ranges(const WaveRanges& ranges) {
  SUPERL_CHECK(ranges.ncomponents >= 0 && ranges.ncomponents <= WaveField::kMaxComponents / 2,
               "wave component count out of range");
  params_.waves = ranges;
}

void AquaticTask::set_sea(const WaveField& sea) {
  waves_ = sea;
  wave_t0_ = data_->time;
}

void AquaticTask::place_at_start() {
  mjData* d = data_.get();
  mj_resetData(model_, d);
  // at rest on calm water, level, facing `start` yaw
  mjtNum* q = d->qpos + qpos_adr_;
  q[0] = params_.start[0];
  q[1] = params_.start[1];
  q[2] = start_z_;
  const double half = 0.5 * params_.start[2];
  q[3] = std::cos(half);
  q[4] = 0.0;
  q[5] = 0.0;
  q[6] = std::sin(half);
  waves_.set_calm();
  wave_t0_ = d->time;
  thrust_now_[0] = thrust_now_[1] = 0.0;
}

void AquaticTask::restart() {
  place_at_start();
  continue_next_ = false;
  steps_ = 0;
  // until the first reset the target sits at the start
  target_[0] = params_.start[0];
  target_[1] = params_.start[1];
  mjData* d = data_.get();
  for (int i = 0; i < 2; ++i) d->mocap_pos[3 * target_mocap_ + i] = target_[i];
  // perfect sensors until the first reset draws their errors
  gps_error_[0] = gps_error_[1] = 0.0;
  compass_bias_now_ = compass_error_ = 0.0;
  move_water_under_boat();
  clear_warnings(d);
  mj_forward(model_, d);
  distance_prev_ = target_distance();
}

void AquaticTask::draw_sensor_noise(bool stationary) {
  Rng& rng = sensor_rng_;
  if (stationary) {
    // a fresh start: the errors from their stationary distributions, a new compass bias
    gps_error_[0] = params_.gps_noise * rng.normal();
    gps_error_[1] = params_.gps_noise * rng.normal();
    compass_bias_now_ = rng.uniform(-params_.compass_bias, params_.compass_bias);
  } else {
    // one control period of the Gauss-Markov process: e = keep e + fresh sigma N(0, 1)
    for (double& e : gps_error_) e = gps_keep_ * e + gps_fresh_ * params_.gps_noise * rng.normal();
  }
  compass_error_ = compass_bias_now_ + params_.compass_noise * rng.normal();
}

void AquaticTask::reset(Rng& rng) {
  mjData* d = data_.get();
  const bool keep_pose = continue_next_;
  if (!keep_pose) place_at_start();
  continue_next_ = false;
  steps_ = 0;

  // the target: a uniformly random direction, a distance in range, from where the boat is
  const double angle = rng.uniform(-kPi, kPi);
  const double distance = rng.uniform(params_.target_distance_min, params_.target_distance_max);
  const mjtNum* q = d->qpos + qpos_adr_;
  target_[0] = q[0] + distance * std::cos(angle);
  target_[1] = q[1] + distance * std::sin(angle);
  d->mocap_pos[3 * target_mocap_ + 0] = target_[0];
  d->mocap_pos[3 * target_mocap_ + 1] = target_[1];
  d->mocap_pos[3 * target_mocap_ + 2] = 0.0;

  // the sea: from calm at the start pose, crossfading from the present one when continuing
  if (keep_pose)
    waves_.crossfade(params_.waves, rng, wave_time());
  else
    waves_.randomize(params_.waves, rng);
  wave_t0_ = d->time;

  // the sensors: their own stream, seeded from the episode's; after a success the GPS error
  // and the compass bias carry on (the same receiver, the same compass)
  sensor_rng_ = Rng(rng.next_u64(), Stream::kEpisode, 1);
  draw_sensor_noise(!keep_pose);

  move_water_under_boat();
  clear_warnings(d);
  // derived quantities (geom and site poses for rendering) consistent with the new episode
  mj_forward(model_, d);
  distance_prev_ = target_distance();
}

double AquaticTask::wave_time() const { return data_->time - wave_t0_; }

void AquaticTask::move_water_under_boat() {
  // whole grid cells, so the nodes sample the field at the same world points as the boat moves
  const mjModel* m = model_;
  const mjtNum* size = m->hfield_size + 4 * hfield_id_;
  const double cell_x = 2.0 * size[0] / (m->hfield_ncol[hfield_id_] - 1);
  const double cell_y = 2.0 * size[1] / (m->hfield_nrow[hfield_id_] - 1);
  const mjtNum* q = data_->qpos + qpos_adr_;
  mjtNum* water = data_->mocap_pos + 3 * water_mocap_;
  if (std::isfinite(q[0]) && std::isfinite(q[1])) {
    water[0] = cell_x * std::nearbyint(q[0] / cell_x);
    water[1] = cell_y * std::nearbyint(q[1] / cell_y);
  }
}

void AquaticTask::fill_hfield(float* out) const {
  fill_wave_hfield(waves_, wave_time(), model_, hfield_id_, data_->geom_xpos + 3 * water_geom_,
                   out);
}

void AquaticTask::prepare_render_model(mjModel* m) const {
  // the water's 2D texture is fixed to the height field's grid, which the task moves under the
  // boat one cell at a time: a pattern of any other period (the scene's checker spans two
  // cells) would jump at every move. It is redrawn as the texture's mean colour with a thin
  // line along each grid cell, one texture period per cell: the lines stay put in the world
  // and, bending with the surface, show waves of a few centimetres that shading alone hides.
  const int mat = m->geom_matid[water_geom_];
  if (mat < 0 || m->mat_texid[mat] < 0) return;
  const int tex = m->mat_texid[mat];
  for (int k = 0; k < m->nmat; ++k)
    if (k != mat && m->mat_texid[k] == tex) return;  // shared: not ours to redraw
  if (m->tex_type[tex] != mjTEXTURE_2D) return;
  const int width = m->tex_width[tex], height = m->tex_height[tex];
  mjtByte* rgb = m->tex_rgb + m->tex_adr[tex];
  const long ntexel = static_cast<long>(width) * height;
  double mean[3] = {0, 0, 0};
  for (long i = 0; i < ntexel; ++i)
    for (int c = 0; c < 3; ++c) mean[c] += rgb[3 * i + c];
  for (double& v : mean) v /= std::max(1L, ntexel);
  const int line = std::max(1, width / 64);  // texels: 1/64 of a cell
  for (int r = 0; r < height; ++r)
    for (int col = 0; col < width; ++col) {
      const bool on_line = r < line || col < line;
      for (int c = 0; c < 3; ++c) {
        const double v = on_line ? mean[c] + kWaterLineLift * (255.0 - mean[c]) : mean[c];
        rgb[3 * (static_cast<long>(r) * width + col) + c] = static_cast<mjtByte>(std::lround(v));
      }
    }
  m->mat_texrepeat[2 * mat + 0] = static_cast<float>(m->hfield_ncol[hfield_id_] - 1);
  m->mat_texrepeat[2 * mat + 1] = static_cast<float>(m->hfield_nrow[hfield_id_] - 1);
  m->mat_texuniform[mat] = 0;
}

void AquaticTask::update_render_model(mjModel* m, const mjData* d, double clock,
                                      std::vector<int>& changed_hfields) const {
  // the current sea at the frame's own time, positioned where the renderer's water geom is
  float* elevation = m->hfield_data + m->hfield_adr[hfield_id_];
  fill_wave_hfield(waves_, clock, m, hfield_id_, d->geom_xpos + 3 * water_geom_, elevation);
  changed_hfields.push_back(hfield_id_);
}

void AquaticTask::boat_rotation(double mat[9]) const {
  double quat[4];
  mju_copy4(quat, data_->qpos + qpos_adr_ + 3);
  mju_normalize4(quat);
  mju_quat2Mat(mat, quat);
}

double AquaticTask::yaw() const {
  double r[9];
  boat_rotation(r);
  // the body x axis (column 0) projected on the ground
  return std::atan2(r[3], r[0]);
}

double AquaticTask::pitch() const {
  double r[9];
  boat_rotation(r);
  // elevation of the body x axis: positive bow up
  return std::atan2(r[6], std::sqrt(r[0] * r[0] + r[3] * r[3]));
}

double AquaticTask::tilt() const {
  double r[9];
  boat_rotation(r);
  return std::acos(clamp(r[8], -1.0, 1.0));
}

double AquaticTask::height() const { return data_->qpos[qpos_adr_ + 2]; }

double AquaticTask::target_distance() const {
  const mjtNum* q = data_->qpos + qpos_adr_;
  return std::hypot(target_[0] - q[0], target_[1] - q[1]);
}

void AquaticTask::target_position(double xy[2]) const {
  xy[0] = target_[0];
  xy[1] = target_[1];
}

void AquaticTask::observe(float* obs) const {
  const mjtNum* q = data_->qpos + qpos_adr_;
  // as the GPS and the compass see it
  const double dx = target_[0] - (q[0] + gps_error_[0]);
  const double dy = target_[1] - (q[1] + gps_error_[1]);
  const double heading = yaw() + compass_error_;
  // (distance / max spawn distance, bearing / pi with bearing > 0 to port, pitch / scale)
  const double values[3] = {
      std::hypot(dx, dy) / params_.target_distance_max,
      wrap_angle(std::atan2(dy, dx) - heading) / kPi,
      pitch() / params_.pitch_scale,
  };
  for (int i = 0; i < 3; ++i) {
    const double v = std::isfinite(values[i]) ? values[i] : 0.0;
    obs[i] = static_cast<float>(clamp(v, info_.obs_low[i], info_.obs_high[i]));
  }
}

// small 3-vector helpers, inlined (the mju_ versions are calls into the shared library, and
// this loop runs at every physics step)
namespace {
inline void cross(double out[3], const double a[3], const double b[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}
// out = mat * v, mat row-major 3x3
inline void rotate(double out[3], const double* mat, const double v[3]) {
  out[0] = mat[0] * v[0] + mat[1] * v[1] + mat[2] * v[2];
  out[1] = mat[3] * v[0] + mat[4] * v[1] + mat[5] * v[2];
  out[2] = mat[6] * v[0] + mat[7] * v[1] + mat[8] * v[2];
}
// out = mat^T * v
inline void rotate_back(double out[3], const double* mat, const double v[3]) {
  out[0] = mat[0] * v[0] + mat[3] * v[1] + mat[6] * v[2];
  out[1] = mat[1] * v[0] + mat[4] * v[1] + mat[7] * v[2];
  out[2] = mat[2] * v[0] + mat[5] * v[1] + mat[8] * v[2];
}
}  // namespace

void AquaticTask::apply_forces(double thrust_left, double thrust_right) {
  const mjData* d = data_.get();
  // local copies: the compiler then knows they do not alias the scratch arrays
  double rot[9], origin[3], linear[3], angular_body[3], angular[3];
  mju_copy(rot, d->xmat + 9 * boat_body_, 9);       // body -> world, row-major
  mju_copy3(origin, d->xpos + 3 * boat_body_);      // the free joint's anchor
  mju_copy3(linear, d->qvel + dof_adr_);            // world frame, of the body origin
  mju_copy3(angular_body, d->qvel + dof_adr_ + 3);  // body frame
  rotate(angular, rot, angular_body);
  const double origin_z = origin[2];
  const int n = npoints_;
  const double rho_g = params_.water_density * kGravity;

  // the points in the world, and the sea at each (all at once: the wave loop vectorizes)
  double* offset_x = point_offset_[0];
  double* offset_y = point_offset_[1];
  double* offset_z = point_offset_[2];
  const double* local_x = point_local_[0];
  const double* local_y = point_local_[1];
  const double* local_z = point_local_[2];
  WavePoints& water = wave_points_;
  water.n = n;
  for (int j = 0; j < n; ++j) {
    offset_x[j] = rot[0] * local_x[j] + rot[1] * local_y[j] + rot[2] * local_z[j];
    offset_y[j] = rot[3] * local_x[j] + rot[4] * local_y[j] + rot[5] * local_z[j];
    offset_z[j] = rot[6] * local_x[j] + rot[7] * local_y[j] + rot[8] * local_z[j];
    water.x[j] = origin[0] + offset_x[j];
    water.y[j] = origin[1] + offset_y[j];
  }
  waves_.sample(water, wave_time());

  // the force on each point, branch-free so that this loop vectorizes too (a dry point has
  // depth 0: no buoyancy, no drag)
  double* force_x = point_force_[0];
  double* force_y = point_force_[1];
  double* force_z = point_force_[2];
  double* moment_x = point_moment_[0];
  double* moment_y = point_moment_[1];
  double* moment_z = point_moment_[2];
  const double* c1 = point_drag_linear_;
  const double* c2 = point_drag_quadratic_;
  for (int j = 0; j < n; ++j) {
    // (value selects, not std::min/max, whose references keep the loop from vectorizing)
    double depth = water.height[j] - (origin_z + offset_z[j]);
    depth = depth > 0.0 ? depth : 0.0;
    depth = depth < point_depth_max_[j] ? depth : point_depth_max_[j];

    // buoyancy of the point's column, rho g A h up; on a sloping surface the pressure gradient
    // also pushes it down-slope by rho g A h * slope (the Froude-Krylov force of a small body)
    const double lift = rho_g * point_area_[j] * depth;

    // drag on the velocity relative to the water, per body axis: -(c1 + c2 |v|) v, scaled by
    // how wet the point is (full at the rest draft and deeper)
    const double wet = depth < rest_draft_ ? depth * inv_rest_draft_ : 1.0;
    // point velocity v + w x offset, minus the water's
    const double vx = linear[0] + angular[1] * offset_z[j] - angular[2] * offset_y[j] -
                      water.velocity_x[j];
    const double vy = linear[1] + angular[2] * offset_x[j] - angular[0] * offset_z[j] -
                      water.velocity_y[j];
    const double vz = linear[2] + angular[0] * offset_y[j] - angular[1] * offset_x[j] -
                      water.velocity_z[j];
    // to the body frame (R^T v), drag there, back to the world (R drag)
    const double bx = rot[0] * vx + rot[3] * vy + rot[6] * vz;
    const double by = rot[1] * vx + rot[4] * vy + rot[7] * vz;
    const double bz = rot[2] * vx + rot[5] * vy + rot[8] * vz;
    const double dx = -wet * (c1[0] + c2[0] * std::fabs(bx)) * bx;
    const double dy = -wet * (c1[1] + c2[1] * std::fabs(by)) * by;
    const double dz = -wet * (c1[2] + c2[2] * std::fabs(bz)) * bz;
    const double fx = rot[0] * dx + rot[1] * dy + rot[2] * dz - water.slope_x[j] * lift;
    const double fy = rot[3] * dx + rot[4] * dy + rot[5] * dz - water.slope_y[j] * lift;
    const double fz = rot[6] * dx + rot[7] * dy + rot[8] * dz + lift;
    force_x[j] = fx;
    force_y[j] = fy;
    force_z[j] = fz;
    // its moment about the body origin, offset x f
    moment_x[j] = offset_y[j] * fz - offset_z[j] * fy;
    moment_y[j] = offset_z[j] * fx - offset_x[j] * fz;
    moment_z[j] = offset_x[j] * fy - offset_y[j] * fx;
  }

  // the resultant force (world) and its moment about the body origin (world), summed in a fixed
  // order
  double force[3] = {0, 0, 0};
  double moment[3] = {0, 0, 0};
  for (int j = 0; j < n; ++j) {
    force[0] += force_x[j];
    force[1] += force_y[j];
    force[2] += force_z[j];
    moment[0] += moment_x[j];
    moment[1] += moment_y[j];
    moment[2] += moment_z[j];
  }

  // thrust along the hull axis (body x) at each thruster
  const double axis[3] = {rot[0], rot[3], rot[6]};
  const double thrust[2] = {thrust_left, thrust_right};
  for (int side = 0; side < 2; ++side) {
    const mjtNum* site = d->site_xpos + 3 * thruster_site_[side];
    const double arm[3] = {site[0] - origin[0], site[1] - origin[1], site[2] - origin[2]};
    const double f[3] = {axis[0] * thrust[side], axis[1] * thrust[side], axis[2] * thrust[side]};
    double m[3];
    cross(m, arm, f);
    for (int i = 0; i < 3; ++i) {
      force[i] += f[i];
      moment[i] += m[i];
    }
  }

  // as generalized forces of the free joint (its dofs: world translation of the origin, then
  // rotation about the body axes): J^T f = (F, R^T M) with M the moment about the origin.
  // Equivalent to xfrc_applied, without MuJoCo's per-step Jacobian for it.
  mjtNum* generalized = data_->qfrc_applied + dof_adr_;
  double moment_body[3];
  rotate_back(moment_body, rot, moment);
  for (int i = 0; i < 3; ++i) {
    generalized[i] = force[i];
    // angular damping about the body axes, directly in body coordinates
    generalized[3 + i] = moment_body[i] - params_.angular_damping[i] * angular_body[i];
  }
}

bool AquaticTask::absurd_state() const {
  const mjtNum* q = data_->qpos + qpos_adr_;
  const mjtNum* v = data_->qvel + dof_adr_;
  for (int i = 0; i < 7; ++i)
    if (!std::isfinite(q[i])) return true;
  for (int i = 0; i < 6; ++i)
    if (!std::isfinite(v[i])) return true;
  // sunk or flown off (the hulls are 0.12 m high; waves a few decimetres), too fast, capsized
  if (std::fabs(q[2]) > 2.0) return true;
  if (std::fabs(q[0]) > 1e4 || std::fabs(q[1]) > 1e4) return true;
  if (mju_norm3(v) > 20.0 || mju_norm3(v + 3) > 50.0) return true;
  return tilt() > params_.max_tilt;
}

StepResult AquaticTask::step(const Action& action) {
  SUPERL_CHECK(action.values != nullptr, "aquatic takes a continuous action");
  mjData* d = data_.get();
  // action in [-1, 1]^2 -> thrust command of each motor; a propeller pushes less astern
  double command[2];
  for (int side = 0; side < 2; ++side) {
    const double a = std::isfinite(action.values[side]) ? clamp(action.values[side], -1.0, 1.0)
                                                         : 0.0;
    command[side] = params_.thrust_max * (a < 0.0 ? params_.thrust_reverse * a : a);
  }

  move_water_under_boat();
  StepResult result;
  bool diverged = false;
  for (int i = 0; i < substeps_ && !diverged; ++i) {
    mj_step1(model_, d);
    // each motor's thrust follows its command with a first-order lag
    for (int side = 0; side < 2; ++side)
      thrust_now_[side] += thrust_blend_ * (command[side] - thrust_now_[side]);
    apply_forces(thrust_now_[0], thrust_now_[1]);
    mj_step2(model_, d);
    ++physics_steps_;
    diverged = sim_diverged(d);
  }
  ++steps_;
  waves_.settle(wave_time());
  draw_sensor_noise(false);

  if (diverged || absurd_state()) {
    // the episode is over and will restart from the start pose; observe() stays finite
    result.terminal = Terminal::kDiverged;
    continue_next_ = false;
    return result;
  }

  // dense shaping 10 (d_prev - d): reported, not part of the sparse training reward
  const double distance = target_distance();
  result.dense_reward = 10.0 * (distance_prev_ - distance);
  distance_prev_ = distance;
  if (distance < params_.success_radius) {
    result.reward = 1.0;
    result.terminal = Terminal::kSuccess;
    continue_next_ = true;
  } else if (steps_ >= params_.max_steps) {
    result.reward = -1.0;
    result.terminal = Terminal::kTimeout;
  }
  return result;
}

// between episodes the boat may go on from where it is (after a success): its physics, the sea
// and its clock, the motors' thrust and the sensors' errors all carry over
void AquaticTask::save_state(Writer& w) const {
  save_physics(w, model_, data_.get());
  waves_.save(w);
  w.f64(wave_t0_);
  w.doubles(thrust_now_, 2);
  w.rng(sensor_rng_);
  w.doubles(gps_error_, 2);
  w.f64(compass_bias_now_);
  w.f64(compass_error_);
  w.doubles(target_, 2);
  w.f64(distance_prev_);
  w.i32(steps_);
  w.flag(continue_next_);
}

void AquaticTask::load_state(Reader& r) {
  load_physics(r, model_, data_.get());
  waves_.load(r);
  wave_t0_ = r.f64("wave clock");
  r.doubles(thrust_now_, 2, "motor thrust");
  r.rng(sensor_rng_, "sensor stream");
  r.doubles(gps_error_, 2, "gps error");
  compass_bias_now_ = r.f64("compass bias");
  compass_error_ = r.f64("compass error");
  r.doubles(target_, 2, "target");
  distance_prev_ = r.f64("target distance");
  steps_ = r.i32("episode steps");
  continue_next_ = r.flag("continue flag");
  for (double v : {wave_t0_, thrust_now_[0], thrust_now_[1], gps_error_[0], gps_error_[1],
                   compass_bias_now_, compass_error_, target_[0], target_[1], distance_prev_})
    if (!std::isfinite(v)) r.fail("the aquatic task state is not finite");
  if (steps_ < 0 || steps_ > params_.max_steps) r.fail("episode step count out of range");
}

std::unique_ptr<NavigationTask> make_aquatic_task(std::shared_ptr<const Scene> scene) {
  return std::unique_ptr<NavigationTask>(new AquaticTask(std::move(scene)));
}

}  // namespace superl
