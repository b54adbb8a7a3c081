// a short `train` run writes every file of a run folder with the documented columns, and the
// same seed gives the same rows for any thread count
#include <catch2/catch.hpp>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/fs.h"
#include "run/algorithms.h"
#include "run/checkpoint.h"
#include "run/trainer.h"
#include "evo/supe_rl/supe_rl.h"
#include "run_helpers.h"

using namespace superl;

namespace {

using test::lines_of;
using test::TempRoot;
using test::without_wall;

TrainResult short_run(const std::string& task, const std::string& algo, int threads,
                      const std::string& out, int episodes, int seed = 7) {
  return train(test::tiny_run(task, algo, episodes, out, seed, threads));
}

}  // namespace

TEST_CASE("a short train run writes every file with the documented columns", "[train]") {
  TempRoot tmp;
  const std::string root = tmp.path;
  TrainResult r = short_run("aquatic", "gppo", 2, root, 6);
  const std::string f = r.folder;
  CHECK(path_exists(f + "/config.toml"));
  CHECK(path_exists(f + "/summary.json"));
  CHECK(path_exists(f + "/checkpoints/final.ckpt"));
  auto ep = lines_of(f + "/episodes.csv");
  REQUIRE(ep.size() == 7);  // header + 6 episodes
  // the documented columns (README, run folder table), spelled out here: a renamed or moved
  // column breaks the scripts that read these files
  CHECK(ep[0] == "episode,env_steps,steps,reward,dense_reward,success,reason,success_rate,"
                 "exploration,wall_s");
  for (int e = 1; e <= 6; ++e) CHECK(ep[e].rfind(std::to_string(e) + ",", 0) == 0);
  auto ge = lines_of(f + "/genetic.csv");
  REQUIRE(ge.size() == 4);  // header + evaluations after episodes 2, 4, 6
  for (int k = 1; k <= 3; ++k) CHECK(ge[k].rfind(std::to_string(2 * k) + ",", 0) == 0);
  CHECK(ge[0] == "episode,generation,mut_p,agent_fitness,best_fitness,winner,updated,"
                 "cumulative_updates,transitions_shared,eval_wall_s");
  const std::string summary = read_file(f + "/summary.json");
  for (const char* key : {"final_success_rate", "best_success_rate", "episodes", "env_steps",
                          "wall_seconds", "env_steps_per_second", "genetic_updates"})
    CHECK(summary.find(std::string("\"") + key + "\"") != std::string::npos);
  PolicyCheckpoint ck = load_checkpoint(f + "/checkpoints/final.ckpt");
  CHECK(ck.task == "aquatic");
  CHECK(ck.algo == "gppo");
  CHECK(ck.sizes == std::vector<int>({3, 32, 32, 2}));
  // the resolved config reads back
  RunConfig back;
  Config c;
  back.bind(c);
  c.load_file(f + "/config.toml");
  CHECK(back.run.seed == 7);
  CHECK(back.strategy_as<SupeRlSettings>().values.every == 2);
}

TEST_CASE("same seed, any thread count: identical rows and checkpoint", "[train]") {
  TempRoot tmp;
  const std::string root = tmp.path;
  for (const char* algo : {"gppo", "sgrainbow"}) {
    DYNAMIC_SECTION(algo) {
      const std::string task = std::string(algo) == "gppo" ? "aquatic" : "indoor";
      TrainResult one = short_run(task, algo, 1, root, 4);
      TrainResult two = short_run(task, algo, 2, root, 4);
      TrainResult other = short_run(task, algo, 2, root, 4, 8);
      auto e1 = without_wall(lines_of(one.folder + "/episodes.csv"));
      auto e2 = without_wall(lines_of(two.folder + "/episodes.csv"));
      auto e3 = without_wall(lines_of(other.folder + "/episodes.csv"));
      CHECK(e1 == e2);
      CHECK(e1 != e3);
      CHECK(without_wall(lines_of(one.folder + "/genetic.csv")) ==
            without_wall(lines_of(two.folder + "/genetic.csv")));
      CHECK(read_file(one.folder + "/checkpoints/final.ckpt") ==
            read_file(two.folder + "/checkpoints/final.ckpt"));
      CHECK(read_file(one.folder + "/checkpoints/final.ckpt") !=
            read_file(other.folder + "/checkpoints/final.ckpt"));
    }
  }
}
