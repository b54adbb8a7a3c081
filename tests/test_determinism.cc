// same seed -> byte-identical checkpoints and CSV rows for 1, 2 and 4 threads, for every
// algorithm; another seed -> other results
#include <catch2/catch.hpp>

#include "run_helpers.h"

using namespace superl;
using namespace superl::test;

TEST_CASE("every algorithm: 1, 2 and 4 threads give byte-identical runs, seeds differ",
          "[determinism]") {
  TempRoot tmp;
  struct Case {
    const AlgoSpec* algo;
    std::string task;
    std::string extra;  // more keys set, "k=v,k=v"
  };
  std::vector<Case> cases;
  for (const AlgoSpec& algo : algo_specs()) {
    cases.push_back(
        {&algo, algo.has_learner() && !algo.learner_spec().continuous ? "indoor" : "aquatic", ""});
    // PPO on locomotion, with its normalisers (the task's presets), on one environment and on
    // three whose physics the threads share
    if (algo.has_learner() && algo.learner == "ppo") {
      cases.push_back({&algo, "hopper", ""});
      cases.push_back({&algo, "hopper", "ppo.envs=3"});
    }
  }
  for (const Case& c : cases) {
    const AlgoSpec& algo = *c.algo;
    const std::string& task = c.task;
    DYNAMIC_SECTION(algo.name << " on " << task << (c.extra.empty() ? "" : " ") << c.extra) {
      // a standalone strategy (ga) plays 8 episodes a generation in tiny_run: 2 generations
      const int episodes = algo.has_learner() ? 6 : 16, every = episodes / 2;
      std::vector<TrainResult> runs;
      for (int threads : {1, 2, 4}) {
        TrainOptions opt = tiny_run(task, algo.name, episodes, tmp.path, 7, threads);
        if (!c.extra.empty()) set_keys(opt, c.extra);
        opt.checkpoint_every = every;
        runs.push_back(train(opt));
      }
      TrainOptions other = tiny_run(task, algo.name, episodes, tmp.path, 8, 2);
      if (!c.extra.empty()) set_keys(other, c.extra);
      other.checkpoint_every = every;
      const TrainResult seed8 = train(other);
      const std::string& one = runs[0].folder;
      if (algo.genetic()) REQUIRE(runs[0].evaluations == (algo.has_learner() ? 3 : 2));
      for (size_t i = 1; i < runs.size(); ++i) {
        const std::string& f = runs[i].folder;
        CHECK(read_file(f + "/checkpoints/final.ckpt") == read_file(one + "/checkpoints/final.ckpt"));
        // every checkpoint, the periodic one and best.ckpt included (with several environments
        // two episodes may end in one step: it is named by the count after the step)
        const std::vector<std::string> files = list_folder(one + "/checkpoints");
        CHECK(files.size() == 3u);
        CHECK(list_folder(f + "/checkpoints") == files);
        for (const std::string& name : files)
          CHECK(read_file(f + "/checkpoints/" + name) == read_file(one + "/checkpoints/" + name));
        CHECK(csv_rows(f + "/episodes.csv") == csv_rows(one + "/episodes.csv"));
        if (algo.genetic()) CHECK(csv_rows(f + "/genetic.csv") == csv_rows(one + "/genetic.csv"));
      }
      CHECK(read_file(seed8.folder + "/checkpoints/final.ckpt") !=
            read_file(one + "/checkpoints/final.ckpt"));
      CHECK(csv_rows(seed8.folder + "/episodes.csv") != csv_rows(one + "/episodes.csv"));
    }
  }
}
