#include "run/bench.h"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <vector>

#include "core/error.h"
#include "core/timer.h"
#include "evo/evaluator.h"
#include "evo/pderl/pderl.h"
#include "nn/mlp.h"
#include "rl/registry.h"
#include "run/algorithms.h"
#include "sim/rollout.h"
#include "sim/registry.h"

namespace superl {

namespace {

// the median of a sample (the upper one of an even count)
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// a random action for any task
void random_action(const TaskInfo& info, Rng& rng, Action& a, float* values) {
  if (info.discrete) {
    a = Action::discrete(static_cast<int>(rng.below(info.nact)));
  } else {
    for (int i = 0; i < info.nact; ++i) values[i] = static_cast<float>(rng.uniform(-1, 1));
    a = Action::continuous(values);
  }
}

// uniformly random actions as run_episode's `act`: through the rollout, as training runs
// them (sensing, reward and all)
auto random_actor(const TaskInfo& info, Rng& rng) {
  return [&info, &rng](const float*, int* index, float* values) {
    if (info.discrete) *index = static_cast<int>(rng.below(info.nact));
    else
      for (int i = 0; i < info.nact; ++i) values[i] = static_cast<float>(rng.uniform(-1, 1));
  };
}

// control steps per second of `nthreads` tasks stepping random actions in parallel: by the
// wall clock, or (one thread) by the thread's CPU clock
template <class Clock>
double control_steps_per_second(const std::shared_ptr<const Scene>& scene, const TaskSpec& spec,
                                int nthreads, double seconds) {
  std::vector<std::unique_ptr<Task>> tasks;
  for (int t = 0; t < nthreads; ++t) tasks.push_back(spec.make(scene));
  std::vector<long> counts(nthreads, 0);
  std::vector<double> walls(nthreads, 0.0);
#pragma omp parallel num_threads(nthreads)
  {
    const int t = omp_get_thread_num();
    Task& task = *tasks[t];
    Rng rng(1, Stream::kBench, t);
    Rng episode_rng(1, Stream::kEpisode, t);
    RolloutScratch scratch(task.info());
    const auto random_act = random_actor(task.info(), rng);
    task.restart();
    Clock timer;
    long n = 0;
    while (timer.seconds() < seconds) {
      task.reset(episode_rng);
      n += run_episode(task, scratch, random_act).steps;
    }
    counts[t] = n;
    walls[t] = timer.seconds();
  }
  double rate = 0.0;
  for (int t = 0; t < nthreads; ++t) rate += counts[t] / walls[t];
  return rate;
}

// raw mj_step/s on the task's own model and state, the same controls held, by the thread's
// CPU clock
double raw_steps_per_second(const TaskSpec& spec, const std::shared_ptr<const Scene>& scene,
                            double seconds, int* physics_per_control) {
  auto task = spec.make(scene);
  Rng episode_rng(1, Stream::kEpisode, 0);
  task->restart();
  task->reset(episode_rng);
  Rng rng(2, Stream::kBench);
  float values[16];
  Action a;
  random_action(task->info(), rng, a, values);
  long before = task->physics_steps();
  task->step(a);
  *physics_per_control = static_cast<int>(task->physics_steps() - before);
  const mjModel* m = task->model();
  mjData* d = task->data();
  SimData snapshot(m);
  mj_copyData(snapshot.get(), m, d);
  ThreadCpuTimer timer;
  long n = 0;
  while (timer.seconds() < seconds) {
    for (int k = 0; k < 200; ++k) mj_step(m, d);
    n += 200;
    mj_copyData(d, m, snapshot.get());  // stay near the task's operating point
  }
  return n / timer.seconds();
}

// MuJoCo's own timers, read through its global callback (bench only): microseconds
mjtNum microseconds_now() {
  using namespace std::chrono;
  return static_cast<mjtNum>(
             duration_cast<nanoseconds>(steady_clock::now().time_since_epoch()).count()) *
         1e-3;
}

// where a control step's time goes on one thread: MuJoCo's timers per mj_step by phase, the
// contacts and constraint rows per step, and the rest of the control step (sensing, reward,
// the rollout) as the control step's time less the physics it contains
void bench_profile(const TaskSpec& spec, const std::shared_ptr<const Scene>& scene,
                   double seconds) {
  auto task = spec.make(scene);
  const TaskInfo& info = task->info();
  Rng rng(1, Stream::kBench, 0), episode_rng(1, Stream::kEpisode, 0);
  RolloutScratch scratch(info);
  mjData* d = task->data();
  task->restart();
  long contacts = 0, rows = 0, iterations = 0, steps = 0, controls = 0;
  const long physics_before = task->physics_steps();
  const auto act = random_actor(info, rng);
  // MuJoCo's timers of each episode, added up here: a task's reset may clear them
  // (mj_resetData zeroes mjData's timers; the locomotion tasks call it, indoor does not)
  double duration[mjNTIMER] = {};
  long number[mjNTIMER] = {};
  mjcb_time = microseconds_now;
  Timer wall;
  while (wall.seconds() < seconds) {
    task->reset(episode_rng);
    for (int i = 0; i < mjNTIMER; ++i) d->timer[i].duration = 0, d->timer[i].number = 0;
    controls += run_episode(*task, scratch, act, [&](const Transition&, const StepResult&) {
      contacts += d->ncon;
      rows += d->nefc;
      iterations += d->solver_iter;
      ++steps;
    }).steps;
    for (int i = 0; i < mjNTIMER; ++i) {
      duration[i] += d->timer[i].duration;
      number[i] += d->timer[i].number;
    }
  }
  const double total_us = wall.seconds() * 1e6;
  mjcb_time = nullptr;
  const long physics = task->physics_steps() - physics_before;
  auto per_step = [&](int t) { return duration[t] / std::max(1L, physics); };
  // the phases MuJoCo times inside mj_step
  const double phases = per_step(mjTIMER_POSITION) + per_step(mjTIMER_VELOCITY) +
                        per_step(mjTIMER_ACTUATION) + per_step(mjTIMER_ACCELERATION) +
                        per_step(mjTIMER_CONSTRAINT);
  const double per_control = total_us / std::max(1L, controls);
  if (number[mjTIMER_STEP] < physics / 2) {  // a few mj_step calls at resets at most
    std::printf("%-12s profile: the task steps with mj_step1/mj_step2 (its own forces between "
                "them), which MuJoCo 2.2 does not time; a control step %.1f us, %ld physics "
                "steps\n",
                spec.name.c_str(), per_control, physics / std::max(1L, controls));
    return;
  }
  std::printf("%-12s profile (1 thread, %ld control steps, %ld physics steps): per physics step "
              "%.2f us in MuJoCo's phases = position %.2f (kinematics %.2f, inertia %.2f, "
              "collision %.2f, make %.2f, project %.2f), velocity %.2f, actuation %.2f, "
              "acceleration %.2f, constraint solver %.2f; %.1f contacts, %.1f constraint rows, "
              "%.1f solver iterations at the end of a control step; a control step %.1f us, %.1f "
              "of it outside those phases\n",
              spec.name.c_str(), controls, physics, phases, per_step(mjTIMER_POSITION),
              per_step(mjTIMER_POS_KINEMATICS), per_step(mjTIMER_POS_INERTIA),
              per_step(mjTIMER_POS_COLLISION), per_step(mjTIMER_POS_MAKE),
              per_step(mjTIMER_POS_PROJECT), per_step(mjTIMER_VELOCITY),
              per_step(mjTIMER_ACTUATION), per_step(mjTIMER_ACCELERATION),
              per_step(mjTIMER_CONSTRAINT), double(contacts) / std::max(1L, steps),
              double(rows) / std::max(1L, steps), double(iterations) / std::max(1L, steps),
              per_control, per_control - phases * physics / std::max(1L, controls));
}

void bench_mlp(double seconds) {
  Mlp net({21, 64, 64, 5}, {Activation::kRelu, Activation::kRelu, Activation::kLinear});
  Rng rng(3, Stream::kBench);
  net.init(rng);
  const int batch = 64;
  std::vector<float> x(batch * 21), dy(batch * 5), grad(net.nparams(), 0.0f);
  for (auto& v : x) v = static_cast<float>(rng.uniform());
  for (auto& v : dy) v = static_cast<float>(rng.uniform(-1, 1));
  MlpWorkspace ws;
  std::vector<double> samples;
  Timer total;
  while (total.seconds() < seconds) {
    Timer t;
    for (int i = 0; i < 100; ++i) {
      forward_batch(net, x.data(), batch, ws);
      backward_batch(net, ws, dy.data(), grad.data());
    }
    samples.push_back(t.seconds() / 100);
  }
  const double us = median(samples) * 1e6;
  // forward 2*MACs, backward 4*MACs (dW and dX)
  const double macs = 21.0 * 64 + 64.0 * 64 + 64.0 * 5;
  const double flops = 6.0 * macs * batch;
  std::printf("mlp 21-64-64-5 batch 64 forward+backward: %.2f us (median), %.2f GFLOP/s\n", us,
              flops / (us * 1e-6) / 1e9);
}

// the median seconds of one call of `body`, over rounds of `reps` calls for `seconds` in all
template <class Body>
double median_call(double seconds, int reps, Body&& body) {
  std::vector<double> samples;
  Timer total;
  while (total.seconds() < seconds || samples.empty()) {
    Timer t;
    for (int i = 0; i < reps; ++i) body();
    samples.push_back(t.seconds() / reps);
  }
  return median(samples);
}

// the off-policy learners' cost (TD3, DDPG, SAC at CleanRL's sizes on hopper): one batch of 256
// through the actor 11-256-256-3 and each of the twin critics 14-256-256-1, forward and
// backward, against the machine's float GEMM rate at the same width (256 x 256 times 256 x 256,
// Eigen, one thread): what fraction of the peak the gradient step reaches
void bench_gradient_step(double seconds) {
  Rng rng(5, Stream::kBench);
  const int n = 256;
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(n, n), b = Eigen::MatrixXf::Random(n, n), c(n, n);
  const double gemm_s = median_call(seconds / 2, 20, [&] { c.noalias() = a * b; });
  const double peak = 2.0 * n * n * n / gemm_s / 1e9;

  const int batch = 256, nobs = 11, nact = 3, h = 256;
  Mlp actor({nobs, h, h, nact}, {Activation::kRelu, Activation::kRelu, Activation::kTanh});
  Mlp critic({nobs + nact, h, h, 1}, {Activation::kRelu, Activation::kRelu, Activation::kLinear});
  actor.init(rng);
  critic.init(rng);
  std::vector<float> xa(batch * nobs), xc(batch * (nobs + nact)), da(batch * nact), dq(batch);
  for (auto* v : {&xa, &xc, &da, &dq})
    for (float& f : *v) f = static_cast<float>(rng.uniform(-1, 1));
  std::vector<float> ga(actor.nparams(), 0.0f), gc(critic.nparams(), 0.0f);
  std::vector<float> dx(batch * (nobs + nact));
  MlpWorkspace wa, w1, w2;
  const double step_s = median_call(seconds / 2, 10, [&] {
    forward_batch(actor, xa.data(), batch, wa);
    backward_batch(actor, wa, da.data(), ga.data());
    for (MlpWorkspace* w : {&w1, &w2}) {  // the twin critics, the input gradient included
      forward_batch(critic, xc.data(), batch, *w);
      backward_batch(critic, *w, dq.data(), gc.data(), dx.data());
    }
  });
  // forward 2*MACs, backward 4*MACs (dW and dX), per sample
  const double macs_actor = double(nobs) * h + double(h) * h + double(h) * nact;
  const double macs_critic = double(nobs + nact) * h + double(h) * h + double(h);
  const double flops = 6.0 * batch * (macs_actor + 2 * macs_critic);
  const double rate = flops / step_s / 1e9;
  std::printf("gradient step, batch 256: actor 11-256-256-3 and twin critics 14-256-256-1 "
              "forward+backward %.1f us (median), %.2f GFLOP/s = %.0f%% of the GEMM peak "
              "(256x256x256 float, one thread: %.2f GFLOP/s)\n",
              step_s * 1e6, rate, 100.0 * rate / peak, peak);
}

// a whole training step of each off-policy learner at its defaults on hopper's sizes (batch 256,
// 256-256 networks; ERL's learner at its own), replay sampling included, on 1 thread and on `threads` (the twin critics
// in parallel): what a 1M-step run costs beyond its physics (CleanRL trains from step 25k on)
void bench_offpolicy_steps(double seconds, int threads) {
  TaskInfo info;
  info.name = "hopper";
  info.nobs = 11;
  info.nact = 3;
  // ERL's learner at its preset (ERL's networks: LayerNorm, the critic's 200 + 200 -> 300 ELU
  // branches; batch 128), and with CleanRL's layers at its 128 width instead
  const struct {
    const char* label;
    const char* algo;
    const char* keys;
  } rows[] = {{"td3", "td3", ""},
              {"ddpg", "ddpg", ""},
              {"sac", "sac", ""},
              {"erl's ddpg", "erl", ""},
              {"erl's ddpg, ddpg.network=cleanrl", "erl", "ddpg.network=cleanrl"}};
  for (const auto& row : rows) {
    const char* name = row.label;
    const AlgoSpec& algo = algo_spec(row.algo);
    RunConfig cfg;
    cfg.apply_algo_defaults(algo, info);
    Config c;
    cfg.bind(c);
    // a small buffer filled by random steps up to learning_starts: every later step trains
    const std::string section = algo.learner;
    c.set(section + ".buffer_size=20000");
    c.set(section + ".learning_starts=2000");
    if (*row.keys) c.set(row.keys);
    auto learner = make_learner(algo, info, cfg);
    Rng rng(6, Stream::kBench);
    std::vector<float> s(info.nobs), s2(info.nobs), a(info.nact);
    auto env_step = [&] {
      for (float& v : s) v = static_cast<float>(rng.uniform(-1, 1));
      for (float& v : s2) v = static_cast<float>(rng.uniform(-1, 1));
      int index = 0;
      learner->act(s.data(), rng, &index, a.data(), 0);
      Transition t;
      t.obs = s.data();
      t.values = a.data();
      t.reward = static_cast<float>(rng.uniform(-1, 1));
      t.next_obs = s2.data();
      learner->observe(t);
    };
    for (int i = 0; i <= 2000; ++i) env_step();
    std::vector<double> ms;
    for (int nthreads : {1, threads}) {
      learner->set_threads(nthreads);
      ms.push_back(1e3 * median_call(seconds / 2, 10, env_step));
    }
    std::printf("%s training step, hopper sizes: %.2f ms on 1 thread, %.2f ms on %d (%.2fx); "
                "1M steps (975k of them training) %.0f min of updates\n",
                name, ms[0], ms[1], threads, ms[0] / ms[1], ms[1] * 975000 / 6e4);
  }
}

// PDERL's operators at its defaults on hopper's sizes (evo/pderl: DDPG's actor 11-256-256-3):
// one distillation child (a full memory of 8000 states, 12 epochs of 62 batches of 128) and
// one proximal mutation (256 states, a backward pass per action); the Q-filter's two critic
// passes over the memory are left out (they depend on the learner)
void bench_pderl_operators(double seconds) {
  Rng rng(7, Stream::kBench);
  const int nobs = 11, nact = 3, h = 256;
  const PderlConfig cfg;
  const Mlp net({nobs, h, h, nact}, {Activation::kRelu, Activation::kRelu, Activation::kTanh});
  Mlp child = net;
  child.init_fan_in(rng);
  const int n = cfg.memory;
  std::vector<float> x(static_cast<size_t>(n) * nobs), targets(static_cast<size_t>(n) * nact);
  for (float& v : x) v = static_cast<float>(rng.normal());
  for (float& v : targets) v = static_cast<float>(rng.uniform(-1, 1));
  std::vector<float> genome(child.params(), child.params() + child.nparams());
  const double distill_s = median_call(seconds / 2, 1, [&] {
    std::vector<float> g = genome;
    pderl_distill(g.data(), net, x.data(), targets.data(), n, cfg.distill_epochs,
                  cfg.distill_batch, cfg.distill_lr, true, rng);
  });
  const double mutate_s = median_call(seconds / 2, 5, [&] {
    std::vector<float> g = genome;
    pderl_proximal_mutate(g.data(), net, x.data(), cfg.mutation_batch, cfg.mutation_magnitude,
                          rng);
  });
  std::printf("pderl operators, hopper sizes (actor 11-256-256-3): a distillation child "
              "(%d states, %d epochs of batch %d) %.0f ms, a proximal mutation (%d states) "
              "%.2f ms (medians)\n",
              n, cfg.distill_epochs, cfg.distill_batch, distill_s * 1e3, cfg.mutation_batch,
              mutate_s * 1e3);
}

// one genetic evaluation of the paper's sizes (appendix D): the agent and N = 10 children, every
// member on the same 10 episodes (the paper runs 10-20), the children mutated at the first rate
// of Algorithm 2 (a fraction 0.75 of the weights, each += N(0, 0.1)). Fixed here, whatever a
// strategy's settings say, so that the figures of different builds and configs compare
constexpr int kBenchChildren = 10;
constexpr int kBenchEpisodes = 10;
constexpr double kBenchMutP = 0.75;
constexpr double kBenchMutV = 0.1;

// the acting policy, at its defaults, of the first algorithm in the registry that has a
// population strategy and a learner for the task's actions (today gppo: 3-32-32-2 on aquatic,
// the paper's 21-64-64-5 on indoor)
std::unique_ptr<Policy> genetic_policy(const TaskInfo& info) {
  for (const AlgoSpec& algo : algo_specs()) {
    if (!algo.genetic() || !algo.has_learner()) continue;
    const LearnerSpec& learner = algo.learner_spec();
    if (!(info.discrete ? learner.discrete : learner.continuous)) continue;
    RunConfig cfg;
    cfg.apply_algo_defaults(algo, info);
    return make_learner(algo, info, cfg)->make_policy();
  }
  throw Error("bench: no algorithm with a population strategy runs task " + info.name);
}

// the genetic evaluation above on 1 and on `threads` threads through the shared population
// evaluator: wall time and speed-up, the medians of `repeats` runs. The children are mutated
// before the clock starts: the figure is the evaluation's, episodes only
void bench_genetic(const TaskSpec& spec, const std::shared_ptr<const Scene>& scene, int threads,
                   int repeats) {
  auto probe = spec.make(scene);
  const std::unique_ptr<Policy> policy = genetic_policy(probe->info());
  const int n = policy->genome_size(), nmembers = kBenchChildren + 1;
  // members[0] = the agent, members[1..N] = its children
  std::vector<Member> members;
  for (int c = 0; c < nmembers; ++c) {
    Rng rng(4, Stream::kBench, c);
    std::vector<float> genome(n);
    mutate(policy->genome(), genome.data(), n, c ? kBenchMutP : 0.0, kBenchMutV, rng);
    members.push_back(Member::explicit_genome(std::move(genome)));
  }
  auto median_wall = [&](int nthreads) {
    PopulationEvaluator evaluator(spec, scene, nthreads);
    std::vector<double> walls;
    long steps = 0;
    for (int r = 0; r < repeats; ++r) {
      Timer t;
      const Evaluation res =
          evaluator.evaluate(*policy, {}, members, {5, static_cast<uint64_t>(r), kBenchEpisodes},
                             false);
      walls.push_back(t.seconds());
      steps = 0;
      for (const MemberResult& m : res.members) steps += m.steps;
    }
    return std::make_pair(median(walls), steps);
  };
  auto [one, steps] = median_wall(1);
  auto [many, steps_many] = median_wall(threads);
  (void)steps_many;
  std::printf("%-12s genetic evaluation (%d members x %d episodes, %ld steps): %.3f s on 1 thread, "
              "%.3f s on %d, speed-up %.2fx\n",
              spec.name.c_str(), nmembers, kBenchEpisodes, steps, one, many, threads, one / many);
}

}  // namespace

void run_bench(const BenchOptions& opt) {
  // NaN or a tiny time would leave a measurement without a sample
  if (!(opt.seconds >= 1e-3 && opt.seconds <= 3600.0))
    throw UsageError("--seconds must be in [0.001, 3600] (got " + std::to_string(opt.seconds) + ")");
  if (opt.threads < 0)
    throw UsageError("--threads must be positive (got " + std::to_string(opt.threads) + ")");
  if (!opt.only_task.empty()) task_spec(opt.only_task);  // unknown names list the valid ones
  const int all = opt.threads > 0 ? opt.threads : omp_get_num_procs();
  std::printf("%-12s %14s %10s %16s %16s %14s\n", "task", "mj_step/s", "phys/ctrl",
              "ctrl/s 1 thread", "ctrl/s threads", "ctrl cost");
  for (const auto& spec : task_specs()) {
    if (!opt.only_task.empty() && spec.name != opt.only_task) continue;
    auto scene = Scene::load(default_scene_path(spec));
    // the raw physics and one thread's control steps in 5 alternating rounds, each by the
    // thread's CPU clock, so that other load on the machine moves neither much: the medians,
    // and a control step's cost relative to the raw physics it contains as the median of the
    // rounds' ratios
    int per_control = 0;
    constexpr int kRounds = 5;
    std::vector<double> raws, ones, ratios;
    for (int round = 0; round < kRounds; ++round) {
      raws.push_back(raw_steps_per_second(spec, scene, opt.seconds / kRounds, &per_control));
      ones.push_back(
          control_steps_per_second<ThreadCpuTimer>(scene, spec, 1, opt.seconds / kRounds));
      ratios.push_back((1.0 / ones.back()) / (per_control / raws.back()));
    }
    const double raw = median(raws), one = median(ones), ratio = median(ratios);
    const double many = control_steps_per_second<Timer>(scene, spec, all, opt.seconds);
    char threads_label[32];
    std::snprintf(threads_label, sizeof threads_label, "(%d)", all);
    std::printf("%-12s %14.0f %10d %16.0f %11.0f %-4s %13.2fx\n", spec.name.c_str(), raw,
                per_control, one, many, threads_label, ratio);
  }
  for (const auto& spec : task_specs()) {
    if (!opt.only_task.empty() && spec.name != opt.only_task) continue;
    bench_profile(spec, Scene::load(default_scene_path(spec)), opt.seconds);
  }
  bench_mlp(opt.seconds);
  bench_gradient_step(opt.seconds);
  bench_offpolicy_steps(opt.seconds, all);
  bench_pderl_operators(opt.seconds);
  for (const auto& spec : task_specs()) {
    if (!opt.only_task.empty() && spec.name != opt.only_task) continue;
    bench_genetic(spec, Scene::load(default_scene_path(spec)), all, 3);
  }
}

}  // namespace superl
