// the locomotion tasks against gymnasium's definitions (src/sim/tasks/locomotion/locomotion.cc
// cites them): observation layout, reward terms by hand, truncation, reset noise, the model
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <string>
#include <vector>

#include "core/rng.h"
#include "run_helpers.h"
#include "sim/registry.h"

using namespace superl;

namespace {

struct Moments {
  double n = 0, sum = 0, sq = 0, lo = 1e300, hi = -1e300;
  void add(double x) {
    n += 1;
    sum += x;
    sq += x * x;
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  double mean() const { return sum / n; }
  double var() const { return sq / n - mean() * mean(); }
};

// sum of squares of the action clipped to [-1, 1]: what a control cost charges
double clipped_squares(const float* a, int n) {
  double sum = 0.0;
  for (int i = 0; i < n; ++i) {
    const double c = std::clamp(static_cast<double>(a[i]), -1.0, 1.0);
    sum += c * c;
  }
  return sum;
}

}  // namespace

TEST_CASE("half_cheetah: the model has gymnasium's masses, step and sizes", "[locomotion]") {
  LoadedTask loaded = load_task("half_cheetah");
  const Task& task = *loaded.task;
  const mjModel* m = task.model();
  const TaskInfo& info = task.info();
  CHECK(m->nq == 9);
  CHECK(m->nv == 9);
  CHECK(m->nu == 6);
  CHECK(info.nobs == 17);
  CHECK(info.nact == 6);
  CHECK_FALSE(info.discrete);
  CHECK_FALSE(info.has_success);
  CHECK(info.fitness == Fitness::kReturn);
  CHECK(info.max_steps == 1000);
  CHECK(info.control_dt == Approx(0.05));
  CHECK(m->opt.timestep == 0.01);
  CHECK(m->opt.integrator == mjINT_EULER);
  // the standard model's body masses after settotalmass 14 (gymnasium's model.body_mass)
  const double masses[8] = {0.0, 6.25020921, 1.54351464, 1.58744770,
                            1.09539749, 1.43807531, 1.20083682, 0.88451883};
  for (int b = 0; b < 8; ++b) CHECK(m->body_mass[b] == Approx(masses[b]).margin(1e-6));
  const double gears[6] = {120, 90, 60, 120, 60, 30};
  for (int a = 0; a < 6; ++a) {
    CHECK(m->actuator_gear[6 * a] == gears[a]);
    CHECK(m->actuator_ctrlrange[2 * a] == -1.0);
    CHECK(m->actuator_ctrlrange[2 * a + 1] == 1.0);
  }
  CHECK(info.obs_names.front() == "rootz_pos");
  CHECK(info.obs_names.back() == "ffoot_vel");
}

TEST_CASE("half_cheetah: observation is qpos[1:] then qvel; the reward is forward velocity "
          "minus 0.1 |a|^2 of the clipped action; 1000 steps then a timeout",
          "[locomotion]") {
  LoadedTask loaded = load_task("half_cheetah");
  Task& task = *loaded.task;
  const mjModel* m = task.model();
  const mjData* d = task.data();
  Rng episode(3, Stream::kEpisode, 0), actions(3, Stream::kTest);
  task.reset(episode);
  std::vector<float> obs(task.info().nobs);
  for (int t = 1; t <= 1000; ++t) {
    float a[6];
    for (float& v : a) v = static_cast<float>(actions.uniform(-1.5, 1.5));  // some beyond range
    const double x0 = d->qpos[0];
    const StepResult r = task.step(Action::continuous(a));
    const double cost = clipped_squares(a, static_cast<int>(std::size(a)));
    INFO("step " << t);
    REQUIRE(r.reward == Approx((d->qpos[0] - x0) / 0.05 - 0.1 * cost).margin(1e-9));
    task.observe(obs.data());
    for (int i = 1; i < m->nq; ++i) REQUIRE(obs[i - 1] == static_cast<float>(d->qpos[i]));
    for (int i = 0; i < m->nv; ++i) REQUIRE(obs[m->nq - 1 + i] == static_cast<float>(d->qvel[i]));
    // never terminal: the 1000th step is a truncation
    REQUIRE(r.terminal == (t < 1000 ? Terminal::kNone : Terminal::kTimeout));
  }
  CHECK(task.physics_steps() == 5000);
}

TEST_CASE("half_cheetah: reset noise is U(-0.1, 0.1) on qpos and 0.1 N(0, 1) on qvel",
          "[locomotion]") {
  LoadedTask loaded = load_task("half_cheetah");
  Task& task = *loaded.task;
  const mjModel* m = task.model();
  const mjData* d = task.data();
  Moments q, v;
  for (int e = 0; e < 2000; ++e) {
    Rng episode(5, Stream::kEpisode, e);
    task.reset(episode);
    for (int i = 0; i < m->nq; ++i) q.add(d->qpos[i] - m->qpos0[i]);
    for (int i = 0; i < m->nv; ++i) v.add(d->qvel[i]);
  }
  // 18000 draws each: uniform variance 0.1^2/3, normal 0.1^2; within 5 standard errors
  CHECK(q.lo >= -0.1);
  CHECK(q.hi <= 0.1);
  CHECK(q.mean() == Approx(0.0).margin(5 * 0.0577 / std::sqrt(q.n)));
  CHECK(q.var() == Approx(0.01 / 3).epsilon(0.05));
  CHECK(v.mean() == Approx(0.0).margin(5 * 0.1 / std::sqrt(v.n)));
  CHECK(v.var() == Approx(0.01).epsilon(0.05));
  CHECK((v.lo < -0.3 && v.hi > 0.3));  // normal tails, beyond a uniform's reach
}

TEST_CASE("hopper: the model's figures; observation qpos[1:] then qvel clipped to 10; reward "
          "alive + forward - 0.001 |a|^2; a fall ends the episode",
          "[locomotion]") {
  LoadedTask loaded = load_task("hopper");
  const TaskInfo& info = loaded.task->info();
  Task& task = *loaded.task;
  mjData* d = task.data();
  const mjModel* m = task.model();
  CHECK(info.nobs == 11);
  CHECK(info.nact == 3);
  CHECK(info.control_dt == Approx(0.008));
  CHECK(m->opt.integrator == mjINT_RK4);
  CHECK(m->qpos0[1] == 1.25);  // rootz's ref: qpos[1] is the torso's height
  CHECK(info.action_names == std::vector<std::string>({"thigh_joint", "leg_joint", "foot_joint"}));
  for (int a = 0; a < 3; ++a) CHECK(m->actuator_gear[6 * a] == 200);
  Rng episode(4, Stream::kEpisode, 0), actions(4, Stream::kTest);
  std::vector<float> obs(info.nobs);
  int falls = 0, episodes = 0;
  for (int t = 0; t < 20000 && episodes < 20; ++t) {
    if (task.steps() == 0) task.reset(episode);
    float a[3];
    for (float& v : a) v = static_cast<float>(actions.uniform(-1.2, 1.2));
    const double x0 = d->qpos[0];
    const StepResult r = task.step(Action::continuous(a));
    const double cost = clipped_squares(a, static_cast<int>(std::size(a)));
    bool healthy = d->qpos[1] > 0.7 && d->qpos[2] > -0.2 && d->qpos[2] < 0.2;
    for (int i = 2; i < m->nq; ++i) healthy &= std::fabs(d->qpos[i]) < 100;
    for (int i = 0; i < m->nv; ++i) healthy &= std::fabs(d->qvel[i]) < 100;
    INFO("step " << task.steps());
    REQUIRE(r.reward ==
            Approx((healthy ? 1.0 : 0.0) + (d->qpos[0] - x0) / 0.008 - 1e-3 * cost).margin(1e-9));
    REQUIRE((r.terminal == Terminal::kCollision) == !healthy);
    task.observe(obs.data());
    for (int i = 1; i < m->nq; ++i) REQUIRE(obs[i - 1] == static_cast<float>(d->qpos[i]));
    for (int i = 0; i < m->nv; ++i)
      REQUIRE(obs[m->nq - 1 + i] == static_cast<float>(std::clamp(d->qvel[i], -10.0, 10.0)));
    if (r.terminal != Terminal::kNone) {
      falls += r.terminal == Terminal::kCollision;
      ++episodes;
      Rng next(4, Stream::kEpisode, episodes);
      episode = next;
      task.reset(episode);
    }
  }
  CHECK(falls == episodes);  // random torques fall long before 1000 steps
  CHECK(episodes == 20);
}

TEST_CASE("hopper: v4 pays the alive bonus on the falling step too; reset noise U(-0.005, 0.005)",
          "[locomotion]") {
  test::TempRoot tmp;
  const std::string v4 = test::edited_scene("hopper", {{"locomotion_version", "4"}},
                                            tmp.path + "/hopper_v4.xml");
  LoadedTask five = load_task("hopper"), four = load_task("hopper", v4);
  Rng e5(6, Stream::kEpisode, 0), e4(6, Stream::kEpisode, 0);
  five.task->reset(e5);
  four.task->reset(e4);
  const float a[3] = {1.0f, -1.0f, 1.0f};
  StepResult r5, r4;
  while (r5.terminal == Terminal::kNone) {
    r5 = five.task->step(Action::continuous(a));
    r4 = four.task->step(Action::continuous(a));
    REQUIRE(r4.terminal == r5.terminal);  // the same physics
    if (r5.terminal == Terminal::kNone) REQUIRE(r4.reward == r5.reward);
  }
  CHECK(r5.terminal == Terminal::kCollision);
  CHECK(r4.reward == Approx(r5.reward + 1.0).margin(1e-12));
  Moments q, v;
  const mjModel* m = five.task->model();
  for (int e = 0; e < 1000; ++e) {
    Rng episode(7, Stream::kEpisode, e);
    five.task->reset(episode);
    for (int i = 0; i < m->nq; ++i) q.add(five.task->data()->qpos[i] - m->qpos0[i]);
    for (int i = 0; i < m->nv; ++i) v.add(five.task->data()->qvel[i]);
  }
  CHECK((q.lo >= -0.005 && q.hi <= 0.005 && v.lo >= -0.005 && v.hi <= 0.005));
  CHECK(q.var() == Approx(0.005 * 0.005 / 3).epsilon(0.06));
  CHECK(v.var() == Approx(0.005 * 0.005 / 3).epsilon(0.06));
}

TEST_CASE("walker2d: the model's figures, masses by hand, v5 and v4 feet", "[locomotion]") {
  // a capsule of radius r and half-length h at density 1000: a cylinder and a sphere
  auto capsule = [](double r, double h) {
    return 1000.0 * (M_PI * r * r * 2.0 * h + 4.0 / 3.0 * M_PI * r * r * r);
  };
  for (const char* file : {"", "walker2d_v4.xml"}) {
    const std::string scene = *file ? model_dir() + "/" + file : "";
    LoadedTask loaded = load_task("walker2d", scene);
    const mjModel* m = loaded.task->model();
    const TaskInfo& info = loaded.task->info();
    INFO("scene " << (*file ? file : "walker2d.xml"));
    CHECK(m->nq == 9);
    CHECK(m->nv == 9);
    CHECK(m->nu == 6);
    CHECK(info.nobs == 17);
    CHECK(info.control_dt == Approx(0.008));
    CHECK(m->opt.integrator == mjINT_RK4);
    CHECK(m->qpos0[1] == 1.25);
    CHECK(info.action_names == std::vector<std::string>({"thigh_joint", "leg_joint", "foot_joint",
                                                         "thigh_left_joint", "leg_left_joint",
                                                         "foot_left_joint"}));
    for (int a = 0; a < 6; ++a) CHECK(m->actuator_gear[6 * a] == 100);
    auto body_mass = [&](const char* name) {
      return m->body_mass[mj_name2id(m, mjOBJ_BODY, name)];
    };
    CHECK(body_mass("torso") == Approx(capsule(0.05, 0.2)).epsilon(1e-9));
    for (const char* side : {"", "_left"}) {
      CHECK(body_mass((std::string("thigh") + side).c_str()) ==
            Approx(capsule(0.05, 0.225)).epsilon(1e-9));
      CHECK(body_mass((std::string("leg") + side).c_str()) ==
            Approx(capsule(0.04, 0.25)).epsilon(1e-9));
      CHECK(body_mass((std::string("foot") + side).c_str()) ==
            Approx(capsule(0.06, 0.1)).epsilon(1e-9));
    }
    auto friction = [&](const char* geom) {
      return m->geom_friction[3 * mj_name2id(m, mjOBJ_GEOM, geom)];
    };
    CHECK(friction("floor") == Approx(0.7));
    CHECK(friction("torso_geom") == Approx(0.9));
    CHECK(friction("foot_left_geom") == Approx(1.9));
    // v4's right foot keeps the old 0.9 (gymnasium issue 477); v5 made it 1.9
    CHECK(friction("foot_geom") == Approx(*file ? 0.9 : 1.9));
    // the body touches the floor only, never itself
    for (int g = 0; g < m->ngeom; ++g)
      for (int h = 0; h < m->ngeom; ++h)
        if (g != h && m->geom_bodyid[g] != 0 && m->geom_bodyid[h] != 0)
          CHECK((m->geom_contype[g] & m->geom_conaffinity[h]) == 0);
  }
}

TEST_CASE("walker2d: observation qpos[1:] then qvel clipped to 10; reward alive + forward - "
          "0.001 |a|^2; healthy while 0.8 < z < 2 and |pitch| < 1; v4 pays the falling step",
          "[locomotion]") {
  LoadedTask loaded = load_task("walker2d");
  LoadedTask v4 = load_task("walker2d", model_dir() + "/walker2d_v4.xml");
  for (LoadedTask* lt : {&loaded, &v4}) {
    const bool four = lt == &v4;
    Task& task = *lt->task;
    const TaskInfo& info = task.info();
    mjData* d = task.data();
    const mjModel* m = task.model();
    Rng episode(5, Stream::kEpisode, 0), actions(5, Stream::kTest);
    std::vector<float> obs(info.nobs);
    int falls = 0, episodes = 0;
    for (int t = 0; t < 40000 && episodes < 20; ++t) {
      if (task.steps() == 0) task.reset(episode);
      float a[6];
      for (float& v : a) v = static_cast<float>(actions.uniform(-1.2, 1.2));
      const double x0 = d->qpos[0];
      const StepResult r = task.step(Action::continuous(a));
      const double cost = clipped_squares(a, 6);
      const bool healthy = d->qpos[1] > 0.8 && d->qpos[1] < 2.0 && d->qpos[2] > -1.0 &&
                           d->qpos[2] < 1.0;
      INFO("v" << (four ? 4 : 5) << " step " << task.steps());
      const double alive = healthy || four ? 1.0 : 0.0;
      REQUIRE(r.reward == Approx(alive + (d->qpos[0] - x0) / 0.008 - 1e-3 * cost).margin(1e-9));
      REQUIRE((r.terminal == Terminal::kCollision) == !healthy);
      task.observe(obs.data());
      for (int i = 1; i < m->nq; ++i) REQUIRE(obs[i - 1] == static_cast<float>(d->qpos[i]));
      for (int i = 0; i < m->nv; ++i)
        REQUIRE(obs[m->nq - 1 + i] == static_cast<float>(std::clamp(d->qvel[i], -10.0, 10.0)));
      if (r.terminal != Terminal::kNone) {
        falls += r.terminal == Terminal::kCollision;
        ++episodes;
        episode = Rng(5, Stream::kEpisode, episodes);
        task.reset(episode);
      }
    }
    CHECK(falls == episodes);
    CHECK(episodes == 20);
  }
  // reset noise: U(-0.005, 0.005) on every qpos and qvel entry
  Moments q, v;
  const mjModel* m = loaded.task->model();
  for (int e = 0; e < 600; ++e) {
    Rng episode(8, Stream::kEpisode, e);
    loaded.task->reset(episode);
    for (int i = 0; i < m->nq; ++i) q.add(loaded.task->data()->qpos[i] - m->qpos0[i]);
    for (int i = 0; i < m->nv; ++i) v.add(loaded.task->data()->qvel[i]);
  }
  CHECK((q.lo >= -0.005 && q.hi <= 0.005 && v.lo >= -0.005 && v.hi <= 0.005));
  CHECK(q.var() == Approx(0.005 * 0.005 / 3).epsilon(0.06));
  CHECK(v.var() == Approx(0.005 * 0.005 / 3).epsilon(0.06));
}

TEST_CASE("each locomotion task's random_return is a uniform random policy's mean return",
          "[locomotion]") {
  // the registry's figure is what the mutation schedule's progress counts from
  // (TaskSpec::progress): measured on 200 episodes (SUPERL_PRINT_RANDOM_RETURNS=1 prints them),
  // checked here on about 20000 steps a task, within 10% of the threshold's span
  for (const TaskSpec& spec : task_specs()) {
    LoadedTask loaded = load_task(spec.name);
    if (loaded.task->info().has_success) continue;
    Task& task = *loaded.task;
    const int nact = task.info().nact;
    Rng actions(11, Stream::kTest);
    std::vector<float> a(nact);
    double sum = 0.0;
    const bool print = std::getenv("SUPERL_PRINT_RANDOM_RETURNS") != nullptr;
    const int episodes = print ? 200 : std::max(20, 20000 / task.info().max_steps);
    for (int e = 0; e < episodes; ++e) {
      Rng episode(11, Stream::kEpisode, e);
      task.reset(episode);
      StepResult r;
      while (r.terminal == Terminal::kNone) {
        for (float& v : a) v = static_cast<float>(actions.uniform(-1.0, 1.0));
        r = task.step(Action::continuous(a.data()));
        sum += r.reward;
      }
    }
    const double mean = sum / episodes;
    INFO(spec.name << ": a random policy's mean return " << mean);
    if (print) std::printf("%s %.2f\n", spec.name.c_str(), mean);
    const double span = spec.return_threshold - spec.random_return;
    CHECK(std::abs(mean - spec.random_return) <= 0.1 * span);
    CHECK(spec.progress(spec.random_return) == 0.0);
    CHECK(spec.progress(spec.return_threshold) == 1.0);
    CHECK(spec.progress(0.5 * (spec.random_return + spec.return_threshold)) == Approx(0.5));
  }
}

TEST_CASE("swimmer: observation qpos[2:] then qvel; reward forward - 1e-4 |a|^2; no end but the "
          "timeout; reset noise U(-0.1, 0.1) on both",
          "[locomotion]") {
  LoadedTask loaded = load_task("swimmer");
  Task& task = *loaded.task;
  const TaskInfo& info = task.info();
  const mjModel* m = task.model();
  mjData* d = task.data();
  CHECK(m->nq == 5);
  CHECK(m->nv == 5);
  CHECK(info.nobs == 8);
  CHECK(info.nact == 2);
  CHECK(info.control_dt == Approx(0.04));
  CHECK(m->opt.integrator == mjINT_RK4);
  CHECK(m->opt.density == 4000);
  CHECK(m->opt.viscosity == Approx(0.1));
  CHECK(info.action_names == std::vector<std::string>({"motor1_rot", "motor2_rot"}));
  for (int a = 0; a < 2; ++a) CHECK(m->actuator_gear[6 * a] == 150);
  for (int g = 0; g < m->ngeom; ++g) CHECK((m->geom_contype[g] | m->geom_conaffinity[g]) == 0);
  Rng episode(3, Stream::kEpisode, 0), actions(3, Stream::kTest);
  task.reset(episode);
  std::vector<float> obs(info.nobs);
  StepResult r;
  int steps = 0;
  while (r.terminal == Terminal::kNone) {
    float a[2];
    for (float& v : a) v = static_cast<float>(actions.uniform(-1.2, 1.2));
    const double x0 = d->qpos[0];
    r = task.step(Action::continuous(a));
    ++steps;
    const double want = (d->qpos[0] - x0) / 0.04 - 1e-4 * clipped_squares(a, 2);
    REQUIRE(r.reward == Approx(want).margin(1e-9));
    task.observe(obs.data());
    for (int i = 2; i < m->nq; ++i) REQUIRE(obs[i - 2] == static_cast<float>(d->qpos[i]));
    for (int i = 0; i < m->nv; ++i) REQUIRE(obs[m->nq - 2 + i] == static_cast<float>(d->qvel[i]));
  }
  CHECK(r.terminal == Terminal::kTimeout);
  CHECK(steps == 1000);
  Moments q, v;
  for (int e = 0; e < 800; ++e) {
    Rng ep(9, Stream::kEpisode, e);
    task.reset(ep);
    for (int i = 0; i < m->nq; ++i) q.add(d->qpos[i] - m->qpos0[i]);
    for (int i = 0; i < m->nv; ++i) v.add(d->qvel[i]);
  }
  CHECK((q.lo >= -0.1 && q.hi <= 0.1 && v.lo >= -0.1 && v.hi <= 0.1));
  CHECK(q.var() == Approx(0.01 / 3).epsilon(0.06));
  CHECK(v.var() == Approx(0.01 / 3).epsilon(0.06));
}

TEST_CASE("reacher: observation, reward after (v5) or before (v4) the step, 50 steps, the target "
          "on the disc of radius 0.2", "[locomotion]") {
  test::TempRoot tmp;
  const std::string v4 =
      test::edited_scene("reacher", {{"locomotion_version", "4"}}, tmp.path + "/reacher_v4.xml");
  for (const bool four : {false, true}) {
    LoadedTask loaded = four ? load_task("reacher", v4) : load_task("reacher");
    Task& task = *loaded.task;
    const TaskInfo& info = task.info();
    const mjModel* m = task.model();
    mjData* d = task.data();
    INFO("v" << (four ? 4 : 5));
    CHECK(info.nobs == (four ? 11 : 10));
    CHECK(info.nact == 2);
    CHECK(info.max_steps == 50);
    CHECK(info.control_dt == Approx(0.02));
    CHECK(m->opt.integrator == mjINT_RK4);
    for (int a = 0; a < 2; ++a) CHECK(m->actuator_gear[6 * a] == 200);
    for (int g = 0; g < m->ngeom; ++g) CHECK((m->geom_contype[g] & m->geom_conaffinity[g]) == 0);
    const int tip = mj_name2id(m, mjOBJ_BODY, "fingertip");
    const int target = mj_name2id(m, mjOBJ_BODY, "target");
    auto dist = [&] {
      double s = 0.0;
      for (int i = 0; i < 3; ++i) s += (d->xpos[3 * tip + i] - d->xpos[3 * target + i]) *
                                        (d->xpos[3 * tip + i] - d->xpos[3 * target + i]);
      return std::sqrt(s);
    };
    Rng episode(2, Stream::kEpisode, 0), actions(2, Stream::kTest);
    task.reset(episode);
    std::vector<float> obs(info.nobs);
    StepResult r;
    int steps = 0;
    while (r.terminal == Terminal::kNone) {
      float a[2];
      for (float& v : a) v = static_cast<float>(actions.uniform(-1.2, 1.2));
      const double before = dist();
      r = task.step(Action::continuous(a));
      ++steps;
      const double charged = four ? before : dist();
      REQUIRE(r.reward == Approx(-charged - clipped_squares(a, 2)).margin(1e-12));
      task.observe(obs.data());
      REQUIRE(obs[0] == static_cast<float>(std::cos(d->qpos[0])));
      REQUIRE(obs[1] == static_cast<float>(std::cos(d->qpos[1])));
      REQUIRE(obs[2] == static_cast<float>(std::sin(d->qpos[0])));
      REQUIRE(obs[3] == static_cast<float>(std::sin(d->qpos[1])));
      REQUIRE(obs[4] == static_cast<float>(d->qpos[2]));
      REQUIRE(obs[5] == static_cast<float>(d->qpos[3]));
      REQUIRE(obs[6] == static_cast<float>(d->qvel[0]));
      REQUIRE(obs[7] == static_cast<float>(d->qvel[1]));
      for (int i = 0; i < (four ? 3 : 2); ++i)
        REQUIRE(obs[8 + i] == static_cast<float>(d->xpos[3 * tip + i] - d->xpos[3 * target + i]));
    }
    CHECK(r.terminal == Terminal::kTimeout);
    CHECK(steps == 50);
    // the places the step left are a physics step behind its positions (gymnasium reads them
    // so): kinematics of the final qpos move the fingertip
    std::vector<double> stale(d->xpos + 3 * tip, d->xpos + 3 * tip + 3);
    mj_kinematics(m, d);
    CHECK(std::hypot(stale[0] - d->xpos[3 * tip], stale[1] - d->xpos[3 * tip + 1]) > 1e-6);
  }
  // resets: the arm's angles U(-0.1, 0.1) around qpos0, the target uniform on the disc, its
  // speed 0, the arm's U(-0.005, 0.005)
  LoadedTask loaded = load_task("reacher");
  const mjModel* m = loaded.task->model();
  mjData* d = loaded.task->data();
  Moments arm, r2, vel;
  for (int e = 0; e < 2000; ++e) {
    Rng episode(4, Stream::kEpisode, e);
    loaded.task->reset(episode);
    for (int i = 0; i < 2; ++i) arm.add(d->qpos[i] - m->qpos0[i]);
    for (int i = 0; i < 2; ++i) vel.add(d->qvel[i]);
    REQUIRE(d->qvel[2] == 0.0);
    REQUIRE(d->qvel[3] == 0.0);
    const double rr = d->qpos[2] * d->qpos[2] + d->qpos[3] * d->qpos[3];
    REQUIRE(rr < 0.04);
    r2.add(rr / 0.04);  // uniform on the disc: r^2 / R^2 is uniform on [0, 1)
    // the target's place is its joints' positions
    const int target = mj_name2id(m, mjOBJ_BODY, "target");
    REQUIRE(d->xpos[3 * target] == Approx(d->qpos[2]).margin(1e-12));
    REQUIRE(d->xpos[3 * target + 1] == Approx(d->qpos[3]).margin(1e-12));
  }
  CHECK((arm.lo >= -0.1 && arm.hi <= 0.1 && vel.lo >= -0.005 && vel.hi <= 0.005));
  CHECK(arm.var() == Approx(0.01 / 3).epsilon(0.06));
  CHECK(r2.mean() == Approx(0.5).margin(0.02));
}

TEST_CASE("ant: masses by hand; observation qpos[2:], qvel and (v5) the bodies' clipped forces; "
          "reward alive + forward (torso xpos) - 0.5 |a|^2 - 5e-4 |forces|^2; healthy inclusive",
          "[locomotion]") {
  test::TempRoot tmp;
  const std::string v4 =
      test::edited_scene("ant", {{"locomotion_version", "4"}}, tmp.path + "/ant_v4.xml");
  for (const bool four : {false, true}) {
    LoadedTask loaded = four ? load_task("ant", v4) : load_task("ant");
    Task& task = *loaded.task;
    const TaskInfo& info = task.info();
    const mjModel* m = task.model();
    mjData* d = task.data();
    INFO("v" << (four ? 4 : 5));
    CHECK(m->nq == 15);
    CHECK(m->nv == 14);
    CHECK(m->nu == 8);
    CHECK(m->nbody == 14);
    CHECK(info.nobs == (four ? 27 : 105));
    CHECK(info.control_dt == Approx(0.05));
    CHECK(m->opt.integrator == mjINT_RK4);
    CHECK(info.action_names == std::vector<std::string>({"hip_4", "ankle_4", "hip_1", "ankle_1",
                                                         "hip_2", "ankle_2", "hip_3", "ankle_3"}));
    CHECK(info.obs_names[0] == "root_2_pos");  // the torso's height: x and y are left out
    CHECK(m->body_mass[1] == Approx(5.0 * 4.0 / 3.0 * M_PI * std::pow(0.25, 3)).epsilon(1e-9));
    const double hip = std::sqrt(0.08), foot = std::sqrt(0.32), r = 0.08;
    auto capsule = [&](double length) {
      return 5.0 * (M_PI * r * r * length + 4.0 / 3.0 * M_PI * r * r * r);
    };
    for (const char* leg : {"front_left_leg", "front_right_leg", "back_leg", "right_back_leg"})
      CHECK(m->body_mass[mj_name2id(m, mjOBJ_BODY, leg)] == Approx(capsule(hip)).epsilon(1e-9));
    CHECK(m->body_mass[4] == Approx(capsule(foot)).epsilon(1e-9));  // the first ankle body
    const int torso = mj_name2id(m, mjOBJ_BODY, "torso");
    Rng episode(6, Stream::kEpisode, 0), actions(6, Stream::kTest);
    std::vector<float> obs(info.nobs);
    int episodes = 0, falls = 0;
    bool touched = false;
    task.reset(episode);
    task.observe(obs.data());
    if (!four)
      for (int i = 27; i < 105; ++i) CHECK(obs[i] == 0.0f);  // no forces before a step
    for (int t = 0; t < 6000 && episodes < 4; ++t) {
      float a[8];
      for (float& v : a) v = static_cast<float>(actions.uniform(-1.2, 1.2));
      const double x0 = d->xpos[3 * torso];
      const StepResult res = task.step(Action::continuous(a));
      double contact = 0.0;
      for (int i = 0; i < 6 * m->nbody; ++i) {
        const double f = std::clamp(d->cfrc_ext[i], -1.0, 1.0);
        contact += f * f;
      }
      const bool healthy = d->qpos[2] >= 0.2 && d->qpos[2] <= 1.0;
      const double alive = healthy || four ? 1.0 : 0.0;
      INFO("step " << task.steps());
      REQUIRE(res.reward == Approx(alive + (d->xpos[3 * torso] - x0) / 0.05 -
                                   0.5 * clipped_squares(a, 8) - (four ? 0.0 : 5e-4 * contact))
                                .margin(1e-9));
      REQUIRE((res.terminal == Terminal::kCollision) == !healthy);
      task.observe(obs.data());
      for (int i = 2; i < m->nq; ++i) REQUIRE(obs[i - 2] == static_cast<float>(d->qpos[i]));
      for (int i = 0; i < m->nv; ++i) REQUIRE(obs[13 + i] == static_cast<float>(d->qvel[i]));
      if (!four)
        for (int i = 0; i < 78; ++i) {
          REQUIRE(obs[27 + i] == static_cast<float>(std::clamp(d->cfrc_ext[6 + i], -1.0, 1.0)));
          touched = touched || obs[27 + i] != 0.0f;
        }
      if (res.terminal != Terminal::kNone) {
        falls += res.terminal == Terminal::kCollision;
        ++episodes;
        episode = Rng(6, Stream::kEpisode, episodes);
        task.reset(episode);
      }
    }
    CHECK(episodes >= 1);
    if (!four) CHECK(touched);  // the feet meet the floor: forces are observed
  }
  // resets: U(-0.1, 0.1) on every qpos entry and 0.1 N(0, 1) on every qvel entry; the
  // quaternion gets its noise too, and MuJoCo 2.2's mj_forward then normalises it in qpos
  LoadedTask loaded = load_task("ant");
  const mjModel* m = loaded.task->model();
  mjData* d = loaded.task->data();
  Moments q, v;
  for (int e = 0; e < 400; ++e) {
    Rng episode(8, Stream::kEpisode, e);
    loaded.task->reset(episode);
    for (int i = 0; i < m->nq; ++i)
      if (i < 3 || i > 6) q.add(d->qpos[i] - m->qpos0[i]);
    REQUIRE(std::hypot(std::hypot(d->qpos[3], d->qpos[4]), std::hypot(d->qpos[5], d->qpos[6])) ==
            Approx(1.0).margin(1e-12));
    REQUIRE(std::abs(d->qpos[4]) < 0.12);
    for (int i = 0; i < m->nv; ++i) v.add(d->qvel[i]);
  }
  CHECK((q.lo >= -0.1 && q.hi <= 0.1));
  CHECK(q.var() == Approx(0.01 / 3).epsilon(0.06));
  CHECK(v.var() == Approx(0.01).epsilon(0.06));
  CHECK(v.hi > 0.25);  // a normal's tail, not a uniform's
}
