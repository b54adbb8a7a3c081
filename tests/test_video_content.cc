// io/video: what a frame shows is where it should be. Known world points (the top of the robot,
// the target marker at the task's target, the end of an indoor laser ray, and a bare
// piece of floor) are projected through the scene's fixed "overview" camera by hand (pinhole
// model from the camera's pose and fovy) and the rendered pixel there must have the colour of
// the geom that a ray from the camera hits first.
//
// Colours are made predictable by rendering the scene unlit: no lights, a headlight of zero
// intensity, every material emission 0.7. OpenGL's fixed-function colour is then
// (emission + kAmbient) * rgb, where kAmbient = 0.3 is what MuJoCo 2.2's renderer still adds
// with no light at all (measured: materials of emission 0 render at 0.30 x rgb; the test
// checks it again on the floor), i.e. exactly the material's rgb. A transparent solid of
// alpha a is drawn with both its faces, the far one and then the near one, each blended as
// a * colour + (1 - a) * below, so over c_behind it shows A * colour + (1 - A) * c_behind with
// A = 1 - (1 - a)^2. The indoor task's decorations (laser lines and hit dots) keep the default
// emission 0.6 of sim/render_hooks.h, so a hit dot of rgba (1, 0.15, 0.1, 0.9) shows colour
// (0.6 + 0.3) * (1, 0.15, 0.1) at A = 0.99.
// The geometry is the task's own scene.
#include <catch2/catch.hpp>
#include <cmath>
#include <regex>
#include <string>
#include <vector>

#include "core/fs.h"
#include "core/rng.h"
#include "io/video.h"
#include "sim/registry.h"
#include "sim/scene.h"

using namespace superl;

namespace {

// the target side of a navigation task; fails the test for a task without one
const NavigationTask& navigation_of(const Task& task) {
  const NavigationTask* nav = navigation(task);
  REQUIRE(nav != nullptr);
  return *nav;
}

// 4:3 at the largest height the scenes' off-screen buffers allow (1280x720): the robot's lidar
// cap (7 cm across) then spans ~8 pixels from the overview camera
constexpr int kWidth = 960, kHeight = 720;
// per channel, 0..255: 8-bit rounding of each blend (the frames here differ by at most 1)
constexpr int kTolerance = 3;
// emission of every material in the unlit scenes, and what MuJoCo adds with no lights (above)
constexpr double kEmission = 0.7, kAmbient = 0.3;

struct Rgb {
  double r, g, b;  // 0..1
};

// the task's scene, unlit: headlight off, lights removed, every material emissive. The indoor
// floor's checker texture is replaced by a plain grey, so a floor pixel has one known colour
std::string unlit(std::string xml) {
  xml = std::regex_replace(xml, std::regex("<headlight[^>]*/>"), "<headlight active=\"0\" ambient=\"0 0 0\" diffuse=\"0 0 0\" specular=\"0 0 0\"/>");
  xml = std::regex_replace(xml, std::regex("<light [^>]*/>"), "");
  xml = std::regex_replace(xml, std::regex("texture=\"floor_grid\" texrepeat=\"8 8\""),
                           "rgba=\"0.7 0.7 0.7 1\"");
  xml = std::regex_replace(xml, std::regex("(<material [^>]*?) emission=\"[^\"]*\""), "$1");
  xml = std::regex_replace(xml, std::regex("<material "), "<material emission=\"" + std::to_string(kEmission) + "\" ");
  return xml;
}

// a world point's pixel through a camera at `pos` with orientation `mat` (3x3 row-major, its
// columns the camera's x (right), y (up) and z (backwards) axes in the world, as MuJoCo's
// cam_xmat) and vertical field of view fovy:
//   v = mat^T (p - pos),  depth = -v_z,  ndc_y = v_y / (depth tan(fovy/2)),
//   ndc_x = v_x / (depth tan(fovy/2) width/height),  pixel = (ndc + 1)/2 * size
// with rows counted from the bottom, as mjr_readPixels stores them
struct Pixel {
  int col = -1, row = -1;
  bool inside = false;
};
Pixel project(const double pos[3], const double mat[9], double fovy_deg, const double p[3]) {
  double v[3] = {0, 0, 0};
  for (int axis = 0; axis < 3; ++axis)
    for (int i = 0; i < 3; ++i) v[axis] += mat[3 * i + axis] * (p[i] - pos[i]);
  const double depth = -v[2];
  const double t = std::tan(0.5 * fovy_deg * 3.14159265358979323846 / 180.0);
  const double ndc_x = v[0] / (depth * t * kWidth / kHeight), ndc_y = v[1] / (depth * t);
  Pixel px;
  px.col = static_cast<int>(std::floor(0.5 * (ndc_x + 1.0) * kWidth));
  px.row = static_cast<int>(std::floor(0.5 * (ndc_y + 1.0) * kHeight));
  px.inside = depth > 0 && px.col >= 0 && px.col < kWidth && px.row >= 0 && px.row < kHeight;
  return px;
}

// a render-independent copy of the task's state: poses, cameras (mj_camlight) and rays
struct Probe {
  const mjModel* m;
  mjData* d;
  int camera;
  explicit Probe(const Task& task) : m(task.model()), d(mj_makeData(task.model())) {
    mju_copy(d->qpos, task.data()->qpos, m->nq);
    mju_copy(d->mocap_pos, task.data()->mocap_pos, 3 * m->nmocap);
    mju_copy(d->mocap_quat, task.data()->mocap_quat, 4 * m->nmocap);
    mj_kinematics(m, d);
    mj_camlight(m, d);
    camera = mj_name2id(m, mjOBJ_CAMERA, "overview");
    REQUIRE(camera >= 0);
  }
  ~Probe() { mj_deleteData(d); }
  Probe(const Probe&) = delete;
  Probe& operator=(const Probe&) = delete;

