// the network under verification: a copy of an acting Mlp in double precision.
//
// the verifier judges the network in exact arithmetic on its float weights. Bounds, the
// concrete checks of counterexamples and the tests' sampling all run in double, whose rounding
// (~1e-16 relative) is far below anything a property decides on; the float forward of the
// policy itself differs from the exact value by ~1e-6 relative, which only matters on the
// decision boundary (a set of zero volume). Counterexamples report both.
//
// layer l (0-based) maps x_l (sizes[l]) to z_l = W_l x_l + b_l (sizes[l+1]), then
// x_{l+1} = act_l(z_l); x_0 is the input, x_L the output.
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

#include "nn/mlp.h"

namespace superl {

struct VerifyNet {
  std::vector<int> sizes;                  // (nlayers + 1) widths, input first
  std::vector<Activation> acts;            // (nlayers)
  std::vector<Eigen::MatrixXd> weight;     // weight[l]: (sizes[l+1], sizes[l])
  std::vector<Eigen::MatrixXd> weight_abs; // |weight[l]|, for interval radii
  std::vector<Eigen::VectorXd> bias;       // bias[l]: (sizes[l+1])
  std::string description;                 // "21-64-64-5 relu,relu,linear (dueling folded)"

  int nlayers() const { return static_cast<int>(acts.size()); }
  int nin() const { return sizes.front(); }
  int nout() const { return sizes.back(); }
  int max_width() const;
  // x (nin) -> y (nout), in double
  void forward(const double* x, double* y) const;
};

// linear, ReLU and tanh: what the bounds and the branch-and-bound are written for
bool verifiable_activation(Activation a);
// the same network in double; Error naming the layer when one is not verifiable (ELU, a layer
// norm: ERL's networks)
VerifyNet verify_net_from_mlp(const Mlp& net);
// a dueling network whose last layer outputs [V, A_0 .. A_{nact-1}] (rl/rainbow.h), folded into a
// plain network computing Q_a = V + A_a - mean_b A_b: the last layer's rows are recombined in
// double, w_a = w_V + w_{A_a} - mean_b w_{A_b} (and the same for the biases), so the folded
// network equals the dueling one up to double rounding. Throws Error if nout != 1 + nact.
VerifyNet verify_net_from_dueling(const Mlp& net, int nact);

}  // namespace superl
