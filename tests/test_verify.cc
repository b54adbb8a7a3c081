// the verifier: bounds are sound (they contain every sampled output), the fast interval path
// equals its naive reference, symbolic is never looser than interval, the bisection's answer
// brackets a known violation area and converges to it, regions reported safe really are,
// sampled violation rates fall in [violated, violated + undecided], property files are
// validated with clear messages, and the dueling fold is exact.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/rng.h"
#include "nn/mlp.h"
#include "run/algorithms.h"
#include "rl/rainbow/rainbow.h"
#include "sim/registry.h"
#include "verify/bounds.h"
#include "verify/network.h"
#include "verify/property.h"
#include "verify/verifier.h"
#include "cli/verify.h"
#include "run_helpers.h"

using namespace superl;

namespace {

// bounds are computed in double from the same double weights as the sampled forward: the
// only slack needed is double rounding
constexpr double kSoundTol = 1e-9;

Mlp random_mlp(Rng& rng, std::vector<int> sizes, std::vector<Activation> acts, double scale = 1.0) {
  Mlp m(sizes, acts);
  m.init(rng);
  for (int i = 0; i < m.nparams(); ++i) m.params()[i] *= static_cast<float>(scale);
  for (int l = 0; l < m.nlayers(); ++l)
    for (int j = 0; j < m.nout(l); ++j)
      m.params()[m.bias_offset(l) + j] = static_cast<float>(rng.uniform(-0.5, 0.5));
  return m;
}

// a random network of a random shape from a small menu, relu and tanh hidden layers, linear or
// tanh outputs
Mlp random_network(Rng& rng, int trial) {
  const int nin = 2 + static_cast<int>(rng.below(4));
  const int nout = 2 + static_cast<int>(rng.below(3));
  const int hidden = 1 + static_cast<int>(rng.below(3));
  std::vector<int> sizes = {nin};
  std::vector<Activation> acts;
  for (int h = 0; h < hidden; ++h) {
    sizes.push_back(3 + static_cast<int>(rng.below(10)));
    acts.push_back(rng.below(2) ? Activation::kRelu : Activation::kTanh);
  }
  sizes.push_back(nout);
  acts.push_back(trial % 3 == 0 ? Activation::kTanh : Activation::kLinear);
  return random_mlp(rng, sizes, acts, 0.5 + 1.5 * rng.uniform());
}

void random_box(Rng& rng, int n, std::vector<double>& lo, std::vector<double>& hi) {
  lo.resize(n);
  hi.resize(n);
  for (int i = 0; i < n; ++i) {
    const double c = rng.uniform(-1, 1), r = rng.uniform(0.0, 0.7);
    lo[i] = c - r;
    hi[i] = c + r;
  }
}

// objectives: every output alone, then every pairwise difference
Eigen::MatrixXd identity_and_differences(int nout) {
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(nout + nout * (nout - 1), nout);
  int r = 0;
  for (int o = 0; o < nout; ++o) c(r++, o) = 1.0;
  for (int a = 0; a < nout; ++a)
    for (int b = 0; b < nout; ++b)
      if (a != b) {
        c(r, a) = 1.0;
        c(r++, b) = -1.0;
      }
  return c;
}

// a task info for property tests, shaped like the indoor task
TaskInfo indoor_like() {
  TaskInfo info;
  info.name = "indoor";
  info.nobs = 21;
  info.nact = 5;
  info.discrete = true;
  info.obs_low.assign(21, 0.0f);
  info.obs_high.assign(21, 1.0f);
  info.obs_low[20] = -1.0f;
  for (int i = 0; i < 19; ++i) info.obs_names.push_back("laser_" + std::to_string(i));
  info.obs_names.push_back("target_distance");
  info.obs_names.push_back("target_bearing");
  info.action_names = {"turn_-90", "turn_-45", "turn_0", "turn_45", "turn_90"};
  return info;
}

TaskInfo box_task(const std::string& name, int nobs, int nact, bool discrete, double lo,
                  double hi) {
  TaskInfo info;
  info.name = name;
  info.nobs = nobs;
  info.nact = nact;
  info.discrete = discrete;
  info.obs_low.assign(nobs, static_cast<float>(lo));
  info.obs_high.assign(nobs, static_cast<float>(hi));
  for (int i = 0; i < nobs; ++i) info.obs_names.push_back("x" + std::to_string(i));
  for (int a = 0; a < nact; ++a) info.action_names.push_back("a" + std::to_string(a));
  return info;
}

std::string error_of(const std::string& toml, const TaskInfo& info) {
  return test::error_message([&] { parse_property(toml, "t.toml", info); });
}

// the hand-built 2-input network: Q_0 = |x - 0.5| + |y - 0.5| (four ReLUs), Q_1 = 0.3.
// Allowed {0}: violated where Q_1 > Q_0, the diamond |x - 0.5| + |y - 0.5| < 0.3 of area
// 2 * 0.3^2 = 0.18 in the unit square.
VerifyNet diamond_net() {
  Mlp m({2, 4, 2}, {Activation::kRelu, Activation::kLinear});
  float* p = m.params();
  MatrixMap w0 = m.weight(0, p);
  VectorMap b0 = m.bias(0, p);
  w0 << 1, 0, -1, 0, 0, 1, 0, -1;
  b0 << -0.5f, 0.5f, -0.5f, 0.5f;
  MatrixMap w1 = m.weight(1, p);
  VectorMap b1 = m.bias(1, p);
  w1 << 1, 1, 1, 1, 0, 0, 0, 0;
  b1 << 0.0f, 0.3f;
  return verify_net_from_mlp(m);
}

Property diamond_property() {
  TaskInfo info = box_task("square", 2, 2, true, 0.0, 1.0);
  return parse_property("name = 'diamond'\ntask = 'square'\n[output]\nallowed = [0]\n", "d", info);
}

// sampled estimates must lie in [violated, violated + undecided] up to sampling noise
void check_rate_bracket(const VerifyNet& net, const Property& p, const VerifyResult& r, Rng& rng,
                        int samples) {
  const CompiledProperty cp = compile_property(p, net.nout());
  std::vector<double> x(net.nin()), y(net.nout());
  int violations = 0;
  for (int s = 0; s < samples; ++s) {
    for (int i = 0; i < net.nin(); ++i) x[i] = rng.uniform(p.lo[i], p.hi[i]);
    net.forward(x.data(), y.data());
    violations += !holds_at(cp, y.data());
  }
  const double rate = 100.0 * violations / samples;
  // 5 standard deviations of a binomial proportion at worst (p = 0.5), in percent
  const double tol = 5.0 * 100.0 * 0.5 / std::sqrt(static_cast<double>(samples));
  INFO("sampled " << rate << "% violated; verifier " << r.violated_pct << "% violated, "
                  << r.undecided_pct << "% undecided");
  CHECK(rate >= r.violated_pct - tol);
  CHECK(rate <= r.violated_pct + r.undecided_pct + tol);
}

}  // namespace

