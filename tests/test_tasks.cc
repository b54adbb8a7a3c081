// every registered task: loads, resets, steps random actions with finite, in-range observations;
// scene loading errors are messages, not exits
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "run_helpers.h"
#include "sim/registry.h"

using namespace superl;

TEST_CASE("every registered task steps 1000 random actions within its declared ranges",
          "[tasks]") {
  REQUIRE(task_specs().size() >= 2);
  for (const TaskSpec& spec : task_specs()) {
    DYNAMIC_SECTION(spec.name) {
      LoadedTask lt = load_task(spec.name);
      Task& task = *lt.task;
      const TaskInfo& info = task.info();
      CHECK(info.name == spec.name);
      REQUIRE(info.nobs > 0);
      REQUIRE(info.nact > 0);
      REQUIRE(static_cast<int>(info.obs_low.size()) == info.nobs);
      REQUIRE(static_cast<int>(info.obs_high.size()) == info.nobs);
      REQUIRE(static_cast<int>(info.obs_names.size()) == info.nobs);
      REQUIRE(static_cast<int>(info.action_names.size()) == info.nact);
      CHECK(info.max_steps > 0);
      CHECK(info.control_dt > 0.0);
      Rng rng(1, Stream::kTest);
      task.restart();
      int episodes = 0;
      Rng ep(1, Stream::kEpisode, episodes);
      task.reset(ep);
      std::vector<float> obs(info.nobs), values(info.nact);
      for (int step = 0; step < 1000; ++step) {
        task.observe(obs.data());
        for (int i = 0; i < info.nobs; ++i) {
          INFO("step " << step << " obs " << info.obs_names[i] << " = " << obs[i]);
          REQUIRE(std::isfinite(obs[i]));
          REQUIRE(obs[i] >= info.obs_low[i]);
          REQUIRE(obs[i] <= info.obs_high[i]);
        }
        Action a;
        if (info.discrete) {
          a = Action::discrete(static_cast<int>(rng.below(info.nact)));
        } else {
          for (auto& v : values) v = static_cast<float>(rng.uniform(-1, 1));
          a = Action::continuous(values.data());
        }
        StepResult s = task.step(a);
        REQUIRE(std::isfinite(s.reward));
        REQUIRE(std::isfinite(s.dense_reward));
        CHECK(s.terminal != Terminal::kDiverged);
        if (s.terminal != Terminal::kNone) {
          Rng next(1, Stream::kEpisode, ++episodes);
          task.reset(next);
        }
      }
      CHECK(episodes > 0);  // random driving ends some episodes within 1000 steps
    }
  }
}

TEST_CASE("a malformed MJCF file gives a clear error naming the file and MuJoCo's message",
          "[tasks]") {
  // in a folder of its own: the working directory is shared with other test runs
  test::TempRoot tmp;
  const std::string path = tmp.path + "/malformed.xml";
  {
    std::ofstream f(path);
    f << "<mujoco><worldbody><body name='a'><geom type='sphere' size='0.1'/></worldbody></mujoco>";
  }
  REQUIRE(std::ifstream(path).good());
  std::string msg;
  try {
    Scene::load(path);
  } catch (const Error& e) {
    msg = e.what();
  }
  // the file, and MuJoCo's own words for the unclosed <body> (tinyxml's error name, on one line)
  CHECK_THAT(msg, Catch::StartsWith("cannot load scene " + path + ": XML parse error"));
  CHECK_THAT(msg, Catch::Contains("XML_ERROR_MISMATCHED_ELEMENT"));
  CHECK(msg.find('\n') == std::string::npos);

  try {
    Scene::load("no/such/scene.xml");
    FAIL("missing file loaded");
  } catch (const Error& e) {
    CHECK_THAT(std::string(e.what()), Catch::Contains("no/such/scene.xml"));
  }
}

TEST_CASE("unknown task names list the valid ones", "[tasks]") {
  try {
    task_spec("underwater");
    FAIL("accepted an unknown task");
  } catch (const UsageError& e) {
    CHECK_THAT(std::string(e.what()), Catch::Contains("indoor") && Catch::Contains("aquatic"));
  }
}

TEST_CASE("tasks on one scene are independent: each its own mjData", "[tasks]") {
  for (const TaskSpec& spec : task_specs()) {
    DYNAMIC_SECTION(spec.name) {
      auto scene = Scene::load(default_scene_path(spec));
      auto a = spec.make(scene), b = spec.make(scene);
      CHECK(a->data() != b->data());
      CHECK(a->model() == b->model());
      Rng r1(5, Stream::kEpisode, 1), r2(5, Stream::kEpisode, 1);
      a->restart();
      b->restart();
      a->reset(r1);
      b->reset(r2);
      std::vector<float> oa(a->info().nobs), ob(b->info().nobs);
      a->observe(oa.data());
      b->observe(ob.data());
      CHECK(oa == ob);
    }
  }
}

TEST_CASE("indoor and aquatic are navigation tasks: success, fitness by targets, camera on target",
          "[tasks]") {
  for (const char* name : {"indoor", "aquatic"}) {
    DYNAMIC_SECTION(name) {
      LoadedTask lt = load_task(name);
      Task& task = *lt.task;
      CHECK(task.info().has_success);
      CHECK(task.info().fitness == Fitness::kSuccesses);  // the paper's: targets reached
      const NavigationTask* nav = navigation(task);
      REQUIRE(nav != nullptr);
      const mjModel* m = task.model();
      const int marker = m->body_mocapid[mj_name2id(m, mjOBJ_BODY, "target")];
      REQUIRE(marker >= 0);
      for (uint64_t episode = 0; episode < 3; ++episode) {
        Rng rng(5, Stream::kEpisode, episode);
        task.reset(rng);
        // the target is where the scene's marker stands, and the follow camera keeps it in view
        double target[2], focus[2] = {0, 0};
        nav->target_position(target);
        CHECK(target[0] == task.data()->mocap_pos[3 * marker + 0]);
        CHECK(target[1] == task.data()->mocap_pos[3 * marker + 1]);
        REQUIRE(task.camera_focus(focus));
        CHECK(focus[0] == target[0]);
        CHECK(focus[1] == target[1]);
      }
    }
  }
}
