#include "nn/mlp.h"

#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/error.h"

namespace superl {

void check_layer_width(const std::string& what, long width) {
  if (width > kMaxLayerWidth)
    throw UsageError(what + " makes a network layer " + std::to_string(width) + " wide; at most " +
                     std::to_string(kMaxLayerWidth) + " is supported");
}

namespace {
constexpr int kMaxWidth = kMaxLayerWidth;  // single-input forward keeps two layers on the stack
}

const char* activation_name(Activation a) {
  switch (a) {
    case Activation::kLinear: return "linear";
    case Activation::kRelu: return "relu";
    case Activation::kTanh: return "tanh";
    case Activation::kElu: return "elu";
    case Activation::kLayerNormTanh: return "layernorm-tanh";
    case Activation::kLayerNormElu: return "layernorm-elu";
  }
  return "unknown";
}

bool layer_normed(Activation a) {
  return a == Activation::kLayerNormTanh || a == Activation::kLayerNormElu;
}

Activation pointwise(Activation a) {
  switch (a) {
    case Activation::kLayerNormTanh: return Activation::kTanh;
    case Activation::kLayerNormElu: return Activation::kElu;
    default: return a;
  }
}

namespace {

// y = f(y) in place, f the layer's function after any norm
void apply_pointwise(Activation a, float* y, int n) {
  switch (pointwise(a)) {
    case Activation::kRelu:
      for (int i = 0; i < n; ++i) y[i] = y[i] > 0.0f ? y[i] : 0.0f;
      break;
    case Activation::kTanh:
      for (int i = 0; i < n; ++i) y[i] = std::tanh(y[i]);
      break;
    case Activation::kElu:
      for (int i = 0; i < n; ++i) y[i] = y[i] > 0.0f ? y[i] : std::expm1(y[i]);
      break;
    default: break;
  }
}

// delta *= f'(z), written in terms of the layer's output y = f(z)
void multiply_derivative(Activation a, const float* y, float* delta, int n) {
  switch (pointwise(a)) {
    case Activation::kRelu:
      for (int i = 0; i < n; ++i) delta[i] = y[i] > 0.0f ? delta[i] : 0.0f;
      break;
    case Activation::kTanh:
      for (int i = 0; i < n; ++i) delta[i] *= 1.0f - y[i] * y[i];
      break;
    case Activation::kElu:  // exp(z) = y + 1 below 0
      for (int i = 0; i < n; ++i) delta[i] *= y[i] > 0.0f ? 1.0f : y[i] + 1.0f;
      break;
    default: break;
  }
}

// z (n) -> (z - mean) / (std + eps) in place, std the unbiased one, which it returns
float normalise(float* z, int n) {
  double mean = 0.0;
  for (int i = 0; i < n; ++i) mean += z[i];
  mean /= n;
  double ss = 0.0;
  for (int i = 0; i < n; ++i) ss += (z[i] - mean) * (z[i] - mean);
  const double sd = std::sqrt(ss / (n - 1));
  const double inv = 1.0 / (sd + kLayerNormEps);
  for (int i = 0; i < n; ++i) z[i] = static_cast<float>((z[i] - mean) * inv);
  return static_cast<float>(sd);
}

// d loss / d xhat (n, in delta) -> d loss / d z in place, for xhat = normalise(z) with std sd:
//   du_k = dxhat_k / (sd + eps) - xhat_k sum_i dxhat_i xhat_i / ((n - 1) sd)
//   dz_k = du_k - mean_i du_i
void normalise_backward(const float* xhat, float sd, float* delta, int n) {
  double dot = 0.0;
  for (int i = 0; i < n; ++i) dot += static_cast<double>(delta[i]) * xhat[i];
  const double inv = 1.0 / (static_cast<double>(sd) + kLayerNormEps);
  // a constant z (sd 0) normalises to 0 whatever its spread would be: no second term
  const double c = sd > 0.0f ? dot / ((n - 1) * static_cast<double>(sd)) : 0.0;
  double mean = 0.0;
  for (int i = 0; i < n; ++i) {
    const double du = delta[i] * inv - xhat[i] * c;
    delta[i] = static_cast<float>(du);
    mean += du;
  }
  mean /= n;
  for (int i = 0; i < n; ++i) delta[i] = static_cast<float>(delta[i] - mean);
}

}  // namespace

Mlp::Mlp(std::vector<int> sizes, std::vector<Activation> acts)
    : sizes_(std::move(sizes)), acts_(std::move(acts)) {
  SUPERL_CHECK(sizes_.size() >= 2 && acts_.size() == sizes_.size() - 1, "mlp shape");
  int offset = 0;
  for (int l = 0; l < nlayers(); ++l) {
    SUPERL_CHECK(sizes_[l] > 0 && sizes_[l + 1] > 0, "mlp layer sizes must be positive");
    SUPERL_CHECK(acts_[l] >= Activation::kLinear && acts_[l] <= kLastActivation,
                 "mlp activation out of range");
    SUPERL_CHECK(!layer_normed(acts_[l]) || sizes_[l + 1] >= 2,
                 "a layer norm needs a layer at least 2 wide");
    offsets_.push_back(offset);
    offset += sizes_[l] * sizes_[l + 1] + sizes_[l + 1];
    if (layer_normed(acts_[l])) offset += 2 * sizes_[l + 1];
  }
  for (int s : sizes_) max_width_ = std::max(max_width_, s);
  SUPERL_CHECK(max_width_ <= kMaxWidth, "mlp layer wider than 1024");
  params_.assign(offset, 0.0f);
  reset_norms();
}

bool Mlp::has_layer_norm() const {
  return std::any_of(acts_.begin(), acts_.end(), layer_normed);
}

void Mlp::reset_norms() {
  for (int l = 0; l < nlayers(); ++l) {
    if (!layer_normed(acts_[l])) continue;
    float* g = params_.data() + norm_offset(l);
    std::fill(g, g + nout(l), 1.0f);
    std::fill(g + nout(l), g + 2 * nout(l), 0.0f);
  }
}

void Mlp::scale_layer(int l, float s) {
  weight(l, params_.data()) *= s;
  bias(l, params_.data()) *= s;
}

std::string Mlp::describe() const {
  std::ostringstream os;
  for (size_t i = 0; i < sizes_.size(); ++i) os << (i ? "-" : "") << sizes_[i];
  os << " ";
  for (size_t i = 0; i < acts_.size(); ++i) os << (i ? "," : "") << activation_name(acts_[i]);
  return os.str();
}

ConstMatrixMap Mlp::weight(int l, const float* buf) const {
  return ConstMatrixMap(buf + weight_offset(l), nout(l), nin(l));
}
ConstVectorMap Mlp::bias(int l, const float* buf) const {
  return ConstVectorMap(buf + bias_offset(l), nout(l));
}
MatrixMap Mlp::weight(int l, float* buf) const {
  return MatrixMap(buf + weight_offset(l), nout(l), nin(l));
}
VectorMap Mlp::bias(int l, float* buf) const { return VectorMap(buf + bias_offset(l), nout(l)); }

void Mlp::init(Rng& rng, float last_scale) {
  for (int l = 0; l < nlayers(); ++l) {
    // Glorot-uniform; ReLU layers get the He gain sqrt(2)
    double gain = acts_[l] == Activation::kRelu ? std::sqrt(2.0) : 1.0;
    double limit = gain * std::sqrt(6.0 / (nin(l) + nout(l)));
    if (l == nlayers() - 1) limit *= last_scale;
    float* w = params_.data() + weight_offset(l);
    for (int i = 0; i < nin(l) * nout(l); ++i) w[i] = static_cast<float>(rng.uniform(-limit, limit));
    float* b = params_.data() + bias_offset(l);
    for (int i = 0; i < nout(l); ++i) b[i] = 0.0f;
  }
  reset_norms();
}

void Mlp::init_orthogonal(Rng& rng, const std::vector<double>& gains) {
  SUPERL_CHECK(static_cast<int>(gains.size()) == nlayers(), "one gain per layer");
  for (int l = 0; l < nlayers(); ++l) {
    const int rows = nout(l), cols = nin(l);
    // a tall Gaussian matrix (the larger dimension first), its QR, Q's columns signed by R
    const int tall = std::max(rows, cols), wide = std::min(rows, cols);
    Eigen::MatrixXd a(tall, wide);
    for (int j = 0; j < wide; ++j)
      for (int i = 0; i < tall; ++i) a(i, j) = rng.normal();
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
    Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(tall, wide);
    const Eigen::MatrixXd r = qr.matrixQR().topRows(wide).triangularView<Eigen::Upper>();
    for (int j = 0; j < wide; ++j)
      if (r(j, j) < 0.0) q.col(j) *= -1.0;
    MatrixMap w = weight(l, params_.data());
    if (rows >= cols) w = (gains[l] * q).cast<float>();
    else w = (gains[l] * q.transpose()).cast<float>();
    bias(l, params_.data()).setZero();
  }
  reset_norms();
}

void Mlp::init_fan_in(Rng& rng) {
  for (int l = 0; l < nlayers(); ++l) {
    const double bound = 1.0 / std::sqrt(static_cast<double>(nin(l)));
    MatrixMap w = weight(l, params_.data());
    for (int j = 0; j < w.cols(); ++j)
      for (int i = 0; i < w.rows(); ++i) w(i, j) = static_cast<float>(rng.uniform(-bound, bound));
    VectorMap b = bias(l, params_.data());
    for (int i = 0; i < b.size(); ++i) b(i) = static_cast<float>(rng.uniform(-bound, bound));
  }
  reset_norms();
}

void Mlp::forward(const float* x, float* y) const {
  // aligned scratch: the kernels' split into vector and scalar parts is then the same for any
  // caller's x and y
  alignas(64) float buf[3][kMaxWidth];
  std::copy(x, x + nin(), buf[2]);
  const float* in = buf[2];
  for (int l = 0; l < nlayers(); ++l) {
    float* out = buf[l & 1];
    VectorMap o(out, nout(l));
    o.noalias() = weight(l) * ConstVectorMap(in, nin(l));
    o += bias(l);
    if (layer_normed(acts_[l])) {
      normalise(out, nout(l));
      o.array() = o.array() * norm_gain(l).array() + norm_shift(l).array();
    }
    apply_pointwise(acts_[l], out, nout(l));
    in = out;
  }
  std::copy(in, in + nout(), y);
}

void MlpWorkspace::prepare(const Mlp& net, int b) {
  if (static_cast<int>(acts.size()) != net.nlayers() + 1) {
    acts.assign(net.nlayers() + 1, Eigen::MatrixXf());
    grads.assign(net.nlayers() + 1, Eigen::MatrixXf());
    normed.assign(net.nlayers(), Eigen::MatrixXf());
    stds.assign(net.nlayers(), Eigen::VectorXf());
    batch = 0;
  }
  if (batch == b && acts[0].rows() == net.nin()) return;
  for (int l = 0; l <= net.nlayers(); ++l) {
    acts[l].resize(net.sizes()[l], b);
    grads[l].resize(net.sizes()[l], b);
  }
  for (int l = 0; l < net.nlayers(); ++l) {
    const bool norm = layer_normed(net.activation(l));
    normed[l].resize(norm ? net.nout(l) : 0, norm ? b : 0);
    stds[l].resize(norm ? b : 0);
  }
  batch = b;
}

const Eigen::MatrixXf& forward_batch(const Mlp& net, const float* x, int batch, MlpWorkspace& ws,
                                     float* y) {
  ws.prepare(net, batch);
  ws.acts[0] = ConstMatrixMap(x, net.nin(), batch);
  for (int l = 0; l < net.nlayers(); ++l) {
    Eigen::MatrixXf& out = ws.acts[l + 1];  // (nout_l, batch)
    out.noalias() = net.weight(l) * ws.acts[l];
    out.colwise() += net.bias(l);
    const Activation a = net.activation(l);
    if (layer_normed(a)) {
      const int n = net.nout(l);
      const ConstVectorMap g = net.norm_gain(l), beta = net.norm_shift(l);
      if (ws.normed[l].rows() != n || ws.normed[l].cols() != batch) {
        ws.normed[l].resize(n, batch);  // a workspace last used by a network without the norm
        ws.stds[l].resize(batch);
      }
      for (int j = 0; j < batch; ++j) {
        ws.stds[l](j) = normalise(out.col(j).data(), n);
        ws.normed[l].col(j) = out.col(j);
        out.col(j).array() = out.col(j).array() * g.array() + beta.array();
      }
    }
    switch (pointwise(a)) {
      case Activation::kRelu: out = out.cwiseMax(0.0f); break;
      case Activation::kTanh: out = out.array().tanh(); break;
      case Activation::kElu:
        // exp(z) - 1 in Eigen's vector exp: libm's scalar expm1 per unit took a third of ERL's
        // critic step (Eigen's expm1 and select are scalar); below 0 the two differ by float
        // rounding
        // as max(z, 0) + (exp(min(z, 0)) - 1): exact above 0, every step a vector op
        out = out.array().max(0.0f) + (out.array().min(0.0f).exp() - 1.0f);
        break;
      default: break;
    }
  }
  if (y) MatrixMap(y, net.nout(), batch) = ws.acts.back();
  return ws.acts.back();
}

void backward_batch(const Mlp& net, MlpWorkspace& ws, const float* dy, float* grad, float* dx) {
  const int batch = ws.batch;
  const int L = net.nlayers();
  // delta = d loss / d pre-activation of the layer being processed, (nout_l, batch)
  Eigen::MatrixXf& delta_top = ws.grads[L];
  delta_top = ConstMatrixMap(dy, net.nout(), batch);
  for (int l = L - 1; l >= 0; --l) {
    Eigen::MatrixXf& delta = ws.grads[l + 1];
    const Eigen::MatrixXf& y = ws.acts[l + 1];
    // multiply by the activation's derivative, written in terms of its output y
    const Activation a = net.activation(l);
    switch (pointwise(a)) {
      case Activation::kLinear: break;
      case Activation::kRelu: delta = (y.array() > 0.0f).select(delta, 0.0f); break;
      case Activation::kTanh: delta.array() *= 1.0f - y.array().square(); break;
      default:
        multiply_derivative(a, y.data(), delta.data(), static_cast<int>(delta.size()));
        break;
    }
    if (layer_normed(a)) {
      // h = g xhat + beta: dg += sum_j delta xhat, dbeta += sum_j delta; then through xhat
      const int n = net.nout(l);
      const ConstVectorMap g = net.norm_gain(l);
      for (int j = 0; j < batch; ++j) {
        if (grad) {
          VectorMap gg(grad + net.norm_offset(l), n), gbeta(grad + net.norm_offset(l) + n, n);
          gg.array() += delta.col(j).array() * ws.normed[l].col(j).array();
          gbeta += delta.col(j);
        }
        delta.col(j).array() *= g.array();
        normalise_backward(ws.normed[l].col(j).data(), ws.stds[l](j), delta.col(j).data(), n);
      }
    }
    if (grad) {
      // dW += delta * x^T, db += sum over the batch of delta
      net.weight(l, grad).noalias() += delta * ws.acts[l].transpose();
      // column by column: a fixed summation order per element, whatever grad's alignment
      VectorMap gb = net.bias(l, grad);
      for (int j = 0; j < batch; ++j) gb += delta.col(j);
    }
    if (l > 0) {
      ws.grads[l].noalias() = net.weight(l).transpose() * delta;
    } else if (dx) {
      MatrixMap(dx, net.nin(), batch).noalias() = net.weight(0).transpose() * delta;
    }
  }
}

void soft_update(float* theta, const float* other, int n, float tau) {
  for (int i = 0; i < n; ++i) theta[i] = tau * theta[i] + (1.0f - tau) * other[i];
}

float clip_grad_norm(float* g, int n, float max_norm) {
  double sq = 0.0;
  for (int i = 0; i < n; ++i) sq += static_cast<double>(g[i]) * g[i];
  float norm = static_cast<float>(std::sqrt(sq));
  if (max_norm > 0.0f && norm > max_norm) {
    float scale = max_norm / (norm + 1e-6f);
    for (int i = 0; i < n; ++i) g[i] *= scale;
  }
  return norm;
}

bool all_finite(const float* x, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(x[i])) return false;
  return true;
}

}  // namespace superl
