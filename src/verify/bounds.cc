#include "verify/bounds.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace superl {

namespace {

// below this width a tanh interval is a point for the relaxation: the chord slope would be
// 0/0; the min-slope lines are valid for any width
constexpr double kTinyWidth = 1e-12;
// back-substitutions of at most this many rows run as matrix-vector products
constexpr int kGemvRows = 16;

double dtanh(double z) {
  const double t = std::tanh(z);
  return 1.0 - t * t;
}

// monotone activation of an interval
void activate_interval(Activation a, const Eigen::VectorXd& zlo, const Eigen::VectorXd& zhi,
                       Eigen::VectorXd& xlo, Eigen::VectorXd& xhi) {
  switch (a) {
    case Activation::kLinear:
      xlo = zlo;
      xhi = zhi;
      break;
    case Activation::kRelu:
      xlo = zlo.cwiseMax(0.0);
      xhi = zhi.cwiseMax(0.0);
      break;
    case Activation::kTanh:
      xlo = zlo.array().tanh().matrix();
      xhi = zhi.array().tanh().matrix();
      break;
    default: SUPERL_CHECK(false, "a VerifyNet holds linear, ReLU and tanh layers only");
  }
}

}  // namespace

const char* bound_method_name(BoundMethod m) {
  return m == BoundMethod::kInterval ? "interval" : "symbolic";
}

Bounder::Bounder(const VerifyNet& net, const Eigen::MatrixXd& objectives)
    : net_(net), objectives_(objectives) {
  SUPERL_CHECK(objectives.cols() == net.nout(), "objective matrix width is the network's nout");
  SUPERL_CHECK(objectives.rows() >= 1, "at least one objective");
  objectives_abs_ = objectives_.cwiseAbs();
  const int L = net.nlayers();
  if (net.acts[L - 1] == Activation::kLinear) {
    last_objectives_ = objectives_ * net.weight[L - 1];
    last_objectives_abs_ = last_objectives_.cwiseAbs();
    last_offsets_ = objectives_ * net.bias[L - 1];
  }
  xlo_.resize(L + 1);
  xhi_.resize(L + 1);
  zlo_.resize(L);
  zhi_.resize(L);
  lower_slope_.resize(L);
  lower_icpt_.resize(L);
  upper_slope_.resize(L);
  upper_icpt_.resize(L);
  for (int l = 0; l <= L; ++l) {
    xlo_[l].setZero(net.sizes[l]);
    xhi_[l].setZero(net.sizes[l]);
  }
  for (int l = 0; l < L; ++l) {
    const int n = net.sizes[l + 1];
    zlo_[l].setZero(n);
    zhi_[l].setZero(n);
    lower_slope_[l].setZero(n);
    lower_icpt_[l].setZero(n);
    upper_slope_[l].setZero(n);
    upper_icpt_[l].setZero(n);
  }
  const int width = net.max_width();
  const int max_rows = 2 * std::max(nobj(), width);
  a_.setZero(width, max_rows);
  a_next_.setZero(width, max_rows);
  a_pos_.setZero(width, max_rows);
  a_neg_.setZero(width, max_rows);
  d_.setZero(max_rows);
  objective_radius_.setZero(nobj());
  sym_lower_.setZero(max_rows);
  centre_.setZero(width);
  radius_.setZero(width);
  unstable_.assign(width, 0);
  grad_lo_.setZero(width, nobj());
  grad_hi_.setZero(width, nobj());
  grad_c_.setZero(width, nobj());
  grad_r_.setZero(width, nobj());
  hidden_offset_.assign(L, 0);
  for (int l = 0; l < L; ++l) {
    hidden_offset_[l] = nhidden_;
    if (l < L - 1) nhidden_ += net.sizes[l + 1];
  }
  coef_.setZero(width);
  coef_next_.setZero(width);
}