TEST_CASE("fast interval bounds equal the naive reference", "[verify]") {
  Rng rng(11, Stream::kTest);
  double worst = 0.0;
  for (int trial = 0; trial < 60; ++trial) {
    const VerifyNet net = verify_net_from_mlp(random_network(rng, trial));
    const Eigen::MatrixXd c = identity_and_differences(net.nout());
    Bounder bounder(net, c);
    std::vector<double> lo, hi;
    random_box(rng, net.nin(), lo, hi);
    std::vector<double> fl(c.rows()), fu(c.rows()), rl(c.rows()), ru(c.rows());
    bounder.bound(BoundMethod::kInterval, lo.data(), hi.data(), fl.data(), fu.data());
    std::vector<std::vector<double>> xlo, xhi;
    interval_bounds_reference(net, c, lo.data(), hi.data(), xlo, xhi, rl.data(), ru.data());
    for (int l = 0; l <= net.nlayers(); ++l)
      for (int j = 0; j < net.sizes[l]; ++j) {
        const double dl = bounder.post_lower(l)(j) - xlo[l][j];
        const double du = bounder.post_upper(l)(j) - xhi[l][j];
        worst = std::max(worst, std::abs(dl) / (1 + std::abs(xlo[l][j])));
        worst = std::max(worst, std::abs(du) / (1 + std::abs(xhi[l][j])));
      }
    for (int k = 0; k < c.rows(); ++k) {
      worst = std::max(worst, std::abs(fl[k] - rl[k]) / (1 + std::abs(rl[k])));
      worst = std::max(worst, std::abs(fu[k] - ru[k]) / (1 + std::abs(ru[k])));
    }
  }
  // the same sums in a different order (centre/radius against term by term)
  INFO("worst relative difference " << worst);
  CHECK(worst < 1e-12);
}

