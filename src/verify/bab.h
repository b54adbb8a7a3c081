// complete decision of one input box by branch-and-bound on ReLU phases (the idea of
// alpha,beta-CROWN, written here for the verifier's networks: ReLU hidden layers, a linear
// output layer).
//
// the question: is there an x in the box where the property's verdict is `holds` (or is not)?
// Each such question is a union of conjunctions, one BabQuestion each: the set
//     S = { x in box : R_r y(x) < m_r for every base row r }
// is a conjunction of strict linear inequalities over the outputs y:
//   discrete, a violation: forbidden f above every allowed a, rows Q_a - Q_f < 0, one S per f;
//   discrete, the property holding: allowed a above every forbidden f, rows Q_f - Q_a < 0;
//   continuous, a violation of requirement k (c_k y > m_k): the row c_k y < m_k, one S per k;
//   continuous, holding: every -c_k y < -m_k, one S.
// (An action tied with another for the greedy one is left out: ties are a set of zero volume.)
//
// the search over S, best-first: a domain is the box with some ReLUs constrained to a phase.
//   bound      CROWN over the box with the constrained neurons' intervals clipped to their side
//              (Bounder::set_phases): sound on the domain. S is empty on the domain when some
//              proof row's lower bound reaches its margin: a base row (R_r y >= m_r), or the
//              mean of a set of base rows (then some base row reaches its margin); or when a
//              constrained neuron cannot take its phase (the domain is empty).
//   attack     the corner minimising the best proof row's linear lower bound, and the box's
//              centre at the root, checked with a forward pass: a point of S ends the search.
//   leaf       when no neuron is unstable (every one constrained, or stable by its bounds), the
//              network is affine on the domain and S is decided by one LP (verify/lp.h) over
//              the box and the split constraints, all with a common slack: a point, or a
//              certified empty domain.
//   branch     otherwise on the unstable neuron of largest BaBSR score (Bounder::
//              branch_scores) for the best proof row; the two children (active, inactive) take
//              the parent's bound as their key. Domains are taken smallest key first (the least
//              proven: where a point of S is likeliest), ties in creation order.
// everything runs on the calling thread in a fixed order, so the answer, the point and the
// counts depend only on the box, the question and the budget.
#pragma once
#include <Eigen/Core>
#include <memory>
#include <vector>

#include "verify/bounds.h"
#include "verify/network.h"

namespace superl {

struct CompiledProperty;

struct BabQuestion {
  Eigen::MatrixXd rows;           // (nproof, nout): the base rows first, then their means
  std::vector<double> margins;    // (nproof)
  int nbase = 0;
};

// the questions of a property: any nonempty S of `violation` holds a violation, any nonempty S
// of `holding` a point where the property holds
struct BabQuestions {
  std::vector<BabQuestion> violation, holding;
};
BabQuestions bab_questions(const CompiledProperty& c);

// whether branch-and-bound on ReLU phases is complete for the network: ReLU hidden layers and a
// linear output layer (a tanh network is not piecewise linear); else the reason in *why
bool bab_supported(const VerifyNet& net, std::string* why = nullptr);

enum class BabAnswer { kEmpty = 0, kFound = 1, kUnknown = 2 };

struct BabCounters {
  long domains = 0;      // domains bounded
  long lps = 0;          // LP leaves solved
  long lp_unknown = 0;   // LP leaves the tolerance could not settle
  long exhausted = 0;    // questions stopped by their domain budget
};

// one thread's solver for one network and property; makes its Bounders once
class BabSolver {
 public:
  BabSolver(const VerifyNet& net, const CompiledProperty& c);
  ~BabSolver();

  // whether some S of `questions` (violation or holding) is nonempty on the box; kFound puts
  // the point (nin) and its outputs (nout), checked by a forward pass, in point/out. Each S
  // gets at most `budget` domains; kUnknown when one ran out (or an LP stayed unsettled) and
  // no other S was found nonempty.
  BabAnswer search(bool holding, const double* lo, const double* hi, long budget,
                   std::vector<double>* point, std::vector<double>* out, BabCounters* counters);

  size_t scratch_bytes() const;

 private:
  BabAnswer search_one(const BabQuestion& q, Bounder& bounder, bool holding, const double* lo,
                       const double* hi, long budget, std::vector<double>* point,
                       std::vector<double>* out, BabCounters* counters);
  // the LP of a domain whose every neuron is fixed (phases, or stable by the bounder's bounds)
  BabAnswer leaf(const BabQuestion& q, const Bounder& bounder, const int8_t* phases, bool holding,
                 const double* lo, const double* hi, std::vector<double>* point,
                 std::vector<double>* out, BabCounters* counters);
  // a forward pass at x: true when the property's verdict there is `holding`
  bool verdict_is(bool holding, const double* x, std::vector<double>* out);

  const VerifyNet& net_;
  const CompiledProperty& prop_;
  BabQuestions questions_;
  std::vector<std::unique_ptr<Bounder>> violation_bounders_, holding_bounders_;
  std::vector<double> lower_, upper_, scores_, x_;
  size_t peak_domains_ = 0;
};

}  // namespace superl