size_t Bounder::scratch_bytes() const {
  size_t n = 0;
  auto add = [&n](const Eigen::MatrixXd& m) { n += sizeof(double) * m.size(); };
  auto addv = [&n](const std::vector<Eigen::VectorXd>& v) {
    for (const auto& x : v) n += sizeof(double) * x.size();
  };
  add(objectives_); add(objectives_abs_); add(last_objectives_); add(last_objectives_abs_);
  add(a_); add(a_next_); add(a_pos_); add(a_neg_);
  add(grad_lo_); add(grad_hi_); add(grad_c_); add(grad_r_);
  n += sizeof(double) * (d_.size() + objective_radius_.size() + sym_lower_.size() + centre_.size() +
                         radius_.size() + last_offsets_.size());
  addv(xlo_); addv(xhi_); addv(zlo_); addv(zhi_);
  addv(lower_slope_); addv(lower_icpt_); addv(upper_slope_); addv(upper_icpt_);
  return n;
}

void Bounder::interval_layers() {
  const int L = net_.nlayers();
  for (int l = 0; l < L; ++l) {
    // z = W x + b over the box of x: centre W c + b, radius |W| r
    const int n = net_.sizes[l];
    centre_.head(n) = 0.5 * (xlo_[l] + xhi_[l]);
    radius_.head(n) = 0.5 * (xhi_[l] - xlo_[l]);
    zlo_[l] = net_.bias[l];
    zlo_[l].noalias() += net_.weight[l] * centre_.head(n);
    zhi_[l] = zlo_[l];
    Eigen::VectorXd& r = d_;  // scratch (sizes[l+1] <= max rows)
    r.head(net_.sizes[l + 1]).noalias() = net_.weight_abs[l] * radius_.head(n);
    zlo_[l] -= r.head(net_.sizes[l + 1]);
    zhi_[l] += r.head(net_.sizes[l + 1]);
    activate_interval(net_.acts[l], zlo_[l], zhi_[l], xlo_[l + 1], xhi_[l + 1]);
  }
}

void Bounder::interval_objectives(double* lower, double* upper) {
  const int L = net_.nlayers();
  const int k = nobj();
  Eigen::Map<Eigen::VectorXd> lo(lower, k), hi(upper, k);
  if (net_.acts[L - 1] == Activation::kLinear) {
    // g = (C W_L) x_{L-1} + C b_L over the box of the last hidden layer
    const int n = net_.sizes[L - 1];
    centre_.head(n) = 0.5 * (xlo_[L - 1] + xhi_[L - 1]);
    radius_.head(n) = 0.5 * (xhi_[L - 1] - xlo_[L - 1]);
    lo = last_offsets_;
    lo.noalias() += last_objectives_ * centre_.head(n);
    objective_radius_.noalias() = last_objectives_abs_ * radius_.head(n);
  } else {
    const int n = net_.nout();
    centre_.head(n) = 0.5 * (xlo_[L] + xhi_[L]);
    radius_.head(n) = 0.5 * (xhi_[L] - xlo_[L]);
    lo.noalias() = objectives_ * centre_.head(n);
    objective_radius_.noalias() = objectives_abs_ * radius_.head(n);
  }
  hi = lo + objective_radius_;
  lo -= objective_radius_;
}

