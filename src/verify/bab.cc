#include "verify/bab.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <queue>
#include <string>

#include "core/error.h"
#include "core/rng.h"
#include "verify/lp.h"
#include "verify/verifier.h"

namespace superl {

namespace {

// a question from its base rows (one per row of `base`), with the means of every pair and of
// all of them (when more than two) as further proof rows
BabQuestion make_question(const std::vector<Eigen::RowVectorXd>& base,
                          const std::vector<double>& margins) {
  const int n = static_cast<int>(base.size());
  std::vector<std::vector<int>> sets;
  for (int i = 0; i < n; ++i) sets.push_back({i});
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) sets.push_back({i, j});
  if (n > 2) {
    sets.emplace_back();
    for (int i = 0; i < n; ++i) sets.back().push_back(i);
  }
  BabQuestion q;
  q.nbase = n;
  q.rows.setZero(static_cast<int>(sets.size()), base[0].size());
  for (size_t s = 0; s < sets.size(); ++s) {
    double m = 0.0;
    for (int i : sets[s]) {
      q.rows.row(s) += base[i] / static_cast<double>(sets[s].size());
      m += margins[i] / sets[s].size();
    }
    q.margins.push_back(m);
  }
  return q;
}

struct Domain {
  double key;  // the parent's best proof margin (smaller: less proven)
  long seq;    // creation order, for ties
  std::vector<int8_t> phases;
};
struct LaterFirst {
  bool operator()(const Domain* a, const Domain* b) const {
    return a->key != b->key ? a->key > b->key : a->seq > b->seq;
  }
};

}  // namespace

BabQuestions bab_questions(const CompiledProperty& c) {
  BabQuestions out;
  const int nout = static_cast<int>(c.objectives.cols());
  auto unit = [nout](int a) {
    Eigen::RowVectorXd r = Eigen::RowVectorXd::Zero(nout);
    r(a) = 1.0;
    return r;
  };
  if (c.discrete) {
    // a violation: forbidden f strictly above every allowed a
    for (int f : c.forbidden) {
      std::vector<Eigen::RowVectorXd> rows;
      for (int a : c.allowed) rows.push_back(unit(a) - unit(f));
      out.violation.push_back(make_question(rows, std::vector<double>(rows.size(), 0.0)));
    }
    // holding: allowed a strictly above every forbidden f
    for (int a : c.allowed) {
      std::vector<Eigen::RowVectorXd> rows;
      for (int f : c.forbidden) rows.push_back(unit(f) - unit(a));
      out.holding.push_back(make_question(rows, std::vector<double>(rows.size(), 0.0)));
    }
    return out;
  }
  std::vector<Eigen::RowVectorXd> all;
  std::vector<double> all_margins;
  for (int k = 0; k < c.objectives.rows(); ++k) {
    const Eigen::RowVectorXd row = c.objectives.row(k);
    out.violation.push_back(make_question({row}, {c.margins[k]}));
    all.push_back(-row);
    all_margins.push_back(-c.margins[k]);
  }
  out.holding.push_back(make_question(all, all_margins));
  return out;
}

bool bab_supported(const VerifyNet& net, std::string* why) {
  const int L = net.nlayers();
  for (int l = 0; l < L - 1; ++l)
    if (net.acts[l] != Activation::kRelu) {
      if (why) *why = "its hidden layer " + std::to_string(l + 1) + " is not ReLU";
      return false;
    }
  if (net.acts[L - 1] != Activation::kLinear) {
    if (why) *why = "its output layer is not linear";
    return false;
  }
  return true;
}

