#include "verify/lp.h"

#include <glpk.h>

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace superl {

namespace {

// GLPK reports through its terminal hook; the verifier prints its own messages
int silent(void*, const char*) { return 1; }

}  // namespace

SlackLpResult solve_slack_lp(const Eigen::MatrixXd& g, const Eigen::VectorXd& h, const double* lo,
                             const double* hi, const double* slack) {
  const int m = static_cast<int>(g.rows()), n = static_cast<int>(g.cols());
  SUPERL_CHECK(m >= 1 && h.size() == m, "slack LP has rows and one right-hand side each");
  glp_term_hook(silent, nullptr);
  // t_floor: every x of the box satisfies g_r x + t <= h_r once t <= h_r - max_box g_r x
  auto s = [slack](int r) { return slack ? slack[r] : 1.0; };
  double floor = -1.0;
  for (int r = 0; r < m; ++r) {
    if (s(r) == 0.0) continue;
    double top = 0.0;
    for (int i = 0; i < n; ++i) top += std::max(g(r, i) * lo[i], g(r, i) * hi[i]);
    floor = std::min(floor, h(r) - top - 1.0);
  }
  glp_prob* lp = glp_create_prob();
  glp_set_obj_dir(lp, GLP_MAX);
  glp_add_rows(lp, m);
  glp_add_cols(lp, n + 1);  // x_1 .. x_n, then t
  for (int r = 0; r < m; ++r) glp_set_row_bnds(lp, r + 1, GLP_UP, 0.0, h(r));
  for (int i = 0; i < n; ++i) {
    if (hi[i] > lo[i])
      glp_set_col_bnds(lp, i + 1, GLP_DB, lo[i], hi[i]);
    else
      glp_set_col_bnds(lp, i + 1, GLP_FX, lo[i], lo[i]);
  }
  glp_set_col_bnds(lp, n + 1, GLP_DB, floor, 1.0);
  glp_set_obj_coef(lp, n + 1, 1.0);
  // the constraint matrix, 1-based triplets (GLPK ignores index 0)
  std::vector<int> ia(1), ja(1);
  std::vector<double> ar(1);
  for (int r = 0; r < m; ++r) {
    for (int i = 0; i < n; ++i)
      if (g(r, i) != 0.0) {
        ia.push_back(r + 1);
        ja.push_back(i + 1);
        ar.push_back(g(r, i));
      }
    if (s(r) != 0.0) {
      ia.push_back(r + 1);
      ja.push_back(n + 1);
      ar.push_back(s(r));
    }
  }
  glp_load_matrix(lp, static_cast<int>(ia.size()) - 1, ia.data(), ja.data(), ar.data());
  glp_smcp parm;
  glp_init_smcp(&parm);
  parm.msg_lev = GLP_MSG_OFF;
  parm.presolve = GLP_OFF;  // the duals of the rows as given
  parm.it_lim = 100000;     // a deterministic limit (time limits are not)
  glp_scale_prob(lp, GLP_SF_AUTO);
  const int rc = glp_simplex(lp, &parm);
  SlackLpResult res;
  if (rc != 0 || glp_get_status(lp) != GLP_OPT) {
    glp_delete_prob(lp);
    return res;  // unknown
  }
  res.slack = glp_get_obj_val(lp);
  res.x.resize(n);
  for (int i = 0; i < n; ++i) res.x[i] = glp_get_col_prim(lp, i + 1);
  // weak duality with lambda clipped to >= 0 (any such lambda gives a valid bound)
  Eigen::VectorXd lambda(m);
  for (int r = 0; r < m; ++r) lambda(r) = std::max(0.0, glp_get_row_dual(lp, r + 1));
  glp_delete_prob(lp);
  const Eigen::VectorXd coef = -(g.transpose() * lambda);  // of x in the Lagrangian
  double tcoef = 1.0;
  for (int r = 0; r < m; ++r) tcoef -= lambda(r) * s(r);
  double bound = lambda.dot(h) + std::max(tcoef * floor, tcoef * 1.0);
  for (int i = 0; i < n; ++i) bound += std::max(coef(i) * lo[i], coef(i) * hi[i]);
  res.dual_bound = bound;
  if (res.slack > kSlackTolerance)
    res.answer = LpAnswer::kPositive;
  else if (bound <= kSlackTolerance)
    res.answer = LpAnswer::kNonPositive;
  return res;
}

}  // namespace superl