void Bounder::relax(int l) {
  const Activation act = net_.acts[l];
  const int n = net_.sizes[l + 1];
  Eigen::VectorXd& ls = lower_slope_[l];
  Eigen::VectorXd& li = lower_icpt_[l];
  Eigen::VectorXd& us = upper_slope_[l];
  Eigen::VectorXd& ui = upper_icpt_[l];
  Eigen::VectorXd& xlo = xlo_[l + 1];
  Eigen::VectorXd& xhi = xhi_[l + 1];
  for (int j = 0; j < n; ++j) {
    const double lo = zlo_[l](j), hi = zhi_[l](j);
    if (act == Activation::kLinear) {
      ls(j) = us(j) = 1.0;
      li(j) = ui(j) = 0.0;
      xlo(j) = lo;
      xhi(j) = hi;
    } else if (act == Activation::kRelu) {
      xlo(j) = std::max(lo, 0.0);
      xhi(j) = std::max(hi, 0.0);
      if (hi <= 0.0) {
        ls(j) = li(j) = us(j) = ui(j) = 0.0;
      } else if (lo >= 0.0) {
        ls(j) = us(j) = 1.0;
        li(j) = ui(j) = 0.0;
      } else {
        // upper: the chord from (lo, 0) to (hi, hi); lower: z or 0, whichever is closer (CROWN)
        const double s = hi / (hi - lo);
        us(j) = s;
        ui(j) = -s * lo;
        ls(j) = hi > -lo ? 1.0 : 0.0;
        li(j) = 0.0;
      }
    } else {  // tanh
      const double tlo = std::tanh(lo), thi = std::tanh(hi);
      xlo(j) = tlo;
      xhi(j) = thi;
      const double dlo = 1.0 - tlo * tlo, dhi = 1.0 - thi * thi;
      const double smin = std::min(dlo, dhi);
      // the always-valid lines of slope smin through each end
      ls(j) = smin;
      li(j) = tlo - smin * lo;
      us(j) = smin;
      ui(j) = thi - smin * hi;
      if (hi - lo > kTinyWidth) {
        const double chord = (thi - tlo) / (hi - lo);
        if (hi <= 0.0 || lo >= 0.0) {
          const double mid = 0.5 * (lo + hi);
          const double tmid = std::tanh(mid), dmid = 1.0 - tmid * tmid;
          if (hi <= 0.0) {
            // convex: chord above, tangents below
            us(j) = chord;
            ui(j) = tlo - chord * lo;
            ls(j) = dmid;
            li(j) = tmid - dmid * mid;
          } else {
            // concave: chord below, tangents above
            ls(j) = chord;
            li(j) = tlo - chord * lo;
            us(j) = dmid;
            ui(j) = tmid - dmid * mid;
          }
        } else {
          // tanh - chord is zero at both ends and has a unimodal derivative: it keeps one sign
          // on [lo, hi] exactly when the chord leaves the end on the right side of tanh
          if (chord <= dlo) {
            ls(j) = chord;
            li(j) = tlo - chord * lo;
          }
          if (chord <= dhi) {
            us(j) = chord;
            ui(j) = thi - chord * hi;
          }
        }
      }
    }
  }
}

void Bounder::back_substitute(int k, int rows) {
  for (int l = k - 1; l >= 0; --l) {
    const int n = net_.sizes[l + 1], m = net_.sizes[l];
    auto a = a_.topLeftCorner(n, rows);  // column r: row r's coefficients over x_{l+1}
    auto d = d_.head(rows);
    if (net_.acts[l] != Activation::kLinear) {
      // x_{l+1} = act(z_l): a positive coefficient takes the lower line, a negative the upper
      auto pos = a_pos_.topLeftCorner(n, rows);
      auto neg = a_neg_.topLeftCorner(n, rows);
      pos = a.cwiseMax(0.0);
      neg = a.cwiseMin(0.0);
      d.noalias() += pos.transpose() * lower_icpt_[l];
      d.noalias() += neg.transpose() * upper_icpt_[l];
      a = lower_slope_[l].asDiagonal() * pos;
      a.noalias() += upper_slope_[l].asDiagonal() * neg;
    }
    // z_l = W_l x_l + b_l: coefficients over x_l are W_l^T a
    d.noalias() += a.transpose() * net_.bias[l];
    if (rows <= kGemvRows) {
      // a few rows: one matrix-vector product each (a GEMM would repack W_l every call)
      for (int r = 0; r < rows; ++r)
        a_next_.col(r).head(m).noalias() = net_.weight[l].transpose() * a.col(r);
    } else {
      a_next_.topLeftCorner(m, rows).noalias() = net_.weight[l].transpose() * a;
    }
    a_.swap(a_next_);
  }
}

void Bounder::concretise_lower(int rows, double* out) {
  // min over the box of a x + d = a c + d - |a| r
  const int n = net_.nin();
  centre_.head(n) = 0.5 * (xlo_[0] + xhi_[0]);
  radius_.head(n) = 0.5 * (xhi_[0] - xlo_[0]);
  auto a = a_.topLeftCorner(n, rows);
  auto a_abs = a_pos_.topLeftCorner(n, rows);
  a_abs = a.cwiseAbs();
  Eigen::Map<Eigen::VectorXd> o(out, rows);
  o = d_.head(rows);
  o.noalias() += a.transpose() * centre_.head(n);
  o.noalias() -= a_abs.transpose() * radius_.head(n);
}

