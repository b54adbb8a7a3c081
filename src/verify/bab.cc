#include "verify/bab.h"

#include <algorithm>
#include <queue>
#include <string>

#include "core/error.h"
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

BabAnswer BabSolver::search(bool holding, const double* lo, const double* hi, long budget,
                            std::vector<double>* point, std::vector<double>* out,
                            BabCounters* counters) {
  const auto& qs = holding ? questions_.holding : questions_.violation;
  auto& bounders = holding ? holding_bounders_ : violation_bounders_;
  // the centre first: a point of any S answers the whole search
  for (int i = 0; i < net_.nin(); ++i) x_[i] = 0.5 * (lo[i] + hi[i]);
  if (verdict_is(holding, x_.data(), out)) {
    point->assign(x_.begin(), x_.end());
    return BabAnswer::kFound;
  }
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
    if (verdict_is(holding, x_.data(), out)) {
      point->assign(x_.begin(), x_.end());
      answer = BabAnswer::kFound;
      break;
    }
    bounder.set_phases(d->phases.data());
    bounder.branch_scores(best, scores_.data());
    bounder.set_phases(nullptr);
    // the unstable neuron of largest score (an unstable neuron with score 0 still splits)
    int split = -1;
    double top = -1.0;
    const int L = net_.nlayers();
    for (int l = 0; l < L - 1; ++l) {
      const int off = bounder.hidden_offset(l);
      for (int j = 0; j < net_.sizes[l + 1]; ++j) {
        const double zl = bounder.pre_lower(l)(j), zu = bounder.pre_upper(l)(j);
        if (d->phases[off + j] != 0 || !(zl < 0.0 && zu > 0.0)) continue;
        if (scores_[off + j] > top) {
          top = scores_[off + j];
          split = off + j;
        }
      }
    }
    if (split < 0) {
      const BabAnswer a = leaf(q, bounder, d->phases.data(), holding, lo, hi, point, out,
                               counters);
      if (a == BabAnswer::kFound) {
        answer = a;
        break;
      }
      unknown |= a == BabAnswer::kUnknown;
      continue;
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

BabAnswer BabSolver::leaf(const BabQuestion& q, const Bounder& bounder, const int8_t* phases,
                          bool holding, const double* lo, const double* hi,
                          std::vector<double>* point, std::vector<double>* out,
                          BabCounters* counters) {
  ++counters->lps;
  const int L = net_.nlayers(), nin = net_.nin();
  // the affine map x -> x_l on the domain: x_l = F x + f
  Eigen::MatrixXd F = Eigen::MatrixXd::Identity(nin, nin), Z;
  Eigen::VectorXd f = Eigen::VectorXd::Zero(nin), z;
  std::vector<Eigen::RowVectorXd> g_rows;
  std::vector<double> h_rows;
  for (int l = 0; l < L; ++l) {
    Z.noalias() = net_.weight[l] * F;
    z = net_.weight[l] * f + net_.bias[l];
    if (l == L - 1) break;
    const int off = bounder.hidden_offset(l);
    for (int j = 0; j < net_.sizes[l + 1]; ++j) {
      const int8_t p = phases[off + j];
      const bool active = p > 0 || (p == 0 && bounder.pre_lower(l)(j) >= 0.0);
      // a split neuron's phase is a constraint of the domain, with the common slack:
      // active z_j >= t, inactive z_j <= -t (a stable neuron is implied by the box)
      if (p > 0) {
        g_rows.push_back(-Z.row(j));
        h_rows.push_back(z(j));
      } else if (p < 0) {
        g_rows.push_back(Z.row(j));
        h_rows.push_back(-z(j));
      }
      if (!active) {
        Z.row(j).setZero();
        z(j) = 0.0;
      }
    }
    F.swap(Z);
    f.swap(z);
  }
  // the base rows over the outputs y = Z x + z: R_r y < m_r
  for (int r = 0; r < q.nbase; ++r) {
    g_rows.push_back(q.rows.row(r) * Z);
    h_rows.push_back(q.margins[r] - q.rows.row(r).dot(z));
  }
  Eigen::MatrixXd g(static_cast<int>(g_rows.size()), nin);
  Eigen::VectorXd h(static_cast<int>(h_rows.size()));
  for (size_t r = 0; r < g_rows.size(); ++r) {
    g.row(r) = g_rows[r];
    h(r) = h_rows[r];
  }
  const SlackLpResult lp = solve_slack_lp(g, h, lo, hi);
  if (lp.answer == LpAnswer::kNonPositive) return BabAnswer::kEmpty;
  if (lp.answer == LpAnswer::kPositive) {
    // the optimum, clamped into the box against the solver's rounding, checked concretely
    for (int i = 0; i < nin; ++i) x_[i] = std::min(hi[i], std::max(lo[i], lp.x[i]));
    if (verdict_is(holding, x_.data(), out)) {
      point->assign(x_.begin(), x_.end());
      return BabAnswer::kFound;
    }
  }
  ++counters->lp_unknown;
  return BabAnswer::kUnknown;
}

}  // namespace superl
