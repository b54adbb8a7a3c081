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
//   attack     before the search, projected signed-gradient descent (PGD) on the verdict's
//              margin from the box's centre and a few uniform starts; then at every domain the
//              corner minimising the best proof row's linear lower bound. Every candidate is
//              checked with a forward pass: a point with the verdict sought ends the search.
//              Every candidate (the LP's optimum too) is tried first a millionth of the width
//              inside the box's faces, so a reported point lies inside the box, not on a face
//              that two property boxes share (Theta_I0 and Theta_I1 meet on one).
//   LP         when at most kLpUnstable neurons are unstable (neither constrained nor stable
//              by their bounds), one LP (verify/lp.h) over the box: every split constraint
//              exact, each unstable neuron's output a variable in its triangle (a >= 0,
//              a >= z, a <= u (z - l) / (u - l)), S's inequalities and the split constraints
//              with a common slack, the triangle's without. Its optimum proves S empty on the
//              domain (certified by the dual bound), or gives a point, checked concretely.
//              With no unstable neuron the network is affine on the domain and the LP is exact:
//              it decides the domain (a leaf). This is the bound beta-CROWN's optimised form
//              converges to (the relaxation with the splits as exact constraints), at the price
//              of an LP; the CROWN bound, which ignores the splits' half-spaces, screens first.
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

constexpr double kFaceOffset = 1e-6;  // of a box's width: how far search points keep off faces
constexpr int kLpUnstable = 16;       // most unstable neurons of a domain the LP takes
constexpr int kAttackStarts = 16;     // gradient attacks per box and search
constexpr int kAttackSteps = 30;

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
  long lps = 0;          // LPs solved (relaxed domains and leaves)
  long lp_unknown = 0;   // leaves (no unstable neuron) the LP tolerance could not settle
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
  // the LP of a domain with `unstable` neurons neither constrained nor stable by the bounder's
  // bounds: exact when there are none, else over their triangle relaxation
  BabAnswer lp_domain(const BabQuestion& q, const Bounder& bounder, const int8_t* phases,
                      int unstable, bool holding, const double* lo, const double* hi,
                      std::vector<double>* point, std::vector<double>* out,
                      BabCounters* counters);
  // a candidate x: checked first pulled kFaceOffset of the width off the box's faces (a point
  // of the open box, so never on a face two property boxes share), else as it is; true, with
  // the point and its outputs, when the verdict there is `holding`
  bool try_point(bool holding, const double* lo, const double* hi, const double* x,
                 std::vector<double>* point, std::vector<double>* out);
  // phi(x) and its gradient (nin) into grad: phi < 0 where the verdict is `holding` (discrete:
  // the best action of the side that must lose minus the best of the side that must win;
  // continuous: the requirement closest to failing, signed)
  double margin(bool holding, const double* x, double* grad);
  // projected signed-gradient descent on phi from the centre and kAttackStarts - 1 uniform
  // starts (keyed by the box's coordinates), kAttackSteps steps each; true with a checked point
  bool attack(bool holding, const double* lo, const double* hi, std::vector<double>* point,
              std::vector<double>* out);
  // a forward pass at x: true when the property's verdict there is `holding`
  bool verdict_is(bool holding, const double* x, std::vector<double>* out);

  const VerifyNet& net_;
  const CompiledProperty& prop_;
  BabQuestions questions_;
  std::vector<std::unique_ptr<Bounder>> violation_bounders_, holding_bounders_;
  std::vector<double> lower_, upper_, scores_, x_, attack_x_, attack_g_;
  std::vector<std::vector<double>> acts_, pre_, delta_;  // margin()'s forward and backward
  size_t peak_domains_ = 0;
};

}  // namespace superl