bool Bounder::clip_phases(int l) {
  const int8_t* p = phases_ + hidden_offset_[l];
  for (int j = 0; j < net_.sizes[l + 1]; ++j) {
    if (p[j] > 0) {
      if (zhi_[l](j) < 0.0) return false;
      zlo_[l](j) = std::max(zlo_[l](j), 0.0);
    } else if (p[j] < 0) {
      if (zlo_[l](j) > 0.0) return false;
      zhi_[l](j) = std::min(zhi_[l](j), 0.0);
    }
  }
  return true;
}

void Bounder::branch_scores(int row, double* scores) {
  const int L = net_.nlayers();
  for (int q = 0; q < nhidden_; ++q) scores[q] = 0.0;
  // the row's coefficients over x_L, then back through the layers as back_substitute does for
  // its lower bound
  int n = net_.nout();
  coef_.head(n) = objectives_.row(row).transpose();
  for (int l = L - 1; l >= 0; --l) {
    n = net_.sizes[l + 1];
    const int m = net_.sizes[l];
    if (net_.acts[l] != Activation::kLinear) {
      if (l < L - 1 && net_.acts[l] == Activation::kRelu) {
        const int8_t* p = phases_ ? phases_ + hidden_offset_[l] : nullptr;
        for (int j = 0; j < n; ++j) {
          const double lo = zlo_[l](j), hi = zhi_[l](j), a = coef_(j);
          if ((p && p[j] != 0) || !(lo < 0.0 && hi > 0.0)) continue;
          scores[hidden_offset_[l] + j] =
              a < 0.0 ? -a * hi * (-lo) / (hi - lo) : 0.25 * a * std::min(hi, -lo);
        }
      }
      for (int j = 0; j < n; ++j)
        coef_(j) *= coef_(j) > 0.0 ? lower_slope_[l](j) : upper_slope_[l](j);
    }
    coef_next_.head(m).noalias() = net_.weight[l].transpose() * coef_.head(n);
    coef_.swap(coef_next_);
  }
}

void Bounder::lower_argmin(int row, double* x) const {
  for (int i = 0; i < net_.nin(); ++i) x[i] = a_(i, row) > 0.0 ? xlo_[0](i) : xhi_[0](i);
}

void Bounder::symbolic_bound(double* lower, double* upper) {
  const int L = net_.nlayers();
  infeasible_ = false;
  const bool nonlinear_out = net_.acts[L - 1] != Activation::kLinear;
  for (int l = 0; l < L; ++l) {
    const int nin = net_.sizes[l], n = net_.sizes[l + 1];
    const Activation act = net_.acts[l];
    // interval bounds from the (already intersected) previous layer
    centre_.head(nin) = 0.5 * (xlo_[l] + xhi_[l]);
    radius_.head(nin) = 0.5 * (xhi_[l] - xlo_[l]);
    zlo_[l] = net_.bias[l];
    zlo_[l].noalias() += net_.weight[l] * centre_.head(nin);
    zhi_[l] = zlo_[l];
    sym_lower_.head(n).noalias() = net_.weight_abs[l] * radius_.head(nin);
    zlo_[l] -= sym_lower_.head(n);
    zhi_[l] += sym_lower_.head(n);
    const bool constrained = phases_ && l < L - 1 && act == Activation::kRelu;
    if (constrained && !clip_phases(l)) {
      infeasible_ = true;
      return;
    }
    // the first layer's interval bounds are exact; the output layer's pre-activations are
    // needed only to relax a nonlinear output activation. A ReLU the interval bounds already
    // fix (always on or off) has an exact relaxation: only the unstable ones are refined
    if (l >= 1 && (l < L - 1 || nonlinear_out)) {
      int nu = 0;
      for (int j = 0; j < n; ++j)
        if (act != Activation::kRelu || (zlo_[l](j) < 0.0 && zhi_[l](j) > 0.0)) unstable_[nu++] = j;
      if (nu > 0) {
        for (int q = 0; q < nu; ++q) {
          const int j = unstable_[q];
          a_.col(q).head(nin) = net_.weight[l].row(j).transpose();
          a_.col(nu + q).head(nin) = -net_.weight[l].row(j).transpose();
          d_(q) = net_.bias[l](j);
          d_(nu + q) = -net_.bias[l](j);
        }
        back_substitute(l, 2 * nu);
        concretise_lower(2 * nu, sym_lower_.data());
        for (int q = 0; q < nu; ++q) {
          const int j = unstable_[q];
          double lo = std::max(zlo_[l](j), sym_lower_(q));
          double hi = std::min(zhi_[l](j), -sym_lower_(nu + q));
          // two sound bounds of the same value cannot cross except by rounding
          if (lo > hi) lo = hi = 0.5 * (lo + hi);
          zlo_[l](j) = lo;
          zhi_[l](j) = hi;
        }
      }
      if (constrained && !clip_phases(l)) {
        infeasible_ = true;
        return;
      }
    }
    relax(l);  // the lines, and the post-activation bounds x_{l+1}
  }
  // the interval objective bounds from the intersected layers, then the back-substituted ones
  interval_objectives(lower, upper);
  const int k = nobj();
  a_.topLeftCorner(net_.nout(), k) = objectives_.transpose();
  a_.block(0, k, net_.nout(), k) = -objectives_.transpose();
  d_.head(2 * k).setZero();
  back_substitute(L, 2 * k);
  concretise_lower(2 * k, sym_lower_.data());
  for (int i = 0; i < k; ++i) {
    lower[i] = std::max(lower[i], sym_lower_(i));
    upper[i] = std::min(upper[i], -sym_lower_(k + i));
    if (lower[i] > upper[i]) lower[i] = upper[i] = 0.5 * (lower[i] + upper[i]);
  }
}

