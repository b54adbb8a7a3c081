// verification of one property by bisection of its input box (ProVe-style, Corsi et al. 2020),
// completed by branch-and-bound on ReLU phases where the network allows it.
//
// the story of verify_property():
//   compile    the property becomes objectives over the outputs (rows of C, bounded together):
//              discrete, Q_a - Q_f for every allowed a and forbidden f, plus convex
//              combinations (mean over pairs and over all of the allowed actions, minus Q_f;
//              Q_a minus the mean over pairs and all of the forbidden ones), because
//              max_a Q_a >= any mean of the Q_a: a combination can prove what no single action
//              does over the box (one action greedy in one part of it, another elsewhere);
//              continuous, one row per requirement
//   loop       take up to `batch` boxes off the top of the frontier (a stack), bound them in
//              parallel (one Bounder per thread, results in indexed slots), then, in slot
//              order: count each decided box, split each undecided one in two along the
//              chosen input and push both halves, or count it undecided at the depth limit.
//              The batch size is fixed, so which boxes are bounded together - and everything
//              reported - is independent of the thread count.
//   decide     discrete: safe when, for every forbidden f, some row "mean of allowed - Q_f"
//              has lower bound > 0 (f is never greedy); violated when, for every allowed a,
//              some row "Q_a - mean of forbidden" has upper bound < 0 (a is never greedy).
//              continuous: safe when every requirement's lower bound exceeds its margin;
//              violated when some requirement's upper bound is at most its margin.
//   complete   with opt.bab, a box the bounds leave open at depth >= bab_from is decided by
//              branch-and-bound on ReLU phases (verify/bab.h), still inside the parallel step
//              (one BabSolver per thread): safe (no violation), violated (no point where the
//              property holds), mixed (both found) or, out of budget, undecided. Mixed and
//              undecided boxes are split on like undecided ones.
//   split      widest: the widest input (ties: the lowest index). smart: the input of largest
//              smear on the undecided objectives (verify/bounds.h), widest if all are 0.
//   report     a box at depth d holds 2^-d of the input volume (each split halves it); volumes
//              are sums of exact counts per depth, so the percentages are exact and
//              deterministic. violated + mixed + safe + undecided = 100%. The verdict: safe
//              when every box is, violated when a counterexample was checked, else undecided.
// counterexamples: the centre of each of the largest violated boxes (it violates: the whole box
// does), checked concretely; else the branch-and-bound's points in mixed boxes; else, the
// centres of undecided boxes at the depth limit where the property fails concretely.
// sampling: with opt.samples > 0, that many inputs drawn uniformly from the box (chunks of a
// fixed size, chunk c from Rng(c, Stream::kEvaluation, hash of the property name)) are checked
// concretely. Not a proof: a plain rate with its 95% Wilson interval. The counting bound draws
// as many from the union of the open (mixed and undecided) boxes instead, a box by its volume
// (its own stream), and states the whole box's rate at opt.confidence: the proved violated
// volume plus the open volume times the Clopper-Pearson interval of the open boxes' rate.
// memory: our own accounting of the peak bytes the verifier holds: the frontier's boxes at its
// largest, the batch slots and every thread's Bounder scratch (getrusage's ru_maxrss is a
// process-wide high-water mark, reported beside it as a delta).
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "verify/bounds.h"
#include "verify/network.h"
#include "verify/property.h"