TEST_CASE("bounds contain every sampled output, for both methods", "[verify]") {
  Rng rng(12, Stream::kTest);
  for (BoundMethod method : {BoundMethod::kInterval, BoundMethod::kSymbolic}) {
    long checked = 0, outside = 0;
    double worst = 0.0;
    for (int trial = 0; trial < 80; ++trial) {
      const VerifyNet net = verify_net_from_mlp(random_network(rng, trial));
      const Eigen::MatrixXd c = identity_and_differences(net.nout());
      Bounder bounder(net, c);
      std::vector<double> lo, hi;
      random_box(rng, net.nin(), lo, hi);
      std::vector<double> lower(c.rows()), upper(c.rows()), x(net.nin()), y(net.nout());
      bounder.bound(method, lo.data(), hi.data(), lower.data(), upper.data());
      for (int s = 0; s < 200; ++s) {
        for (int i = 0; i < net.nin(); ++i) {
          // corners too: where interval arithmetic is tight
          x[i] = s < 8 ? ((s >> (i % 3)) & 1 ? hi[i] : lo[i]) : rng.uniform(lo[i], hi[i]);
        }
        net.forward(x.data(), y.data());
        const Eigen::VectorXd g = c * Eigen::Map<Eigen::VectorXd>(y.data(), net.nout());
        for (int k = 0; k < c.rows(); ++k) {
          ++checked;
          const double excess = std::max(lower[k] - g(k), g(k) - upper[k]);
          worst = std::max(worst, excess);
          outside += excess > kSoundTol;
        }
      }
    }
    INFO(bound_method_name(method) << ": " << outside << " of " << checked
                                   << " sampled objectives outside their bounds, worst excess "
                                   << worst);
    CHECK(checked > 100000);
    CHECK(outside == 0);
  }
}

TEST_CASE("symbolic bounds are never looser than interval bounds, and usually tighter",
          "[verify]") {
  Rng rng(13, Stream::kTest);
  int tighter = 0, trials = 0;
  double worst = 0.0;
  for (int trial = 0; trial < 120; ++trial) {
    const VerifyNet net = verify_net_from_mlp(random_network(rng, trial));
    const Eigen::MatrixXd c = identity_and_differences(net.nout());
    Bounder bounder(net, c);
    std::vector<double> lo, hi;
    random_box(rng, net.nin(), lo, hi);
    std::vector<double> il(c.rows()), iu(c.rows()), sl(c.rows()), su(c.rows());
    bounder.bound(BoundMethod::kInterval, lo.data(), hi.data(), il.data(), iu.data());
    std::vector<Eigen::VectorXd> ilayer_lo, ilayer_hi;
    for (int l = 0; l <= net.nlayers(); ++l) {
      ilayer_lo.push_back(bounder.post_lower(l));
      ilayer_hi.push_back(bounder.post_upper(l));
    }
    bounder.bound(BoundMethod::kSymbolic, lo.data(), hi.data(), sl.data(), su.data());
    double width_i = 0.0, width_s = 0.0;
    for (int k = 0; k < c.rows(); ++k) {
      worst = std::max(worst, il[k] - sl[k]);
      worst = std::max(worst, su[k] - iu[k]);
      width_i += iu[k] - il[k];
      width_s += su[k] - sl[k];
    }
    for (int l = 0; l <= net.nlayers(); ++l) {
      worst = std::max(worst, (ilayer_lo[l] - bounder.post_lower(l)).maxCoeff());
      worst = std::max(worst, (bounder.post_upper(l) - ilayer_hi[l]).maxCoeff());
    }
    ++trials;
    tighter += width_s < width_i * (1.0 - 1e-6);
  }
  INFO("symbolic looser than interval by at most " << worst << "; strictly tighter in " << tighter
                                                   << " of " << trials);
  CHECK(worst <= 1e-12);
  // a method that is never tighter is not symbolic at all
  CHECK(tighter > trials / 2);
}

