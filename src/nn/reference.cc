#include "nn/reference.h"

#include <cmath>

namespace superl::reference {

namespace {
double activate(Activation a, double x) {
  switch (pointwise(a)) {
    case Activation::kRelu: return x > 0.0 ? x : 0.0;
    case Activation::kTanh: return std::tanh(x);
    case Activation::kElu: return x > 0.0 ? x : std::exp(x) - 1.0;
    default: return x;
  }
}
// derivative at the function's input h
double derivative(Activation a, double h) {
  switch (pointwise(a)) {
    case Activation::kRelu: return h > 0.0 ? 1.0 : 0.0;
    case Activation::kTanh: return 1.0 - std::tanh(h) * std::tanh(h);
    case Activation::kElu: return h > 0.0 ? 1.0 : std::exp(h);
    default: return 1.0;
  }
}

// one layer's values for one sample: z = W x + b, then (layer norm) h = g (z - m) / (s + eps)
// + beta, else h = z; y = f(h)
struct Layer {
  std::vector<double> z, h, y;
  double mean = 0.0, sd = 0.0;
};

Layer layer_forward(const Mlp& net, int l, const std::vector<double>& x) {
  const int nin = net.nin(l), nout = net.nout(l);
  const float* p = net.params();
  const float* w = p + net.weight_offset(l);  // column-major (nout, nin): w[o + i*nout]
  const float* b = p + net.bias_offset(l);
  Layer out;
  out.z.assign(nout, 0.0);
  for (int o = 0; o < nout; ++o) {
    double sum = b[o];
    for (int i = 0; i < nin; ++i) sum += static_cast<double>(w[o + i * nout]) * x[i];
    out.z[o] = sum;
  }
  out.h = out.z;
  if (layer_normed(net.activation(l))) {
    for (double v : out.z) out.mean += v / nout;
    double ss = 0.0;
    for (double v : out.z) ss += (v - out.mean) * (v - out.mean);
    out.sd = std::sqrt(ss / (nout - 1));
    const float* g = p + net.norm_offset(l);
    const float* beta = g + nout;
    for (int o = 0; o < nout; ++o)
      out.h[o] = g[o] * (out.z[o] - out.mean) / (out.sd + kLayerNormEps) + beta[o];
  }
  out.y.resize(nout);
  for (int o = 0; o < nout; ++o) out.y[o] = activate(net.activation(l), out.h[o]);
  return out;
}

std::vector<Layer> sample_forward(const Mlp& net, const float* x) {
  std::vector<Layer> layers;
  std::vector<double> in(x, x + net.nin());
  for (int l = 0; l < net.nlayers(); ++l) {
    layers.push_back(layer_forward(net, l, in));
    in = layers.back().y;
  }
  return layers;
}
}  // namespace

void forward(const Mlp& net, const float* x, int batch, float* y,
             std::vector<std::vector<float>>* acts_out) {
  std::vector<std::vector<float>> acts(net.nlayers() + 1);
  acts[0].assign(x, x + batch * net.nin());
  for (int l = 0; l < net.nlayers(); ++l) acts[l + 1].assign(batch * net.nout(l), 0.0f);
  for (int s = 0; s < batch; ++s) {
    const std::vector<Layer> layers = sample_forward(net, x + s * net.nin());
    for (int l = 0; l < net.nlayers(); ++l)
      for (int o = 0; o < net.nout(l); ++o)
        acts[l + 1][s * net.nout(l) + o] = static_cast<float>(layers[l].y[o]);
  }
  for (int i = 0; i < batch * net.nout(); ++i) y[i] = acts.back()[i];
  if (acts_out) *acts_out = std::move(acts);
}

void backward(const Mlp& net, const float* x, int batch, const float* dy, float* grad,
              float* dx) {
  const float* p = net.params();
  for (int s = 0; s < batch; ++s) {
    const std::vector<Layer> layers = sample_forward(net, x + s * net.nin());
    std::vector<double> dout(dy + s * net.nout(), dy + (s + 1) * net.nout());  // d loss / d y
    for (int l = net.nlayers() - 1; l >= 0; --l) {
      const Layer& L = layers[l];
      const int nin = net.nin(l), nout = net.nout(l);
      std::vector<double> dh(nout), dz(nout, 0.0);
      for (int o = 0; o < nout; ++o) dh[o] = dout[o] * derivative(net.activation(l), L.h[o]);
      if (layer_normed(net.activation(l))) {
        // the norm's Jacobian written out: with u = z - m and d = s + eps,
        //   d xhat_k / d z_m = ((delta_km - 1/n) d - u_k u_m / ((n - 1) s)) / d^2
        const float* g = p + net.norm_offset(l);
        float* gg = grad + net.norm_offset(l);
        const double d = L.sd + kLayerNormEps;
        for (int k = 0; k < nout; ++k) {
          const double uk = L.z[k] - L.mean;
          gg[k] += static_cast<float>(dh[k] * uk / d);
          gg[nout + k] += static_cast<float>(dh[k]);
          for (int m = 0; m < nout; ++m) {
            const double um = L.z[m] - L.mean;
            const double ds = L.sd > 0.0 ? um / ((nout - 1) * L.sd) : 0.0;
            const double jac = (((k == m ? 1.0 : 0.0) - 1.0 / nout) * d - uk * ds) / (d * d);
            dz[m] += dh[k] * g[k] * jac;
          }
        }
      } else {
        dz = dh;
      }
      const std::vector<double> in =
          l > 0 ? layers[l - 1].y : std::vector<double>(x + s * nin, x + (s + 1) * nin);
      float* gw = grad + net.weight_offset(l);
      float* gb = grad + net.bias_offset(l);
      const float* w = p + net.weight_offset(l);
      std::vector<double> prev(nin, 0.0);
      for (int o = 0; o < nout; ++o) {
        gb[o] += static_cast<float>(dz[o]);
        for (int i = 0; i < nin; ++i) {
          gw[o + i * nout] += static_cast<float>(dz[o] * in[i]);
          prev[i] += w[o + i * nout] * dz[o];
        }
      }
      dout = prev;
    }
    if (dx)
      for (int i = 0; i < net.nin(); ++i) dx[s * net.nin() + i] = static_cast<float>(dout[i]);
  }
}

}  // namespace superl::reference
