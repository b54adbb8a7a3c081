// bounds of linear objectives of a network's outputs over an input box.
//
// an objective is g_k(x) = C_k . f(x), a row of C (nobj, nout): a difference Q_a - Q_f of two
// actions, or a linear inequality over the continuous outputs. Bounding g_k directly is far
// tighter than bounding each output and subtracting the intervals: the shared terms cancel.
//
// two methods, both sound for the network in exact arithmetic (verify/network.h):
//   interval   interval arithmetic layer by layer (centre/radius form: c' = W c + b,
//              r' = |W| r; ReLU and tanh are monotone). When the last layer is linear the
//              objective is bounded as the linear function (C W_L) x_{L-1} + C b_L of the
//              last hidden layer, so Q_a - Q_f never pays for the shared hidden terms twice.
//   symbolic   CROWN-style linear relaxation (Zhang et al. 2018; DeepPoly's back-substitution):
//              every nonlinear neuron gets a lower and an upper line valid on its pre-activation
//              interval; the bounds of each layer's pre-activations and of the objectives are
//              linear functions back-substituted to the input box, and concretised there. Each
//              layer's bounds are intersected with the interval ones computed from the
//              (already intersected) previous layer, and the objective bounds with the interval
//              objective bounds, so symbolic is never looser than interval.
// relaxations, for a neuron with pre-activation z in [l, u]:
//   relu   u <= 0: 0;  l >= 0: z;  else upper u (z - l) / (u - l), lower z if u > -l else 0
//   tanh   u <= 0 (convex): upper the chord, lower the tangent at (l + u) / 2
//          l >= 0 (concave): lower the chord, upper the tangent at (l + u) / 2
//          l < 0 < u: the chord where it stays on the right side (its slope at most tanh' at
//          the end it passes), else the line of slope s = min(tanh'(l), tanh'(u)) through that
//          end: tanh(z) - s z is non-decreasing on [l, u], so the line through (l, tanh l) is
//          below and the one through (u, tanh u) above
// smart split: ReluVal's smear, the influence of input i on the undecided objectives summed
// over them: (interval bound of |d g / d x_i| over the box) * width_i, the gradient interval
// propagated backwards through the layers' derivative intervals (an unstable ReLU's is [0, 1]).
// It uses the layer bounds of the method that bounded the box, so symbolic bounds sharpen it.
// (The back-substituted input coefficients |a_i| * width_i were tried first: they miss the
// slack of unstable neurons, and an input whose every neuron straddles zero got no influence
// and was never split.)
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "verify/network.h"

namespace superl {

enum class BoundMethod { kInterval = 0, kSymbolic = 1 };
const char* bound_method_name(BoundMethod m);

// one thread's bound computations for one network and one objective matrix; all scratch is
// made once in the constructor (a bound call allocates only inside Eigen's small products)
class Bounder {
 public:
  // objectives: (nobj, nout)
  Bounder(const VerifyNet& net, const Eigen::MatrixXd& objectives);

  int nobj() const { return static_cast<int>(objectives_.rows()); }
  // bounds of every objective over the box [lo, hi] (nin each): lower, upper (nobj)
  void bound(BoundMethod method, const double* lo, const double* hi, double* lower,
             double* upper);
  // after bound(): the smear (nin) of each input on the objectives `rows` (nrows), from the
  // layer bounds of the last bound() call; zero-width inputs get 0
  void influence(const int* rows, int nrows, double* out);

  // ReLU phase constraints for the symbolic method (the branch-and-bound's domains,
  // verify/bab.h): phases[hidden_offset(l) + j] is +1 when neuron j of hidden layer l is
  // constrained active (z >= 0), -1 inactive (z <= 0), 0 free; nullptr: none. The pointer is
  // kept: the array must outlive the bound() calls. Each constrained pre-activation interval is
  // clipped to its side before the neuron is relaxed, which is sound on the domain (the box
  // intersected with the constraints): the bounds stay valid there, and only the domain matters.
  void set_phases(const int8_t* phases) { phases_ = phases; }
  // after a symbolic bound() with phases: a constrained neuron's interval lies wholly on its
  // other side, so the domain holds no point (the objective bounds are then meaningless)
  bool infeasible() const { return infeasible_; }
  // neurons of the hidden layers (every layer but the last), and where layer l starts
  int nhidden() const { return nhidden_; }
  int hidden_offset(int l) const { return hidden_offset_[l]; }
  // after a symbolic bound(): the branching score of every hidden neuron (nhidden) for raising
  // the lower bound of objective `row`: BaBSR's intercept score (Bunel et al. 2020), the
  // row's back-substituted coefficient a_j on the neuron's output times the intercept of its
  // upper line when a_j < 0 (the bound loses -a_j * u (-l) / (u - l) there), else, for the
  // lower line's slack, |a_j| min(u, -l) / 4 (a smaller weight, so intercepts go first);
  // 0 for a stable or constrained neuron
  void branch_scores(int row, double* scores);
  // after a symbolic bound(): the corner of the box where the back-substituted linear lower
  // bound of objective `row` is smallest (nin): where the row is most likely small
  void lower_argmin(int row, double* x) const;

