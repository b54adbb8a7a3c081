#include "verify/verifier.h"

#include <omp.h>
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include "core/error.h"
#include "core/rng.h"
#include "core/timer.h"
#include "verify/bab.h"
#include "verify/lp.h"

namespace superl {

namespace {

double max_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss * 1024.0 / 1e6;  // ru_maxrss is in KiB on Linux
}

// user + system CPU seconds of the whole process (every thread)
double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + 1e-6 * u.ru_utime.tv_usec + u.ru_stime.tv_sec +
         1e-6 * u.ru_stime.tv_usec;
}

int widest_input(const double* lo, const double* hi, int n) {
  int best = -1;
  double w = 0.0;
  for (int i = 0; i < n; ++i)
    if (hi[i] - lo[i] > w) {
      w = hi[i] - lo[i];
      best = i;
    }
  return best;  // -1: the box is a point
}

// what the parallel part computes for one box
struct Slot {
  BoxStatus status = BoxStatus::kUnknown;
  int split = -1;          // input to split along (undecided or mixed boxes above the depth limit)
  bool centre_violates = false;
  std::vector<double> centre_out;  // (nout) outputs at the centre, when checked
  int centre_greedy = -1;
  // branch-and-bound: a violation it found (a mixed box), and its work on this box
  bool found = false;
  std::vector<double> found_x, found_out, scratch_out;
  BabCounters bab;
};

// samples per chunk of the sampled estimate: a chunk's draws come from its own stream, so the
// estimate does not depend on the thread count
constexpr long kSampleChunk = 4096;

uint64_t name_hash(const std::string& s) {
  uint64_t h = 0xcbf29ce484222325ull;  // FNV-1a
  for (unsigned char c : s) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

// the 95% Wilson score interval of k successes in n trials, as fractions
void wilson(long k, long n, double* low, double* high) {
  const double z = 1.959963984540054, p = static_cast<double>(k) / n;
  const double denom = 1.0 + z * z / n;
  const double centre = (p + z * z / (2.0 * n)) / denom;
  const double half = z * std::sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denom;
  *low = std::max(0.0, centre - half);
  *high = std::min(1.0, centre + half);
}

// the regularised incomplete beta function I_x(a, b), by its continued fraction (evaluated with
// the modified Lentz method) on the side of x where it converges fast
double incomplete_beta(double a, double b, double x) {
  if (x <= 0.0) return 0.0;
  if (x >= 1.0) return 1.0;
  if (x > (a + 1.0) / (a + b + 2.0)) return 1.0 - incomplete_beta(b, a, 1.0 - x);
  const double log_front = std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) +
                           a * std::log(x) + b * std::log1p(-x);
  constexpr double kTiny = 1e-300, kEps = 1e-15;
  double c = 1.0, d = 1.0 - (a + b) * x / (a + 1.0);
  if (std::abs(d) < kTiny) d = kTiny;
  d = 1.0 / d;
  double h = d;
  for (int m = 1; m <= 100000; ++m) {
    // the even term m (b - m) x / ((a + 2m - 1)(a + 2m)), then the odd one
    for (int odd = 0; odd < 2; ++odd) {
      const double num = odd ? -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1.0))
                             : m * (b - m) * x / ((a + 2 * m - 1.0) * (a + 2 * m));
      d = 1.0 + num * d;
      if (std::abs(d) < kTiny) d = kTiny;
      c = 1.0 + num / c;
      if (std::abs(c) < kTiny) c = kTiny;
      d = 1.0 / d;
      h *= d * c;
      if (odd && std::abs(d * c - 1.0) < kEps) return std::exp(log_front) * h / a;
    }
  }
  return std::exp(log_front) * h / a;
}