  Pixel pixel(const double p[3]) const {
    return project(d->cam_xpos + 3 * camera, d->cam_xmat + 9 * camera, m->cam_fovy[camera], p);
  }
  // the geom a ray from the camera towards p hits first, among the rendered groups (0, 1, 2:
  // mjv_defaultOption's), or -1 when p itself is not the first surface on the way (within 2 mm)
  int visible_geom(const double p[3]) const {
    const double* from = d->cam_xpos + 3 * camera;
    double dir[3];
    for (int i = 0; i < 3; ++i) dir[i] = p[i] - from[i];
    const double length = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
    for (double& x : dir) x /= length;
    const mjtByte groups[mjNGROUP] = {1, 1, 1, 0, 0, 0};
    int geom = -1;
    const double hit = mj_ray(m, d, from, dir, groups, 1, -1, &geom);
    return hit >= 0 && std::fabs(hit - length) < 0.002 ? geom : -1;
  }
  Rgb geom_rgb(int geom) const {
    const int mat = m->geom_matid[geom];
    const float* c = mat >= 0 ? m->mat_rgba + 4 * mat : m->geom_rgba + 4 * geom;
    return {c[0], c[1], c[2]};
  }
  float geom_alpha(int geom) const {
    const int mat = m->geom_matid[geom];
    return mat >= 0 ? m->mat_rgba[4 * mat + 3] : m->geom_rgba[4 * geom + 3];
  }
  int geom(const char* name) const {
    const int id = mj_name2id(m, mjOBJ_GEOM, name);
    REQUIRE(id >= 0);
    return id;
  }
};

// the effective alpha of a transparent solid of alpha a: its far and its near face (above)
double two_faces(double a) { return 1.0 - (1.0 - a) * (1.0 - a); }

Rgb blend(double alpha, Rgb front, Rgb behind) {
  return {alpha * front.r + (1 - alpha) * behind.r, alpha * front.g + (1 - alpha) * behind.g,
          alpha * front.b + (1 - alpha) * behind.b};
}

// the pixel at px of a frame (rows bottom-up) against an expected colour, per channel
void check_colour(const std::vector<unsigned char>& rgb, Pixel px, Rgb expected,
                  const std::string& what) {
  INFO(what << " at column " << px.col << ", row " << px.row << " from the bottom");
  REQUIRE(px.inside);
  const unsigned char* p = rgb.data() + 3 * (static_cast<size_t>(px.row) * kWidth + px.col);
  const double want[3] = {255 * expected.r, 255 * expected.g, 255 * expected.b};
  INFO("rendered " << int(p[0]) << " " << int(p[1]) << " " << int(p[2]) << ", expected "
                   << want[0] << " " << want[1] << " " << want[2] << " (tolerance "
                   << kTolerance << ")");
  for (int c = 0; c < 3; ++c) CHECK(std::fabs(p[c] - want[c]) <= kTolerance);
}

std::vector<unsigned char> render_overview(const Scene& scene, const Task& task) {
  VideoOptions o;
  o.width = kWidth;
  o.height = kHeight;
  o.camera = "overview";
  SceneRenderer renderer(scene, task, o);
  std::vector<unsigned char> rgb(static_cast<size_t>(kWidth) * kHeight * 3);
  renderer.capture(task, true);
  renderer.render(1.0, 0.0, nullptr, rgb.data());  // alpha 1: exactly the task's state
  return rgb;
}

}  // namespace