  // after bound(): the pre-activation bounds of layer l (sizes[l+1]) and the post-activation
  // bounds of x_l (sizes[l]), l = 0 is the input, for tests
  const Eigen::VectorXd& pre_lower(int l) const { return zlo_[l]; }
  const Eigen::VectorXd& pre_upper(int l) const { return zhi_[l]; }
  const Eigen::VectorXd& post_lower(int l) const { return xlo_[l]; }
  const Eigen::VectorXd& post_upper(int l) const { return xhi_[l]; }

  // bytes of scratch this bounder holds (the verifier's memory accounting)
  size_t scratch_bytes() const;

 private:
  void interval_layers();           // zlo_, zhi_, xlo_, xhi_ from xlo_[0], xhi_[0]
  void interval_objectives(double* lower, double* upper);
  // the lines of layer l's activation on [zlo_[l], zhi_[l]], and the bounds of x_{l+1}
  void relax(int l);
  // in place: rows of a over x_k (stored as columns: a_ is (sizes[k], rows)) with constants d
  // (rows) become coefficients a' over x_0 (nin, rows) with constants d' such that
  // a x_k + d >= a' x_0 + d' on the box (lower bounds; for upper bounds pass negated rows).
  // Uses the relaxations of layers < k.
  void back_substitute(int k, int rows);
  // min over the input box of a x_0 + d for the first `rows` rows of a_ (after back_substitute)
  void concretise_lower(int rows, double* out);
  void symbolic_bound(double* lower, double* upper);
  // clips layer l's pre-activation intervals to the phase constraints; false if one is empty
  bool clip_phases(int l);
  void smear(const int* rows, int nrows, double* out);

  const VerifyNet& net_;
  Eigen::MatrixXd objectives_;        // C (nobj, nout)
  Eigen::MatrixXd objectives_abs_;    // |C|
  Eigen::MatrixXd last_objectives_;   // C W_L (nobj, sizes[L-1]) when the last layer is linear
  Eigen::MatrixXd last_objectives_abs_;
  Eigen::VectorXd last_offsets_;      // C b_L (nobj)

  // bounds of the current box
  std::vector<Eigen::VectorXd> xlo_, xhi_;  // (nlayers + 1) post-activation, xlo_[0] = input
  std::vector<Eigen::VectorXd> zlo_, zhi_;  // (nlayers) pre-activation
  Eigen::VectorXd centre_, radius_;         // (max width) scratch
  std::vector<int> unstable_;               // (max width) neurons a layer refines
  // relaxation lines per layer: act(z) >= lower_slope z + lower_icpt, <= upper_slope z + upper_icpt
  std::vector<Eigen::VectorXd> lower_slope_, lower_icpt_, upper_slope_, upper_icpt_;
  // back-substitution scratch: a_ (width, rows), one column per bounded row; d_ (rows)
  Eigen::MatrixXd a_, a_next_, a_pos_, a_neg_;
  Eigen::VectorXd d_;
  Eigen::VectorXd objective_radius_;        // (nobj) interval objective radii
  Eigen::MatrixXd grad_lo_, grad_hi_, grad_c_, grad_r_;  // (width, nobj) smear scratch
  Eigen::VectorXd sym_lower_;               // (2 * max(nobj, width)) back-substituted bounds
  const int8_t* phases_ = nullptr;          // ReLU phase constraints (set_phases)
  bool infeasible_ = false;
  int nhidden_ = 0;
  std::vector<int> hidden_offset_;          // (nlayers) start of each layer's hidden neurons
  Eigen::VectorXd coef_, coef_next_;        // (width) branch_scores' back-substituted row
};

// naive reference of interval propagation, scalar loops only (the fast Bounder is compared
// with it in tests): post-activation bounds of every layer x_0..x_L into xlo, xhi
// ((nlayers + 1) vectors), and the interval objective bounds (nobj) the same way as Bounder
void interval_bounds_reference(const VerifyNet& net, const Eigen::MatrixXd& objectives,
                               const double* lo, const double* hi,
                               std::vector<std::vector<double>>& xlo,
                               std::vector<std::vector<double>>& xhi, double* lower,
                               double* upper);

}  // namespace superl
