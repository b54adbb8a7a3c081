// a multi-layer perceptron over one flat float buffer.
//
// parameters: [W_0 | b_0 | W_1 | b_1 | ...], W_l is (nout_l, nin_l) column-major (Eigen's
// default), b_l is (nout_l); a layer-normed layer has its gain and offset (nout_l each) after
// b_l. Mutation, soft updates, checkpoints and verification all work on
// this one buffer; layers are Eigen::Map views into it.
// batches are column-major (n, batch): sample j is the contiguous column j, i.e. a row-major
// (batch, n) array.
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/rng.h"

namespace superl {

// the widest layer an Mlp takes; settings refuse a wider one first, as a UsageError naming
// `what` (the key or size that makes it), instead of failing an internal check
constexpr int kMaxLayerWidth = 1024;
void check_layer_width(const std::string& what, long width);

// what follows a layer's affine map z = W x + b. The layer-normed kinds first normalise z over
// the layer's units, h = g (z - mean z) / (std z + 1e-6) + beta, with the unbiased std and a
// learned gain g and offset beta per unit (2 nout more parameters), as the LayerNorm of ERL's
// and PDERL's networks (core/ddpg.py) computes it, then apply their function to h.
// ELU: z > 0 ? z : exp(z) - 1 (alpha 1, PyTorch's F.elu).
enum class Activation {
  kLinear = 0,
  kRelu = 1,
  kTanh = 2,
  kElu = 3,
  kLayerNormTanh = 4,
  kLayerNormElu = 5,
};
constexpr Activation kLastActivation = Activation::kLayerNormElu;
const char* activation_name(Activation a);  // "tanh", "layernorm-elu", ...
// whether the layer normalises before its function, and the function alone
bool layer_normed(Activation a);
Activation pointwise(Activation a);
constexpr float kLayerNormEps = 1e-6f;

// flat buffers are aligned to Eigen's widest packet: the vectorised kernels then split work the
// same way for every copy of a network, so results do not depend on where malloc put a buffer
using AlignedFloats = std::vector<float, Eigen::aligned_allocator<float>>;

using MatrixMap = Eigen::Map<Eigen::MatrixXf>;
using ConstMatrixMap = Eigen::Map<const Eigen::MatrixXf>;
using VectorMap = Eigen::Map<Eigen::VectorXf>;
using ConstVectorMap = Eigen::Map<const Eigen::VectorXf>;

class Mlp {
 public:
  Mlp() = default;
  // sizes: (nlayers + 1) widths, input first; acts: (nlayers) activation after each layer (a
  // layer-normed one needs a layer at least 2 wide)
  Mlp(std::vector<int> sizes, std::vector<Activation> acts);

  int nlayers() const { return static_cast<int>(acts_.size()); }
  int nin() const { return sizes_.front(); }
  int nout() const { return sizes_.back(); }
  int nin(int layer) const { return sizes_[layer]; }
  int nout(int layer) const { return sizes_[layer + 1]; }
  int max_width() const { return max_width_; }
  Activation activation(int layer) const { return acts_[layer]; }
  const std::vector<int>& sizes() const { return sizes_; }
  const std::vector<Activation>& activations() const { return acts_; }
  std::string describe() const;  // "21-64-64-5 relu,relu,linear"
  bool has_layer_norm() const;

  int nparams() const { return static_cast<int>(params_.size()); }
  float* params() { return params_.data(); }
  const float* params() const { return params_.data(); }
  int weight_offset(int layer) const { return offsets_[layer]; }
  int bias_offset(int layer) const { return offsets_[layer] + nin(layer) * nout(layer); }
  // a layer-normed layer's gain (nout), then its offset (nout), after its bias
  int norm_offset(int layer) const { return bias_offset(layer) + nout(layer); }

