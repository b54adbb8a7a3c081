#include "evo/ga/ga.h"

#include <algorithm>
#include <numeric>

#include "core/error.h"
#include "core/serial.h"
#include "core/timer.h"
#include "rl/distributions.h"
#include "rl/registry.h"

namespace superl {

void GaConfig::bind(Config& c) {
  c.add("ga.population", &population, "N: members per generation, the elite included", 2, 100000);
  c.add("ga.truncation", &truncation, "T: the top T members are the next generation's parents", 1,
        100000);
  c.add("ga.sigma", &sigma, "mutation: child = parent + sigma * N(0, 1) on every weight", 0.0,
        100.0);
  c.add("ga.eval_episodes", &eval_episodes,
        "episodes per member and generation, the same seeds for every member", 1, 10000);
  c.add("ga.elite_candidates", &elite_candidates,
        "C: the top C members are run again to choose the elite", 1, 100000);
  c.add("ga.elite_episodes", &elite_episodes, "episodes of the elite candidates' second run", 1,
        10000);
  c.add("ga.test_episodes", &test_episodes,
        "the elite's test episodes per generation, apart from the run's (0: none)", 0, 10000);
  c.add("ga.continuous_hidden", &continuous_hidden,
        "hidden width of the members' network on a continuous-action task", 1, kMaxLayerWidth);
  c.add("ga.discrete_hidden", &discrete_hidden,
        "hidden width of the members' network on a discrete-action task", 1, kMaxLayerWidth);
}

void GaSettings::validate() const {
  if (values.truncation > values.population)
    throw UsageError("ga.truncation (" + std::to_string(values.truncation) +
                     ") must not exceed ga.population (" + std::to_string(values.population) +
                     ")");
  if (values.elite_candidates > values.population)
    throw UsageError("ga.elite_candidates (" + std::to_string(values.elite_candidates) +
                     ") must not exceed ga.population (" + std::to_string(values.population) +
                     ")");
}

namespace {
int hidden_of(const GaConfig& cfg, const TaskInfo& info) {
  return info.discrete ? cfg.discrete_hidden : cfg.continuous_hidden;
}
const char* hidden_key(const TaskInfo& info) {
  return info.discrete ? "ga.discrete_hidden" : "ga.continuous_hidden";
}
}  // namespace

Mlp ga_network(const GaConfig& cfg, const TaskInfo& info, uint64_t seed, int member) {
  Rng rng(seed, Stream::kInit, 2, static_cast<uint64_t>(member));
  const int h = hidden_of(cfg, info);
  const Activation hidden = info.discrete ? Activation::kRelu : Activation::kTanh;
  const Activation out = info.discrete ? Activation::kLinear : Activation::kTanh;
  Mlp net({info.nobs, h, h, info.nact}, {hidden, hidden, out});
  net.init(rng);
  return net;
}

void GaSettings::validate(const TaskInfo& info) const {
  check_layer_width(std::string(hidden_key(info)) + " = " + std::to_string(hidden_of(values, info)),
                    hidden_of(values, info));
}

PolicyHead GaSettings::head(const TaskInfo& info) const {
  PolicyHead h;  // direct: the outputs are the scores (discrete) or the action (continuous)
  h.nact = info.nact;
  h.scores = info.discrete ? "action scores" : "actions";
  return h;
}

void GaSettings::apply_head(const PolicyHead& recorded, const TaskInfo& info) {
  const PolicyHead mine = head(info);
  if (recorded != mine)
    throw Error("the GA's network has a " + mine.describe() + ", not a " + recorded.describe());
}

void GaSettings::apply_hidden(const std::vector<int>& sizes, const std::vector<Activation>& acts,
                              const TaskInfo& info) {
  // nobs-H-H-nact, H of one key per action space (ga_network)
  const Activation hidden = info.discrete ? Activation::kRelu : Activation::kTanh;
  const std::string have = "its network (" + network_text(sizes, acts) + ")";
  const bool fits = sizes.size() == 4 && acts.size() == 3 && sizes[1] == sizes[2] &&
                    acts[0] == hidden && acts[1] == hidden;
  if (!fits)
    throw Error(have + " has hidden layers the GA does not build on task " + info.name +
                ": two of one width (" + hidden_key(info) + "), " + activation_name(hidden));
  set_through_keys(values, {std::string(hidden_key(info)) + "=" + std::to_string(sizes[1])},
                   have + " has hidden layers outside the GA's settings");
}

std::unique_ptr<Policy> GaSettings::make_policy(const TaskInfo& info, uint64_t seed) const {
  return std::make_unique<GaPolicy>(ga_network(values, info, seed, 0), info.discrete);
}

GaPolicy::GaPolicy(Mlp net, bool discrete)
    : net_(std::move(net)), discrete_(discrete), out_(net_.nout(), 0.0f) {}

void GaPolicy::act(const float* obs, int* index, float* values) {
  if (discrete_) {
    net_.forward(obs, out_.data());
    *index = all_finite(out_.data(), net_.nout()) ? argmax(out_.data(), net_.nout()) : -1;
  } else {
    net_.forward(obs, values);  // tanh outputs: the action, in [-1, 1] (NaN stays NaN)
  }
}

std::unique_ptr<Policy> GaPolicy::clone() const {
  return std::make_unique<GaPolicy>(net_, discrete_);
}

PolicyHead GaPolicy::output_head() const {
  PolicyHead h;
  h.nact = net_.nout();
  h.scores = discrete_ ? "action scores" : "actions";
  return h;
}

Ga::Ga(const TaskSpec& spec, std::shared_ptr<const Scene> scene, const GaConfig& cfg,
       uint64_t seed, int threads)
    : cfg_(cfg), seed_(seed), evaluator_(spec, std::move(scene), threads) {
  prototype_ = std::make_unique<GaPolicy>(ga_network(cfg_, evaluator_.info(), seed, 0),
                                          evaluator_.info().discrete);
  elite_.assign(prototype_->genome(), prototype_->genome() + prototype_->genome_size());
}

std::vector<std::string> Ga::columns() const {
  return {"generation", "sigma", "best_fitness", "mean_fitness", "elite", "elite_fitness",
          "test_fitness", "eval_wall_s"};
}

std::vector<int> ga_ranking(const std::vector<MemberResult>& members) {
  std::vector<int> order(members.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return members[a].fitness > members[b].fitness; });
  return order;
}