TEST_CASE("the verifier brackets a known violation area and converges to it", "[verify]") {
  const VerifyNet net = diamond_net();
  const Property p = diamond_property();
  const double exact = 18.0;  // % of the unit square: the diamond's area 2 * 0.3^2
  for (BoundMethod method : {BoundMethod::kInterval, BoundMethod::kSymbolic}) {
    for (SplitRule split : {SplitRule::kWidest, SplitRule::kSmart}) {
      double last_undecided = 101.0;
      for (int depth : {4, 8, 12, 16, 20}) {
        VerifierOptions opt;
        opt.bounds = method;
        opt.split = split;
        opt.depth = depth;
        const VerifyResult r = verify_property(net, p, opt);
        INFO(bound_method_name(method) << " " << split_rule_name(split) << " depth " << depth
                                       << ": violated " << r.violated_pct << "%, undecided "
                                       << r.undecided_pct << "%, safe " << r.safe_pct << "%");
        CHECK(r.violated_pct <= exact + 1e-9);
        CHECK(r.violated_pct + r.undecided_pct >= exact - 1e-9);
        CHECK(r.violated_pct + r.safe_pct + r.undecided_pct == Approx(100.0).epsilon(1e-12));
        CHECK(r.undecided_pct <= last_undecided);
        last_undecided = r.undecided_pct;
        if (depth == 20) CHECK(r.undecided_pct < 1.0);
        if (depth >= 8) {
          // a violated box was found: its centre violates concretely
          REQUIRE(!r.counterexamples.empty());
          const Counterexample& c = r.counterexamples.front();
          CHECK(c.from_violated_box);
          CHECK(std::abs(c.input[0] - 0.5) + std::abs(c.input[1] - 0.5) < 0.3);
          CHECK(c.greedy == 1);
        }
      }
    }
  }
}

TEST_CASE("a continuous property on a tanh network brackets its known violation area", "[verify]") {
  // out_0 = tanh(tanh(x - 0.5 y)), out_1 = tanh(0) = 0 on x in [-1, 1], y in [0, 1]; the
  // requirement out_0 - out_1 > 0 fails where x <= 0.5 y: (1 + 0.25) / 2 = 62.5% of the box
  Mlp m({2, 1, 2}, {Activation::kTanh, Activation::kTanh});
  float* p = m.params();
  m.weight(0, p) << 1.0f, -0.5f;
  m.weight(1, p) << 1.0f, 0.0f;
  const VerifyNet net = verify_net_from_mlp(m);
  TaskInfo info = box_task("plane", 2, 2, false, -1.0, 1.0);
  const Property prop = parse_property(
      "name = 'half'\ntask = 'plane'\n[input]\nx1 = [0.0, 1.0]\n"
      "[[output.require]]\ncoeffs = { a0 = 1.0, a1 = -1.0 }\ngreater_than = 0.0\n",
      "half", info);
  for (BoundMethod method : {BoundMethod::kInterval, BoundMethod::kSymbolic}) {
    VerifierOptions opt;
    opt.bounds = method;
    opt.depth = 18;
    const VerifyResult r = verify_property(net, prop, opt);
    INFO(bound_method_name(method) << ": violated " << r.violated_pct << "%, undecided "
                                   << r.undecided_pct);
    CHECK(r.violated_pct <= 62.5 + 1e-9);
    CHECK(r.violated_pct + r.undecided_pct >= 62.5 - 1e-9);
    CHECK(r.undecided_pct < 2.0);
  }
}

