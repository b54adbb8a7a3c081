#include "fuzz_inputs.h"

#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>

#include "core/config.h"
#include "core/error.h"
#include "rl/ppo/ppo.h"
#include "run/algorithms.h"
#include "run/checkpoint.h"
#include "sim/registry.h"
#include "cli/policy.h"
#include "cli/verify.h"

// src/cli/main.cc built a second time with -DSUPERL_FUZZ_CLI -Dmain=superl_cli_main: parses and
// validates, never runs a command
int superl_cli_main(int argc, char** argv);

namespace superl::fuzz {

namespace {

// a failed SUPERL_CHECK is a bug in superl whatever the input
void check_not_internal(const Error& e) {
  if (std::string(e.what()).rfind("internal error", 0) == 0) {
    std::fprintf(stderr, "fuzz: %s\n", e.what());
    std::abort();
  }
}

// the tasks' interfaces, loaded once
const TaskInfo& task_info(const std::string& name) {
  static std::map<std::string, LoadedTask> tasks;
  auto it = tasks.find(name);
  if (it == tasks.end()) it = tasks.emplace(name, load_task(name)).first;
  return it->second.task->info();
}

}  // namespace

void checkpoint_input(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    const PolicyCheckpoint ck = decode_checkpoint(bytes, "fuzz.ckpt");
    // what a decoded checkpoint must allow: its network built, its genome copied and run
    Mlp net(ck.sizes, ck.acts);
    if (static_cast<size_t>(net.nparams()) != ck.genome.size()) {
      std::fprintf(stderr, "fuzz: decoded genome of %zu floats for a network of %d\n",
                   ck.genome.size(), net.nparams());
      std::abort();
    }
    std::copy(ck.genome.begin(), ck.genome.end(), net.params());
    std::vector<float> x(net.nin(), 0.5f), y(net.nout());
    net.forward(x.data(), y.data());
    const TaskInfo& info = task_info(ck.task);
    // eval's and render's greedy policy of it: the learner built with its recorded head
    // (rejects shapes and heads the algorithm does not build), then one action
    try {
      const std::unique_ptr<Policy> policy = checkpoint_policy(ck, nullptr, info, "fuzz.ckpt");
      std::vector<float> obs(info.nobs, 0.5f), values(info.nact);
      int index = 0;
      policy->act(obs.data(), &index, values.data());
    } catch (const Error& e) {
      check_not_internal(e);
    }
    // verify's acting network of it, on its task (rejects shapes that do not fit)
    const VerifyTarget target = make_verify_target(ck, nullptr, info, "fuzz.ckpt");
    std::vector<double> xd(info.nobs, 0.0);
    std::vector<float> out(info.nact + 1);
    target.float_outputs(xd.data(), out.data());
  } catch (const Error& e) {
    check_not_internal(e);
  }
}

void config_input(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  RunConfig cfg;
  Config c;
  cfg.bind(c);
  try {
    c.load_string(text, "fuzz.toml");
  } catch (const Error& e) {
    check_not_internal(e);
    return;
  }
  // an accepted config writes itself back, and that text reads back to itself
  const std::string written = c.to_toml();
  RunConfig again;
  Config c2;
  again.bind(c2);
  try {
    c2.load_string(written, "written.toml");
  } catch (const Error& e) {
    std::fprintf(stderr, "fuzz: the written config does not load: %s\n", e.what());
    std::abort();
  }
  if (c2.to_toml() != written) {
    std::fprintf(stderr, "fuzz: the written config does not read back to itself\n");
    std::abort();
  }
  try {
    cfg.learner_values<PpoConfig>().validate();
  } catch (const Error& e) {
    check_not_internal(e);
  }
}

std::vector<std::string> cli_arguments(const uint8_t* data, size_t size) {
  std::vector<std::string> args;
  std::string cur;
  for (size_t i = 0; i < size && args.size() < 64; ++i) {
    if (data[i] == '\n') {
      args.push_back(cur);
      cur.clear();
    } else {
      cur += static_cast<char>(data[i]);
    }
  }
  if (!cur.empty() && args.size() < 64) args.push_back(cur);
  return args;
}

void cli_input(const uint8_t* data, size_t size) {
  std::vector<std::string> args = cli_arguments(data, size);
  args.insert(args.begin(), "superl");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  superl_cli_main(static_cast<int>(args.size()), argv.data());
}

Input input_of(const std::string& target) {
  if (target == "checkpoint") return checkpoint_input;
  if (target == "config") return config_input;
  if (target == "cli") return cli_input;
  return nullptr;
}

std::vector<std::string> target_names() { return {"checkpoint", "config", "cli"}; }

}  // namespace superl::fuzz