TEST_CASE("indoor: robot, target, a laser hit and the floor are drawn where they are",
          "[video-content]") {
  const TaskSpec& spec = task_spec("indoor");
  auto scene =
      Scene::from_string(unlit(read_file(default_scene_path(spec))), "unlit indoor scene");
  std::unique_ptr<Task> task = spec.make(scene);
  const TaskInfo& info = task->info();
  const int nrays = static_cast<int>(scene->param("indoor_laser_rays", 19));
  const double range = scene->param("indoor_laser_range", 1.0);
  // the task's rays: evenly over [-fov/2, fov/2] from the heading, counter-clockwise
  const double fov = scene->param("indoor_laser_fov", 180.0) * 3.14159265358979323846 / 180.0;

  // a start and a target where the robot's top and the target disc are in the camera's sight
  std::vector<float> obs(info.nobs);
  bool found = false;
  for (uint64_t seed = 1; seed <= 40 && !found; ++seed) {
    Rng rng(seed, Stream::kTest);
    task->restart();
    task->reset(rng);
    task->observe(obs.data());
    Probe probe(*task);
    double xy[2];
    navigation_of(*task).target_position(xy);
    // the disc's top (pos z 0.002, half-height 0.002), 3 cm towards the camera from its
    // centre, clear of the pole
    const double* cam = probe.d->cam_xpos + 3 * probe.camera;
    const double toward = std::hypot(cam[0] - xy[0], cam[1] - xy[1]);
    const double disc[3] = {xy[0] + 0.03 * (cam[0] - xy[0]) / toward,
                            xy[1] + 0.03 * (cam[1] - xy[1]) / toward, 0.004};
    found = probe.visible_geom(disc) == probe.geom("target_disc");
    const int lidar = probe.geom("lidar");
    const double* lp = probe.d->geom_xpos + 3 * lidar;
    const double cap[3] = {lp[0], lp[1], lp[2] + probe.m->geom_size[3 * lidar + 1]};
    found = found && probe.visible_geom(cap) == lidar;
  }
  REQUIRE(found);

  Probe probe(*task);
  const std::vector<unsigned char> rgb = render_overview(*scene, *task);
  const Rgb floor = probe.geom_rgb(probe.geom("floor"));
  CHECK(floor.r == Approx(0.7f));  // the unlit scene's plain floor
  const Rgb laser_red = {(0.6 + kAmbient) * 1.0, (0.6 + kAmbient) * 0.15,
                         (0.6 + kAmbient) * 0.1};  // hit rgb x (emission 0.6 + ambient)

  // the robot: the centre of the lidar cap, the topmost part of the robot (opaque)
  const int lidar = probe.geom("lidar");
  const double* lp = probe.d->geom_xpos + 3 * lidar;
  const double cap[3] = {lp[0], lp[1], lp[2] + probe.m->geom_size[3 * lidar + 1]};
  check_colour(rgb, probe.pixel(cap), probe.geom_rgb(lidar), "robot (lidar cap)");

  // the target: the disc (alpha 0.7, a thin cylinder: two faces) over the floor, at the
  // task's target
  double xy[2];
  navigation_of(*task).target_position(xy);
  const double* cam = probe.d->cam_xpos + 3 * probe.camera;
  const double toward = std::hypot(cam[0] - xy[0], cam[1] - xy[1]);
  const double disc[3] = {xy[0] + 0.03 * (cam[0] - xy[0]) / toward,
                          xy[1] + 0.03 * (cam[1] - xy[1]) / toward, 0.004};
  const int target_disc = probe.geom("target_disc");
  CHECK(probe.geom_alpha(target_disc) == Approx(0.7f));
  check_colour(rgb, probe.pixel(disc),
               blend(two_faces(probe.geom_alpha(target_disc)), probe.geom_rgb(target_disc), floor),
               "target disc");

  // the end of a laser ray that hits something within range where the camera sees it: the
  // task's range along the ray's direction from the laser site, at the site's height. The
  // renderer draws a dot there (alpha 0.9) over the surface hit
  const int site = mj_name2id(probe.m, mjOBJ_SITE, "laser");
  REQUIRE(site >= 0);
  const double* origin = probe.d->site_xpos + 3 * site;
  const double* sm = probe.d->site_xmat + 9 * site;
  const double heading = std::atan2(sm[3], sm[0]);  // the site's x axis, on the floor
  int rays_checked = 0;
  for (int i = 0; i < nrays && rays_checked == 0; ++i) {
    if (obs[i] >= 1.0f) continue;  // beyond range: a faint line, no dot
    const double angle = heading + (nrays == 1 ? 0.0 : -0.5 * fov + i * fov / (nrays - 1));
    const double dir[3] = {std::cos(angle), std::sin(angle), 0.0};
    const double hit = obs[i] * range;
    const double end[3] = {origin[0] + hit * dir[0], origin[1] + hit * dir[1], origin[2]};
    // the surface the ray hit (walls and obstacles, group 1), and that the camera sees it there
    const mjtByte groups[mjNGROUP] = {0, 1, 0, 0, 0, 0};
    int surface = -1;
    const double again = mj_ray(probe.m, probe.d, origin, dir, groups, 1, -1, &surface);
    INFO("ray " << i << " of " << nrays << ": " << hit << " m");
    CHECK(again == Approx(hit).margin(1e-5 * range));  // the observation is float
    if (surface < 0 || probe.visible_geom(end) != surface) continue;
    check_colour(rgb, probe.pixel(end), blend(two_faces(0.9), laser_red, probe.geom_rgb(surface)),
                 std::string("laser hit on ") + mj_id2name(probe.m, mjOBJ_GEOM, surface));
    ++rays_checked;
  }
  CHECK(rays_checked == 1);

  // bare floor: a point farther than the laser reaches from the robot and away from the
  // target, which the camera sees directly
  const double* robot = probe.d->xpos + 3 * mj_name2id(probe.m, mjOBJ_BODY, "robot");
  bool checked_floor = false;
  for (double x = -1.8; x <= 1.8 && !checked_floor; x += 0.3)
    for (double y = -1.8; y <= 1.8 && !checked_floor; y += 0.3) {
      const double p[3] = {x, y, 0.0};
      if (std::hypot(x - robot[0], y - robot[1]) < range + 0.3) continue;
      if (std::hypot(x - xy[0], y - xy[1]) < 0.3) continue;
      if (probe.visible_geom(p) != probe.geom("floor")) continue;
      // and nothing else near it in the camera's sight: the neighbours 5 cm around are floor too
      bool open = true;
      for (double dx : {-0.05, 0.05})
        for (double dy : {-0.05, 0.05}) {
          const double q[3] = {x + dx, y + dy, 0.0};
          open = open && probe.visible_geom(q) == probe.geom("floor");
        }
      if (!open) continue;
      check_colour(rgb, probe.pixel(p), floor, "floor");
      checked_floor = true;
    }
  CHECK(checked_floor);
}