TEST_CASE("regions reported safe hold under dense sampling; sampled rates lie in the bracket",
          "[verify]") {
  Rng rng(14, Stream::kTest);
  for (int trial = 0; trial < 8; ++trial) {
    // discrete: Q over 3 inputs, 4 actions; continuous: 2 tanh outputs
    const bool discrete = trial % 2 == 0;
    const Activation hidden = trial % 4 < 2 ? Activation::kRelu : Activation::kTanh;
    const Mlp m = random_mlp(rng, {3, 8, 8, discrete ? 4 : 2},
                             {hidden, hidden, discrete ? Activation::kLinear : Activation::kTanh});
    const VerifyNet net = verify_net_from_mlp(m);
    const TaskInfo info = box_task("cube", 3, discrete ? 4 : 2, discrete, -1.0, 1.0);
    const std::string out = discrete ? "[output]\nallowed = [0, 2]\n"
                                     : "[[output.require]]\ncoeffs = { a0 = 1.0, a1 = -0.5 }\n"
                                       "greater_than = -0.1\n";
    const Property p =
        parse_property("name = 'p'\ntask = 'cube'\n[input]\nx2 = [-0.5, 0.5]\n" + out, "p", info);
    const CompiledProperty cp = compile_property(p, net.nout());
    VerifierOptions opt;
    opt.bounds = trial < 4 ? BoundMethod::kSymbolic : BoundMethod::kInterval;
    opt.split = trial % 3 == 0 ? SplitRule::kWidest : SplitRule::kSmart;
    opt.depth = 12;
    opt.record_leaves = true;
    const VerifyResult r = verify_property(net, p, opt);
    // inside every safe box nothing violates, inside every violated box everything does
    std::vector<double> x(3), y(net.nout());
    long wrong = 0, sampled = 0;
    for (const VerifyLeaf& leaf : r.leaves) {
      if (leaf.status == BoxStatus::kUnknown) continue;
      for (int s = 0; s < 20; ++s) {
        for (int i = 0; i < 3; ++i) x[i] = rng.uniform(leaf.lo[i], leaf.hi[i]);
        net.forward(x.data(), y.data());
        const bool holds = holds_at(cp, y.data());
        wrong += leaf.status == BoxStatus::kSafe ? !holds : holds;
        ++sampled;
      }
    }
    INFO("trial " << trial << ": " << r.safe_boxes << " safe, " << r.violated_boxes
                  << " violated boxes, " << sampled << " samples in them");
    CHECK(sampled > 0);
    CHECK(wrong == 0);
    check_rate_bracket(net, p, r, rng, 20000);
    // the verifier's own estimate agrees with the bracket too
    opt.samples = 20000;
    opt.record_leaves = false;
    const VerifyResult s = verify_property(net, p, opt);
    const double tol = 5.0 * 100.0 * 0.5 / std::sqrt(20000.0);
    CHECK(s.sampled_pct >= s.violated_pct - tol);
    CHECK(s.sampled_pct <= s.violated_pct + s.undecided_pct + tol);
    CHECK(s.sampled_low_pct <= s.sampled_pct);
    CHECK(s.sampled_high_pct >= s.sampled_pct);
  }
}

TEST_CASE("a mean of allowed actions proves what no single allowed action can", "[verify]") {
  // Q_0 = x, Q_1 = -x, Q_2 = -0.5 on x in [-1, 1]; allowed {0, 1}. Neither Q_0 - Q_2 nor
  // Q_1 - Q_2 is positive over the box, but (Q_0 + Q_1) / 2 - Q_2 = 0.5 is: max(Q_0, Q_1) =
  // |x| > -0.5 everywhere, proved on the root box alone
  Mlp m({1, 3}, {Activation::kLinear});
  m.weight(0, m.params()) << 1.0f, -1.0f, 0.0f;
  m.bias(0, m.params()) << 0.0f, 0.0f, -0.5f;
  const VerifyNet net = verify_net_from_mlp(m);
  const TaskInfo info = box_task("line", 1, 3, true, -1.0, 1.0);
  const Property p =
      parse_property("name = 'p'\ntask = 'line'\n[output]\nallowed = [0, 1]\n", "p", info);
  VerifierOptions opt;
  opt.depth = 10;
  const VerifyResult r = verify_property(net, p, opt);
  CHECK(r.boxes == 1);
  CHECK(r.safe_pct == 100.0);
  // and the mirror image: allowed {2} is violated everywhere, again on the root box
  const Property q =
      parse_property("name = 'q'\ntask = 'line'\n[output]\nallowed = [2]\n", "q", info);
  const VerifyResult v = verify_property(net, q, opt);
  CHECK(v.boxes == 1);
  CHECK(v.violated_pct == 100.0);
  REQUIRE(v.counterexamples.size() == 1);
  CHECK(v.counterexamples[0].input[0] == 0.0);
  CHECK(v.counterexamples[0].greedy != 2);
}

