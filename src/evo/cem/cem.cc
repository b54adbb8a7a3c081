#include "evo/cem/cem.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.h"
#include "core/serial.h"
#include "core/timer.h"
#include "rl/registry.h"

namespace superl {

void CemConfig::bind(Config& c) {
  c.add("cem.population", &population, "samples per generation (CEM-RL: 10)", 2, 10000);
  c.add("cem.n_grad", &n_grad, "samples that take TD3 gradient steps before their evaluation",
        0, 10000);
  c.add("cem.sigma_init", &sigma_init, "initial variance of every parameter", 0.0, 100.0);
  c.add("cem.damp", &damp, "noise added to the variance after each update, at the start", 0.0,
        100.0);
  c.add("cem.damp_limit", &damp_limit, "... decaying towards this", 0.0, 100.0);
  c.add("cem.damp_tau", &damp_tau, "decay of the noise: damp = tau damp + (1 - tau) limit", 0.0,
        1.0);
  c.add("cem.antithetic", &antithetic, "mirrored samples when the population is even");
  c.add("cem.eval_episodes", &eval_episodes, "episodes per sample and generation", 1, 10000);
  c.add("cem.test_episodes", &test_episodes,
        "mu's test episodes per generation, in no replay (0: none)", 0, 10000);
  c.add("cem.start_steps", &start_steps, "no gradient steps before this many environment steps",
        0, 2000000000);
  c.add("cem.hidden", &hidden, "width of the actor's and critics' two ReLU layers", 1,
        kMaxLayerWidth);
  c.add("cem.learning_rate", &learning_rate, "TD3's Adam step size, actor and critics", 0.0, 1.0);
  c.add("cem.batch_size", &batch_size, "transitions per gradient step", 1, 1 << 16);
  c.add("cem.buffer_size", &buffer_size, "replay slots", 1, 4000000);
  c.add("cem.gamma", &gamma, "discount factor", 0.0, 1.0);
  c.add("cem.tau", &tau, "Polyak rate of the target networks", 0.0, 1.0);
  c.add("cem.policy_noise", &policy_noise, "std of TD3's target smoothing noise", 0.0, 10.0);
  c.add("cem.noise_clip", &noise_clip, "the smoothing noise is clipped to +-noise_clip", 0.0,
        10.0);
}

void CemConfig::validate() const {
  if (n_grad > population)
    throw UsageError("cem.n_grad (" + std::to_string(n_grad) +
                     ") must not exceed cem.population (" + std::to_string(population) + ")");
}

Td3Config CemConfig::td3() const {
  Td3Config t;
  t.common.buffer_size = buffer_size;
  t.common.batch_size = batch_size;
  t.common.gamma = gamma;
  t.common.tau = tau;
  t.common.learning_starts = 0;  // never acts: the gradient phase starts by start_steps
  t.common.hidden = hidden;
  t.learning_rate = learning_rate;
  t.policy_noise = policy_noise;
  t.noise_clip = noise_clip;
  return t;
}

std::vector<double> cem_weights(int k) {
  std::vector<double> w(k);
  double sum = 0.0;
  for (int i = 0; i < k; ++i) sum += w[i] = std::log((k + 1.0) / (i + 1.0));
  for (double& x : w) x /= sum;
  return w;
}

Cem::Cem(const TaskSpec& spec, std::shared_ptr<const Scene> scene, const CemConfig& cfg,
         uint64_t seed, int threads)
    : cfg_(cfg), seed_(seed), evaluator_(spec, std::move(scene), threads), damp_(cfg.damp) {
  td3_ = std::make_unique<Td3Learner>(evaluator_.info(), cfg_.td3(), seed);
  td3_->set_threads(threads);
  // mu_0: a freshly initialised actor (TD3's); the variance sigma_init everywhere
  mu_.assign(td3_->genome(), td3_->genome() + td3_->genome_size());
  cov_.assign(mu_.size(), static_cast<float>(cfg_.sigma_init));
}

std::vector<std::string> Cem::columns() const {
  return {"generation", "best_fitness", "mean_fitness", "grad_fitness",
          "damp",       "mean_sigma",   "critic_updates", "test_fitness", "eval_wall_s"};
}

std::vector<std::vector<float>> Cem::ask(uint64_t generation) const {
  const int k = cfg_.population;
  const size_t n = mu_.size();
  const bool mirrored = cfg_.antithetic && k % 2 == 0;
  const int draws = mirrored ? k / 2 : k;
  std::vector<std::vector<float>> out(k, std::vector<float>(n));
  for (int i = 0; i < draws; ++i) {
    Rng rng(seed_, Stream::kMutation, generation, static_cast<uint64_t>(i));
    for (size_t j = 0; j < n; ++j) {
      const double e = rng.normal() * std::sqrt(static_cast<double>(cov_[j]));
      out[i][j] = static_cast<float>(mu_[j] + e);
      if (mirrored) out[i + draws][j] = static_cast<float>(mu_[j] - e);
    }
  }
  return out;
}

void Cem::tell(const std::vector<std::vector<float>>& samples,
               const std::vector<double>& fitness) {
  const int k = static_cast<int>(samples.size()), parents = k / 2;
  SUPERL_CHECK(static_cast<int>(fitness.size()) == k && parents >= 1, "cem tell: the samples");
  // best first; ties to the higher index (numpy's argsort reversed, as ERL's ranking)
  const std::vector<int> order = rank_best_first(fitness);
  const std::vector<double> w = cem_weights(parents);
  damp_ = cfg_.damp_tau * damp_ + (1.0 - cfg_.damp_tau) * cfg_.damp_limit;
  const size_t n = mu_.size();
  for (size_t j = 0; j < n; ++j) {
    double m = 0.0, v = 0.0;
    for (int i = 0; i < parents; ++i) {
      const double x = samples[order[i]][j];
      m += w[i] * x;
      v += w[i] * (x - mu_[j]) * (x - mu_[j]);
    }
    mu_[j] = static_cast<float>(m);
    cov_[j] = static_cast<float>(v / parents + damp_);
  }
}

GenerationReport Cem::generation(Learner*, const GenerationContext& context) {
  Timer timer;
  const uint64_t g = static_cast<uint64_t>(context.generation);
  std::vector<std::vector<float>> samples = ask(g);
  // the gradient phase, from the previous generation's steps
  const long updates_before = td3_->updates();
  double grad_fitness = 0.0;
  const int ngrad = std::min(cfg_.n_grad, cfg_.population);
  Timer training;
  if (total_steps_ > cfg_.start_steps && last_steps_ > 0)
    for (int i = 0; i < ngrad; ++i)
      td3_->improve(samples[i].data(), last_steps_ / ngrad, last_steps_);
  const double learner_seconds = training.seconds();

  std::vector<Member> members;
  for (const auto& s : samples) members.push_back(Member::explicit_genome(s));
  auto prototype = td3_->make_policy();
  const Evaluation ev =
      evaluator_.evaluate(*prototype, {}, members, {seed_, g, cfg_.eval_episodes}, true);
  std::vector<double> fitness;
  long steps = 0;
  for (int m = 0; m < cfg_.population; ++m) {
    fitness.push_back(ev.members[m].fitness);
    steps += ev.members[m].steps;
    if (m < ngrad) grad_fitness += ev.members[m].fitness / std::max(1, ngrad);
    for (int e = 0; e < cfg_.eval_episodes; ++e) td3_->add_experience(evaluator_.transitions(m, e));
  }
  tell(samples, fitness);
  last_steps_ = steps;
  total_steps_ += steps;

  GenerationReport r;
  const double test =
      test_champion(evaluator_, *prototype, mu_.data(), seed_, g, cfg_.test_episodes, r);
  r.members = ev.members;
  for (int m = 0; m < cfg_.population; ++m)
    for (int e = 0; e < ev.episodes; ++e)
      r.episodes.push_back(ev.items[static_cast<size_t>(m) * ev.episodes + e]);
  double sigma = 0.0;
  for (float c : cov_) sigma += std::sqrt(static_cast<double>(c));
  sigma /= static_cast<double>(cov_.size());
  r.exploration = sigma;
  r.updated = false;
  r.learner_seconds = learner_seconds;
  r.wall_seconds = timer.seconds();
  const double best = *std::max_element(fitness.begin(), fitness.end());
  const double mean = std::accumulate(fitness.begin(), fitness.end(), 0.0) / cfg_.population;
  using F = MetricValue::Format;
  r.row = {{"generation", static_cast<double>(context.generation), F::kInteger},
           {"best_fitness", best, F::kFitness},
           {"mean_fitness", mean, F::kFixed3},
           {"grad_fitness", grad_fitness, F::kFixed3},
           {"damp", damp_, F::kFixed3},
           {"mean_sigma", sigma, F::kFixed3},
           {"critic_updates", static_cast<double>(td3_->updates() - updates_before), F::kInteger},
           {"test_fitness", test, F::kFixed3},
           {"eval_wall_s", r.wall_seconds, F::kFixed3}};
  return r;
}

std::unique_ptr<Policy> Cem::policy() const {
  auto p = td3_->make_policy();
  std::copy(mu_.begin(), mu_.end(), p->genome());
  return p;
}

void Cem::save_state(Writer& w) const {
  w.floats(mu_);
  w.floats(cov_);
  w.f64(damp_);
  w.i64(total_steps_);
  w.i64(last_steps_);
  td3_->save_state(w);
}

void Cem::load_state(Reader& r) {
  r.floats(mu_, "CEM mean");
  r.floats(cov_, "CEM variance");
  damp_ = r.f64("CEM damping");
  total_steps_ = static_cast<long>(r.i64("CEM steps"));
  last_steps_ = static_cast<long>(r.i64("CEM last steps"));
  if (!(damp_ >= 0.0) || total_steps_ < 0 || last_steps_ < 0) r.fail("invalid CEM counters");
  for (float c : cov_)
    if (!(c >= 0.0f)) r.fail("a negative or non-finite CEM variance");
  td3_->load_state(r);
}

// ---------------------------------------------------------------------------------------------
// the members' network: TD3's actor

void CemSettings::validate(const TaskInfo& info) const {
  if (info.discrete)
    throw UsageError("--algo cem-td3 needs a continuous-action task; " + info.name +
                     " is discrete");
  check_layer_width("cem.hidden = " + std::to_string(values.hidden), values.hidden);
}

PolicyHead CemSettings::head(const TaskInfo& info) const { return deterministic_head(info); }

void CemSettings::apply_head(const PolicyHead& recorded, const TaskInfo& info) {
  require_head(recorded, head(info), "cem-td3", info);
}

void CemSettings::apply_hidden(const std::vector<int>& sizes, const std::vector<Activation>& acts,
                               const TaskInfo& info) {
  OffPolicyConfig c;
  c.hidden = values.hidden;
  offpolicy_apply_hidden(sizes, acts, info, "cem", Activation::kTanh, c);
  values.hidden = c.hidden;
}

std::unique_ptr<Policy> CemSettings::make_policy(const TaskInfo& info, uint64_t seed) const {
  Rng init(seed, Stream::kInit, 0);
  return std::make_unique<ActorPolicy>(
      DeterministicActor(info.nobs, info.nact, values.hidden, values.learning_rate, init).net,
      deterministic_head(info));
}

}  // namespace superl