BabSolver::BabSolver(const VerifyNet& net, const CompiledProperty& c) : net_(net), prop_(c) {
  SUPERL_CHECK(bab_supported(net), "branch-and-bound needs a ReLU network with a linear output");
  questions_ = bab_questions(c);
  for (const auto& q : questions_.violation)
    violation_bounders_.emplace_back(new Bounder(net, q.rows));
  for (const auto& q : questions_.holding) holding_bounders_.emplace_back(new Bounder(net, q.rows));
  size_t most = 0;
  for (const auto& q : questions_.violation) most = std::max<size_t>(most, q.rows.rows());
  for (const auto& q : questions_.holding) most = std::max<size_t>(most, q.rows.rows());
  lower_.resize(most);
  upper_.resize(most);
  scores_.resize(violation_bounders_.empty() ? 0 : violation_bounders_[0]->nhidden());
  x_.resize(net.nin());
  acts_.resize(net.nlayers() + 1);
  pre_.resize(net.nlayers());
  delta_.resize(net.nlayers() + 1);
}

BabSolver::~BabSolver() = default;

size_t BabSolver::scratch_bytes() const {
  size_t n = 0;
  for (const auto& b : violation_bounders_) n += b->scratch_bytes();
  for (const auto& b : holding_bounders_) n += b->scratch_bytes();
  n += peak_domains_ * (sizeof(Domain) + scores_.size());
  return n + sizeof(double) * (lower_.size() + upper_.size() + scores_.size() + x_.size());
}

bool BabSolver::verdict_is(bool holding, const double* x, std::vector<double>* out) {
  out->resize(net_.nout());
  net_.forward(x, out->data());
  return holds_at(prop_, out->data()) == holding;
}

bool BabSolver::try_point(bool holding, const double* lo, const double* hi, const double* x,
                          std::vector<double>* point, std::vector<double>* out) {
  const int n = net_.nin();
  std::vector<double>& p = *point;
  p.resize(n);
  for (int i = 0; i < n; ++i) {
    const double w = hi[i] - lo[i];
    const double f =
        w > 0.0 ? std::min(1.0 - kFaceOffset, std::max(kFaceOffset, (x[i] - lo[i]) / w)) : 0.0;
    p[i] = w > 0.0 ? lo[i] + f * w : lo[i];
  }
  if (verdict_is(holding, p.data(), out)) return true;
  p.assign(x, x + n);
  return verdict_is(holding, p.data(), out);
}

double BabSolver::margin(bool holding, const double* x, double* grad) {
  // forward, keeping every layer's pre-activation
  const int L = net_.nlayers();
  acts_[0].assign(x, x + net_.nin());
  for (int l = 0; l < L; ++l) {
    const int n = net_.sizes[l + 1];
    Eigen::Map<const Eigen::VectorXd> in(acts_[l].data(), net_.sizes[l]);
    pre_[l].resize(n);
    Eigen::Map<Eigen::VectorXd> zv(pre_[l].data(), n);
    zv = net_.bias[l];
    zv.noalias() += net_.weight[l] * in;
    acts_[l + 1].resize(n);
    for (int j = 0; j < n; ++j) {
      const double zj = pre_[l][j];
      acts_[l + 1][j] = net_.acts[l] == Activation::kRelu   ? (zj > 0.0 ? zj : 0.0)
                        : net_.acts[l] == Activation::kTanh ? std::tanh(zj)
                                                            : zj;
    }
  }
  const std::vector<double>& y = acts_[L];
  // phi and d phi / d y: phi < 0 where the verdict is `holding`
  std::vector<double>& c = delta_[L];
  c.assign(net_.nout(), 0.0);
  double phi;
  if (prop_.discrete) {
    // the best of the side that must lose minus the best of the side that must win
    const std::vector<int>& lose = holding ? prop_.forbidden : prop_.allowed;
    const std::vector<int>& win = holding ? prop_.allowed : prop_.forbidden;
    int bl = lose[0], bw = win[0];
    for (int a : lose)
      if (y[a] > y[bl]) bl = a;
    for (int a : win)
      if (y[a] > y[bw]) bw = a;
    phi = y[bl] - y[bw];
    c[bl] += 1.0;
    c[bw] -= 1.0;
  } else {
    // the requirement closest to failing, s_k = c_k y - m_k: a violation wants min s_k <= 0,
    // holding wants it > 0
    const Eigen::Map<const Eigen::VectorXd> yv(y.data(), static_cast<int>(y.size()));
    int worst = 0;
    double least = 0.0;
    for (size_t k = 0; k < prop_.margins.size(); ++k) {
      const double sk = prop_.objectives.row(k).dot(yv) - prop_.margins[k];
      if (k == 0 || sk < least) {
        least = sk;
        worst = static_cast<int>(k);
      }
    }
    const double sign = holding ? -1.0 : 1.0;
    phi = sign * least;
    for (int o = 0; o < net_.nout(); ++o) c[o] = sign * prop_.objectives(worst, o);
  }
  // back through the layers
  for (int l = L - 1; l >= 0; --l) {
    const int n = net_.sizes[l + 1];
    std::vector<double>& dz = delta_[l + 1];
    for (int j = 0; j < n; ++j) {
      const double zj = pre_[l][j];
      const double d = net_.acts[l] == Activation::kRelu   ? (zj > 0.0 ? 1.0 : 0.0)
                       : net_.acts[l] == Activation::kTanh ? 1.0 - acts_[l + 1][j] * acts_[l + 1][j]
                                                           : 1.0;
      dz[j] *= d;
    }
    delta_[l].resize(net_.sizes[l]);
    Eigen::Map<Eigen::VectorXd>(delta_[l].data(), net_.sizes[l]).noalias() =
        net_.weight[l].transpose() * Eigen::Map<const Eigen::VectorXd>(dz.data(), n);
  }
  for (int i = 0; i < net_.nin(); ++i) grad[i] = delta_[0][i];
  return phi;
}