TEST_CASE("results do not depend on the thread count", "[verify]") {
  Rng rng(15, Stream::kTest);
  const Mlp m = random_mlp(rng, {4, 16, 16, 5},
                           {Activation::kRelu, Activation::kRelu, Activation::kLinear});
  const VerifyNet net = verify_net_from_mlp(m);
  const TaskInfo info = box_task("hyper", 4, 5, true, 0.0, 1.0);
  const Property p =
      parse_property("name = 'p'\ntask = 'hyper'\n[output]\nallowed = [1, 3]\n", "p", info);
  VerifierOptions opt;
  opt.depth = 14;
  opt.batch = 4;  // many batches
  opt.threads = 1;
  opt.samples = 10000;
  const VerifyResult a = verify_property(net, p, opt);
  opt.threads = 2;
  const VerifyResult b = verify_property(net, p, opt);
  INFO(a.boxes << " boxes");
  REQUIRE(a.boxes > 20);
  CHECK(a.boxes == b.boxes);
  CHECK(a.violated_pct == b.violated_pct);
  CHECK(a.safe_pct == b.safe_pct);
  CHECK(a.undecided_pct == b.undecided_pct);
  CHECK(a.sampled_pct == b.sampled_pct);
  REQUIRE(a.counterexamples.size() == b.counterexamples.size());
  for (size_t i = 0; i < a.counterexamples.size(); ++i)
    CHECK(a.counterexamples[i].input == b.counterexamples[i].input);
  // and a box limit counts the unexplored frontier as undecided
  opt.max_boxes = a.boxes / 2;
  const VerifyResult c = verify_property(net, p, opt);
  CHECK(c.hit_box_limit);
  CHECK(c.boxes == a.boxes / 2);
  CHECK(c.undecided_pct >= a.undecided_pct);
  CHECK(c.violated_pct + c.safe_pct + c.undecided_pct == Approx(100.0).epsilon(1e-12));
}