namespace superl {

enum class SplitRule { kWidest = 0, kSmart = 1 };
const char* split_rule_name(SplitRule s);

// kMixed (branch-and-bound only): the box holds both a violation and a point where the
// property holds, each found and checked by a forward pass
enum class BoxStatus : uint8_t { kSafe = 0, kViolated = 1, kUnknown = 2, kMixed = 3 };

// a property as objectives over the network's outputs
struct CompiledProperty {
  bool discrete = true;
  std::vector<int> allowed, forbidden;  // discrete: action indices
  Eigen::MatrixXd objectives;           // (nobj, nout): the rows bounded for every box
  // discrete: safe_groups[j] lists rows g with g > 0 => forbidden[j] is not greedy;
  // violation_groups[i] lists rows g with g < 0 => allowed[i] is not greedy
  std::vector<std::vector<int>> safe_groups, violation_groups;
  std::vector<double> margins;          // continuous: row k must exceed margins[k]
};
CompiledProperty compile_property(const Property& p, int nout);

// the status of a box from its objective bounds (nobj each)
BoxStatus decide(const CompiledProperty& c, const double* lower, const double* upper);
// whether the property holds for the outputs y (nout); discrete: *greedy = argmax (ties: the
// lowest index, as the policies act)
bool holds_at(const CompiledProperty& c, const double* y, int* greedy = nullptr);
// the objective rows of an undecided box that the smart split should shrink: discrete, for each
// forbidden action not yet proved never greedy, its row closest to proving it; continuous,
// every requirement not yet proved. Returns their number, rows filled (at most nobj).
int undecided_rows(const CompiledProperty& c, const double* lower, const double* upper, int* rows);

struct VerifierOptions {
  BoundMethod bounds = BoundMethod::kSymbolic;  // how boxes are bounded
  SplitRule split = SplitRule::kSmart;          // which input a box is split along
  int depth = 20;              // most bisections along any path; undecided boxes there stay so
  int threads = 1;             // OpenMP threads bounding a batch
  long max_boxes = 0;          // 0: no limit; else stop bounding after this many boxes and count
                               // the rest of the frontier undecided
  int batch = 1024;            // boxes bounded per parallel step (fixed, for determinism)
  int max_counterexamples = 5; // counterexamples kept (largest violated boxes first)
  bool record_leaves = false;  // keep every decided box and undecided leaf (tests)
  long samples = 0;            // uniform random inputs for the sampled violation rate; 0: none
  // complete decision of the boxes the bounds leave undecided (verify/bab.h), from input depth
  // bab_from on: each box is proved safe, proved violated, or shown to hold both (mixed); only
  // mixed boxes and those whose search ran out are split further. ReLU networks only.
  bool bab = false;
  int bab_from = 6;            // input bisections before the branch-and-bound takes over
  long bab_budget = 300;       // domains per question (one per action or requirement) per box
  long max_domains = 0;        // 0: no limit; else stop after the batch that reaches it
  // the counting bound: `samples` inputs drawn uniformly from the boxes left open (mixed and
  // undecided, by volume) bound the violation rate there at this confidence (Clopper-Pearson),
  // and so the whole box's: violated + open * [low, high]
  double confidence = 0.99;
  uint64_t sample_seed = 0;    // keys both samplings' streams (with the property's name)
};

struct Counterexample {
  std::vector<double> input;   // (nin) a point where the property fails
  std::vector<double> output;  // (nout) the network's outputs there, in double
  int greedy = -1;             // discrete: the greedy action
  int depth = 0;               // depth of the box it is the centre of
  bool from_violated_box = true;  // false: found at the centre of an undecided box
  bool from_search = false;    // found by the branch-and-bound (inside a mixed box)
};

struct VerifyLeaf {
  std::vector<double> lo, hi;  // (nin)
  BoxStatus status = BoxStatus::kUnknown;
  int depth = 0;
};

struct VerifyResult {
  double violated_pct = 0.0, safe_pct = 0.0, undecided_pct = 0.0;  // of the input box volume
  double mixed_pct = 0.0;      // boxes proved to hold both (branch-and-bound)
  long boxes = 0;              // boxes bounded (the root included)
  long violated_boxes = 0, safe_boxes = 0, undecided_boxes = 0, mixed_boxes = 0;
  // the complete answer: "safe" (every box proved safe), "violated" (a checked
  // counterexample), or "undecided"
  std::string verdict;
  // branch-and-bound work: domains bounded, LP leaves, leaves the LP tolerance left open,
  // questions stopped by bab_budget, and whether max_domains stopped the search
  long domains = 0, lps = 0, lp_unknown = 0, bab_exhausted = 0;
  bool hit_domain_limit = false;
  // the counting bound on the violation rate of the whole box, in %, at `confidence`
  // (violated + open * Clopper-Pearson interval of the open boxes' samples); -1 without samples
  double confidence = 0.0;
  long open_samples = 0;       // of the samples, drawn in the open boxes
  double counting_low_pct = -1.0, counting_high_pct = -1.0;
  long undecided_violating = 0;  // undecided leaves whose centre violates concretely
  int deepest = 0;             // deepest box bounded
  bool hit_box_limit = false;  // max_boxes stopped the search
  double seconds = 0.0;        // wall time
  double cpu_seconds = 0.0;    // CPU time of the process over the same span, all threads
  double parallel_fraction = 0.0;  // share of the wall time spent in the parallel bounding
                                   // (Amdahl: T threads at most 1 / (1 - f + f / T) faster)
  size_t peak_frontier = 0;    // most boxes waiting in the frontier at once
  double memory_mb = 0.0;      // peak bytes held by the verifier (see above), MB = 1e6 bytes
  double rss_delta_mb = 0.0;   // growth of the process's ru_maxrss during the call, MB
  // a statistical estimate beside the formal answer: the fraction of `samples` uniform random
  // inputs where the property fails, with its 95% Wilson interval (all in %; -1 without samples)
  long samples = 0;
  double sampled_pct = -1.0, sampled_low_pct = -1.0, sampled_high_pct = -1.0;
  std::vector<Counterexample> counterexamples;
  std::vector<VerifyLeaf> leaves;  // with record_leaves
};

// the exact (Clopper-Pearson) two-sided interval for a binomial rate, k successes in n trials,
// at the given confidence, as fractions; n >= 1
void clopper_pearson(long k, long n, double confidence, double* low, double* high);

// verifies p on net over p's input box; p must have been parsed for net's input size
VerifyResult verify_property(const VerifyNet& net, const Property& p, const VerifierOptions& opt);

}  // namespace superl
