// the linear programme of a branch-and-bound leaf (verify/bab.h), solved by GLPK's simplex.
//
// a leaf is a region where every ReLU has a fixed phase, so the network is affine there and the
// question "is there an x in the box where these strict linear inequalities all hold?" is one
// LP with a common slack t:
//
//     max t   s.t.   g_r . x + s_r t <= h_r  (every row r),   lo <= x <= hi,   t_floor <= t <= 1
//
// with s_r = 1 for the strict inequalities (every row, unless told otherwise) and s_r = 0 for
// plain ones (a relaxation's constraints, verify/bab.h), and t_floor low enough that every x of
// the box meets the rows with slack at t = t_floor (it is computed from their interval bounds
// over the box). The LP has an optimum whenever some x meets the plain rows; when none does,
// the solver reports no optimum and the answer is unknown. The answer:
//   positive      t* > kSlackTolerance: x* satisfies every inequality strictly (the caller
//                 checks it concretely with a forward pass)
//   nonpositive   an upper bound U on t*, from the row duals lambda >= 0 by weak duality, is at
//                 most kSlackTolerance: no x satisfies every row with slack above the tolerance.
//                 For any lambda >= 0 and any feasible (x, t),
//                   t <= lambda.h + (1 - lambda.s) t - (g^T lambda) . x
//                     <= lambda.h + max over t of (1 - lambda.s) t + sum_i max over x_i of
//                        -(g^T lambda)_i x_i,
//                 so U is a bound whatever the solver's rounding did to lambda; only U's own
//                 few double operations round (~1e-15 of the rows' scale, far below the
//                 tolerance).
//   unknown       neither (t* is within the tolerance of 0 but the dual bound does not confirm
//                 it, or the solver failed): the caller counts the leaf undecided
// the tolerance is in the rows' own units (Q-value differences, pre-activations): a region whose
// every inequality holds by less than 1e-9 is far inside the float policy's own rounding.
#pragma once
#include <Eigen/Core>
#include <vector>

namespace superl {

constexpr double kSlackTolerance = 1e-9;

enum class LpAnswer { kPositive = 0, kNonPositive = 1, kUnknown = 2 };

struct SlackLpResult {
  LpAnswer answer = LpAnswer::kUnknown;
  double slack = 0.0;          // t* as the solver reports it
  double dual_bound = 0.0;     // U, the certified upper bound on t*
  std::vector<double> x;       // (n) the optimum's x
};

// g (m, n), h (m), the box lo/hi (n each); m >= 1; slack (m) the s_r, nullptr: all 1.
// Thread-safe: each call makes and frees its own problem (GLPK keeps one environment per thread)
SlackLpResult solve_slack_lp(const Eigen::MatrixXd& g, const Eigen::VectorXd& h, const double* lo,
                             const double* hi, const double* slack = nullptr);

}  // namespace superl
