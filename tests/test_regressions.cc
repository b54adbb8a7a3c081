// inputs that once crashed superl or the fuzz targets (tests/regressions/<target>/*, one file an
// input, format as the target's: tests/fuzz/fuzz_inputs.h) replayed through the same code the
// libFuzzer targets run: each must be handled without a crash, an internal error or a leak;
// and the checkpoint target's seeds (tests/fuzz/corpus/checkpoint) still read
#include <catch2/catch.hpp>
#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "cli/policy.h"
#include "fuzz/fuzz_inputs.h"
#include "core/fs.h"
#include "run/checkpoint.h"
#include "sim/registry.h"

namespace fs = std::filesystem;

TEST_CASE("fuzz regressions replay without a crash", "[fuzz]") {
  const std::string dir = "tests/regressions";
  REQUIRE(fs::is_directory(dir));
  int replayed = 0;
  for (const auto& target_dir : fs::directory_iterator(dir)) {
    if (!target_dir.is_directory()) continue;
    const std::string target = target_dir.path().filename().string();
    INFO("target " << target);
    const superl::fuzz::Input input = superl::fuzz::input_of(target);
    REQUIRE(input != nullptr);
    std::vector<fs::path> files;
    for (const auto& f : fs::directory_iterator(target_dir.path()))
      if (f.is_regular_file()) files.push_back(f.path());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      INFO("input " << f.string());
      const std::string bytes = superl::read_file(f.string());
      input(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
      ++replayed;
    }
  }
  CHECK(replayed > 0);
}

TEST_CASE("the checkpoint fuzz seeds still decode; those of format 4 build their policy bare",
          "[fuzz]") {
  // tests/fuzz/corpus/checkpoint: files of format 1 (no head) and 4 (a recorded head); a seed
  // that no longer decodes would leave the fuzzer at the first check
  const std::string dir = "tests/fuzz/corpus/checkpoint";
  REQUIRE(fs::is_directory(dir));
  int seeds = 0, with_head = 0;
  for (const auto& f : fs::directory_iterator(dir)) {
    if (!f.is_regular_file()) continue;
    INFO("seed " << f.path().string());
    const superl::PolicyCheckpoint ck = superl::load_checkpoint(f.path().string());
    ++seeds;
    if (!ck.head) continue;
    ++with_head;
    superl::LoadedTask lt = superl::load_task(ck.task);
    // no config: the algorithm's defaults with the recorded head over them
    const auto policy = superl::checkpoint_policy(ck, nullptr, lt.task->info(), f.path().string());
    CHECK(policy->output_head() == *ck.head);
    const std::string bytes = superl::read_file(f.path().string());
    superl::fuzz::checkpoint_input(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  }
  CHECK(seeds >= 7);
  CHECK(with_head >= 3);
}