TEST_CASE("aquatic: the drone and the target marker are drawn where they are",
          "[video-content]") {
  const TaskSpec& spec = task_spec("aquatic");
  auto scene =
      Scene::from_string(unlit(read_file(default_scene_path(spec))), "unlit aquatic scene");
  std::unique_ptr<Task> task = spec.make(scene);
  Rng rng(3, Stream::kTest);
  task->restart();
  task->reset(rng);
  // a few control steps with the thrusters off: the boat settles on the water
  const std::vector<float> zeros(task->info().nact, 0.0f);
  for (int i = 0; i < 5; ++i)
    REQUIRE(task->step(Action::continuous(zeros.data())).terminal == Terminal::kNone);

  Probe probe(*task);
  const std::vector<unsigned char> rgb = render_overview(*scene, *task);

  // the target: the top face of its cylinder (pos z 0.1, half-height 0.2) at the task's target
  double xy[2];
  navigation_of(*task).target_position(xy);
  const double top[3] = {xy[0], xy[1], 0.1 + 0.2};
  const int target = probe.geom("target");
  REQUIRE(probe.visible_geom(top) == target);
  check_colour(rgb, probe.pixel(top), probe.geom_rgb(target), "target");

  // the drone: the top of its electronics box, at a point beside the mast the camera sees
  const int box = probe.geom("electronics");
  const double* c = probe.d->geom_xpos + 3 * box;
  const double* bm = probe.d->geom_xmat + 9 * box;  // columns: the box's axes
  const double* size = probe.m->geom_size + 3 * box;
  bool checked = false;
  for (double fx : {-0.5, 0.5})
    for (double fy : {-0.5, 0.5}) {
      if (checked) break;
      double p[3];
      for (int i = 0; i < 3; ++i)
        p[i] = c[i] + fx * size[0] * bm[3 * i + 0] + fy * size[1] * bm[3 * i + 1] +
               size[2] * bm[3 * i + 2];
      if (probe.visible_geom(p) != box) continue;
      check_colour(rgb, probe.pixel(p), probe.geom_rgb(box), "drone (electronics box)");
      checked = true;
    }
  CHECK(checked);
}

