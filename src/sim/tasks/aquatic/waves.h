// a seeded, time-varying wave field: a sum of K directional sinusoids (linear deep-water waves)
//
//   eta(x, y, t) = s(t) sum_k a_k cos(theta_k),
//   theta_k = kappa_k (d_k . (x, y)) - omega_k t + phi_k
//
// with amplitude a_k, wavenumber kappa_k = 2 pi / wavelength_k, unit direction d_k, frequency
// omega_k = speed_k * sqrt(g kappa_k) (the deep-water dispersion relation, scaled) and phase
// phi_k. s(t) is a smoothstep ramp from 0 to 1 over `ramp` seconds so that a new sea builds up
// instead of appearing at once; a sea that replaces another one mid-run (crossfade) fades the
// old components out with 1 - s(t) while the new ones fade in. The water's orbital velocity at
// the surface is, per component, a_k omega_k (d_k cos theta_k, sin theta_k): horizontal along
// the travel direction under a crest, vertical equal to d eta / dt. Everything is plain
// arithmetic on a few numbers: a WaveField is a value, cheap to copy, with no global state.
#pragma once
#include <mujoco/mujoco.h>

#include "core/rng.h"

namespace superl {

class Writer;
class Reader;

struct WaveComponent {
  double amplitude = 0.0;   // a_k, m
  double wavenumber = 0.0;  // kappa_k = 2 pi / wavelength, rad/m
  double dir_x = 1.0;       // d_k, unit travel direction
  double dir_y = 0.0;
  double omega = 0.0;       // rad/s
  double phase = 0.0;       // phi_k, rad
  int fade = 0;             // +1 fades in with s(t), -1 fades out with 1 - s(t), 0 steady
};

// the ranges a sea is drawn from (each component independently)
struct WaveRanges {
  int ncomponents = 3;
  double amplitude_min = 0.01, amplitude_max = 0.05;    // m
  double wavelength_min = 2.0, wavelength_max = 6.0;    // m
  double spread = 0.6;  // rad: component direction = mean direction + spread * U(-1, 1)
  double speed_min = 0.8, speed_max = 1.2;  // factor on the deep-water omega = sqrt(g kappa)
  double ramp = 1.0;    // s: build-up time at the start of an episode (0: none)
  // surface current: speed uniform in [min, max] (m/s), direction uniform in [0, 2pi)
  double current_min = 0.0, current_max = 0.0;
};

// the surface at one point: height, slope, and the water's velocity there
struct WaveSample {
  double height = 0.0;       // eta, m
  double slope[2] = {0, 0};  // (d eta/dx, d eta/dy)
  double velocity[3] = {0, 0, 0};  // velocity of the surface water (orbital + current), m/s
};

// many points at once, structure of arrays so that the loop over points vectorizes (the physics
// samples every hull point each step); fill x, y and n, read the rest
struct WavePoints {
  static constexpr int kMaxPoints = 32;
  int n = 0;
  double x[kMaxPoints], y[kMaxPoints];              // where, m
  double height[kMaxPoints];                        // eta, m
  double slope_x[kMaxPoints], slope_y[kMaxPoints];  // d eta/dx, d eta/dy
  double velocity_x[kMaxPoints], velocity_y[kMaxPoints], velocity_z[kMaxPoints];  // m/s
  // (orbital velocity plus the current)
};

class WaveField {
 public:
  static constexpr int kMaxComponents = 16;  // a crossfade holds two seas of up to 8
  static constexpr double kGravity = 9.81;

  // a calm sea
  WaveField() = default;

  // draws a new sea from `rng` that builds up from calm, still water at t = 0: the mean
  // direction, then per component amplitude, wavelength, direction, speed and phase, then the
  // current's speed and direction, in that order (the order is part of the episode
  // definition); ranges.ncomponents <= 8
  void randomize(const WaveRanges& ranges, Rng& rng);
  // the same draw, but the current sea, as it is at its time `t_now`, fades out while the new
  // one builds up, so the surface stays continuous; time restarts at 0 for the pair. Components
  // still fading out at t_now are dropped (a handover inside a ramp is not continuous).
  void crossfade(const WaveRanges& ranges, Rng& rng, double t_now);
  // sets the components explicitly (tests), with no current; n <= kMaxComponents
  void set(const WaveComponent* components, int n, double ramp);
  // sets a steady current (m/s, world x and y), keeping the waves (tests)
  void set_current(double x, double y);
  void set_calm() {
    ncomponents_ = 0;
    current_[0] = current_[1] = current_old_[0] = current_old_[1] = 0.0;
  }
  // once the ramp is over: drops faded-out components, makes faded-in ones steady
  void settle(double t);

  // height, slope and orbital velocity of points.n points at time t (seconds since the sea began)
  void sample(WavePoints& points, double t) const;
  // the same for one point
  WaveSample sample(double x, double y, double t) const;
  double height(double x, double y, double t) const { return sample(x, y, t).height; }
  // unit surface normal (-eta_x, -eta_y, 1) / |.|
  void normal(double x, double y, double t, double n[3]) const;

  int ncomponents() const { return ncomponents_; }
  const WaveComponent& component(int k) const { return components_[k]; }
  double ramp() const { return ramp_; }
  // sum of amplitudes: no height exceeds it
  double max_height() const;
  // the current at time t (m/s, world x and y)
  void current(double t, double out[2]) const;

  // every component, the ramp and the currents, bit for bit (checkpoints)
  void save(Writer& w) const;
  void load(Reader& r);

 private:
  // smoothstep build-up factor and its time derivative
  void ramp_factor(double t, double* s, double* ds) const;

  WaveComponent components_[kMaxComponents];
  int ncomponents_ = 0;
  double ramp_ = 0.0;
  double current_[2] = {0, 0};      // the current building up with s(t) (steady once built)
  double current_old_[2] = {0, 0};  // the one fading out with 1 - s(t)
};

// fills the elevation of height field `hfield_id` of `m` (out: nrow*ncol floats, row-major,
// row r at y = origin_y + (2r/(nrow-1) - 1) * size_y, column c at x likewise) with the wave
// surface at time t, for a hfield geom whose frame is at world position `origin` (axis-aligned):
// MuJoCo draws node z = origin_z + data * size_z, so data = (eta - origin_z) / size_z, clipped
// to [0, 1]. Usually out = hfield_data + hfield_adr[id] of a renderer's own model copy, then
// mjr_uploadHField.
void fill_wave_hfield(const WaveField& waves, double t, const mjModel* m, int hfield_id,
                      const double origin[3], float* out);

}  // namespace superl
