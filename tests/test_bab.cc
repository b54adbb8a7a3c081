// the complete verifier: the LP leaf on hand-built cases, branch-and-bound on ReLU phases
// against exhaustive enumeration of the phases, a property input bisection cannot decide but
// ReLU splitting can, the counting bound's coverage, and thread-count invariance.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "core/rng.h"
#include "nn/mlp.h"
#include "verify/bab.h"
#include "verify/lp.h"
#include "verify/network.h"
#include "verify/property.h"
#include "verify/verifier.h"

using namespace superl;

namespace {

TaskInfo box_info(int nobs, int nact, double lo, double hi, bool discrete = true) {
  TaskInfo info;
  info.name = "box";
  info.nobs = nobs;
  info.nact = nact;
  info.discrete = discrete;
  info.obs_low.assign(nobs, static_cast<float>(lo));
  info.obs_high.assign(nobs, static_cast<float>(hi));
  for (int i = 0; i < nobs; ++i) info.obs_names.push_back("x" + std::to_string(i));
  for (int a = 0; a < nact; ++a) info.action_names.push_back("a" + std::to_string(a));
  return info;
}

Property allowed_property(const TaskInfo& info, const std::string& allowed,
                          const std::string& input = "") {
  return parse_property("name = 'p'\ntask = 'box'\n" + input + "[output]\nallowed = " + allowed +
                            "\n",
                        "p", info);
}

VerifyNet random_relu_net(Rng& rng, const std::vector<int>& sizes) {
  std::vector<Activation> acts(sizes.size() - 2, Activation::kRelu);
  acts.push_back(Activation::kLinear);
  Mlp m(sizes, acts);
  m.init(rng);
  for (int l = 0; l < m.nlayers(); ++l)
    for (int j = 0; j < m.nout(l); ++j)
      m.params()[m.bias_offset(l) + j] = static_cast<float>(rng.uniform(-0.5, 0.5));
  return verify_net_from_mlp(m);
}

// brute force: whether the strict conjunction {R_r y(x) < m_r} of a question meets the box, by
// one LP per phase pattern of every hidden neuron (each neuron's sign a constraint, with the
// common slack)
bool enumerate_phases(const VerifyNet& net, const BabQuestion& q, const double* lo,
                      const double* hi) {
  const int L = net.nlayers(), nin = net.nin();
  int nh = 0;
  for (int l = 0; l < L - 1; ++l) nh += net.sizes[l + 1];
  for (long pattern = 0; pattern < (1L << nh); ++pattern) {
    Eigen::MatrixXd F = Eigen::MatrixXd::Identity(nin, nin);
    Eigen::VectorXd f = Eigen::VectorXd::Zero(nin);
    std::vector<Eigen::RowVectorXd> g;
    std::vector<double> h;
    int bit = 0;
    for (int l = 0; l < L - 1; ++l) {
      Eigen::MatrixXd Z = net.weight[l] * F;
      Eigen::VectorXd z = net.weight[l] * f + net.bias[l];
      for (int j = 0; j < net.sizes[l + 1]; ++j, ++bit) {
        if (pattern >> bit & 1) {  // active: z >= t
          g.push_back(-Z.row(j));
          h.push_back(z(j));
        } else {  // inactive: z <= -t
          g.push_back(Z.row(j));
          h.push_back(-z(j));
          Z.row(j).setZero();
          z(j) = 0.0;
        }
      }
      F = Z;
      f = z;
    }
    const Eigen::MatrixXd Y = net.weight[L - 1] * F;
    const Eigen::VectorXd y = net.weight[L - 1] * f + net.bias[L - 1];
    for (int r = 0; r < q.nbase; ++r) {
      g.push_back(q.rows.row(r) * Y);
      h.push_back(q.margins[r] - q.rows.row(r).dot(y));
    }
    Eigen::MatrixXd G(static_cast<int>(g.size()), nin);
    Eigen::VectorXd H(static_cast<int>(h.size()));
    for (size_t r = 0; r < g.size(); ++r) {
      G.row(r) = g[r];
      H(r) = h[r];
    }
    const SlackLpResult res = solve_slack_lp(G, H, lo, hi);
    REQUIRE(res.answer != LpAnswer::kUnknown);
    if (res.answer == LpAnswer::kPositive) return true;
  }
  return false;
}

}  // namespace

