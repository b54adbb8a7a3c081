#include "sim/tasks/aquatic/waves.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/serial.h"

namespace superl {

namespace {

constexpr double kTwoPi = 6.283185307179586;

// round to the nearest integer for |v| < 2^51: adding 1.5 * 2^52 pushes the fraction out of the
// mantissa. Unlike std::nearbyint / std::floor this vectorizes under default (trapping) math.
inline double round_nearest(double v) {
  constexpr double kMagic = 6755399441055744.0;  // 1.5 * 2^52
  return (v + kMagic) - kMagic;
}

// sin and cos of x together, for the physics inner loop (a few points times a few components
// every 10 ms): Cody-Waite reduction to r in [-pi/4, pi/4] around the nearest multiple n of
// pi/2, Taylor polynomials to r^11 / r^12 (truncation error < 1e-11), then the quadrant n mod 4
// by selects, not table lookups or branches, so that a loop over points vectorizes. Pure
// arithmetic: the same binary gives the same bits everywhere. Error < 1e-11 measured for
// |x| < 2e4; phases stay small because each sea's clock restarts at 0.
inline void fast_sincos(double x, double* sin_out, double* cos_out) {
  const double n = round_nearest(x * 0.6366197723675814);  // x * 2/pi
  // pi/2 split in two so that n * pi/2 is subtracted with ~2x double precision
  const double r = (x - n * 1.5707963267948966) - n * 6.123233995736766e-17;
  const double r2 = r * r;
  const double sin_r =
      r + r * r2 *
              (-1.0 / 6 +
               r2 * (1.0 / 120 +
                     r2 * (-1.0 / 5040 + r2 * (1.0 / 362880 + r2 * (-1.0 / 39916800)))));
  const double cos_r =
      1.0 + r2 * (-0.5 + r2 * (1.0 / 24 +
                               r2 * (-1.0 / 720 +
                                     r2 * (1.0 / 40320 +
                                           r2 * (-1.0 / 3628800 + r2 * (1.0 / 479001600))))));
  // quadrant q = n mod 4 (exact: floor(n/4) = round(n/4 - 3/8) for integer n):
  // (sin, cos) = (s, c), (c, -s), (-s, -c), (-c, s) for q = 0, 1, 2, 3
  const double q = n - 4.0 * round_nearest(n * 0.25 - 0.375);
  const bool odd = q == 1.0 || q == 3.0;
  const double s = odd ? cos_r : sin_r;
  const double c = odd ? sin_r : cos_r;
  *sin_out = q >= 2.0 ? -s : s;
  *cos_out = (q == 1.0 || q == 2.0) ? -c : c;
}

// appends ranges.ncomponents components drawn from `rng`, each with fade `fade`
int draw_components(const WaveRanges& ranges, Rng& rng, int fade, WaveComponent* out) {
  SUPERL_CHECK(ranges.ncomponents >= 0 && ranges.ncomponents <= WaveField::kMaxComponents / 2,
               "wave component count out of range");
  SUPERL_CHECK(ranges.wavelength_min > 0.0, "wavelengths must be positive");
  // the sea has a mean travel direction; components fan out around it
  const double mean_direction = rng.uniform(0.0, kTwoPi);
  for (int k = 0; k < ranges.ncomponents; ++k) {
    WaveComponent& w = out[k];
    w.amplitude = rng.uniform(ranges.amplitude_min, ranges.amplitude_max);
    const double wavelength = rng.uniform(ranges.wavelength_min, ranges.wavelength_max);
    const double direction = mean_direction + ranges.spread * rng.uniform(-1.0, 1.0);
    const double speed = rng.uniform(ranges.speed_min, ranges.speed_max);
    w.phase = rng.uniform(0.0, kTwoPi);
    w.wavenumber = kTwoPi / wavelength;
    w.dir_x = std::cos(direction);
    w.dir_y = std::sin(direction);
    // deep water: omega^2 = g kappa; `speed` scales the phase speed omega / kappa
    w.omega = speed * std::sqrt(WaveField::kGravity * w.wavenumber);
    w.fade = fade;
  }
  return ranges.ncomponents;
}

// draws the current (speed, then direction) into out[2]
void draw_current(const WaveRanges& ranges, Rng& rng, double out[2]) {
  const double speed = rng.uniform(ranges.current_min, ranges.current_max);
  const double direction = rng.uniform(0.0, kTwoPi);
  out[0] = speed * std::cos(direction);
  out[1] = speed * std::sin(direction);
}

}  // namespace

void WaveField::randomize(const WaveRanges& ranges, Rng& rng) {
  ramp_ = ranges.ramp;
  // from calm water: with no ramp the sea is there at once
  ncomponents_ = draw_components(ranges, rng, ramp_ > 0.0 ? +1 : 0, components_);
  // from still water: the current builds up with the waves
  current_old_[0] = current_old_[1] = 0.0;
  draw_current(ranges, rng, current_);
}

void WaveField::crossfade(const WaveRanges& ranges, Rng& rng, double t_now) {
  double s, ds;
  ramp_factor(t_now, &s, &ds);
  // keep the present sea as it is at t_now, re-phased so that its time restarts at 0
  int kept = 0;
  for (int k = 0; k < ncomponents_; ++k) {
    WaveComponent w = components_[k];
    if (w.fade < 0) continue;
    if (w.fade > 0) w.amplitude *= s;
    w.phase -= w.omega * t_now;
    w.phase -= kTwoPi * std::floor(w.phase / kTwoPi);
    w.fade = -1;
    if (w.amplitude != 0.0) components_[kept++] = w;
  }
  // the present current fades out from where it is at t_now
  current(t_now, current_old_);
  ramp_ = ranges.ramp;
  if (ramp_ <= 0.0) kept = 0;  // no ramp: the old sea is gone at once
  ncomponents_ = kept + draw_components(ranges, rng, ramp_ > 0.0 ? +1 : 0, components_ + kept);
  draw_current(ranges, rng, current_);
  if (ramp_ <= 0.0) current_old_[0] = current_old_[1] = 0.0;
}

void WaveField::settle(double t) {
  if (ramp_ > 0.0 && t < ramp_) return;
  current_old_[0] = current_old_[1] = 0.0;
  int kept = 0;
  for (int k = 0; k < ncomponents_; ++k) {
    WaveComponent w = components_[k];
    if (w.fade < 0) continue;
    w.fade = 0;
    components_[kept++] = w;
  }
  ncomponents_ = kept;
}

void WaveField::save(Writer& w) const {
  w.i32(ncomponents_);
  for (int k = 0; k < ncomponents_; ++k) {
    const WaveComponent& c = components_[k];
    const double v[6] = {c.amplitude, c.wavenumber, c.dir_x, c.dir_y, c.omega, c.phase};
    w.doubles(v, 6);
    w.i32(c.fade);
  }
  w.f64(ramp_);
  w.doubles(current_, 2);
  w.doubles(current_old_, 2);
}

void WaveField::load(Reader& r) {
  const int n = r.i32("wave component count");
  if (n < 0 || n > kMaxComponents)
    r.fail("sea of " + std::to_string(n) + " wave components (at most " +
           std::to_string(kMaxComponents) + ")");
  WaveField sea;
  for (int k = 0; k < n; ++k) {
    double v[6];
    r.doubles(v, 6, "wave component");
    WaveComponent& c = sea.components_[k];
    c.amplitude = v[0], c.wavenumber = v[1], c.dir_x = v[2], c.dir_y = v[3], c.omega = v[4],
    c.phase = v[5];
    c.fade = r.i32("wave fade");
    for (double x : v)
      if (!std::isfinite(x)) r.fail("wave component " + std::to_string(k) + " is not finite");
    if (c.fade < -1 || c.fade > 1) r.fail("wave fade is not -1, 0 or 1");
  }
  sea.ncomponents_ = n;
  sea.ramp_ = r.f64("wave ramp");
  r.doubles(sea.current_, 2, "current");
  r.doubles(sea.current_old_, 2, "fading current");
  *this = sea;
}

void WaveField::set(const WaveComponent* components, int n, double ramp) {
  SUPERL_CHECK(n >= 0 && n <= kMaxComponents, "wave component count out of range");
  for (int k = 0; k < n; ++k) {
    SUPERL_CHECK(components[k].fade >= -1 && components[k].fade <= 1, "wave fade is -1, 0 or 1");
    components_[k] = components[k];
  }
  ncomponents_ = n;
  ramp_ = ramp;
  current_[0] = current_[1] = current_old_[0] = current_old_[1] = 0.0;
}

void WaveField::set_current(double x, double y) {
  current_[0] = x;
  current_[1] = y;
  current_old_[0] = current_old_[1] = 0.0;
}

void WaveField::current(double t, double out[2]) const {
  double s, ds;
  ramp_factor(t, &s, &ds);
  // a steady current (ramp over) has s = 1
  out[0] = (1.0 - s) * current_old_[0] + s * current_[0];
  out[1] = (1.0 - s) * current_old_[1] + s * current_[1];
}

void WaveField::ramp_factor(double t, double* s, double* ds) const {
  if (ramp_ <= 0.0 || t >= ramp_) {
    *s = 1.0;
    *ds = 0.0;
    return;
  }
  if (t <= 0.0) {
    *s = 0.0;
    *ds = 0.0;
    return;
  }
  // smoothstep s = 3u^2 - 2u^3, u = t / ramp
  const double u = t / ramp_;
  *s = u * u * (3.0 - 2.0 * u);
  *ds = 6.0 * u * (1.0 - u) / ramp_;
}

void WaveField::sample(WavePoints& points, double t) const {
  SUPERL_CHECK(points.n >= 0 && points.n <= WavePoints::kMaxPoints, "too many wave points");
  double s, ds;
  ramp_factor(t, &s, &ds);
  const double factor[3] = {1.0 - s, 1.0, s};  // by fade + 1
  const double dfactor[3] = {-ds, 0.0, ds};    // its time derivative
  const int n = points.n;
  double* height = points.height;
  double* slope_x = points.slope_x;
  double* slope_y = points.slope_y;
  double* velocity_x = points.velocity_x;
  double* velocity_y = points.velocity_y;
  double* velocity_z = points.velocity_z;
  const double* x = points.x;
  const double* y = points.y;
  // the current, the same everywhere: c(t) = (1 - s) c_old + s c_new
  const double current_x = factor[0] * current_old_[0] + s * current_[0];
  const double current_y = factor[0] * current_old_[1] + s * current_[1];
  for (int i = 0; i < n; ++i) {
    height[i] = slope_x[i] = slope_y[i] = 0.0;
    velocity_x[i] = current_x;
    velocity_y[i] = current_y;
    velocity_z[i] = 0.0;
  }
  for (int k = 0; k < ncomponents_; ++k) {
    const WaveComponent& w = components_[k];
    // eta_k = f a cos(theta), theta = kappa d.(x, y) - omega t + phi:
    //   d/dx = -f a kappa d_x sin, d/dt = f a omega sin + f' a cos,
    //   orbital velocity at the surface f a omega (d cos, sin)
    const double a = factor[w.fade + 1] * w.amplitude;
    const double kx = w.wavenumber * w.dir_x, ky = w.wavenumber * w.dir_y;
    const double phase = w.phase - w.omega * t;
    const double c_slope_x = -a * kx, c_slope_y = -a * ky;
    const double a_omega = a * w.omega;
    const double c_velocity_x = a_omega * w.dir_x, c_velocity_y = a_omega * w.dir_y;
    const double c_ramp = dfactor[w.fade + 1] * w.amplitude;
    for (int i = 0; i < n; ++i) {
      double sn, cs;
      fast_sincos(kx * x[i] + ky * y[i] + phase, &sn, &cs);
      height[i] += a * cs;
      slope_x[i] += c_slope_x * sn;
      slope_y[i] += c_slope_y * sn;
      velocity_x[i] += c_velocity_x * cs;
      velocity_y[i] += c_velocity_y * cs;
      velocity_z[i] += a_omega * sn + c_ramp * cs;
    }
  }
}

WaveSample WaveField::sample(double x, double y, double t) const {
  WavePoints one;
  one.n = 1;
  one.x[0] = x;
  one.y[0] = y;
  sample(one, t);
  WaveSample out;
  out.height = one.height[0];
  out.slope[0] = one.slope_x[0];
  out.slope[1] = one.slope_y[0];
  out.velocity[0] = one.velocity_x[0];
  out.velocity[1] = one.velocity_y[0];
  out.velocity[2] = one.velocity_z[0];
  return out;
}

void WaveField::normal(double x, double y, double t, double n[3]) const {
  const WaveSample p = sample(x, y, t);
  const double inv = 1.0 / std::sqrt(1.0 + p.slope[0] * p.slope[0] + p.slope[1] * p.slope[1]);
  n[0] = -p.slope[0] * inv;
  n[1] = -p.slope[1] * inv;
  n[2] = inv;
}

double WaveField::max_height() const {
  double sum = 0.0;
  for (int k = 0; k < ncomponents_; ++k) sum += std::fabs(components_[k].amplitude);
  return sum;
}

void fill_wave_hfield(const WaveField& waves, double t, const mjModel* m, int hfield_id,
                      const double origin[3], float* out) {
  SUPERL_CHECK(hfield_id >= 0 && hfield_id < m->nhfield, "hfield id out of range");
  const int nrow = m->hfield_nrow[hfield_id];
  const int ncol = m->hfield_ncol[hfield_id];
  const mjtNum* size = m->hfield_size + 4 * hfield_id;  // (x, y, z_top, z_bottom)
  SUPERL_CHECK(nrow >= 2 && ncol >= 2 && size[2] > 0, "degenerate hfield");
  const double inv_z = 1.0 / size[2];
  WavePoints chunk;
  for (int r = 0; r < nrow; ++r) {
    const double y = origin[1] + (2.0 * r / (nrow - 1) - 1.0) * size[1];
    float* row = out + static_cast<long>(r) * ncol;
    for (int c0 = 0; c0 < ncol; c0 += WavePoints::kMaxPoints) {
      chunk.n = std::min(WavePoints::kMaxPoints, ncol - c0);
      for (int i = 0; i < chunk.n; ++i) {
        chunk.x[i] = origin[0] + (2.0 * (c0 + i) / (ncol - 1) - 1.0) * size[0];
        chunk.y[i] = y;
      }
      waves.sample(chunk, t);
      for (int i = 0; i < chunk.n; ++i) {
        const double z = (chunk.height[i] - origin[2]) * inv_z;
        row[c0 + i] = static_cast<float>(z < 0.0 ? 0.0 : (z > 1.0 ? 1.0 : z));
      }
    }
  }
}

}  // namespace superl