// the p-quantile of Beta(a, b), by bisection of the monotone I_x(a, b)
double beta_quantile(double p, double a, double b) {
  double lo = 0.0, hi = 1.0;
  for (int it = 0; it < 200 && hi - lo > 1e-15; ++it) {
    const double mid = 0.5 * (lo + hi);
    (incomplete_beta(a, b, mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

void clopper_pearson(long k, long n, double confidence, double* low, double* high) {
  SUPERL_CHECK(n >= 1 && k >= 0 && k <= n && confidence > 0.0 && confidence < 1.0,
               "Clopper-Pearson takes 0 <= k <= n, n >= 1 and a confidence in (0, 1)");
  const double alpha = 1.0 - confidence;
  *low = k == 0 ? 0.0 : beta_quantile(alpha / 2, static_cast<double>(k),
                                      static_cast<double>(n - k + 1));
  *high = k == n ? 1.0 : beta_quantile(1.0 - alpha / 2, static_cast<double>(k + 1),
                                       static_cast<double>(n - k));
}

const char* split_rule_name(SplitRule s) { return s == SplitRule::kWidest ? "widest" : "smart"; }

CompiledProperty compile_property(const Property& p, int nout) {
  CompiledProperty c;
  c.discrete = p.discrete;
  if (!p.discrete) {
    c.objectives.setZero(static_cast<int>(p.require.size()), nout);
    for (size_t k = 0; k < p.require.size(); ++k) {
      SUPERL_CHECK(static_cast<int>(p.require[k].coeffs.size()) == nout,
                   "property " + p.name + " has one coefficient per output");
      for (int o = 0; o < nout; ++o) c.objectives(k, o) = p.require[k].coeffs[o];
      c.margins.push_back(p.require[k].margin);
    }
    return c;
  }
  for (int a = 0; a < nout; ++a)
    (std::binary_search(p.allowed.begin(), p.allowed.end(), a) ? c.allowed : c.forbidden)
        .push_back(a);
  SUPERL_CHECK(!c.allowed.empty() && !c.forbidden.empty() &&
                   static_cast<int>(c.allowed.size() + c.forbidden.size()) == nout,
               "property " + p.name + " partitions the actions");
  const int na = static_cast<int>(c.allowed.size()), nf = static_cast<int>(c.forbidden.size());
  std::vector<Eigen::RowVectorXd> rows;
  auto add = [&](const Eigen::RowVectorXd& r) {
    rows.push_back(r);
    return static_cast<int>(rows.size()) - 1;
  };
  // the subsets a mean is taken over: every pair, and the whole set when larger than a pair
  auto subsets = [](const std::vector<int>& set) {
    std::vector<std::vector<int>> out;
    const int n = static_cast<int>(set.size());
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) out.push_back({set[i], set[j]});
    if (n > 2) out.push_back(set);
    return out;
  };
  auto mean_of = [nout](const std::vector<int>& set) {
    Eigen::RowVectorXd r = Eigen::RowVectorXd::Zero(nout);
    for (int a : set) r(a) += 1.0 / set.size();
    return r;
  };
  auto unit = [nout](int a) {
    Eigen::RowVectorXd r = Eigen::RowVectorXd::Zero(nout);
    r(a) = 1.0;
    return r;
  };
  // Q_a - Q_f serves both proofs
  std::vector<int> pair_row(na * nf);
  for (int i = 0; i < na; ++i)
    for (int j = 0; j < nf; ++j)
      pair_row[i * nf + j] = add(unit(c.allowed[i]) - unit(c.forbidden[j]));
  c.safe_groups.resize(nf);
  c.violation_groups.resize(na);
  for (int j = 0; j < nf; ++j) {
    for (int i = 0; i < na; ++i) c.safe_groups[j].push_back(pair_row[i * nf + j]);
    // mean over allowed actions - Q_f > 0  =>  max allowed > Q_f
    for (const auto& set : subsets(c.allowed))
      c.safe_groups[j].push_back(add(mean_of(set) - unit(c.forbidden[j])));
  }
  for (int i = 0; i < na; ++i) {
    for (int j = 0; j < nf; ++j) c.violation_groups[i].push_back(pair_row[i * nf + j]);
    // Q_a - mean over forbidden actions < 0  =>  Q_a < max forbidden
    for (const auto& set : subsets(c.forbidden))
      c.violation_groups[i].push_back(add(unit(c.allowed[i]) - mean_of(set)));
  }
  c.objectives.resize(static_cast<int>(rows.size()), nout);
  for (size_t r = 0; r < rows.size(); ++r) c.objectives.row(r) = rows[r];
  return c;
}

BoxStatus decide(const CompiledProperty& c, const double* lower, const double* upper) {
  if (c.discrete) {
    // violated: no allowed action can be greedy anywhere in the box
    bool violated = true;
    for (const auto& group : c.violation_groups) {
      bool beaten = false;
      for (int r : group) beaten |= upper[r] < 0.0;
      violated &= beaten;
    }
    if (violated) return BoxStatus::kViolated;
    // safe: no forbidden action can be greedy anywhere in the box
    for (const auto& group : c.safe_groups) {
      bool beaten = false;
      for (int r : group) beaten |= lower[r] > 0.0;
      if (!beaten) return BoxStatus::kUnknown;
    }
    return BoxStatus::kSafe;
  }
  bool safe = true;
  for (size_t k = 0; k < c.margins.size(); ++k) {
    if (upper[k] <= c.margins[k]) return BoxStatus::kViolated;
    safe &= lower[k] > c.margins[k];
  }
  return safe ? BoxStatus::kSafe : BoxStatus::kUnknown;
}

bool holds_at(const CompiledProperty& c, const double* y, int* greedy) {
  const int nout = static_cast<int>(c.objectives.cols());
  if (c.discrete) {
    int best = 0;
    for (int a = 1; a < nout; ++a)
      if (y[a] > y[best]) best = a;
    if (greedy) *greedy = best;
    return std::binary_search(c.allowed.begin(), c.allowed.end(), best);
  }
  for (int k = 0; k < c.objectives.rows(); ++k) {
    double s = 0.0;
    for (int o = 0; o < nout; ++o) s += c.objectives(k, o) * y[o];
    if (!(s > c.margins[k])) return false;
  }
  return true;
}

int undecided_rows(const CompiledProperty& c, const double* lower, const double* upper, int* rows) {
  int n = 0;
  if (c.discrete) {
    for (const auto& group : c.safe_groups) {
      int best = -1;
      for (int r : group) {
        if (lower[r] > 0.0) {
          best = -1;  // proved: nothing to shrink for this forbidden action
          break;
        }
        if (best < 0 || lower[r] > lower[best]) best = r;
      }
      if (best >= 0) rows[n++] = best;
    }
    return n;
  }
  for (size_t k = 0; k < c.margins.size(); ++k)
    if (!(lower[k] > c.margins[k])) rows[n++] = static_cast<int>(k);
  return n;
}

VerifyResult verify_property(const VerifyNet& net, const Property& p, const VerifierOptions& opt) {
  SUPERL_CHECK(static_cast<int>(p.lo.size()) == net.nin(), "property box has the network's nin");
  SUPERL_CHECK(opt.depth >= 0 && opt.depth <= 1000, "depth in [0, 1000]");
  SUPERL_CHECK(opt.batch >= 1 && opt.threads >= 1, "batch and threads are positive");
  const Timer timer;
  const double rss_before = max_rss_mb();
  const double cpu_before = cpu_seconds();
  const CompiledProperty cp = compile_property(p, net.nout());
  const int nin = net.nin(), nout = net.nout(), nobj = static_cast<int>(cp.objectives.rows());
  const int threads = opt.threads;

  std::vector<std::unique_ptr<Bounder>> bounders;
  for (int t = 0; t < threads; ++t) bounders.emplace_back(new Bounder(net, cp.objectives));
  std::vector<std::unique_ptr<BabSolver>> solvers;
  if (opt.bab) {
    std::string why;
    if (!bab_supported(net, &why))
      throw UsageError("verify: branch-and-bound needs a ReLU network with a linear output, "
                       "and " + why);
    for (int t = 0; t < threads; ++t) solvers.emplace_back(new BabSolver(net, cp));
  }

  // the frontier: a stack of boxes, box b is lo[b*nin ..], hi[b*nin ..], depth[b]
  std::vector<double> stack_lo(p.lo), stack_hi(p.hi);
  std::vector<int> stack_depth = {0};
  // this batch's boxes, copied off the stack, and their results
  std::vector<double> batch_lo, batch_hi;
  std::vector<int> batch_depth;
  std::vector<Slot> slots(opt.batch);
  std::vector<double> bounds_lo(static_cast<size_t>(opt.batch) * nobj),
      bounds_hi(static_cast<size_t>(opt.batch) * nobj);
  // per-thread scratch for the split choice
  std::vector<std::vector<double>> influence(threads, std::vector<double>(nin));
  std::vector<std::vector<int>> rows(threads, std::vector<int>(nobj));
  std::vector<std::vector<double>> centre(threads, std::vector<double>(nin));

  // exact volume counts per depth
  std::vector<uint64_t> n_safe(opt.depth + 1), n_violated(opt.depth + 1),
      n_undecided(opt.depth + 1), n_mixed(opt.depth + 1);
  // the boxes left open (mixed and undecided leaves), for the counting bound
  std::vector<double> open_lo, open_hi;
  std::vector<int> open_depth;
  VerifyResult res;
  std::vector<Counterexample> cex_violated, cex_search, cex_undecided;
  const size_t box_bytes = 2 * nin * sizeof(double) + sizeof(int);
  size_t peak_stack = 1;
  double parallel_seconds = 0.0;  // wall time inside the parallel bounding

  auto keep_counterexample = [&](std::vector<Counterexample>& list, Counterexample&& c) {
    // the largest boxes first; among equals the first found (a fixed order)
    if (static_cast<int>(list.size()) >= opt.max_counterexamples &&
        (opt.max_counterexamples == 0 || list.back().depth <= c.depth))
      return;
    auto pos = std::upper_bound(list.begin(), list.end(), c.depth,
                                [](int d, const Counterexample& e) { return d < e.depth; });
    list.insert(pos, std::move(c));
    if (static_cast<int>(list.size()) > opt.max_counterexamples) list.pop_back();
  };

  while (!stack_depth.empty()) {
    long n = std::min<long>(opt.batch, static_cast<long>(stack_depth.size()));
    if (opt.max_domains > 0 && res.domains >= opt.max_domains) {
      res.hit_domain_limit = true;
      break;
    }
    if (opt.max_boxes > 0) {
      if (res.boxes >= opt.max_boxes) {
        res.hit_box_limit = true;
        break;
      }
      n = std::min<long>(n, opt.max_boxes - res.boxes);
    }
    // take the top n boxes off the stack
    const size_t first = stack_depth.size() - n;
    batch_lo.assign(stack_lo.begin() + first * nin, stack_lo.end());
    batch_hi.assign(stack_hi.begin() + first * nin, stack_hi.end());
    batch_depth.assign(stack_depth.begin() + first, stack_depth.end());
    stack_lo.resize(first * nin);
    stack_hi.resize(first * nin);
    stack_depth.resize(first);

    const Timer parallel_timer;
#pragma omp parallel for schedule(dynamic, 4) num_threads(threads)
    for (long b = 0; b < n; ++b) {
      const int t = omp_get_thread_num();
      Bounder& bounder = *bounders[t];
      const double* lo = batch_lo.data() + b * nin;
      const double* hi = batch_hi.data() + b * nin;
      double* lower = bounds_lo.data() + b * nobj;
      double* upper = bounds_hi.data() + b * nobj;
      Slot& s = slots[b];
      bounder.bound(opt.bounds, lo, hi, lower, upper);
      s.status = decide(cp, lower, upper);
      s.split = -1;
      s.centre_violates = false;
      s.found = false;
      s.bab = BabCounters();
      if (opt.bab && s.status == BoxStatus::kUnknown && batch_depth[b] >= opt.bab_from) {
        // the complete decision: no violation (safe), no point where it holds (violated), or
        // both found (mixed); a search out of budget leaves the box undecided
        BabSolver& solver = *solvers[t];
        const BabAnswer v =
            solver.search(false, lo, hi, opt.bab_budget, &s.found_x, &s.found_out, &s.bab);
        if (v == BabAnswer::kEmpty) {
          s.status = BoxStatus::kSafe;
        } else {
          s.found = v == BabAnswer::kFound;
          const BabAnswer h = solver.search(true, lo, hi, opt.bab_budget, &centre[t],
                                            &s.scratch_out, &s.bab);
          if (h == BabAnswer::kEmpty)
            s.status = BoxStatus::kViolated;
          else if (h == BabAnswer::kFound && s.found)
            s.status = BoxStatus::kMixed;
        }
      }
      const bool open = s.status == BoxStatus::kUnknown || s.status == BoxStatus::kMixed;
      const bool leaf = open && batch_depth[b] >= opt.depth;
      if (open && !leaf) {
        if (opt.split == SplitRule::kSmart) {
          const int nr = undecided_rows(cp, lower, upper, rows[t].data());
          bounder.influence(rows[t].data(), nr, influence[t].data());
          double best = 0.0;
          for (int i = 0; i < nin; ++i)
            if (hi[i] > lo[i] && influence[t][i] > best) {
              best = influence[t][i];
              s.split = i;
            }
        }
        if (s.split < 0) s.split = widest_input(lo, hi, nin);
      }
      const bool unsplittable = open && s.split < 0;
      if (s.status == BoxStatus::kViolated || leaf || unsplittable) {
        // a concrete check of the centre: a counterexample, or evidence in an undecided box
        for (int i = 0; i < nin; ++i) centre[t][i] = 0.5 * (lo[i] + hi[i]);
        s.centre_out.resize(nout);
        net.forward(centre[t].data(), s.centre_out.data());
        s.centre_violates = !holds_at(cp, s.centre_out.data(), &s.centre_greedy);
      }
    }

    parallel_seconds += parallel_timer.seconds();

    // in slot order: count, keep counterexamples, split
    for (long b = 0; b < n; ++b) {
      const Slot& s = slots[b];
      const int d = batch_depth[b];
      const double* lo = batch_lo.data() + b * nin;
      const double* hi = batch_hi.data() + b * nin;
      ++res.boxes;
      res.deepest = std::max(res.deepest, d);
      res.domains += s.bab.domains;
      res.lps += s.bab.lps;
      res.lp_unknown += s.bab.lp_unknown;
      res.bab_exhausted += s.bab.exhausted;
      if (s.found) {
        Counterexample c;
        c.input = s.found_x;
        c.output = s.found_out;
        if (cp.discrete) holds_at(cp, c.output.data(), &c.greedy);
        c.depth = d;
        c.from_violated_box = false;
        c.from_search = true;
        keep_counterexample(cex_search, std::move(c));
      }
      auto centre_example = [&](bool violated_box) {
        Counterexample c;
        c.input.resize(nin);
        for (int i = 0; i < nin; ++i) c.input[i] = 0.5 * (lo[i] + hi[i]);
        c.output = s.centre_out;
        c.greedy = cp.discrete ? s.centre_greedy : -1;
        c.depth = d;
        c.from_violated_box = violated_box;
        return c;
      };
      bool record = false;
      if (s.status == BoxStatus::kSafe) {
        ++n_safe[d];
        ++res.safe_boxes;
        record = true;
      } else if (s.status == BoxStatus::kViolated) {
        ++n_violated[d];
        ++res.violated_boxes;
        record = true;
        // the centre of a violated box violates in exact arithmetic; double rounding could
        // only matter on the decision boundary, so the check keeps honest examples only
        if (s.centre_violates) keep_counterexample(cex_violated, centre_example(true));
      } else if (s.split < 0) {
        if (s.status == BoxStatus::kMixed) {
          ++n_mixed[d];
          ++res.mixed_boxes;
        } else {
          ++n_undecided[d];
          ++res.undecided_boxes;
        }
        record = true;
        open_lo.insert(open_lo.end(), lo, lo + nin);
        open_hi.insert(open_hi.end(), hi, hi + nin);
        open_depth.push_back(d);
        if (s.centre_violates && s.status == BoxStatus::kUnknown) {
          ++res.undecided_violating;
          keep_counterexample(cex_undecided, centre_example(false));
        }
      } else {
        // two halves along the split input, pushed in a fixed order
        const int i = s.split;
        const double mid = 0.5 * (lo[i] + hi[i]);
        for (int half = 0; half < 2; ++half) {
          stack_lo.insert(stack_lo.end(), lo, lo + nin);
          stack_hi.insert(stack_hi.end(), hi, hi + nin);
          if (half == 0)
            stack_hi[stack_hi.size() - nin + i] = mid;
          else
            stack_lo[stack_lo.size() - nin + i] = mid;
          stack_depth.push_back(d + 1);
        }
      }
      if (record && opt.record_leaves)
        res.leaves.push_back({std::vector<double>(lo, lo + nin), std::vector<double>(hi, hi + nin),
                              s.status, d});
    }
    peak_stack = std::max(peak_stack, stack_depth.size() + static_cast<size_t>(n));
  }
  // a box limit leaves part of the frontier unexplored: undecided
  open_lo.insert(open_lo.end(), stack_lo.begin(), stack_lo.end());
  open_hi.insert(open_hi.end(), stack_hi.begin(), stack_hi.end());
  open_depth.insert(open_depth.end(), stack_depth.begin(), stack_depth.end());
  for (size_t b = 0; b < stack_depth.size(); ++b) {
    ++n_undecided[stack_depth[b]];
    ++res.undecided_boxes;
    if (opt.record_leaves)
      res.leaves.push_back({std::vector<double>(stack_lo.begin() + b * nin,
                                                stack_lo.begin() + (b + 1) * nin),
                            std::vector<double>(stack_hi.begin() + b * nin,
                                                stack_hi.begin() + (b + 1) * nin),
                            BoxStatus::kUnknown, stack_depth[b]});
  }

  // volumes: a box at depth d is 2^-d of the input box
  double safe = 0.0, violated = 0.0, undecided = 0.0, mixed = 0.0;
  for (int d = 0; d <= opt.depth; ++d) {
    safe += std::ldexp(static_cast<double>(n_safe[d]), -d);
    violated += std::ldexp(static_cast<double>(n_violated[d]), -d);
    undecided += std::ldexp(static_cast<double>(n_undecided[d]), -d);
    mixed += std::ldexp(static_cast<double>(n_mixed[d]), -d);
  }
  res.safe_pct = 100.0 * safe;
  res.violated_pct = 100.0 * violated;
  res.undecided_pct = 100.0 * undecided;
  res.mixed_pct = 100.0 * mixed;
  // counterexamples: the largest violated boxes' centres, else the searches' points, else
  // undecided boxes' centres
  res.counterexamples = !cex_violated.empty() ? cex_violated
                        : !cex_search.empty() ? cex_search
                                              : cex_undecided;
  const bool proved_safe = res.violated_boxes == 0 && res.mixed_boxes == 0 &&
                           res.undecided_boxes == 0;
  res.verdict = proved_safe ? "safe"
                : (!cex_violated.empty() || !cex_search.empty() || !cex_undecided.empty())
                    ? "violated"
                    : "undecided";
  res.peak_frontier = peak_stack;
  size_t bytes = peak_stack * box_bytes + open_depth.size() * box_bytes;
  bytes += slots.size() * (sizeof(Slot) + nout * sizeof(double)) +
           bounds_lo.size() * 2 * sizeof(double);
  for (const auto& b : bounders) bytes += b->scratch_bytes();
  for (const auto& b : solvers) bytes += b->scratch_bytes();
  res.memory_mb = bytes / 1e6;
  res.rss_delta_mb = max_rss_mb() - rss_before;
  res.seconds = timer.seconds();
  res.cpu_seconds = cpu_seconds() - cpu_before;
  res.parallel_fraction = res.seconds > 0.0 ? parallel_seconds / res.seconds : 0.0;

  // the sampled estimates, outside the verification's time: violations counted per chunk,
  // summed in chunk order (seed 0 keeps the streams of earlier versions)
  const std::string seed_tag = opt.sample_seed ? "#" + std::to_string(opt.sample_seed) : "";
  const long nchunks = (opt.samples + kSampleChunk - 1) / kSampleChunk;
  // opt.samples inputs from draw(rng, x), chunk c from Rng(c, kEvaluation, key): violations
  auto count_violations = [&](uint64_t key, const auto& draw) {
    std::vector<long> violations(nchunks, 0);
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
    for (long c = 0; c < nchunks; ++c) {
      Rng rng(static_cast<uint64_t>(c), Stream::kEvaluation, key);
      std::vector<double> x(nin), y(nout);
      const long n_here = std::min(kSampleChunk, opt.samples - c * kSampleChunk);
      for (long s = 0; s < n_here; ++s) {
        draw(rng, x.data());
        net.forward(x.data(), y.data());
        violations[c] += !holds_at(cp, y.data());
      }
    }
    long k = 0;
    for (long v : violations) k += v;
    return k;
  };
  res.confidence = opt.confidence;
  if (opt.samples > 0 && open_depth.empty()) {
    // nothing open: the rate is known exactly
    res.counting_low_pct = res.counting_high_pct = res.violated_pct;
  } else if (opt.samples > 0) {
    // the counting bound: uniform in the union of the open boxes (a box by its volume, then
    // uniform inside it)
    std::vector<double> cumulative(open_depth.size());
    double total = 0.0;
    for (size_t b = 0; b < open_depth.size(); ++b)
      cumulative[b] = total += std::ldexp(1.0, -open_depth[b]);
    const long k = count_violations(name_hash(p.name + "/open" + seed_tag),
                                    [&](Rng& rng, double* x) {
      const double u = rng.uniform(0.0, total);
      const size_t b = std::min<size_t>(
          std::upper_bound(cumulative.begin(), cumulative.end(), u) - cumulative.begin(),
          cumulative.size() - 1);
      for (int i = 0; i < nin; ++i) x[i] = rng.uniform(open_lo[b * nin + i], open_hi[b * nin + i]);
    });
    double low, high;
    clopper_pearson(k, opt.samples, opt.confidence, &low, &high);
    res.open_samples = opt.samples;
    res.counting_low_pct = 100.0 * (violated + total * low);
    res.counting_high_pct = 100.0 * (violated + total * high);
  }
  if (opt.samples > 0) {
    const long total = count_violations(name_hash(p.name + seed_tag), [&](Rng& rng, double* x) {
      for (int i = 0; i < nin; ++i) x[i] = rng.uniform(p.lo[i], p.hi[i]);
    });
    double low, high;
    wilson(total, opt.samples, &low, &high);
    res.samples = opt.samples;
    res.sampled_pct = 100.0 * total / opt.samples;
    res.sampled_low_pct = 100.0 * low;
    res.sampled_high_pct = 100.0 * high;
  }
  return res;
}

}  // namespace superl