namespace {

// a task that only renders: a mocap "marker" the test moves, and the four rendering hooks
// recording what the renderer hands them. Its decoration is a sphere at the marker, so the
// frame shows where decorate() put it in the renderer's own (interpolated) data
constexpr const char* kHookScene = R"(
<mujoco>
  <compiler autolimits="true"/>
  <visual>
    <global offwidth="960" offheight="720"/>
    <headlight active="0" ambient="0 0 0" diffuse="0 0 0" specular="0 0 0"/>
  </visual>
  <asset>
    <hfield name="bumps" nrow="3" ncol="3" size="0.1 0.1 0.1 0.01"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1" rgba="1 0.5 0 1"/>
    <geom name="bumps" type="hfield" hfield="bumps" pos="5 5 0"/>
    <body name="marker" mocap="true" pos="0.1 0.2 0.5"/>
    <camera name="top" pos="0 0 2"/>
  </worldbody>
</mujoco>)";

class HookTask final : public Task {
 public:
  explicit HookTask(std::shared_ptr<const Scene> scene)
      : scene_(std::move(scene)), data_(scene_->model()) {
    info_.name = "hooks";
    mj_forward(scene_->model(), data_.get());
  }
  const TaskInfo& info() const override { return info_; }
  void restart() override {}
  void reset(Rng&) override {}
  void observe(float*) const override {}
  StepResult step(const Action&) override { return {}; }
  const mjModel* model() const override { return scene_->model(); }
  mjData* data() const override { return data_.get(); }
  int steps() const override { return 0; }
  long physics_steps() const override { return 0; }
  void save_state(Writer&) const override {}
  void load_state(Reader&) override {}

