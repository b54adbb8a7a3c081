// golden values: short runs of every algorithm on its tasks give the numbers they gave before
// the architecture refactor, on 1 and on 2 threads. The determinism and resume tests compare
// the code with itself; this one compares it with recorded values, so a refactor that moves a
// number (a draw from another stream, a reordered sum, a changed default) fails here.
//
// What is pinned, as FNV-1a 64 hashes: episodes.csv and genetic.csv without their wall-clock
// column, and the policy weights of checkpoints/final.ckpt (the floats, not the section around
// them). The values hold for one build: the compiler, its flags and the library versions below.
// Any other build (make asan's -O1, ARCH=-march=native, another compiler) gives other float
// results, and the test then only warns, naming the difference.
//
// A change that moves numbers on purpose refreshes the table in the same commit: run
//   SUPERL_GOLDEN_PRINT=1 build/superl_tests "[golden]"
// and paste the printed rows (and raise kNumericsVersion in run/run_state.h, so that runs do not
// resume across the change).
#include <catch2/catch.hpp>

#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "core/config.h"
#include "core/fs.h"
#include "run/algorithms.h"
#include "run/checkpoint.h"
#include "run/trainer.h"
#include "run_helpers.h"
#include "sim/registry.h"

using namespace superl;

namespace {

struct Golden {
  const char* task;
  const char* algo;
  int episodes;
  uint64_t episodes_csv;  // episodes.csv without wall_s
  uint64_t genetic_csv;   // genetic.csv without eval_wall_s (0: no genetic.csv)
  uint64_t weights;       // the policy section's floats
};

// recorded with SUPERL_GOLDEN_PRINT=1 on the build above (the same on 1 and 2 threads)
const Golden kGolden[] = {
    {"aquatic", "ppo", 30, 0x11bb2fe207fb3f4cull, 0, 0x5a11d2e723c71af7ull},        // success 0.60
    {"aquatic", "gppo", 30, 0x08d92d779b9ff47aull, 0x7e8967d35a2d08e2ull, 0xf7641e15935873a5ull},  // 2/10 updates
    {"indoor", "ppo", 30, 0x4446a5093c33f5aeull, 0, 0xfbe105cd27431aaaull},         // success 0.23
    {"indoor", "gppo", 30, 0x703e9e70268cdb27ull, 0xe030ba9d640727c9ull, 0xe51abae14ec010b8ull},   // 6/10 updates
    {"indoor", "rainbow", 30, 0x54a93e453ec6aa4full, 0, 0x366ef4adf6386718ull},     // success 0.13
    {"indoor", "grainbow", 30, 0x39a32b6f66ddc4ccull, 0x9cb4fe41a99adaafull, 0x4dcf2f33565406b3ull},  // 3/10
    {"indoor", "sgrainbow", 30, 0x91c8e3e27a518b95ull, 0xbc0b6c2143195e76ull, 0xfd9e20b04d81ea61ull},  // 2/10
};

uint64_t hash_lines(const std::vector<std::string>& lines) {
  uint64_t h = fnv1a64("", 0);
  for (const std::string& l : lines) {
    h = fnv1a64(l.data(), l.size(), h);
    h = fnv1a64("\n", 1, h);
  }
  return h;
}

// a short run with every setting spelled out here, so that the table does not move when test
// helpers change: a genetic evaluation every 3 episodes of 6 children on 2 episodes, PPO
// rollouts of 64 steps, Rainbow updating after 100 steps
TrainResult golden_run(const Golden& g, int threads, const std::string& out) {
  TrainOptions opt;
  const AlgoSpec& a = algo_spec(g.algo);
  // scenes where successes come early, so that children win and genetic updates happen
  const bool indoor = std::string(g.task) == "indoor";
  const std::string scene = test::edited_scene(
      g.task,
      indoor ? std::vector<std::pair<std::string, std::string>>{{"indoor_success_radius", "0.45"},
                                                                {"indoor_start", "-1.5 -1.5 45"}}
             : std::vector<std::pair<std::string, std::string>>{{"aquatic_success_radius", "1.45"},
                                                                {"aquatic_target_distance", "1.5 1.6"}},
      out + "/" + g.task + "_easy.xml");
  LoadedTask lt = load_task(g.task, scene);
  opt.config.apply_algo_defaults(a, lt.task->info());
  opt.config.run.scene = scene;
  Config c;
  opt.config.bind(c);
  test::set_read(c, {"run.seed=5", "run.episodes=" + std::to_string(g.episodes),
                     "genetic.every=3", "genetic.population=6", "genetic.eval_episodes=2",
                     "ppo.horizon=64", "ppo.minibatch=32", "rainbow.warmup_steps=100"});
  opt.config_text = c.to_toml();
  opt.out = out;
  opt.threads = threads;
  opt.quiet = true;
  return train(opt);
}

}  // namespace

TEST_CASE("golden values: short runs of every algorithm give the recorded numbers",
          "[golden]") {
  const bool print = std::getenv("SUPERL_GOLDEN_PRINT") != nullptr;
  const std::string diff = test::golden_build_difference();
  if (!diff.empty() && !print) {
    WARN("golden values skipped: this build differs from the one they were recorded on: " + diff);
    return;
  }
  test::TempRoot tmp;
  for (const Golden& g : kGolden) {
    for (int threads : {1, 2}) {
      DYNAMIC_SECTION(g.task << "/" << g.algo << " on " << threads << " threads") {
        const TrainResult r = golden_run(g, threads, tmp.path);
        const uint64_t episodes = hash_lines(test::csv_rows(r.folder + "/episodes.csv"));
        const uint64_t genetic = path_exists(r.folder + "/genetic.csv")
                                     ? hash_lines(test::csv_rows(r.folder + "/genetic.csv"))
                                     : 0;
        const PolicyCheckpoint ck = load_checkpoint(r.folder + "/checkpoints/final.ckpt");
        const uint64_t weights = fnv1a64(ck.genome.data(), ck.genome.size() * sizeof(float));
        if (print) {
          std::printf("    {\"%s\", \"%s\", %d, 0x%016" PRIx64 "ull, 0x%016" PRIx64
                      "ull, 0x%016" PRIx64 "ull},  // %d threads, success %.2f, updates %d/%d\n",
                      g.task, g.algo, g.episodes, episodes, genetic, weights, threads,
                      r.final_success_rate, r.genetic_updates, r.evaluations);
          continue;
        }
        CHECK(episodes == g.episodes_csv);
        CHECK(genetic == g.genetic_csv);
        CHECK(weights == g.weights);
      }
    }
  }
}
