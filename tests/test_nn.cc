// MLP core: fast path vs naive reference, backward vs finite differences, Adam learns
#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "nn/mlp.h"
#include "nn/optim.h"
#include "nn/reference.h"

using namespace superl;
using Catch::Detail::Approx;

namespace {
std::vector<float> random_vector(Rng& rng, int n, double scale = 1.0) {
  std::vector<float> v(n);
  for (auto& x : v) x = static_cast<float>(rng.uniform(-scale, scale));
  return v;
}
float max_abs_diff(const std::vector<float>& a, const std::vector<float>& b) {
  float m = 0.0f;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}
Mlp make_net(Rng& rng, Activation hidden, Activation out) {
  Mlp net({21, 64, 64, 5}, {hidden, hidden, out});
  net.init(rng);
  // non-zero biases so that the bias path is exercised, and layer norms' gains and offsets
  // away from 1 and 0
  for (int l = 0; l < net.nlayers(); ++l) {
    for (int i = 0; i < net.nout(l); ++i) net.params()[net.bias_offset(l) + i] = 0.1f * (i % 7 - 3);
    if (!layer_normed(net.activation(l))) continue;
    for (int i = 0; i < net.nout(l); ++i) {
      net.params()[net.norm_offset(l) + i] = 1.0f + 0.05f * (i % 5 - 2);
      net.params()[net.norm_offset(l) + net.nout(l) + i] = 0.02f * (i % 3 - 1);
    }
  }
  return net;
}
}  // namespace

TEST_CASE("mlp parameter layout is one flat buffer", "[nn]") {
  Mlp net({3, 32, 32, 2}, {Activation::kTanh, Activation::kTanh, Activation::kTanh});
  // 3*32+32 + 32*32+32 + 32*2+2
  CHECK(net.nparams() == 128 + 1056 + 66);
  CHECK(net.weight_offset(1) == 128);
  CHECK(net.bias_offset(2) == 128 + 1056 + 64);
  CHECK(net.describe() == "3-32-32-2 tanh,tanh,tanh");
  CHECK_FALSE(net.has_layer_norm());
}

TEST_CASE("a layer-normed layer keeps a gain and an offset per unit after its bias", "[nn]") {
  Rng rng(2);
  Mlp net({3, 4, 2}, {Activation::kLayerNormTanh, Activation::kTanh});
  // 3*4+4 + 4 gains + 4 offsets, then 4*2+2
  CHECK(net.nparams() == 16 + 8 + 10);
  CHECK(net.norm_offset(0) == 16);
  CHECK(net.weight_offset(1) == 24);
  CHECK(net.describe() == "3-4-2 layernorm-tanh,tanh");
  CHECK(net.has_layer_norm());
  for (int init = 0; init < 3; ++init) {
    std::fill(net.params(), net.params() + net.nparams(), 7.0f);
    if (init == 0) net.init(rng);
    if (init == 1) net.init_fan_in(rng);
    if (init == 2) net.init_orthogonal(rng, {1.0, 1.0});
    for (int i = 0; i < 4; ++i) {
      CHECK(net.norm_gain(0)(i) == 1.0f);
      CHECK(net.norm_shift(0)(i) == 0.0f);
    }
  }
}