void Bounder::bound(BoundMethod method, const double* lo, const double* hi, double* lower,
                    double* upper) {
  const int n = net_.nin();
  xlo_[0] = Eigen::Map<const Eigen::VectorXd>(lo, n);
  xhi_[0] = Eigen::Map<const Eigen::VectorXd>(hi, n);
  if (method == BoundMethod::kInterval) {
    interval_layers();
    interval_objectives(lower, upper);
  } else {
    symbolic_bound(lower, upper);
  }
}

void Bounder::influence(const int* rows, int nrows, double* out) {
  for (int i = 0; i < net_.nin(); ++i) out[i] = 0.0;
  smear(rows, nrows, out);
}

void Bounder::smear(const int* rows, int nrows, double* out) {
  const int L = net_.nlayers();
  const int n_in = net_.nin();
  // gradient intervals [glo, ghi] of each objective row (one column each), over x_L first:
  // exactly the row itself
  int n = net_.nout();
  for (int q = 0; q < nrows; ++q) grad_lo_.col(q).head(n) = objectives_.row(rows[q]).transpose();
  grad_hi_.topLeftCorner(n, nrows) = grad_lo_.topLeftCorner(n, nrows);
  for (int l = L - 1; l >= 0; --l) {
    n = net_.sizes[l + 1];
    const int m = net_.sizes[l];
    if (net_.acts[l] != Activation::kLinear) {
      // the derivative of the activation lies in [dl, dh] >= 0 over z in [zlo, zhi]
      for (int j = 0; j < n; ++j) {
        const double lo = zlo_[l](j), hi = zhi_[l](j);
        double dl, dh;
        if (net_.acts[l] == Activation::kRelu) {
          dl = lo >= 0.0 ? 1.0 : 0.0;
          dh = hi > 0.0 ? 1.0 : 0.0;
        } else {
          // tanh' is largest at the point of [lo, hi] nearest 0, smallest at an end
          const double tlo = xlo_[l + 1](j), thi = xhi_[l + 1](j);
          dl = std::min(1.0 - tlo * tlo, 1.0 - thi * thi);
          dh = dtanh(std::min(std::max(0.0, lo), hi));
        }
        for (int q = 0; q < nrows; ++q) {
          const double a = grad_lo_(j, q), b = grad_hi_(j, q);
          grad_lo_(j, q) = std::min(a * dl, a * dh);
          grad_hi_(j, q) = std::max(b * dl, b * dh);
        }
      }
    }
    // d g / d x_l = W_l^T (d g / d z_l), in interval arithmetic: centre W^T c, radius |W|^T r
    for (int q = 0; q < nrows; ++q) {
      grad_c_.col(q).head(n) = 0.5 * (grad_lo_.col(q).head(n) + grad_hi_.col(q).head(n));
      grad_r_.col(q).head(n) = 0.5 * (grad_hi_.col(q).head(n) - grad_lo_.col(q).head(n));
      grad_lo_.col(q).head(m).noalias() = net_.weight[l].transpose() * grad_c_.col(q).head(n);
      grad_hi_.col(q).head(m) = grad_lo_.col(q).head(m);
      grad_c_.col(q).head(m).noalias() = net_.weight_abs[l].transpose() * grad_r_.col(q).head(n);
      grad_lo_.col(q).head(m) -= grad_c_.col(q).head(m);
      grad_hi_.col(q).head(m) += grad_c_.col(q).head(m);
    }
  }
  for (int q = 0; q < nrows; ++q)
    for (int i = 0; i < n_in; ++i)
      out[i] += std::max(std::abs(grad_lo_(i, q)), std::abs(grad_hi_(i, q))) *
                (xhi_[0](i) - xlo_[0](i));
}