namespace {
void append_items(const Evaluation& ev, const std::vector<int>& members,
                  std::vector<EpisodeStats>& out) {
  for (int m : members)
    for (int e = 0; e < ev.episodes; ++e) out.push_back(ev.items[static_cast<size_t>(m) * ev.episodes + e]);
}
}  // namespace

GenerationReport Ga::generation(Learner*, const GenerationContext& context) {
  Timer timer;
  const uint64_t g = static_cast<uint64_t>(context.generation);
  const int n = prototype_->genome_size();
  const int nmembers = cfg_.population;
  const bool first = parents_.empty();
  SUPERL_CHECK(first == (context.generation == 0), "a GA generation without its parents");

  // the members: generation 0 initialised afresh (ga_network), later ones the elite and
  // mutated parents
  std::vector<Member> members;
  std::vector<const float*> parents;
  if (first) {
    for (int m = 0; m < nmembers; ++m) {
      const Mlp net = ga_network(cfg_, evaluator_.info(), seed_, m);
      members.push_back(
          Member::explicit_genome(std::vector<float>(net.params(), net.params() + n)));
    }
  } else {
    members.push_back(Member::explicit_genome(elite_));
    for (const auto& p : parents_) parents.push_back(p.data());
    for (int c = 1; c < nmembers; ++c) {
      Rng pick(seed_, Stream::kSelection, g, static_cast<uint64_t>(c));
      const int parent = static_cast<int>(pick.below(parents.size()));
      // mut_p 1: every weight gets its own N(0, sigma) draw
      members.push_back(Member::mutated(parent, Mutation{seed_, g, static_cast<uint64_t>(c), 1.0,
                                                         cfg_.sigma}));
    }
  }
  const Evaluation ev =
      evaluator_.evaluate(*prototype_, parents, members, {seed_, g, cfg_.eval_episodes}, false);
  const std::vector<int> order = ga_ranking(ev.members);
  members_.clear();
  for (int m = 0; m < nmembers; ++m)
    members_.emplace_back(evaluator_.genome(m), evaluator_.genome(m) + n);

  // the next parents: the top T, best first
  std::vector<std::vector<float>> next;
  const int t = std::min(cfg_.truncation, nmembers);
  for (int i = 0; i < t; ++i)
    next.emplace_back(evaluator_.genome(order[i]), evaluator_.genome(order[i]) + n);
  // the elite: the top C run again on their own episodes (a key no first run uses), the best
  // of them there; ties go to the better first run
  const int c = std::min(cfg_.elite_candidates, nmembers);
  std::vector<int> candidates(order.begin(), order.begin() + c);
  std::vector<Member> again;
  for (int m : candidates)
    again.push_back(Member::explicit_genome(
        std::vector<float>(evaluator_.genome(m), evaluator_.genome(m) + n)));
  // the first run's episodes before the evaluator reuses its buffers
  GenerationReport r;
  std::vector<int> all(nmembers);
  std::iota(all.begin(), all.end(), 0);
  append_items(ev, all, r.episodes);
  r.members = ev.members;
  const Evaluation second = evaluator_.evaluate(*prototype_, {}, again,
                                                {seed_, (1ull << 32) | g, cfg_.elite_episodes},
                                                false);
  std::vector<int> second_all(c);
  std::iota(second_all.begin(), second_all.end(), 0);
  append_items(second, second_all, r.episodes);
  const int elite_rank = ga_ranking(second.members)[0];
  const int elite = candidates[elite_rank];
  elite_ = again[elite_rank].genome;
  parents_ = std::move(next);
  // what the run reports: the elite on test episodes of its own, apart from the run's
  const double test =
      test_champion(evaluator_, *prototype_, elite_.data(), seed_, g, cfg_.test_episodes, r);

  double mean = 0.0;
  for (const MemberResult& m : ev.members) mean += m.fitness;
  mean /= nmembers;
  r.updated = false;
  r.exploration = cfg_.sigma;
  r.wall_seconds = timer.seconds();
  using F = MetricValue::Format;
  r.row = {{"generation", static_cast<double>(context.generation), F::kInteger},
           {"sigma", cfg_.sigma, F::kFixed3},
           {"best_fitness", ev.members[order[0]].fitness, F::kFitness},
           {"mean_fitness", mean, F::kFixed3},
           {"elite", static_cast<double>(elite), F::kInteger},
           {"elite_fitness", second.members[elite_rank].fitness, F::kFitness},
           {"test_fitness", test, F::kFixed3},
           {"eval_wall_s", r.wall_seconds, F::kFixed3}};
  return r;
}

std::unique_ptr<Policy> Ga::policy() const {
  auto p = prototype_->clone();
  std::copy(elite_.begin(), elite_.end(), p->genome());
  return p;
}

void Ga::save_state(Writer& w) const {
  w.u64(parents_.size());
  for (const auto& p : parents_) w.floats(p.data(), p.size());
  w.floats(elite_.data(), elite_.size());
}

void Ga::load_state(Reader& r) {
  const uint64_t t = r.u64("GA parents");
  if (t > static_cast<uint64_t>(cfg_.truncation)) r.fail("more GA parents than ga.truncation");
  const size_t n = static_cast<size_t>(prototype_->genome_size());
  parents_.assign(t, std::vector<float>(n));
  for (auto& p : parents_) r.floats(p.data(), n, "GA parent");
  r.floats(elite_.data(), n, "GA elite");
}

}  // namespace superl
