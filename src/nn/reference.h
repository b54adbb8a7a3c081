// naive loop kernels, kept beside the fast Eigen path as the reference the tests compare with
#pragma once
#include <vector>

#include "nn/mlp.h"

namespace superl::reference {

// x (batch, nin) row-major -> y (batch, nout); acts (nlayers+1) per-layer activations kept
void forward(const Mlp& net, const float* x, int batch, float* y,
             std::vector<std::vector<float>>* acts = nullptr);
// adds d loss/d params into grad; dx (batch, nin) if given
void backward(const Mlp& net, const float* x, int batch, const float* dy, float* grad,
              float* dx = nullptr);

}  // namespace superl::reference