bool BabSolver::attack(bool holding, const double* lo, const double* hi,
                       std::vector<double>* point, std::vector<double>* out) {
  // the starts come from the box itself (its bits), so a box gets the same attack wherever
  // and whenever it is verified
  const int n = net_.nin();
  uint64_t key = 0x6a09e667f3bcc909ull ^ (holding ? 1u : 0u);
  for (int i = 0; i < n; ++i) {
    uint64_t b[2];
    std::memcpy(&b[0], &lo[i], sizeof(double));
    std::memcpy(&b[1], &hi[i], sizeof(double));
    key = (key ^ b[0]) * 0x100000001b3ull;
    key = (key ^ b[1]) * 0x100000001b3ull;
  }
  Rng rng(key, Stream::kEvaluation);
  std::vector<double>& x = attack_x_;
  std::vector<double>& g = attack_g_;
  x.resize(n);
  g.resize(n);
  for (int start = 0; start < kAttackStarts; ++start) {
    for (int i = 0; i < n; ++i)
      x[i] = start == 0 ? 0.5 * (lo[i] + hi[i]) : lo[i] + rng.uniform() * (hi[i] - lo[i]);
    // projected signed-gradient descent on phi, the step shrinking from a quarter of the
    // width to nothing
    for (int step = 0; step < kAttackSteps; ++step) {
      const double phi = margin(holding, x.data(), g.data());
      if (phi < 0.0 && try_point(holding, lo, hi, x.data(), point, out)) return true;
      const double a = 0.25 * (1.0 - static_cast<double>(step) / kAttackSteps);
      for (int i = 0; i < n; ++i) {
        const double w = hi[i] - lo[i];
        const double xi = x[i] - a * w * (g[i] > 0.0 ? 1.0 : g[i] < 0.0 ? -1.0 : 0.0);
        x[i] = std::min(hi[i], std::max(lo[i], xi));
      }
    }
    if (margin(holding, x.data(), g.data()) < 0.0 &&
        try_point(holding, lo, hi, x.data(), point, out))
      return true;
  }
  return false;
}