TEST_CASE("ERL's layer norm by hand: the unbiased std, eps outside the root", "[nn]") {
  // W = I, b = 0: z = x = (1, 2, 3), mean 2, unbiased std 1 (PyTorch's nn.LayerNorm would take
  // the biased sqrt(2/3) and give +-1.2247); h = g (z - 2) / (1 + 1e-6) + beta
  Mlp net({3, 3}, {Activation::kLayerNormElu});
  net.weight(0, net.params()).setIdentity();
  net.params()[net.norm_offset(0) + 0] = 2.0f;  // gain of unit 0
  net.params()[net.norm_offset(0) + 3 + 2] = 0.5f;  // offset of unit 2
  const float x[3] = {1.0f, 2.0f, 3.0f};
  float y[3];
  net.forward(x, y);
  const double d = 1.0 + 1e-6;
  CHECK(y[0] == Approx(std::expm1(-2.0 / d)).epsilon(1e-6));
  CHECK(y[1] == 0.0f);
  CHECK(y[2] == Approx(1.0 / d + 0.5).epsilon(1e-6));
  // the batch path computes the same
  MlpWorkspace ws;
  const Eigen::MatrixXf& yb = forward_batch(net, x, 1, ws);
  for (int i = 0; i < 3; ++i) CHECK(yb(i, 0) == Approx(y[i]).epsilon(1e-6));
  // a constant layer normalises to 0 and passes no gradient through its spread
  const float flat[3] = {4.0f, 4.0f, 4.0f};
  forward_batch(net, flat, 1, ws);
  CHECK(ws.acts[1](0, 0) == 0.0f);
  const float dy[3] = {1.0f, -2.0f, 0.5f};
  std::vector<float> g(net.nparams(), 0.0f), dx(3);
  backward_batch(net, ws, dy, g.data(), dx.data());
  CHECK(all_finite(g.data(), net.nparams()));
  CHECK(all_finite(dx.data(), 3));
}

TEST_CASE("fast forward and backward equal the naive reference", "[nn]") {
  const float tol = 1e-4f;  // float accumulation order differs between Eigen and the loops
  for (Activation act : {Activation::kRelu, Activation::kTanh, Activation::kElu,
                         Activation::kLayerNormTanh, Activation::kLayerNormElu}) {
    INFO(activation_name(act));
    Rng rng(7, Stream::kTest, static_cast<int>(act));
    Mlp net = make_net(rng, act, Activation::kLinear);
    const int batch = 17;
    auto x = random_vector(rng, batch * net.nin());
    std::vector<float> y_fast(batch * net.nout()), y_ref(batch * net.nout());
    MlpWorkspace ws;
    forward_batch(net, x.data(), batch, ws, y_fast.data());
    reference::forward(net, x.data(), batch, y_ref.data());
    CHECK(max_abs_diff(y_fast, y_ref) < tol);

    // single-input path equals the batch path
    std::vector<float> y1(net.nout());
    net.forward(x.data() + 3 * net.nin(), y1.data());
    for (int o = 0; o < net.nout(); ++o) CHECK(std::abs(y1[o] - y_fast[3 * net.nout() + o]) < tol);

    auto dy = random_vector(rng, batch * net.nout());
    std::vector<float> g_fast(net.nparams(), 0.0f), g_ref(net.nparams(), 0.0f);
    std::vector<float> dx_fast(batch * net.nin()), dx_ref(batch * net.nin());
    backward_batch(net, ws, dy.data(), g_fast.data(), dx_fast.data());
    reference::backward(net, x.data(), batch, dy.data(), g_ref.data(), dx_ref.data());
    CHECK(max_abs_diff(g_fast, g_ref) < tol);
    CHECK(max_abs_diff(dx_fast, dx_ref) < tol);
  }
}

TEST_CASE("backward equals central finite differences", "[nn]") {
  // loss = sum_j c_j * y_j; computed in double through the reference to keep FD noise low
  const auto layers = GENERATE(std::vector<Activation>{Activation::kTanh, Activation::kTanh,
                                                       Activation::kLinear},
                               std::vector<Activation>{Activation::kLayerNormTanh,
                                                       Activation::kLayerNormElu,
                                                       Activation::kElu});
  Mlp net({4, 8, 6, 3}, layers);
  INFO(net.describe());
  Rng rng(11);
  net.init(rng);
  for (int l = 0; l < net.nlayers(); ++l)
    if (layer_normed(net.activation(l)))
      for (int i = 0; i < net.nout(l); ++i) net.params()[net.norm_offset(l) + i] = 0.8f + 0.1f * i;
  const int batch = 5;
  auto x = random_vector(rng, batch * net.nin());
  auto c = random_vector(rng, batch * net.nout());
  auto loss = [&](const Mlp& n) {
    std::vector<float> y(batch * n.nout());
    reference::forward(n, x.data(), batch, y.data());
    double s = 0.0;
    for (size_t i = 0; i < y.size(); ++i) s += static_cast<double>(c[i]) * y[i];
    return s;
  };
  MlpWorkspace ws;
  forward_batch(net, x.data(), batch, ws);
  std::vector<float> g(net.nparams(), 0.0f);
  backward_batch(net, ws, c.data(), g.data());
  const float h = 1e-2f;
  int checked = 0;
  for (int i = 0; i < net.nparams(); i += 3) {
    Mlp plus = net, minus = net;
    plus.params()[i] += h;
    minus.params()[i] -= h;
    double fd = (loss(plus) - loss(minus)) / (2.0 * h);
    // tolerance: O(h^2) truncation with tanh curvature plus float rounding of the forward pass
    CHECK(std::abs(fd - g[i]) < 2e-3 + 2e-3 * std::abs(fd));
    ++checked;
  }
  CHECK(checked > 20);
}

