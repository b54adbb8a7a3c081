#include "nn/reference.h"

#include <cmath>

namespace superl::reference {

namespace {
float activate(Activation a, float x) {
  switch (a) {
    case Activation::kLinear: return x;
    case Activation::kRelu: return x > 0.0f ? x : 0.0f;
    case Activation::kTanh: return std::tanh(x);
  }
  return x;
}
// derivative in terms of the activated output y
float derivative(Activation a, float y) {
  switch (a) {
    case Activation::kLinear: return 1.0f;
    case Activation::kRelu: return y > 0.0f ? 1.0f : 0.0f;
    case Activation::kTanh: return 1.0f - y * y;
  }
  return 1.0f;
}
}  // namespace

void forward(const Mlp& net, const float* x, int batch, float* y,
             std::vector<std::vector<float>>* acts_out) {
  std::vector<std::vector<float>> acts(net.nlayers() + 1);
  acts[0].assign(x, x + batch * net.nin());
  const float* p = net.params();
  for (int l = 0; l < net.nlayers(); ++l) {
    const int nin = net.nin(l), nout = net.nout(l);
    const float* w = p + net.weight_offset(l);  // column-major (nout, nin): w[o + i*nout]
    const float* b = p + net.bias_offset(l);
    acts[l + 1].assign(batch * nout, 0.0f);
    for (int s = 0; s < batch; ++s)
      for (int o = 0; o < nout; ++o) {
        double sum = b[o];
        for (int i = 0; i < nin; ++i) sum += static_cast<double>(w[o + i * nout]) * acts[l][s * nin + i];
        acts[l + 1][s * nout + o] = activate(net.activation(l), static_cast<float>(sum));
      }
  }
  for (int i = 0; i < batch * net.nout(); ++i) y[i] = acts.back()[i];
  if (acts_out) *acts_out = std::move(acts);
}

void backward(const Mlp& net, const float* x, int batch, const float* dy, float* grad,
              float* dx) {
  std::vector<std::vector<float>> acts;
  std::vector<float> y(batch * net.nout());
  forward(net, x, batch, y.data(), &acts);
  const float* p = net.params();
  std::vector<float> delta(dy, dy + batch * net.nout());
  for (int l = net.nlayers() - 1; l >= 0; --l) {
    const int nin = net.nin(l), nout = net.nout(l);
    for (int s = 0; s < batch; ++s)
      for (int o = 0; o < nout; ++o)
        delta[s * nout + o] *= derivative(net.activation(l), acts[l + 1][s * nout + o]);
    float* gw = grad + net.weight_offset(l);
    float* gb = grad + net.bias_offset(l);
    const float* w = p + net.weight_offset(l);
    std::vector<float> prev(batch * nin, 0.0f);
    for (int s = 0; s < batch; ++s)
      for (int o = 0; o < nout; ++o) {
        const float d = delta[s * nout + o];
        gb[o] += d;
        for (int i = 0; i < nin; ++i) {
          gw[o + i * nout] += d * acts[l][s * nin + i];
          prev[s * nin + i] += w[o + i * nout] * d;
        }
      }
    delta.swap(prev);
  }
  if (dx)
    for (int i = 0; i < batch * net.nin(); ++i) dx[i] = delta[i];
}

}  // namespace superl::reference
