#include "cli/verify.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "cli/policy.h"
#include "core/config.h"
#include "core/error.h"
#include "core/json.h"
#include "core/fs.h"
#include "run/run_folder.h"
#include "run/algorithms.h"
#include "sim/registry.h"
#include "verify/bab.h"
#include "verify/property.h"

namespace superl {

namespace {

std::string parent(const std::string& path) {
  const size_t s = path.find_last_of('/');
  return s == std::string::npos ? "." : (s == 0 ? "/" : path.substr(0, s));
}


std::string num(double v, int precision = 17) {
  if (!std::isfinite(v)) return "null";
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.*g", precision, v);
  return buf;
}

template <class T>
std::string json_array(const std::vector<T>& v, int precision = 17) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + num(v[i], precision);
  return s + "]";
}

std::string vec_text(const std::vector<double>& v, int precision = 4) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? " " : "") + num(v[i], precision);
  return s + "]";
}

}  // namespace

void VerifyTarget::float_outputs(const double* x, float* y) const {
  std::vector<float> xf(mlp.nin());
  for (int i = 0; i < mlp.nin(); ++i) xf[i] = static_cast<float>(x[i]);
  // the policy's own scores (a dueling head combined by its learner's code, not by the fold)
  policy->scores(xf.data(), y);
}

int VerifyTarget::policy_greedy(const double* x) const {
  std::vector<float> xf(mlp.nin());
  for (int i = 0; i < mlp.nin(); ++i) xf[i] = static_cast<float>(x[i]);
  int index = -1;
  std::vector<float> values(mlp.nout());  // unused by a discrete policy
  policy->act(xf.data(), &index, values.data());
  return index;
}

VerifyTarget make_verify_target(const PolicyCheckpoint& ck, const RunConfig* cfg,
                                const TaskInfo& info, const std::string& label) {
  const std::string where = "checkpoint " + label + ": ";
  algo_spec(ck.algo);  // a known algorithm, or a clear error
  if (ck.task != info.name)
    throw Error(where + "it is for task " + ck.task + ", not " + info.name);
  if (ck.sizes.size() < 2 || ck.acts.size() + 1 != ck.sizes.size())
    throw Error(where + "malformed network shape");
  if (ck.sizes.front() != info.nobs)
    throw Error(where + "the network takes " + std::to_string(ck.sizes.front()) +
                " inputs but task " + info.name + " has " + std::to_string(info.nobs) +
                " observations");
  VerifyTarget t;
  t.mlp = Mlp(ck.sizes, ck.acts);
  for (int l = 0; l < t.mlp.nlayers(); ++l)
    if (!verifiable_activation(ck.acts[l]))
      throw Error(where + "its network (" + t.mlp.describe() + ") has a " +
                  activation_name(ck.acts[l]) + " layer (layer " + std::to_string(l + 1) +
                  "); verification bounds linear, ReLU and tanh layers only");
  if (static_cast<int>(ck.genome.size()) != t.mlp.nparams())
    throw Error(where + "genome has " + std::to_string(ck.genome.size()) + " floats, network " +
                t.mlp.describe() + " needs " + std::to_string(t.mlp.nparams()));
  std::copy(ck.genome.begin(), ck.genome.end(), t.mlp.params());
  // the head the checkpoint records (format 4 on), else the run's own settings', or the
  // algorithm's defaults' for a bare checkpoint
  const PolicyHead head = policy_head(checkpoint_settings(ck, cfg, info, label), info);
  t.outputs = head.scores;
  t.head = head.describe();
  switch (head.kind) {
    case PolicyHead::Kind::kDistributional:
      throw Error(where + "a C51 head: its Q values are expectations of softmaxes, not a "
                  "piecewise-linear function of the network; verification supports the plain "
                  "and dueling heads only");
    case PolicyHead::Kind::kSquashedGaussian:
      throw Error(where + "a squashed Gaussian head (SAC): its action is tanh of the mean output "
                  "and its other outputs are log-std parameters; verification supports the "
                  "plain and dueling heads only");
    case PolicyHead::Kind::kDueling:
      t.dueling = true;
      if (t.mlp.nout() != 1 + info.nact)
        throw Error(where + "the network has " + std::to_string(t.mlp.nout()) +
                    " outputs; a dueling head on task " + info.name + " has " +
                    std::to_string(1 + info.nact) + " (is the run's config right?)");
      t.net = verify_net_from_dueling(t.mlp, info.nact);
      break;
    case PolicyHead::Kind::kDirect:
      if (t.mlp.nout() != info.nact)
        throw Error(where + "the network has " + std::to_string(t.mlp.nout()) + " outputs; " +
                    t.outputs + " on task " + info.name + " are " + std::to_string(info.nact) +
                    " (is the run's config right?)");
      t.net = verify_net_from_mlp(t.mlp);
      break;
  }
  if (ck.normalizer) {
    // clip(s x + shift) in front of the network: inside the clip range it is the affine map,
    // folded into the first layer in double, W' = W diag(s), b' = b + W shift
    const ObsNormalizer& n = *ck.normalizer;
    Eigen::VectorXd scale(n.size()), shift(n.size());
    for (int i = 0; i < n.size(); ++i) {
      scale(i) = n.scale(i);
      shift(i) = n.shift(i);
    }
    t.net.bias[0] += t.net.weight[0] * shift;
    t.net.weight[0] = t.net.weight[0] * scale.asDiagonal();
    t.net.weight_abs[0] = t.net.weight[0].cwiseAbs();
    t.net.description += " (input normaliser folded)";
    t.normalizer = n;
  }
  // the policy its learner builds from the file, as eval runs it: its greedy actions are
  // reported beside the verifier's
  t.policy = checkpoint_policy(ck, cfg, info, label);
  return t;
}