TEST_CASE("the slack LP: feasible, infeasible and degenerate cases", "[verify][bab]") {
  const double lo[2] = {0.0, 0.0}, hi[2] = {1.0, 1.0};
  Eigen::MatrixXd g(1, 2);
  Eigen::VectorXd h(1);
  SECTION("feasible: x0 + x1 < 1.5 in the unit square, slack 1.5 at the origin (capped at 1)") {
    g << 1.0, 1.0;
    h << 1.5;
    const SlackLpResult r = solve_slack_lp(g, h, lo, hi);
    CHECK(r.answer == LpAnswer::kPositive);
    CHECK(r.slack == Approx(1.0));
    CHECK(r.dual_bound >= r.slack - 1e-12);
  }
  SECTION("infeasible: x0 < -0.5 and x1 < 2 in the unit square; the dual bound proves it") {
    Eigen::MatrixXd g2(2, 2);
    Eigen::VectorXd h2(2);
    g2 << 1.0, 0.0, 0.0, 1.0;
    h2 << -0.5, 2.0;
    const SlackLpResult r = solve_slack_lp(g2, h2, lo, hi);
    CHECK(r.answer == LpAnswer::kNonPositive);
    CHECK(r.slack == Approx(-0.5));
    CHECK(r.dual_bound == Approx(-0.5));
  }
  SECTION("degenerate: x0 < 0 and -x0 < 0 meet only on a face; t* = 0 is not positive") {
    Eigen::MatrixXd g2(3, 2);
    Eigen::VectorXd h2(3);
    g2 << 1.0, 0.0, -1.0, 0.0, 1.0, -1.0;  // x0 < 0, -x0 < 0, x0 - x1 < 0 (redundant at 0)
    h2 << 0.0, 0.0, 0.0;
    const SlackLpResult r = solve_slack_lp(g2, h2, lo, hi);
    CHECK(r.answer == LpAnswer::kNonPositive);
    CHECK(std::abs(r.slack) < 1e-12);
    CHECK(r.dual_bound <= kSlackTolerance);
    CHECK(r.dual_bound >= -1e-12);
  }
  SECTION("a fixed input (zero width) is a fixed column") {
    const double plo[2] = {0.25, 0.0}, phi[2] = {0.25, 1.0};
    g << 1.0, 1.0;
    h << 0.5;  // x1 < 0.25
    const SlackLpResult r = solve_slack_lp(g, h, plo, phi);
    CHECK(r.answer == LpAnswer::kPositive);
    CHECK(r.x[0] == 0.25);
    CHECK(r.slack == Approx(0.25));
  }
}

TEST_CASE("branch-and-bound answers as exhaustive enumeration of the ReLU phases",
          "[verify][bab]") {
  Rng rng(41, Stream::kTest);
  int found = 0, empty = 0;
  long lps = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const int nin = 2 + trial % 2;
    const VerifyNet net = random_relu_net(rng, {nin, 5, 4, 3});
    // discrete properties, and every fourth trial a continuous one with two requirements
    const bool continuous = trial % 4 == 3;
    const TaskInfo info = box_info(nin, 3, -1.0, 1.0, !continuous);
    const Property p =
        continuous
            ? parse_property("name = 'c'\ntask = 'box'\n[[output.require]]\n"
                             "coeffs = { a0 = 1.0, a1 = -1.0 }\ngreater_than = 0.1\n"
                             "[[output.require]]\ncoeffs = { a2 = 1.0 }\n"
                             "greater_than = -0.3\n",
                             "c", info)
            : allowed_property(info, trial % 3 == 0 ? "[0, 2]" : "[1]");
    const CompiledProperty cp = compile_property(p, 3);
    BabSolver solver(net, cp);
    const BabQuestions qs = bab_questions(cp);
    std::vector<double> lo(nin), hi(nin), point, out;
    for (int i = 0; i < nin; ++i) {
      const double c = rng.uniform(-0.6, 0.6), r = rng.uniform(0.05, 0.4);
      lo[i] = c - r;
      hi[i] = c + r;
    }
    for (bool holding : {false, true}) {
      bool expect = false;
      for (const BabQuestion& q : holding ? qs.holding : qs.violation)
        expect |= enumerate_phases(net, q, lo.data(), hi.data());
      BabCounters counters;
      const BabAnswer a =
          solver.search(holding, lo.data(), hi.data(), 100000, &point, &out, &counters);
      INFO("trial " << trial << (holding ? " holding" : " violation"));
      REQUIRE(a != BabAnswer::kUnknown);
      lps += counters.lps;
      CHECK((a == BabAnswer::kFound) == expect);
      if (a == BabAnswer::kFound) {
        ++found;
        // the point is in the box and has the verdict asked for
        for (int i = 0; i < nin; ++i) CHECK((point[i] >= lo[i] && point[i] <= hi[i]));
        std::vector<double> y(3);
        net.forward(point.data(), y.data());
        CHECK(holds_at(cp, y.data()) == holding);
      } else {
        ++empty;
      }
    }
  }
  // both answers occur, so neither is the default
  CHECK(found >= 10);
  CHECK(empty >= 10);
  CHECK(lps > 0);  // and some answers came from LP leaves
}