BabAnswer BabSolver::search(bool holding, const double* lo, const double* hi, long budget,
                            std::vector<double>* point, std::vector<double>* out,
                            BabCounters* counters) {
  const auto& qs = holding ? questions_.holding : questions_.violation;
  auto& bounders = holding ? holding_bounders_ : violation_bounders_;
  // the centre first: a point of any S answers the whole search
  for (int i = 0; i < net_.nin(); ++i) x_[i] = 0.5 * (lo[i] + hi[i]);
  if (try_point(holding, lo, hi, x_.data(), point, out)) return BabAnswer::kFound;
  if (attack(holding, lo, hi, point, out)) return BabAnswer::kFound;
  bool unknown = false;
  for (size_t k = 0; k < qs.size(); ++k) {
    const BabAnswer a =
        search_one(qs[k], *bounders[k], holding, lo, hi, budget, point, out, counters);
    if (a == BabAnswer::kFound) return a;
    unknown |= a == BabAnswer::kUnknown;
  }
  return unknown ? BabAnswer::kUnknown : BabAnswer::kEmpty;
}

BabAnswer BabSolver::search_one(const BabQuestion& q, Bounder& bounder, bool holding,
                                const double* lo, const double* hi, long budget,
                                std::vector<double>* point, std::vector<double>* out,
                                BabCounters* counters) {
  const int nh = bounder.nhidden(), nproof = static_cast<int>(q.rows.rows());
  std::vector<std::unique_ptr<Domain>> pool;
  std::priority_queue<Domain*, std::vector<Domain*>, LaterFirst> open;
  pool.emplace_back(new Domain{0.0, 0, std::vector<int8_t>(nh, 0)});
  open.push(pool.back().get());
  long seq = 1, used = 0;
  bool unknown = false;
  BabAnswer answer = BabAnswer::kEmpty;
  while (!open.empty()) {
    if (used >= budget) {
      ++counters->exhausted;
      answer = BabAnswer::kUnknown;
      break;
    }
    Domain* d = open.top();
    open.pop();
    ++used;
    ++counters->domains;
    bounder.set_phases(d->phases.data());
    bounder.bound(BoundMethod::kSymbolic, lo, hi, lower_.data(), upper_.data());
    bounder.set_phases(nullptr);
    if (bounder.infeasible()) continue;
    int best = 0;
    for (int r = 1; r < nproof; ++r)
      if (lower_[r] - q.margins[r] > lower_[best] - q.margins[best]) best = r;
    const double margin = lower_[best] - q.margins[best];
    if (margin >= 0.0) continue;  // S is empty on the domain
    bounder.lower_argmin(best, x_.data());
    if (try_point(holding, lo, hi, x_.data(), point, out)) {
      answer = BabAnswer::kFound;
      break;
    }
    bounder.set_phases(d->phases.data());
    bounder.branch_scores(best, scores_.data());
    bounder.set_phases(nullptr);
    // the unstable neurons, and the one of largest score (an unstable neuron with score 0
    // still splits)
    int split = -1, unstable = 0;
    double top = -1.0;
    const int L = net_.nlayers();
    for (int l = 0; l < L - 1; ++l) {
      const int off = bounder.hidden_offset(l);
      for (int j = 0; j < net_.sizes[l + 1]; ++j) {
        const double zl = bounder.pre_lower(l)(j), zu = bounder.pre_upper(l)(j);
        if (d->phases[off + j] != 0 || !(zl < 0.0 && zu > 0.0)) continue;
        ++unstable;
        if (scores_[off + j] > top) {
          top = scores_[off + j];
          split = off + j;
        }
      }
    }
    if (unstable <= kLpUnstable) {
      // the LP over the domain: exact with no unstable neuron, else the triangle relaxation
      // of the unstable ones with every split constraint exact
      const BabAnswer a = lp_domain(q, bounder, d->phases.data(), unstable, holding, lo, hi,
                                    point, out, counters);
      if (a == BabAnswer::kFound) {
        answer = a;
        break;
      }
      if (a == BabAnswer::kEmpty) continue;
      if (unstable == 0) {
        unknown = true;
        continue;
      }
    }
    for (int8_t phase : {int8_t(1), int8_t(-1)}) {
      pool.emplace_back(new Domain{margin, seq++, d->phases});
      pool.back()->phases[split] = phase;
      open.push(pool.back().get());
    }
  }
  peak_domains_ = std::max(peak_domains_, pool.size());
  if (answer == BabAnswer::kEmpty && unknown) answer = BabAnswer::kUnknown;
  return answer;
}

