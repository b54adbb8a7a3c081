// the aquatic task's concrete class, for tests and benchmarks;
// everything else uses it through NavigationTask (make_aquatic_task in sim/tasks/aquatic/aquatic.h).
#pragma once
#include <memory>
#include <vector>

#include "sim/scene.h"
#include "sim/task.h"
#include "sim/tasks/aquatic/waves.h"

namespace superl {

// every parameter comes from the scene's <custom><numeric name="aquatic_..."> (defaults in
// brackets are used when the scene does not set one; model/aquatic.xml documents each)
struct AquaticParams {
  double thrust_max = 10.0;          // N per thruster at action +1 (ahead)
  double thrust_reverse = 1.0;       // astern thrust at action -1, as a fraction of thrust_max
  double thrust_time_constant = 0.0; // s: first-order lag of each motor's thrust (0: none)
  double water_density = 1025.0;     // kg/m^3
  int hull_samples = 4;              // buoyancy/drag points along each hull
  double drag_linear[3] = {10, 40, 60};     // N s/m, whole boat, body axes (surge sway heave)
  double drag_quadratic[3] = {6, 40, 60};   // N s^2/m^2
  double angular_damping[3] = {0.5, 0.5, 0.5};  // N m s about body x y z
  double target_distance_min = 1.5;  // m
  double target_distance_max = 4.0;  // m; also the distance observation's scale
  double success_radius = 0.5;       // m
  double control_dt = 0.2;           // s, requested (the task rounds to whole physics steps)
  int max_steps = 100;               // control steps before a timeout
  double start[3] = {0, 0, 0};       // x, y (m), yaw (rad) of the start pose
  WaveRanges waves;                  // the per-episode sea
  double pitch_scale = 0.785398;     // rad: observation pitch / pitch_scale, clipped to [-1, 1]
  // sensors: the GPS position error per axis is a first-order Gauss-Markov process (std m,
  // correlation time s); the compass adds white noise (std rad) to a per-episode bias drawn
  // uniformly in +-compass_bias (rad)
  double gps_noise = 0.0;
  double gps_correlation_time = 1.0;
  double compass_noise = 0.0;
  double compass_bias = 0.0;
  double max_tilt = 1.2;             // rad: beyond this the boat has capsized (diverged)
};

// reads and validates the parameters; throws superl::Error naming the scene, the numeric and
// the reason
AquaticParams read_aquatic_params(const Scene& scene);

class AquaticTask : public NavigationTask {
 public:
  explicit AquaticTask(std::shared_ptr<const Scene> scene);

  const TaskInfo& info() const override { return info_; }
  void restart() override;
  void reset(Rng& rng) override;
  void observe(float* obs) const override;
  StepResult step(const Action& action) override;

  const mjModel* model() const override { return model_; }
  mjData* data() const override { return data_.get(); }
  int steps() const override { return steps_; }
  double target_distance() const override;
  void target_position(double xy[2]) const override;
  long physics_steps() const override { return physics_steps_; }
  void save_state(Writer& w) const override;
  void load_state(Reader& r) override;

  // videos: the water's texture redrawn as a grid of the height field's cells (once), and the
  // `waves` height field refilled with the sea at the frame's wave time (every frame), under
  // the water geom where the renderer's data puts it
  void prepare_render_model(mjModel* render_model) const override;
  double render_clock() const override { return wave_time(); }
  void update_render_model(mjModel* render_model, const mjData* render_data, double clock,
                           std::vector<int>& changed_hfields) const override;
  int robot_body() const override { return boat_body_; }

  // the sea of the current episode and its clock (seconds since it began)
  const WaveField& waves() const { return waves_; }
  double wave_time() const;
  // the `waves` hfield and its geom
  int hfield_id() const { return hfield_id_; }
  int water_geom_id() const { return water_geom_; }
  // fills the `waves` hfield elevation (nrow*ncol floats) with the surface now, positioned
  // where the water geom was at the last kinematics pass; then mjr_uploadHField
  void fill_hfield(float* out) const;