TEST_CASE("ReLU splitting proves what input bisection cannot", "[verify][bab]") {
  // Q_0 = relu(x - 1/3) - relu(x - 1/3) + 0.01 (two separate neurons with the same weights),
  // Q_1 = 0: Q_0 > Q_1 everywhere, so the property "greedy 0" holds on [0, 1]. A box holding
  // 1/3 (never a dyadic point) leaves both neurons unstable, and their relaxations do not
  // cancel: the bound of Q_0 - Q_1 is about 0.01 - width / 2 there.
  Mlp m({1, 2, 2}, {Activation::kRelu, Activation::kLinear});
  float* w = m.params();
  MatrixMap w0 = m.weight(0, w);
  VectorMap b0 = m.bias(0, w);
  w0 << 1, 1;
  b0 << -1.0f / 3, -1.0f / 3;
  MatrixMap w1 = m.weight(1, w);
  VectorMap b1 = m.bias(1, w);
  w1 << 1, -1, 0, 0;
  b1 << 0.01f, 0.0f;
  const VerifyNet net = verify_net_from_mlp(m);
  const TaskInfo info = box_info(1, 2, 0.0, 1.0);
  const Property p = allowed_property(info, "[0]");
  VerifierOptions opt;
  opt.depth = 4;  // boxes of width 1/16 > 0.02
  const VerifyResult bisect = verify_property(net, p, opt);
  CHECK(bisect.undecided_pct > 0.0);
  CHECK(bisect.verdict == "undecided");
  opt.bab = true;
  opt.bab_from = 0;
  opt.depth = 0;  // no input split at all
  const VerifyResult bab = verify_property(net, p, opt);
  CHECK(bab.verdict == "safe");
  CHECK(bab.safe_pct == 100.0);
  CHECK(bab.boxes == 1);
  // the root, then one neuron split: each child's bounds (the interval ones intersected with
  // the linear ones) prove it
  CHECK(bab.domains == 3);
}

TEST_CASE("the Clopper-Pearson interval matches known values", "[verify][bab]") {
  double lo, hi;
  // scipy.stats.beta.ppf(0.025, 5, 96) and beta.ppf(0.975, 6, 95)
  clopper_pearson(5, 100, 0.95, &lo, &hi);
  CHECK(lo == Approx(0.0164318792).epsilon(1e-8));
  CHECK(hi == Approx(0.1128349111).epsilon(1e-8));
  // the closed forms at the ends: (alpha/2)^(1/n)
  clopper_pearson(0, 100, 0.95, &lo, &hi);
  CHECK(lo == 0.0);
  CHECK(hi == Approx(1.0 - std::pow(0.025, 0.01)).epsilon(1e-9));
  clopper_pearson(100, 100, 0.95, &lo, &hi);
  CHECK(lo == Approx(std::pow(0.025, 0.01)).epsilon(1e-9));
  CHECK(hi == 1.0);
  // large counts, as the verifier draws them: beta.ppf(0.005, 30000, 70001) and
  // beta.ppf(0.995, 30001, 70000)
  clopper_pearson(30000, 100000, 0.99, &lo, &hi);
  CHECK(lo == Approx(0.2962718641).epsilon(1e-8));
  CHECK(hi == Approx(0.3037471974).epsilon(1e-8));
}