TEST_CASE("Adam learns a small regression problem", "[nn]") {
  // y = sin(2 x0) + 0.5 x1 on [-1,1]^2
  Rng rng(3);
  Mlp net({2, 32, 32, 1}, {Activation::kTanh, Activation::kTanh, Activation::kLinear});
  net.init(rng);
  Adam opt(net.nparams(), AdamConfig{3e-3});
  const int batch = 64;
  std::vector<float> x(2 * batch), t(batch), dy(batch), g(net.nparams());
  MlpWorkspace ws;
  auto sample = [&]() {
    for (int j = 0; j < batch; ++j) {
      x[2 * j] = static_cast<float>(rng.uniform(-1, 1));
      x[2 * j + 1] = static_cast<float>(rng.uniform(-1, 1));
      t[j] = std::sin(2.0f * x[2 * j]) + 0.5f * x[2 * j + 1];
    }
  };
  auto mse = [&]() {
    const Eigen::MatrixXf& y = forward_batch(net, x.data(), batch, ws);
    double s = 0;
    for (int j = 0; j < batch; ++j) s += (y(0, j) - t[j]) * (y(0, j) - t[j]);
    return s / batch;
  };
  sample();
  const double before = mse();
  for (int it = 0; it < 2000; ++it) {
    sample();
    const Eigen::MatrixXf& y = forward_batch(net, x.data(), batch, ws);
    for (int j = 0; j < batch; ++j) dy[j] = 2.0f * (y(0, j) - t[j]) / batch;
    std::fill(g.begin(), g.end(), 0.0f);
    backward_batch(net, ws, dy.data(), g.data());
    opt.step(net.params(), g.data());
  }
  sample();
  const double after = mse();
  INFO("mse before " << before << " after " << after);
  CHECK(after < 0.01);
  CHECK(after < before * 0.05);
}

TEST_CASE("SGD follows its schedule; soft update and clipping do what they say", "[nn]") {
  std::vector<float> p = {1.0f, -2.0f}, g = {0.5f, 0.5f};
  Sgd sgd(2, 0.1);
  sgd.set_schedule([](int64_t step) { return step == 0 ? 0.1 : 0.01; });
  sgd.step(p.data(), g.data());
  CHECK(p[0] == Approx(0.95f));
  sgd.step(p.data(), g.data());
  CHECK(p[0] == Approx(0.945f));
  CHECK(sgd.lr() == Approx(0.01));

  std::vector<float> a = {1.0f, 2.0f}, b = {3.0f, -2.0f};
  soft_update(a.data(), b.data(), 2, 0.3f);  // 0.3*a + 0.7*b
  CHECK(a[0] == Approx(2.4f));
  CHECK(a[1] == Approx(-0.8f));

  std::vector<float> v = {3.0f, 4.0f};
  CHECK(clip_grad_norm(v.data(), 2, 1.0f) == Approx(5.0f));
  CHECK(std::hypot(v[0], v[1]) == Approx(1.0f).epsilon(1e-4));
}