std::string VerifyTarget::normalizer_clips(const std::vector<double>& lo,
                                           const std::vector<double>& hi) const {
  if (!normalizer) return "";
  const ObsNormalizer& n = *normalizer;
  for (int i = 0; i < n.size() && i < static_cast<int>(lo.size()); ++i) {
    const double a = n.scale(i) * lo[i] + n.shift(i), b = n.scale(i) * hi[i] + n.shift(i);
    const double far = std::max(std::abs(a), std::abs(b));
    if (far > n.clip)
      return "input " + std::to_string(i) + " reaches " + num(far, 4) +
             " standard deviations from the policy's observation mean, where its normaliser "
             "clips (at " + num(n.clip, 4) + "): the folded network is not the policy there";
  }
  return "";
}

namespace {

const char* counterexample_source(const Counterexample& c) {
  return c.from_violated_box ? "centre of a violated box"
         : c.from_search     ? "branch-and-bound point in a mixed box"
                             : "centre of an undecided box";
}

}  // namespace

int run_verify(const VerifyOptions& opt) {
  // options
  if (opt.run.empty() == opt.checkpoint.empty())
    throw UsageError("verify needs exactly one of --run FOLDER or --checkpoint FILE");
  if (opt.depth < -1 || opt.depth > 200)
    throw UsageError("--depth must be in [0, 200] (got " + std::to_string(opt.depth) + ")");
  if (opt.threads < 0)
    throw UsageError("--threads must be positive (got " + std::to_string(opt.threads) + ")");
  if (opt.max_boxes < 0) throw UsageError("--max-boxes must be positive or 0 (no limit)");
  VerifierOptions vo;
  if (opt.method == "interval") vo.bounds = BoundMethod::kInterval;
  else if (opt.method == "symbolic" || opt.method == "bab" || opt.method.empty())
    vo.bounds = BoundMethod::kSymbolic;
  else throw UsageError("--method " + opt.method + ": expected bab, symbolic or interval");
  if (opt.split == "widest") vo.split = SplitRule::kWidest;
  else if (opt.split == "smart") vo.split = SplitRule::kSmart;
  else throw UsageError("--split " + opt.split + ": expected widest or smart");
  vo.threads = opt.threads > 0 ? opt.threads : omp_get_num_procs();
  vo.max_boxes = opt.max_boxes;
  if (opt.samples < 0) throw UsageError("--samples must be positive or 0 (none)");
  vo.samples = opt.samples;
  if (opt.bab_from < 0 || opt.bab_from > 200)
    throw UsageError("--bab-from must be in [0, 200] (got " + std::to_string(opt.bab_from) + ")");
  if (opt.bab_budget < 1)
    throw UsageError("--bab-budget must be at least 1 (got " + std::to_string(opt.bab_budget) +
                     ")");
  if (opt.max_domains < 0) throw UsageError("--max-domains must be positive or 0 (no limit)");
  if (!(opt.confidence > 0.0 && opt.confidence < 1.0))
    throw UsageError("--confidence must be in (0, 1) (got " + num(opt.confidence, 6) + ")");
  vo.bab_from = opt.bab_from;
  vo.bab_budget = opt.bab_budget;
  vo.max_domains = opt.max_domains;
  vo.confidence = opt.confidence;

  // the checkpoint and its run
  std::string folder = opt.run, ckpt = opt.checkpoint;
  check_policy_flag(opt.checkpoint, opt.policy);
  if (!opt.run.empty()) {
    ckpt = run_checkpoint(opt.run, opt.policy);
  } else {
    if (!path_exists(ckpt)) throw UsageError("--checkpoint " + ckpt + ": no such file");
    // <run>/checkpoints/<name>.ckpt: use the run's config when it is there
    const std::string guess = parent(parent(ckpt));
    folder = path_exists(guess + "/config.toml") ? guess : "";
  }
  const PolicyCheckpoint ck = load_checkpoint(ckpt);
  RunConfig cfg;
  const bool have_config = !folder.empty() && path_exists(folder + "/config.toml");
  if (have_config) {
    cfg = load_run_config_file(folder + "/config.toml");
    check_checkpoint_run(ckpt, ck.task, ck.algo, cfg.run, folder + "/config.toml");
  } else if (!ck.head) {
    // format 1 to 3 record no head: the algorithm's defaults say how to read the outputs
    std::fprintf(stderr, "verify: no config.toml for %s: assuming the %s defaults\n",
                 ckpt.c_str(), ck.algo.c_str());
  }
  const std::string scene = !opt.scene.empty() ? opt.scene : (have_config ? cfg.run.scene : "");
  LoadedTask loaded = load_task(ck.task, scene);
  const TaskInfo& info = loaded.task->info();
  const VerifyTarget target = make_verify_target(ck, have_config ? &cfg : nullptr, info, ckpt);

  // the properties
  const std::string dir = opt.properties_dir.empty() ? properties_dir() : opt.properties_dir;
  const std::vector<Property> props = select_properties(opt.properties, dir, info);

  // the method: bab wherever the network is piecewise linear, unless another is asked for
  std::string why;
  const bool bab_ok = bab_supported(target.net, &why);
  const std::string method = !opt.method.empty() ? opt.method : bab_ok ? "bab" : "symbolic";
  if (method == "bab" && !bab_ok)
    throw UsageError("--method bab: the branch-and-bound on ReLU phases needs a ReLU network "
                     "with a linear output, and " + target.net.description + " is not: " + why +
                     " (use --method symbolic)");
  vo.bab = method == "bab";
  vo.depth = opt.depth >= 0 ? opt.depth : vo.bab ? 12 : 20;

  std::fprintf(stderr, "verify: %s/%s %s -> %s (%s%s); method %s, split %s, depth %d, "
               "threads %d\n", ck.task.c_str(), ck.algo.c_str(), target.net.description.c_str(),
               target.outputs.c_str(), target.head.c_str(),
               ck.head ? "; recorded in the checkpoint" : "", method.c_str(),
               opt.split.c_str(), vo.depth, vo.threads);
  if (vo.bab)
    std::fprintf(stderr, "verify: branch-and-bound from depth %d, %ld domains per question and "
                 "box%s\n", vo.bab_from, vo.bab_budget,
                 vo.max_domains ? (", at most " + std::to_string(vo.max_domains) +
                                   " per property").c_str() : "");

  // verify, one table row each
  std::vector<VerifyResult> results;
  const std::string counting_head = "viol. % " + num(100.0 * vo.confidence, 4) + "% bound";
  std::printf("%-12s %-9s %10s %9s %9s %11s %9s %10s %8s %9s %18s %9s\n", "property", "verdict",
              "violated %", "mixed %", "safe %", "undecided %", "boxes", "domains", "time (s)",
              "memory MB", counting_head.c_str(), "sampled %");
  for (const Property& p : props) {
    const std::string clips = target.normalizer_clips(p.lo, p.hi);
    if (!clips.empty()) throw Error("property " + p.name + ": " + clips);
  }
  for (const Property& p : props) {
    VerifyResult r = verify_property(target.net, p, vo);
    std::printf("%-12s %-9s %10.3f %9.3f %9.3f %11.3f %9ld %10ld %8.2f %9.3f", p.name.c_str(),
                r.verdict.c_str(), r.violated_pct, r.mixed_pct, r.safe_pct, r.undecided_pct,
                r.boxes, r.domains, r.seconds, r.memory_mb);
    if (r.samples > 0) {
      const std::string bound = num(r.counting_low_pct, 3) + " - " + num(r.counting_high_pct, 3);
      std::printf(" %18s %9.3f", bound.c_str(), r.sampled_pct);
    } else {
      std::printf(" %18s %9s", "-", "-");
    }
    std::printf("\n");
    std::fflush(stdout);
    results.push_back(std::move(r));
  }

  std::printf("(verdict: safe, every box proved safe; violated, a counterexample checked by a "
              "forward pass; undecided, neither. violated %% is proved; the violated volume "
              "lies in [violated, violated + mixed + undecided]%s)\n",
              vo.bab ? "; mixed boxes were shown to hold both a violation and a safe point" : "");
  if (vo.samples > 0)
    std::printf("(bound: the violation rate at %s%% confidence, from %ld uniform inputs of the "
                "mixed and undecided boxes (Clopper-Pearson) and the proved volumes; sampled %%: "
                "violations among %ld uniform inputs of the whole box, a plain estimate)\n",
                num(100.0 * vo.confidence, 4).c_str(), vo.samples, vo.samples);

  // counterexamples
  auto action_text = [&](int a) {
    return a >= 0 && a < info.nact ? info.action_names[a] : std::string("?");
  };
  bool any = false;
  for (size_t k = 0; k < props.size(); ++k) {
    const VerifyResult& r = results[k];
    if (r.counterexamples.empty()) continue;
    if (!any) std::printf("\ncounterexamples (first per property; all in verify.json):\n");
    any = true;
    const Counterexample& c = r.counterexamples.front();
    std::printf("  %s: input %s\n    -> %s %s", props[k].name.c_str(), vec_text(c.input).c_str(),
                target.outputs.c_str(), vec_text(c.output).c_str());
    if (props[k].discrete) std::printf(", greedy %s", action_text(c.greedy).c_str());
    std::printf(" (%s at depth %d)\n", counterexample_source(c), c.depth);
  }

  // verify.json
  std::ostringstream js;
  js << "{\n";
  js << "  \"checkpoint\": " << json_string(ckpt) << ",\n";
  js << "  \"task\": " << json_string(ck.task) << ",\n";
  js << "  \"algo\": " << json_string(ck.algo) << ",\n";
  js << "  \"network\": " << json_string(target.net.description) << ",\n";
  js << "  \"outputs\": " << json_string(target.outputs) << ",\n";
  js << "  \"head\": " << json_string(target.head) << ",\n";
  js << "  \"method\": " << json_string(method) << ",\n";
  js << "  \"bounds\": " << json_string(bound_method_name(vo.bounds)) << ",\n";
  js << "  \"bab_from\": " << (vo.bab ? std::to_string(vo.bab_from) : "null") << ",\n";
  js << "  \"bab_budget\": " << (vo.bab ? std::to_string(vo.bab_budget) : "null") << ",\n";
  js << "  \"max_domains\": " << vo.max_domains << ",\n";
  js << "  \"confidence\": " << num(vo.confidence, 6) << ",\n";
  js << "  \"split\": " << json_string(opt.split) << ",\n";
  js << "  \"depth\": " << vo.depth << ",\n";
  js << "  \"threads\": " << vo.threads << ",\n";
  js << "  \"max_boxes\": " << vo.max_boxes << ",\n";
  js << "  \"memory_basis\": \"peak bytes held by the verifier: frontier boxes at their most, "
        "batch slots, per-thread bound scratch; rss_delta_mb is the growth of the process's "
        "ru_maxrss\",\n";
  js << "  \"properties\": [";
  for (size_t k = 0; k < props.size(); ++k) {
    const Property& p = props[k];
    const VerifyResult& r = results[k];
    js << (k ? "," : "") << "\n    {\n";
    js << "      \"name\": " << json_string(p.name) << ",\n";
    js << "      \"file\": " << json_string(p.file) << ",\n";
    js << "      \"description\": " << json_string(p.description) << ",\n";
    js << "      \"input_lo\": " << json_array(p.lo) << ",\n";
    js << "      \"input_hi\": " << json_array(p.hi) << ",\n";
    js << "      \"output\": " << json_string(p.output_text) << ",\n";
    js << "      \"verdict\": " << json_string(r.verdict) << ",\n";
    js << "      \"violated_pct\": " << num(r.violated_pct, 10) << ",\n";
    js << "      \"mixed_pct\": " << num(r.mixed_pct, 10) << ",\n";
    js << "      \"violated_volume_bracket_pct\": [" << num(r.violated_pct, 10) << ", "
       << num(r.violated_pct + r.mixed_pct + r.undecided_pct, 10) << "],\n";
    js << "      \"safe_pct\": " << num(r.safe_pct, 10) << ",\n";
    js << "      \"undecided_pct\": " << num(r.undecided_pct, 10) << ",\n";
    js << "      \"boxes\": " << r.boxes << ",\n";
    js << "      \"violated_boxes\": " << r.violated_boxes << ",\n";
    js << "      \"safe_boxes\": " << r.safe_boxes << ",\n";
    js << "      \"undecided_boxes\": " << r.undecided_boxes << ",\n";
    js << "      \"mixed_boxes\": " << r.mixed_boxes << ",\n";
    js << "      \"domains\": " << r.domains << ",\n";
    js << "      \"lp_leaves\": " << r.lps << ",\n";
    js << "      \"lp_unsettled\": " << r.lp_unknown << ",\n";
    js << "      \"bab_exhausted\": " << r.bab_exhausted << ",\n";
    js << "      \"hit_domain_limit\": " << (r.hit_domain_limit ? "true" : "false") << ",\n";
    js << "      \"undecided_violating\": " << r.undecided_violating << ",\n";
    js << "      \"deepest\": " << r.deepest << ",\n";
    js << "      \"hit_box_limit\": " << (r.hit_box_limit ? "true" : "false") << ",\n";
    js << "      \"seconds\": " << num(r.seconds, 6) << ",\n";
    js << "      \"cpu_seconds\": " << num(r.cpu_seconds, 6) << ",\n";
    js << "      \"parallel_fraction\": " << num(r.parallel_fraction, 4) << ",\n";
    js << "      \"peak_frontier_boxes\": " << r.peak_frontier << ",\n";
    js << "      \"memory_mb\": " << num(r.memory_mb, 6) << ",\n";
    js << "      \"rss_delta_mb\": " << num(r.rss_delta_mb, 6) << ",\n";
    js << "      \"samples\": " << r.samples << ",\n";
    js << "      \"sampled_violation_pct\": " << (r.samples ? num(r.sampled_pct, 8) : "null")
       << ",\n";
    js << "      \"sampled_violation_95ci_pct\": "
       << (r.samples ? "[" + num(r.sampled_low_pct, 8) + ", " + num(r.sampled_high_pct, 8) + "]"
                     : "null")
       << ",\n";
    js << "      \"counting_bound_pct\": "
       << (r.samples ? "[" + num(r.counting_low_pct, 8) + ", " + num(r.counting_high_pct, 8) + "]"
                     : "null")
       << ",\n";
    js << "      \"counting_confidence\": " << num(r.confidence, 6) << ",\n";
    js << "      \"counting_samples\": " << r.open_samples << ",\n";
    js << "      \"counterexamples\": [";
    for (size_t e = 0; e < r.counterexamples.size(); ++e) {
      const Counterexample& c = r.counterexamples[e];
      std::vector<float> yf(target.net.nout());
      target.float_outputs(c.input.data(), yf.data());
      std::vector<double> yfd(yf.begin(), yf.end());
      js << (e ? "," : "") << "\n        {\"input\": " << json_array(c.input)
         << ", \"outputs\": " << json_array(c.output)
         << ", \"outputs_float\": " << json_array(yfd, 9);
      // greedy_float: the policy's own choice, as eval and render run it
      if (p.discrete)
        js << ", \"greedy\": " << json_string(action_text(c.greedy)) << ", \"greedy_float\": "
           << json_string(action_text(target.policy_greedy(c.input.data())));
      js << ", \"depth\": " << c.depth << ", \"in\": "
         << json_string(counterexample_source(c)) << "}";
    }
    js << (r.counterexamples.empty() ? "]\n" : "\n      ]\n");
    js << "    }";
  }
  js << "\n  ]\n}\n";
  const std::string json_path =
      !opt.json.empty() ? opt.json
                        : (!folder.empty() ? folder : parent(ckpt)) +
                              (opt.policy == "best" ? "/verify_best.json" : "/verify.json");
  write_file_atomic(json_path, js.str());
  std::fprintf(stderr, "verify: wrote %s\n", json_path.c_str());
  return 0;
}

}  // namespace superl