  void prepare_render_model(mjModel* m) const override {
    // the copy's floor turns light blue; the task's model keeps its orange
    float* rgba = m->geom_rgba + 4 * mj_name2id(m, mjOBJ_GEOM, "floor");
    rgba[0] = 0.0f, rgba[1] = 0.6f, rgba[2] = 1.0f;
    ++prepared;
  }
  double render_clock() const override { return clock; }
  void update_render_model(mjModel* m, const mjData*, double t,
                           std::vector<int>& changed_hfields) const override {
    const int h = mj_name2id(m, mjOBJ_HFIELD, "bumps");
    for (int i = 0; i < m->hfield_nrow[h] * m->hfield_ncol[h]; ++i)
      m->hfield_data[m->hfield_adr[h] + i] = 0.5f;
    changed_hfields.push_back(h);
    clocks_seen.push_back(t);
  }
  void decorate(const mjModel* m, const mjData* d, std::vector<Decoration>& out) const override {
    const double* at = d->xpos + 3 * mj_name2id(m, mjOBJ_BODY, "marker");
    const double radius[3] = {0.05, 0.05, 0.05};
    const float green[4] = {0.2f, 0.8f, 0.4f, 1.0f};
    Decoration ball = Decoration::solid(mjGEOM_SPHERE, radius, at, green);
    ball.emission = static_cast<float>(kEmission);  // unlit: the pixel is exactly its rgb
    out.push_back(ball);
  }

  double clock = 0.0;                        // what render_clock() reports
  mutable int prepared = 0;                  // prepare_render_model() calls
  mutable std::vector<double> clocks_seen;   // update_render_model()'s t, frame by frame

 private:
  std::shared_ptr<const Scene> scene_;
  SimData data_;
  TaskInfo info_;
};

}  // namespace

TEST_CASE("the renderer draws a task through its hooks alone, at the interpolated state",
          "[video-content]") {
  auto scene = Scene::from_string(kHookScene, "hook scene");
  HookTask task(scene);
  VideoOptions o;
  o.width = kWidth;
  o.height = kHeight;
  o.camera = "top";
  SceneRenderer renderer(*scene, task, o);
  CHECK(task.prepared == 1);
  // two states: the marker at x 0.1 (clock 2 s), then at x 0.5 (clock 3 s)
  task.clock = 2.0;
  renderer.capture(task, true);
  task.data()->mocap_pos[0] = 0.5;
  task.clock = 3.0;
  renderer.capture(task, false);
  std::vector<unsigned char> rgb(static_cast<size_t>(kWidth) * kHeight * 3);
  task.clocks_seen.clear();
  renderer.render(0.5, 0.0, nullptr, rgb.data());

  // the clock halfway: 0.5 * 2 + 0.5 * 3
  REQUIRE(task.clocks_seen.size() == 1);
  CHECK(task.clocks_seen[0] == 2.5);
  // the height field of the renderer's copy was rewritten, the task's is untouched (zeros)
  const mjModel* copy = renderer.model();
  const int h = mj_name2id(copy, mjOBJ_HFIELD, "bumps");
  CHECK(copy->hfield_data[copy->hfield_adr[h] + 4] == 0.5f);
  CHECK(scene->model()->hfield_data[scene->model()->hfield_adr[h] + 4] == 0.0f);
  CHECK(scene->model()->geom_rgba[4 * mj_name2id(scene->model(), mjOBJ_GEOM, "floor") + 0] ==
        1.0f);
  REQUIRE(renderer.decorations().size() == 1);

  // by hand, the "top" camera at (0, 0, 2) looking down (x right, y up), fovy 45 deg,
  // t = tan(22.5 deg) = 0.414214, 960x720: the sphere's centre, halfway at (0.3, 0.2, 0.5),
  // depth 1.5: ndc_x = 0.3 / (1.5 t 4/3) = 0.362132 -> column floor(0.5 * 1.362132 * 960) = 653,
  // ndc_y = 0.2 / (1.5 t) = 0.321895 -> row floor(0.5 * 1.321895 * 720) = 475 (its radius
  // 0.05 m spans 29 rows there); its colour is its rgb
  check_colour(rgb, Pixel{653, 475, true}, {0.2, 0.8, 0.4}, "decoration at the interpolated marker");
  // the floor at (-0.5, -0.5, 0), depth 2: ndc_x = -0.5 / (2 t 4/3) = -0.452665 -> column 262,
  // ndc_y = -0.5 / (2 t) = -0.603553 -> row 142; without emission it shows kAmbient x the
  // colour prepare_render_model() gave it
  check_colour(rgb, Pixel{262, 142, true}, {0.0, kAmbient * 0.6, kAmbient * 1.0},
               "floor recoloured in the renderer's copy");
}