void interval_bounds_reference(const VerifyNet& net, const Eigen::MatrixXd& objectives,
                               const double* lo, const double* hi,
                               std::vector<std::vector<double>>& xlo,
                               std::vector<std::vector<double>>& xhi, double* lower,
                               double* upper) {
  const int L = net.nlayers();
  xlo.assign(L + 1, {});
  xhi.assign(L + 1, {});
  xlo[0].assign(lo, lo + net.nin());
  xhi[0].assign(hi, hi + net.nin());
  // sum_i w_i [l_i, u_i] term by term: a positive weight takes l for the lower end
  auto linear = [](const Eigen::MatrixXd& w, const double* b, const std::vector<double>& l,
                   const std::vector<double>& u, std::vector<double>& out_l,
                   std::vector<double>& out_u) {
    out_l.assign(w.rows(), 0.0);
    out_u.assign(w.rows(), 0.0);
    for (int j = 0; j < w.rows(); ++j) {
      double s_lo = b ? b[j] : 0.0, s_hi = s_lo;
      for (int i = 0; i < w.cols(); ++i) {
        const double wi = w(j, i);
        if (wi >= 0.0) {
          s_lo += wi * l[i];
          s_hi += wi * u[i];
        } else {
          s_lo += wi * u[i];
          s_hi += wi * l[i];
        }
      }
      out_l[j] = s_lo;
      out_u[j] = s_hi;
    }
  };
  for (int l = 0; l < L; ++l) {
    std::vector<double> zl, zu;
    linear(net.weight[l], net.bias[l].data(), xlo[l], xhi[l], zl, zu);
    for (size_t j = 0; j < zl.size(); ++j) {
      switch (net.acts[l]) {
        case Activation::kLinear: break;
        case Activation::kRelu:
          zl[j] = zl[j] > 0.0 ? zl[j] : 0.0;
          zu[j] = zu[j] > 0.0 ? zu[j] : 0.0;
          break;
        case Activation::kTanh:
          zl[j] = std::tanh(zl[j]);
          zu[j] = std::tanh(zu[j]);
          break;
        default: SUPERL_CHECK(false, "a VerifyNet holds linear, ReLU and tanh layers only");
      }
    }
    xlo[l + 1] = zl;
    xhi[l + 1] = zu;
  }
  std::vector<double> gl, gu;
  if (net.acts[L - 1] == Activation::kLinear) {
    // (C W_L) by loops, then the same term-by-term sum over the last hidden layer
    const Eigen::MatrixXd& w = net.weight[L - 1];
    Eigen::MatrixXd cw(objectives.rows(), w.cols());
    std::vector<double> cb(objectives.rows(), 0.0);
    for (int k = 0; k < objectives.rows(); ++k) {
      for (int i = 0; i < w.cols(); ++i) {
        double s = 0.0;
        for (int o = 0; o < w.rows(); ++o) s += objectives(k, o) * w(o, i);
        cw(k, i) = s;
      }
      for (int o = 0; o < w.rows(); ++o) cb[k] += objectives(k, o) * net.bias[L - 1](o);
    }
    linear(cw, cb.data(), xlo[L - 1], xhi[L - 1], gl, gu);
  } else {
    linear(objectives, nullptr, xlo[L], xhi[L], gl, gu);
  }
  for (size_t k = 0; k < gl.size(); ++k) {
    lower[k] = gl[k];
    upper[k] = gu[k];
  }
}

}  // namespace superl
