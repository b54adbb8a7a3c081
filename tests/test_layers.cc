// the architecture as the includes draw it: no file includes a file of a higher layer
// (core -> nn, sim -> rl -> evo -> run -> io -> verify -> cli; nn and sim do not include each
// other), and a task, learner or strategy folder is included from outside it only by its
// registry
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <string>
#include <vector>

#include "run_helpers.h"

namespace fs = std::filesystem;

namespace {

// the layer of a folder under src/
const std::map<std::string, int> kLayer = {{"core", 0}, {"nn", 1},  {"sim", 1},
                                           {"rl", 2},   {"evo", 3}, {"run", 4},
                                           {"io", 5},   {"verify", 6}, {"cli", 7}};

struct Include {
  std::string file;  // relative to src/
  int line;
  std::string target;  // the included path, e.g. "rl/ppo/ppo.h"
};

std::vector<Include> includes_of_src() {
  const fs::path src = fs::path(superl::model_dir()) / ".." / "src";
  std::vector<Include> out;
  const std::regex inc("^#include \"([a-z_0-9/]+\\.h)\"");
  for (const auto& e : fs::recursive_directory_iterator(src)) {
    if (!e.is_regular_file()) continue;
    const std::string rel = fs::relative(e.path(), src).generic_string();
    std::ifstream in(e.path());
    int n = 0;
    for (std::string l; std::getline(in, l);) {
      ++n;
      std::smatch m;
      if (std::regex_search(l, m, inc)) out.push_back({rel, n, m[1]});
    }
  }
  return out;
}

std::string top(const std::string& path) { return path.substr(0, path.find('/')); }

}  // namespace

TEST_CASE("no include runs up a layer", "[layers]") {
  const auto all = includes_of_src();
  REQUIRE(all.size() > 100);  // the sources were found
  int checked = 0;
  for (const Include& i : all) {
    const auto from = kLayer.find(top(i.file)), to = kLayer.find(top(i.target));
    if (to == kLayer.end()) continue;  // a generated header (superl_build.h, lcmtypes)
    REQUIRE(from != kLayer.end());
    INFO(i.file << ":" << i.line << " includes " << i.target);
    CHECK(to->second <= from->second);
    if (from->second == to->second) CHECK((top(i.file) == top(i.target) || to->first == "core"));
    ++checked;
  }
  CHECK(checked > 100);
}

TEST_CASE("a task, learner or strategy folder is known only to its registry", "[layers]") {
  // the plug-in folders and who may include them from outside
  const std::vector<std::string> plugins = {"sim/tasks/", "rl/ppo/", "rl/rainbow/",
                                            "evo/supe_rl/"};
  const std::vector<std::string> allowed = {"sim/registry.cc", "rl/registry.cc",
                                            "evo/registry.cc"};
  for (const Include& i : includes_of_src()) {
    for (const std::string& p : plugins) {
      if (i.target.compare(0, p.size(), p) != 0) continue;
      if (i.file.compare(0, p.size(), p) == 0) continue;  // inside its own folder
      INFO(i.file << ":" << i.line << " includes " << i.target);
      CHECK(std::find(allowed.begin(), allowed.end(), i.file) != allowed.end());
    }
  }
}