BabAnswer BabSolver::lp_domain(const BabQuestion& q, const Bounder& bounder,
                               const int8_t* phases, int unstable, bool holding, const double* lo,
                               const double* hi, std::vector<double>* point,
                               std::vector<double>* out, BabCounters* counters) {
  ++counters->lps;
  const int L = net_.nlayers(), nin = net_.nin(), nv = nin + unstable;
  // the variables v: the input x, then one a_j per unstable neuron (its relaxed output); on
  // the domain x_l = F v + f
  Eigen::MatrixXd F = Eigen::MatrixXd::Zero(nin, nv), Z;
  F.leftCols(nin).setIdentity();
  Eigen::VectorXd f = Eigen::VectorXd::Zero(nin), z;
  std::vector<Eigen::RowVectorXd> g_rows;
  std::vector<double> h_rows, slack;
  std::vector<double> vlo(lo, lo + nin), vhi(hi, hi + nin);
  auto add_row = [&](const Eigen::RowVectorXd& g, double h, double s) {
    g_rows.push_back(g);
    h_rows.push_back(h);
    slack.push_back(s);
  };
  int col = nin;
  for (int l = 0; l < L; ++l) {
    Z.noalias() = net_.weight[l] * F;
    z = net_.weight[l] * f + net_.bias[l];
    if (l == L - 1) break;
    const int off = bounder.hidden_offset(l);
    for (int j = 0; j < net_.sizes[l + 1]; ++j) {
      const int8_t p = phases[off + j];
      const double zl = bounder.pre_lower(l)(j), zu = bounder.pre_upper(l)(j);
      // a split neuron's phase is a constraint of the domain, with the common slack:
      // active z_j >= t, inactive z_j <= -t (a stable neuron is implied by the box)
      if (p > 0) add_row(-Z.row(j), z(j), 1.0);
      if (p < 0) add_row(Z.row(j), -z(j), 1.0);
      if (p == 0 && zl < 0.0 && zu > 0.0) {
        // the triangle: a >= 0 (its bound), a >= z, a <= zu (z - zl) / (zu - zl)
        const double s = zu / (zu - zl);
        Eigen::RowVectorXd e = Eigen::RowVectorXd::Zero(nv);
        e(col) = 1.0;
        add_row(Z.row(j) - e, -z(j), 0.0);
        add_row(e - s * Z.row(j), s * (z(j) - zl), 0.0);
        vlo.push_back(0.0);
        vhi.push_back(zu);
        Z.row(j) = e;
        z(j) = 0.0;
        ++col;
      } else if (p < 0 || (p == 0 && zl < 0.0)) {
        Z.row(j).setZero();
        z(j) = 0.0;
      }
    }
    F.swap(Z);
    f.swap(z);
  }
  // the base rows over the outputs y = Z v + z: R_r y < m_r
  for (int r = 0; r < q.nbase; ++r)
    add_row(q.rows.row(r) * Z, q.margins[r] - q.rows.row(r).dot(z), 1.0);
  Eigen::MatrixXd g(static_cast<int>(g_rows.size()), nv);
  Eigen::VectorXd h(static_cast<int>(h_rows.size()));
  for (size_t r = 0; r < g_rows.size(); ++r) {
    g.row(r) = g_rows[r];
    h(r) = h_rows[r];
  }
  const SlackLpResult lp = solve_slack_lp(g, h, vlo.data(), vhi.data(), slack.data());
  if (lp.answer == LpAnswer::kNonPositive) return BabAnswer::kEmpty;
  if (lp.answer == LpAnswer::kPositive) {
    // the optimum's x, clamped into the box against the solver's rounding, checked concretely
    // (with relaxed neurons it may be a point of the relaxation only)
    for (int i = 0; i < nin; ++i) x_[i] = std::min(hi[i], std::max(lo[i], lp.x[i]));
    if (try_point(holding, lo, hi, x_.data(), point, out)) return BabAnswer::kFound;
  }
  if (unstable == 0) ++counters->lp_unknown;
  return BabAnswer::kUnknown;
}

}  // namespace superl
