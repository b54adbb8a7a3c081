// inputs that once crashed superl or the fuzz targets (tests/regressions/<target>/*, one file an
// input, format as the target's: tests/fuzz/fuzz_inputs.h) replayed through the same code the
// libFuzzer targets run: each must be handled without a crash, an internal error or a leak
#include <catch2/catch.hpp>
#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "fuzz/fuzz_inputs.h"
#include "core/fs.h"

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
