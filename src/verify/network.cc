#include "verify/network.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace superl {

int VerifyNet::max_width() const { return *std::max_element(sizes.begin(), sizes.end()); }

void VerifyNet::forward(const double* x, double* y) const {
  // two ping-pong activations on the stack (policy networks are narrow)
  constexpr int kMaxStackWidth = 256;
  double buf[2][kMaxStackWidth];
  std::vector<double> heap;
  double* h = buf[0];
  double* z = buf[1];
  if (max_width() > kMaxStackWidth) {
    heap.resize(2 * max_width());
    h = heap.data();
    z = heap.data() + max_width();
  }
  std::copy(x, x + nin(), h);
  for (int l = 0; l < nlayers(); ++l) {
    const int n = sizes[l + 1];
    Eigen::Map<Eigen::VectorXd> zv(z, n);
    zv = bias[l];
    zv.noalias() += weight[l] * Eigen::Map<const Eigen::VectorXd>(h, sizes[l]);
    switch (acts[l]) {
      case Activation::kLinear: break;
      case Activation::kRelu:
        for (int j = 0; j < n; ++j) z[j] = z[j] > 0.0 ? z[j] : 0.0;
        break;
      case Activation::kTanh:
        for (int j = 0; j < n; ++j) z[j] = std::tanh(z[j]);
        break;
      default: SUPERL_CHECK(false, "a VerifyNet holds linear, ReLU and tanh layers only");
    }
    std::swap(h, z);
  }
  std::copy(h, h + nout(), y);
}

bool verifiable_activation(Activation a) {
  return a == Activation::kLinear || a == Activation::kRelu || a == Activation::kTanh;
}

VerifyNet verify_net_from_mlp(const Mlp& net) {
  for (int l = 0; l < net.nlayers(); ++l)
    if (!verifiable_activation(net.activation(l)))
      throw Error("network " + net.describe() + ": its layer " + std::to_string(l + 1) + " is " +
                  activation_name(net.activation(l)) +
                  "; verification bounds linear, ReLU and tanh layers only");
  VerifyNet v;
  v.sizes = net.sizes();
  v.acts = net.activations();
  for (int l = 0; l < net.nlayers(); ++l) {
    v.weight.push_back(net.weight(l).cast<double>());
    v.weight_abs.push_back(v.weight.back().cwiseAbs());
    v.bias.push_back(net.bias(l).cast<double>());
  }
  v.description = net.describe();
  return v;
}

VerifyNet verify_net_from_dueling(const Mlp& net, int nact) {
  if (nact < 1 || net.nout() != 1 + nact)
    throw Error("dueling network " + net.describe() + ": the last layer must have 1 + " +
                std::to_string(nact) + " outputs [V, A_0..A_" + std::to_string(nact - 1) + "]");
  VerifyNet v = verify_net_from_mlp(net);
  const int last = net.nlayers() - 1;
  const Eigen::MatrixXd w = v.weight[last];  // (1 + nact, H): row 0 is V, row 1 + a is A_a
  const Eigen::VectorXd b = v.bias[last];    // (1 + nact)
  // Q_a = V + A_a - mean_b A_b is linear in the head: fold it into the last layer
  const Eigen::RowVectorXd mean_w = w.bottomRows(nact).colwise().mean();
  const double mean_b = b.tail(nact).mean();
  Eigen::MatrixXd wq(nact, w.cols());  // (nact, H)
  Eigen::VectorXd bq(nact);
  for (int a = 0; a < nact; ++a) {
    wq.row(a) = w.row(0) + w.row(1 + a) - mean_w;
    bq(a) = b(0) + b(1 + a) - mean_b;
  }
  v.weight[last] = wq;
  v.weight_abs[last] = wq.cwiseAbs();
  v.bias[last] = bq;
  v.sizes.back() = nact;
  Mlp shape(v.sizes, v.acts);
  v.description = shape.describe() + " (dueling head folded)";
  return v;
}

}  // namespace superl