TEST_CASE("property files are validated with messages that name the mistake", "[verify]") {
  const TaskInfo info = indoor_like();
  const std::string head = "name = 'P'\ntask = 'indoor'\n";
  const std::string ok_out = "[output]\nallowed = ['turn_45']\n";
  // a valid one: groups, names and indices, free ranges elsewhere
  const Property p = parse_property(head +
                                        "[groups]\nright = { from = 0, to = 5 }\n"
                                        "ahead = [9, 'laser_10']\n"
                                        "[input]\nright = [0.0, 0.1]\nahead = [0.0, 0.2]\n"
                                        "target_distance = [0.5, 1.0]\n20 = [-0.5, 0.5]\n" + ok_out,
                                    "ok", info);
  CHECK(p.lo[3] == 0.0);
  CHECK(p.hi[3] == Approx(0.1));
  CHECK(p.hi[10] == Approx(0.2));
  CHECK(p.lo[19] == Approx(0.5));
  CHECK(p.lo[20] == Approx(-0.5));
  CHECK(p.hi[15] == 1.0);  // free: the declared range
  CHECK(p.allowed == std::vector<int>{3});

  auto rejects = [&](const std::string& text, const std::string& needle) {
    const std::string msg = error_of(text, info);
    INFO(msg);
    CHECK(msg.find(needle) != std::string::npos);
  };
  // missing input indices, by key, by group range, by group list and by name
  rejects(head + "[input]\n25 = [0.0, 0.1]\n" + ok_out, "index 25");
  rejects(head + "[groups]\nfront = { from = 6, to = 25 }\n[input]\nfront = [0, 0.1]\n" + ok_out,
          "index 25");
  rejects(head + "[groups]\nfront = [6, 30]\n" + ok_out, "index 30");
  rejects(head + "[input]\nlaser_25 = [0.0, 0.1]\n" + ok_out, "'laser_25'");
  // an unknown group
  rejects(head + "[groups]\nfront = { from = 6, to = 12 }\n[input]\nrear = [0.0, 0.1]\n" + ok_out,
          "input 'rear' is not a group");
  // actions the task lacks, by name and by index
  rejects(head + "[output]\nallowed = ['turn_135']\n", "'turn_135'");
  rejects(head + "[output]\nallowed = [7]\n", "action 7");
  // other mistakes
  rejects(head + "[input]\nlaser_0 = [0.0, 1.5]\n" + ok_out, "outside the declared range");
  rejects(head + "[groups]\nfront = { from = 6, to = 12 }\n[input]\nfront = [0, 0.1]\n" +
              "laser_9 = [0, 0.1]\n" + ok_out,
          "already set by 'front'");
  rejects(head + "[input]\nlaser_0 = [0.5, 0.1]\n" + ok_out, "lo 0.5 > hi 0.1");
  rejects(head + "[output]\nallowed = [0, 1, 2, 3, 4]\n", "every action");
  rejects(head + "inputs = 3\n" + ok_out, "did you mean 'input'");
  rejects("name = 'P'\ntask = 'aquatic'\n" + ok_out, "is for task 'aquatic'");
  rejects(head + "[[output.require]]\ncoeffs = { turn_0 = 1.0 }\n", "discrete actions");
  const TaskInfo cont = box_task("aquatic", 3, 2, false, -1.0, 1.0);
  const std::string msg = error_of(
      "name = 'A'\ntask = 'aquatic'\n[[output.require]]\ncoeffs = { thrust_up = 1.0 }\n", cont);
  INFO(msg);
  CHECK(msg.find("'thrust_up'") != std::string::npos);
}

TEST_CASE("the shipped property files are valid for their tasks", "[verify]") {
  const std::string dir = properties_dir();
  std::vector<std::string> names;
  for (const char* task : {"indoor", "aquatic"}) {
    LoadedTask t = load_task(task);
    const std::vector<Property> props = select_properties({}, dir, t.task->info());
    for (const Property& p : props) names.push_back(p.name);
  }
  std::sort(names.begin(), names.end());
  CHECK(names ==
        std::vector<std::string>{"Theta_A0", "Theta_A1", "Theta_I0", "Theta_I1", "Theta_I2"});
  LoadedTask indoor = load_task("indoor");
  const Property i0 = select_properties({"Theta_I0"}, dir, indoor.task->info()).front();
  CHECK(i0.allowed == std::vector<int>{3, 4});  // the left turns: +45 and +90 deg/s
  CHECK(i0.hi[0] == Approx(0.35));               // laser_0, the rightmost ray, close
  CHECK(i0.lo[18] == Approx(0.35));              // laser_18, the leftmost, open
  CHECK_THROWS_WITH(select_properties({"Theta_X9"}, dir, indoor.task->info()),
                    Catch::Contains("no such property"));
}

namespace {
// a bare policy checkpoint of a network (no head: the algorithm's own is taken)
PolicyCheckpoint checkpoint_of(const std::string& task, const std::string& algo, const Mlp& net) {
  PolicyCheckpoint ck;
  ck.task = task;
  ck.algo = algo;
  ck.sizes = net.sizes();
  ck.acts = net.activations();
  ck.genome.assign(net.params(), net.params() + net.nparams());
  return ck;
}
}  // namespace