  // pose of the boat from its free joint: yaw (rad, CCW from world x), pitch (rad, bow up),
  // tilt (rad, angle of its deck normal from vertical), centre height (m)
  double yaw() const;
  double pitch() const;
  double tilt() const;
  double height() const;
  const AquaticParams& params() const { return params_; }
  // replaces the sea's ranges for the following resets (tests: calm or roughest seas)
  void set_wave_ranges(const WaveRanges& ranges);
  // replaces the current sea, its clock restarting now (tests: a known surface)
  void set_sea(const WaveField& sea);
  // the rest draft of the hulls (m) and the number of buoyancy points
  double rest_draft() const { return rest_draft_; }
  int npoints() const { return npoints_; }
  // the thrust each motor delivers now (N; side 0 left, 1 right), lagging its command
  double thrust(int side) const { return thrust_now_[side]; }
  // the sensors' errors in the current observation: GPS position (m, world x y) and compass
  // heading (rad, its episode bias included)
  const double* gps_error() const { return gps_error_; }
  double compass_error() const { return compass_error_; }

 private:
  void place_at_start();
  void move_water_under_boat();
  // water, damping and thrust forces into the free joint's qfrc_applied, from the kinematics
  // of mj_step1
  void apply_forces(double thrust_left, double thrust_right);
  bool absurd_state() const;
  void boat_rotation(double mat[9]) const;
  // the sensors' errors for the next observation, from the episode's sensor stream: from their
  // stationary distributions (a fresh start) or one control period on from the last ones
  void draw_sensor_noise(bool stationary);

  std::shared_ptr<const Scene> scene_;
  const mjModel* model_;
  SimData data_;
  AquaticParams params_;
  TaskInfo info_;
  int substeps_ = 1;            // physics steps per control step

  // scene elements
  int boat_body_ = -1;
  int qpos_adr_ = -1;           // free joint: position (3) then quaternion (4)
  int dof_adr_ = -1;            // free joint: linear velocity (world, 3) then angular (body, 3)
  int thruster_site_[2] = {-1, -1};  // left, right
  int target_mocap_ = -1;
  int water_mocap_ = -1;
  int water_geom_ = -1;
  int hfield_id_ = -1;
  // the buoyancy/drag sample points at the bottom of the hulls, made once; structure of
  // arrays (npoints) so the per-step loops over them vectorize
  static constexpr int kMaxPoints = WavePoints::kMaxPoints;
  int npoints_ = 0;
  double point_local_[3][kMaxPoints];  // (3, npoints) position in the body frame
  double point_area_[kMaxPoints];      // waterplane area each stands for, m^2
  double point_depth_max_[kMaxPoints];  // depth at which its column is full (hull height), m
  double rest_draft_ = 0.0;
  double start_z_ = 0.0;        // body-origin height at rest on calm water
  double inv_rest_draft_ = 0.0;
  // per-point drag coefficients, body axes
  double point_drag_linear_[3] = {0, 0, 0};
  double point_drag_quadratic_[3] = {0, 0, 0};
  double thrust_blend_ = 1.0;   // per physics step: thrust += blend * (command - thrust)
  double gps_keep_ = 0.0;       // per control step: error = keep * error + fresh * N(0, 1)
  double gps_fresh_ = 0.0;

  // per physics step scratch: the points' world offsets from the body origin, the sea there,
  // and the force on each (world) with its moment about the body origin
  double point_offset_[3][kMaxPoints];  // (3, npoints)
  WavePoints wave_points_;
  double point_force_[3][kMaxPoints];   // (3, npoints)
  double point_moment_[3][kMaxPoints];  // (3, npoints)

  // episode state
  WaveField waves_;
  double wave_t0_ = 0.0;        // d->time when the sea began
  double thrust_now_[2] = {0, 0};  // N, each motor's delivered thrust (lags the command)
  Rng sensor_rng_;                 // the sensors' noise, seeded by each reset
  double gps_error_[2] = {0, 0};   // m, world x y
  double compass_bias_now_ = 0.0;  // rad, this episode's compass bias
  double compass_error_ = 0.0;     // rad, the bias plus this step's noise
  double target_[2] = {0, 0};
  double distance_prev_ = 0.0;
  int steps_ = 0;
  bool continue_next_ = false;  // the last episode ended in a success: keep the pose
  long physics_steps_ = 0;
};

}  // namespace superl