  // views of a layer inside any buffer laid out like params() (e.g. a gradient buffer)
  ConstMatrixMap weight(int layer, const float* buf) const;
  ConstVectorMap bias(int layer, const float* buf) const;
  MatrixMap weight(int layer, float* buf) const;
  VectorMap bias(int layer, float* buf) const;
  ConstMatrixMap weight(int layer) const { return weight(layer, params()); }
  ConstVectorMap bias(int layer) const { return bias(layer, params()); }
  // a layer-normed layer's gain g and offset beta
  ConstVectorMap norm_gain(int layer) const {
    return ConstVectorMap(params() + norm_offset(layer), nout(layer));
  }
  ConstVectorMap norm_shift(int layer) const {
    return ConstVectorMap(params() + norm_offset(layer) + nout(layer), nout(layer));
  }

  // every initialisation sets the layer norms' gains to 1 and their offsets to 0, as
  // ERL's LayerNorm starts.
  // weights uniform in +-sqrt(6/(nin+nout)) * gain (Glorot; gain sqrt(2) before ReLU), biases 0;
  // `last_scale` multiplies the output layer's weights (small policy heads)
  void init(Rng& rng, float last_scale = 1.0f);
  // orthogonal weights (Saxe et al. 2014) scaled by gains[l] per layer, biases 0: the rows (or
  // columns, whichever are fewer) of W_l are orthonormal, as torch.nn.init.orthogonal_ makes
  // them (the Q of a Gaussian matrix's QR, signs fixed by R's diagonal); CleanRL's PPO uses
  // gains sqrt(2) for hidden layers, 0.01 for the actor's output and 1 for the critic's
  void init_orthogonal(Rng& rng, const std::vector<double>& gains);
  // PyTorch's nn.Linear default: weights and biases uniform in +-1/sqrt(nin_l) (kaiming_uniform
  // with a = sqrt 5), what CleanRL's TD3, DDPG and SAC networks start from
  void init_fan_in(Rng& rng);
  // multiplies layer l's weights and bias by s (ERL's output layers start at 0.1 of nn.Linear's)
  void scale_layer(int layer, float s);

  // one input: x (nin) -> y (nout); thread-safe, allocation-free (stack scratch)
  void forward(const float* x, float* y) const;

  bool same_shape(const Mlp& other) const {
    return sizes_ == other.sizes_ && acts_ == other.acts_;
  }

 private:
  std::vector<int> sizes_;
  std::vector<Activation> acts_;
  std::vector<int> offsets_;  // (nlayers) start of W_l in params_
  AlignedFloats params_;
  int max_width_ = 0;
  void reset_norms();
};

// activations of a batch, kept for the backward pass; made once, reused (no per-step
// allocation once it has seen its largest batch)
struct MlpWorkspace {
  std::vector<Eigen::MatrixXf> acts;   // acts[l]: (sizes[l], batch); acts[0] is the input
  std::vector<Eigen::MatrixXf> grads;  // grads[l]: d loss / d pre-activation output of layer l-1
  // layer-normed layer l: normed[l] its normalised z (nout_l, batch), stds[l] the std per sample
  std::vector<Eigen::MatrixXf> normed;
  std::vector<Eigen::VectorXf> stds;
  int batch = 0;
  void prepare(const Mlp& net, int batch);
};

// batch forward: x (nin, batch) -> returns acts.back() (nout, batch), also copied to y if given
const Eigen::MatrixXf& forward_batch(const Mlp& net, const float* x, int batch, MlpWorkspace& ws,
                                     float* y = nullptr);

// backward after forward_batch: dy (nout, batch) is d loss / d output; ADDS the parameter
// gradient into grad (nparams) if given; writes d loss / d input (nin, batch) into dx if given
// (grad null: only the input gradient, e.g. an actor's loss through a critic it does not train)
void backward_batch(const Mlp& net, MlpWorkspace& ws, const float* dy, float* grad,
                    float* dx = nullptr);

// flat-buffer helpers
// theta = tau * theta + (1 - tau) * other
void soft_update(float* theta, const float* other, int n, float tau);
// scales g so that its L2 norm is at most max_norm; returns the norm before clipping
float clip_grad_norm(float* g, int n, float max_norm);
bool all_finite(const float* x, int n);

}  // namespace superl