TEST_CASE("the dueling head folds into one exact linear layer", "[verify]") {
  Rng rng(16, Stream::kTest);
  const int nact = 5;
  const Mlp dueling = random_mlp(rng, {21, 16, 16, 1 + nact},
                                 {Activation::kRelu, Activation::kRelu, Activation::kLinear});
  const VerifyNet folded = verify_net_from_dueling(dueling, nact);
  const VerifyNet raw = verify_net_from_mlp(dueling);
  REQUIRE(folded.nout() == nact);
  RainbowPolicy policy(dueling, QHead(nact, true, false, 1, 0.0, 0.0));
  std::vector<double> x(21), head(1 + nact), q(nact);
  std::vector<float> xf(21), qf(nact);
  double worst_exact = 0.0, worst_float = 0.0;
  for (int s = 0; s < 200; ++s) {
    for (int i = 0; i < 21; ++i) xf[i] = static_cast<float>(x[i] = rng.uniform(0, 1));
    folded.forward(x.data(), q.data());
    raw.forward(x.data(), head.data());
    double mean = 0.0;
    for (int a = 0; a < nact; ++a) mean += head[1 + a] / nact;
    policy.q_values(xf.data(), qf.data());
    for (int a = 0; a < nact; ++a) {
      // Q_a = V + A_a - mean_b A_b in double: the fold is exact up to double rounding
      worst_exact = std::max(worst_exact, std::abs(q[a] - (head[0] + head[1 + a] - mean)));
      worst_float = std::max(worst_float, std::abs(q[a] - qf[a]));
    }
  }
  INFO("fold vs double dueling " << worst_exact << ", vs the float policy " << worst_float);
  CHECK(worst_exact < 1e-12);
  CHECK(worst_float < 1e-4);
  CHECK_THROWS_WITH(verify_net_from_dueling(dueling, 4), Catch::Contains("1 + 4 outputs"));

  // the checkpoint loader: the dueling head by default, a plain one when the config says so,
  // and a C51 head refused
  LoadedTask indoor = load_task("indoor");
  const TaskInfo& info = indoor.task->info();
  const PolicyCheckpoint ck = checkpoint_of("indoor", "sgrainbow", dueling);
  const VerifyTarget t = make_verify_target(ck, nullptr, info, "t.ckpt");
  CHECK(t.dueling);
  CHECK(t.net.nout() == nact);
  RunConfig cfg;
  cfg.apply_algo_defaults(algo_spec("sgrainbow"), info);
  cfg.learner_values<RainbowConfig>().dueling = false;
  CHECK_THROWS_WITH(make_verify_target(ck, &cfg, info, "t.ckpt"),
                    Catch::Contains("the network has 6 outputs; Q values on task indoor are 5 "
                                    "(is the run's config right?)"));
  cfg.learner_values<RainbowConfig>().dueling = true;
  cfg.learner_values<RainbowConfig>().c51 = true;
  CHECK_THROWS_WITH(make_verify_target(ck, &cfg, info, "t.ckpt"), Catch::Contains("C51"));
  std::vector<float> yf(nact);
  t.float_outputs(x.data(), yf.data());
  folded.forward(x.data(), q.data());
  for (int a = 0; a < nact; ++a) CHECK(yf[a] == Approx(q[a]).margin(1e-4));
}

TEST_CASE("a network of ERL's form is refused by name, not bounded wrongly", "[verify]") {
  LoadedTask aquatic = load_task("aquatic");
  const TaskInfo& info = aquatic.task->info();
  Mlp erl({info.nobs, 8, 8, info.nact},
          {Activation::kLayerNormTanh, Activation::kLayerNormTanh, Activation::kTanh});
  CHECK_THROWS_WITH(verify_net_from_mlp(erl),
                    Catch::Contains("its layer 1 is layernorm-tanh; verification bounds linear, "
                                    "ReLU and tanh layers only"));
  const PolicyCheckpoint ck = checkpoint_of("aquatic", "ddpg", erl);
  CHECK_THROWS_WITH(make_verify_target(ck, nullptr, info, "t.ckpt"),
                    Catch::StartsWith("checkpoint t.ckpt: its network (") &&
                        Catch::Contains("has a layernorm-tanh layer (layer 1)"));
  Mlp elu({info.nobs, 8, info.nact}, {Activation::kElu, Activation::kTanh});
  CHECK_THROWS_WITH(verify_net_from_mlp(elu), Catch::Contains("its layer 1 is elu"));
}