TEST_CASE("the counting bound covers a known violation rate at its confidence",
          "[verify][bab]") {
  // Q_0 = x, Q_1 = 0 on [-0.3, 0.7], allowed {0}: violated exactly where x < 0, 30% of the box.
  // Bisection to depth 3 proves most of it; the box around 0 stays open, and the bound is the
  // proved volume plus that box's sampled share.
  Mlp m({1, 2}, {Activation::kLinear});
  float* w = m.params();
  MatrixMap w0 = m.weight(0, w);
  VectorMap b0 = m.bias(0, w);
  w0 << 1, 0;
  b0 << 0.0f, 0.0f;
  const VerifyNet net = verify_net_from_mlp(m);
  const TaskInfo info = box_info(1, 2, -0.3, 0.7);
  const Property p = allowed_property(info, "[0]");
  VerifierOptions opt;
  opt.depth = 3;
  opt.samples = 200;
  opt.confidence = 0.99;
  int covered = 0;
  const int seeds = 300;
  double open = 0.0;
  for (int s = 1; s <= seeds; ++s) {
    opt.sample_seed = s;
    const VerifyResult r = verify_property(net, p, opt);
    open = r.undecided_pct;
    covered += r.counting_low_pct <= 30.0 && 30.0 <= r.counting_high_pct;
  }
  CHECK(open == Approx(12.5));  // one box of the eight
  INFO(covered << " of " << seeds << " intervals hold the true rate");
  // at a true coverage of 0.99 or more, 10 misses in 300 has probability about 1e-3
  CHECK(covered >= seeds - 10);
  // and a box with nothing open gives the exact volume
  opt.depth = 0;
  const Property half = allowed_property(info, "[0]", "[input]\nx0 = [0.1, 0.5]\n");
  const VerifyResult exact = verify_property(net, half, opt);
  CHECK(exact.safe_pct == 100.0);
  CHECK(exact.counting_low_pct == 0.0);
  CHECK(exact.counting_high_pct == 0.0);
}

TEST_CASE("branch-and-bound results do not depend on the thread count", "[verify][bab]") {
  Rng rng(43, Stream::kTest);
  const VerifyNet net = random_relu_net(rng, {6, 16, 16, 4});
  const TaskInfo info = box_info(6, 4, 0.0, 1.0);
  const Property p = allowed_property(info, "[1, 2]");
  VerifierOptions opt;
  opt.bab = true;
  opt.bab_from = 2;
  opt.bab_budget = 50;
  opt.depth = 8;
  opt.batch = 8;
  opt.samples = 5000;
  opt.threads = 1;
  const VerifyResult a = verify_property(net, p, opt);
  opt.threads = 2;
  const VerifyResult b = verify_property(net, p, opt);
  INFO(a.boxes << " boxes, " << a.domains << " domains");
  REQUIRE(a.domains > 20);
  CHECK(a.boxes == b.boxes);
  CHECK(a.domains == b.domains);
  CHECK(a.lps == b.lps);
  CHECK(a.violated_pct == b.violated_pct);
  CHECK(a.mixed_pct == b.mixed_pct);
  CHECK(a.safe_pct == b.safe_pct);
  CHECK(a.undecided_pct == b.undecided_pct);
  CHECK(a.counting_low_pct == b.counting_low_pct);
  CHECK(a.counting_high_pct == b.counting_high_pct);
  CHECK(a.verdict == b.verdict);
  REQUIRE(a.counterexamples.size() == b.counterexamples.size());
  for (size_t i = 0; i < a.counterexamples.size(); ++i)
    CHECK(a.counterexamples[i].input == b.counterexamples[i].input);
  CHECK(a.violated_pct + a.mixed_pct + a.safe_pct + a.undecided_pct ==
        Approx(100.0).epsilon(1e-12));
  // a domain limit stops after the batch that reaches it, the same on any thread count
  opt.max_domains = a.domains / 3;
  const VerifyResult c = verify_property(net, p, opt);
  opt.threads = 1;
  const VerifyResult d = verify_property(net, p, opt);
  CHECK(c.hit_domain_limit);
  CHECK(c.domains == d.domains);
  CHECK(c.undecided_pct == d.undecided_pct);
}
